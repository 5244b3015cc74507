"""The kernel decomposition of L and of the closed loop.

L is a sum over robots, bodies and obstacles of small terms, and its
gradient follows the same structure (reverse mode, done by hand at the level
of whole terms).  Each kernel below is one such term: a few inputs, built
from :mod:`mmgen.model` with a backend's symbols, differentiated exactly by
that backend, and emitted as a small C function.  The emitted C runs loops
over robots, bodies and obstacles around the kernels (templates/solver.c.j2),
which keeps the code size independent of N, q and z.

The adjoint of the body centres is the one idea that makes this exact: the
loops accumulate lambda_im = dL/d(x_im, y_im) over every term that reads
body m of robot i (each already multiplied by the F_j that owns it), and the
robot kernel differentiates

    Phi_i(q_i, e_i) = F_i (1 + R_i) + (F_i + eps) R_i^lim(th_i, e_i)
                      + sum_r e_ir + sum_m lambda_im . c_im(q_i)

with R_i and lambda_im held at their current values: grad Phi_i equals
grad L restricted to robot i's coordinates, so G = J^T grad_q L, the g terms
and the controls of Theorem 1 are exact.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

from . import model, printed
from .layout import terms_layout
from .shape import Shape


@dataclass(frozen=True)
class KernelSpec:
    name: str
    doc: str
    inputs: tuple          # ((name, size), ...)
    outputs: tuple         # ((name, size), ...)
    build: Callable        # build(ops, grad, inputs: dict[str, list]) -> dict[str, list]
    # Inputs that are symbols during differentiation only: after it the backend
    # replaces each by eliminate[name](ops, inputs) and drops it from the C arguments.
    eliminate: tuple = ()  # ((input name, replacement(ops, inputs) -> list), ...)


def _radii(shape: Shape) -> KernelSpec:
    B = shape.bodies

    def build(ops, grad, a):
        r = model.protective_radii(ops, a["link_length"], a["platform_width"][0], a["clearance"])
        return {"radius": r}

    return KernelSpec(
        "radii", "protective radii r_0..r_n of the bodies",
        (("link_length", B), ("platform_width", 1), ("clearance", 3)),
        (("radius", B),), build)


def _ellipse_frame(shape: Shape) -> KernelSpec:
    def build(ops, grad, a):
        return {"frame": list(model.ellipse_frame(ops, a["ellipse"][4]))}

    return KernelSpec(
        "ellipse_frame", "cos and sin of an ellipse's rotation, once per ellipse",
        (("ellipse", 5),), (("frame", 2),), build)


def _robot_kinematics(shape: Shape) -> KernelSpec:
    n, B = shape.n, shape.bodies

    def build(ops, grad, a):
        q = a["state"][: n + 3]
        centres = model.body_centres(ops, q[0], q[1], a["link_length"], q[2:n + 3])
        flat = [coord for c in centres for coord in c]
        return {"centres": flat, "attraction": [model.target_attraction(q[0], q[1], a["target"])]}

    return KernelSpec(
        "robot_kinematics", "body centres (x_im, y_im) and F_i of one robot",
        (("state", shape.robot_state_size), ("link_length", B), ("target", 2)),
        (("centres", 2 * B), ("attraction", 1)), build)


def _body_wall(shape: Shape) -> KernelSpec:
    def build(ops, grad, a):
        cx, cy = a["centre"]
        W = model.wall_avoidance(cx, cy, a["radius"][0], *a["eta"])
        value = model.inverse_sum(a["alpha"], W)
        return {"value": [value], "adjoint": grad(a["weight"][0] * value, a["centre"]),
                "avoidance": W}

    return KernelSpec(
        "body_wall", "sum_s alpha_is / W_is of one body, weighted gradient in its centre",
        (("centre", 2), ("radius", 1), ("eta", 2), ("alpha", 4), ("weight", 1)),
        (("value", 1), ("adjoint", 2), ("avoidance", 4)), build)


def _body_ellipse(shape: Shape) -> KernelSpec:
    def build(ops, grad, a):
        cx, cy = a["centre"]
        o1, o2 = a["ellipse"][:2]
        EO = model.ellipse_avoidance_scaled(cx, cy, o1, o2, *a["frame"], *a["scale"])
        value = a["gamma"][0] / EO
        return {"value": [value], "adjoint": grad(a["weight"][0] * value, a["centre"]),
                "avoidance": [EO]}

    return KernelSpec(
        "body_ellipse", "gamma_iml / EO_iml of one body and one ellipse",
        (("centre", 2), ("ellipse", 5), ("frame", 2), ("scale", 2), ("gamma", 1), ("weight", 1)),
        (("value", 1), ("adjoint", 2), ("avoidance", 1)), build)


def _ellipse_scale(shape: Shape) -> KernelSpec:
    def build(ops, grad, a):
        A, B = a["ellipse"][2:4]
        return {"scale": list(model.ellipse_scales(A, B, a["radius"][0]))}

    return KernelSpec(
        "ellipse_scale", "1/(A_l + r_m)^2 and 1/(B_l + r_m)^2, once per ellipse and body",
        (("ellipse", 5), ("radius", 1)), (("scale", 2),), build)


def _rod_frame(shape: Shape) -> KernelSpec:
    def build(ops, grad, a):
        return {"frame": list(model.rod_frame(*a["rod"]))}

    return KernelSpec(
        "rod_frame", "a rod's direction and direction / squared length q_k, once per rod",
        (("rod", 4),), (("frame", 4),), build)


def _body_rod(shape: Shape) -> KernelSpec:
    def build(ops, grad, a):
        # lambda is a symbol while differentiating: dRO/dlambda = 0 where lambda is
        # interior (the closest point minimises the distance) and dlambda/dx = 0 where
        # it is clamped, so holding it fixed gives the exact gradient without
        # differentiating through the saturation.
        cx, cy = a["centre"]
        a1, b1 = a["rod"][:2]
        da, db = a["frame"][:2]
        c, d = model.rod_point(a1, b1, da, db, a["lambda"][0])
        RO = model.rod_distance(cx, cy, a["radius"][0], c, d)
        value = a["sigma"][0] / RO
        return {"value": [value], "adjoint": grad(a["weight"][0] * value, a["centre"]),
                "avoidance": [RO]}

    def saturated_lambda(ops, a):
        q1, q2 = a["frame"][2:4]
        return [model.rod_parameter(ops, *a["centre"], *a["rod"][:2], q1, q2)]

    return KernelSpec(
        "body_rod", "sigma_imk / RO_imk of one body and one rod",
        (("centre", 2), ("radius", 1), ("rod", 4), ("frame", 4), ("sigma", 1), ("weight", 1),
         ("lambda", 1)),
        (("value", 1), ("adjoint", 2), ("avoidance", 1)), build,
        eliminate=(("lambda", saturated_lambda),))


def _body_pair(shape: Shape) -> KernelSpec:
    def build(ops, grad, a):
        MO = model.pair_avoidance(*a["centre_a"], a["radius_a"][0], *a["centre_b"], a["radius_b"][0])
        value_a = a["phi_ab"][0] / MO
        value_b = a["phi_ba"][0] / MO
        weighted = a["weight_a"][0] * value_a + a["weight_b"][0] * value_b
        return {"value_a": [value_a], "value_b": [value_b],
                "adjoint_a": grad(weighted, a["centre_a"]),
                "adjoint_b": grad(weighted, a["centre_b"]),
                "avoidance": [MO]}

    return KernelSpec(
        "body_pair", "phi_muij / MO_muij and phi_umji / MO_muij of two bodies of two robots",
        (("centre_a", 2), ("radius_a", 1), ("centre_b", 2), ("radius_b", 1),
         ("phi_ab", 1), ("phi_ba", 1), ("weight_a", 1), ("weight_b", 1)),
        (("value_a", 1), ("value_b", 1), ("adjoint_a", 2), ("adjoint_b", 2), ("avoidance", 1)),
        build)




def _robot_closure(shape: Shape, controller: str = "exact", terms=None) -> KernelSpec:
    """``terms``: the named-terms layout it writes (a mixed fleet's, padded to its largest
    robot: the slots of the bodies this robot lacks are 0); default ``shape``'s own."""
    n, B = shape.n, shape.bodies
    terms = terms or terms_layout(shape)

    def build(ops, grad, a):
        state, ll = a["state"], a["link_length"]
        q = state[: n + 3]
        nu = state[n + 3:]
        e = a["kinetic"]                       # independent symbols, replaced by nu^2/2 below
        # the robot's own limits, read from their per-robot fields of p
        limits = model.RobotGeometry(ll, None, None, a["vmax"][0], a["phi_max"][0], a["wmax"],
                                     a["limit_floor"][0])
        floor = limits.limit_floor
        theta = q[2:]
        F = model.target_attraction(q[0], q[1], a["target"])
        lim, U, S = model.limit_barriers(ops, e, theta, limits, a["beta"], a["xi"])
        local = model.robot_lyapunov(F, e, a["barrier"][0], lim, floor)
        centres = model.body_centres(ops, q[0], q[1], ll, theta)
        coupling = 0
        for m, (cx, cy) in enumerate(centres):
            coupling = coupling + a["adjoint"][2 * m] * cx + a["adjoint"][2 * m + 1] * cy
        phi_total = local + coupling
        grad_q = grad(phi_total, q)
        g = grad(phi_total, e)
        direct = grad(local, q)                  # body centres held fixed
        J = model.velocity_map(ops, ll, theta)
        G = [model.sum_list([J[r][c] * grad_q[r] for r in range(n + 3)]) for c in range(n + 2)]
        delta = a["delta"]
        u = [-(delta[c] * nu[c] + G[c]) / g[c] for c in range(n + 2)]
        qdot = [model.sum_list([J[r][c] * nu[c] for c in range(n + 2)]) for r in range(n + 3)]
        named = [0] * terms.size
        named[terms["f_1"].offset] = direct[0]
        named[terms["f_2"].offset] = direct[1]
        for k in range(2 * B):
            named[terms["f_body"].offset + k] = a["adjoint"][k]
        for m in range(B):
            named[terms["g_theta"].offset + m] = direct[2 + m]
            named[terms["g_omega"].offset + m] = g[1 + m]
            named[terms["G_omega"].offset + m] = G[1 + m]
        named[terms["g_v"].offset] = g[0]
        named[terms["G_1"].offset] = G[0]
        if controller == "printed":
            u, named = _printed_closure(ops, shape, a, F, U, S, terms)
        return {
            "xdot": qdot + u,
            "gradient": list(grad_q) + [nu[c] * g[c] for c in range(n + 2)],
            "controls": u,
            "terms": named,
            "lyapunov": [local],
            "speed": U,
            "joint": S,
        }

    inputs = (("state", shape.robot_state_size), ("link_length", B), ("vmax", 1), ("phi_max", 1),
              ("wmax", n), ("limit_floor", 1),
              ("target", 2), ("beta", n + 2), ("xi", 2 * n - 1), ("delta", n + 2),
              ("barrier", 1), ("adjoint", 2 * B))
    doc = "exact G = J^T grad_q L, g terms, controls of Theorem 1 and xdot of one robot"
    if controller == "printed":
        inputs += (("printed_adjoint", 2 * B),)
        doc = ("exact L and gradient; the paper's printed terms, G, g and controls of Theorem 1"
               " and the xdot they give, of one robot")
    return KernelSpec(
        "robot_closure", doc, inputs + (("kinetic", n + 2),),
        (("xdot", shape.robot_state_size), ("gradient", shape.robot_state_size),
         ("controls", n + 2), ("terms", terms.size), ("lyapunov", 1),
         ("speed", n + 2), ("joint", 2 * n - 1)),
        build,
        eliminate=(("kinetic", lambda ops, a: kinetic_of_state(shape, a["state"])),))


def _robot_plant(shape: Shape) -> KernelSpec:
    """System (1) with the accelerations given, not computed: the plant a sampled controller drives."""
    n, B = shape.n, shape.bodies

    def build(ops, grad, a):
        state = a["state"]
        theta, nu = state[2:n + 3], state[n + 3:]
        J = model.velocity_map(ops, a["link_length"], theta)
        qdot = [model.sum_list([J[r][c] * nu[c] for c in range(n + 2)]) for r in range(n + 3)]
        return {"xdot": qdot + list(a["controls"])}

    return KernelSpec(
        "robot_plant", "system (1) of one robot with given accelerations u: xdot = (J(q) nu, u)",
        (("state", shape.robot_state_size), ("link_length", B), ("controls", n + 2)),
        (("xdot", shape.robot_state_size),), build)


def _per_link_count(shape: Shape, make) -> list[KernelSpec]:
    """The robot kernels ``make(robot_shape)``: one (named as today) for a uniform shape, one
    per distinct link count n_k of a mixed one, named <kernel>_n<k> and built at n = n_k (the
    loops call robot i's own; every body kernel is shared)."""
    if shape.uniform:
        return [make(shape)]
    specs = []
    for k in shape.distinct_link_counts:
        spec = make(Shape(shape.N, k, shape.q, shape.z))
        specs.append(replace(spec, name=f"{spec.name}_n{k}"))
    return specs


def robot_kernel_name(shape: Shape, name: str, links: int) -> str:
    """The C kernel (without k_) that runs ``name`` for a robot of ``links`` links."""
    return name if shape.uniform else f"{name}_n{links}"


def kernel_specs(shape: Shape, controller: str = "exact") -> list[KernelSpec]:
    specs = (_per_link_count(shape, _radii) + _per_link_count(shape, _robot_kinematics)
             + [_body_wall(shape)])
    if shape.q:
        specs += [_ellipse_frame(shape), _ellipse_scale(shape), _body_ellipse(shape)]
    if shape.z:
        specs += [_rod_frame(shape), _body_rod(shape)]
    if shape.N > 1:
        specs.append(_body_pair(shape))
    if controller == "printed":
        specs += _printed_body_kernels(shape)
    terms = terms_layout(shape)
    specs += _per_link_count(shape, lambda robot: _robot_closure(robot, controller, terms))
    specs += _per_link_count(shape, _robot_plant)
    return specs


# ---------------------------------------------------------------------------
# The "printed" controller: the same loops, with the paper's printed f_i,2m+3,
# f_i,2m+4 summands (mmgen.printed) accumulated per body beside the exact
# adjoints, and the robot kernel composing the printed g, G and controls.

def _printed_body_kernels(shape: Shape) -> list[KernelSpec]:
    def wall(ops, grad, a):
        cx, cy = a["centre"]
        W = model.wall_avoidance(cx, cy, a["radius"][0], *a["eta"])
        F = a["weight"][0]
        return {"printed": [-F * printed.wall_brace_x(a["alpha"], W),
                            -F * printed.wall_brace_y(a["alpha"], W)]}

    def ellipse(ops, grad, a):
        cx, cy = a["centre"]
        r = a["radius"][0]
        o1, o2, A, B = a["ellipse"][:4]
        EO = model.ellipse_avoidance(cx, cy, r, o1, o2, A, B, *a["frame"])
        view = printed.EllipseView(a["gamma"][0], EO, o1, o2, A, B, *a["frame"])
        F = a["weight"][0]
        return {"printed": [-F * printed.ellipse_brace_x(view, cx, cy, r),
                            -F * printed.ellipse_brace_y(view, cx, cy, r)]}

    def rod(ops, grad, a):
        cx, cy = a["centre"]
        RO = model.rod_avoidance(ops, cx, cy, a["radius"][0], *a["rod"])
        c, d, q1, q2 = model.rod_closest_point(ops, cx, cy, *a["rod"])
        view = printed.RodView(a["sigma"][0], RO, c, d, *a["rod"], q1, q2)
        F = a["weight"][0]
        return {"printed": [printed.rod_term_x(F, view, cx, cy), printed.rod_term_y(F, view, cx, cy)]}

    def pair(ops, grad, a):
        (xa, ya), (xb, yb) = a["centre_a"], a["centre_b"]
        MO = model.pair_avoidance(xa, ya, a["radius_a"][0], xb, yb, a["radius_b"][0])
        Fa, Fb = a["weight_a"][0], a["weight_b"][0]
        seen_by_a = printed.PartnerView(Fb, xb, yb, a["phi_ab"][0], a["phi_ba"][0], MO)
        seen_by_b = printed.PartnerView(Fa, xa, ya, a["phi_ba"][0], a["phi_ab"][0], MO)
        return {"printed_a": [printed.partner_term_x(Fa, seen_by_a, xa),
                              printed.partner_term_y(Fa, seen_by_a, ya)],
                "printed_b": [printed.partner_term_x(Fb, seen_by_b, xb),
                              printed.partner_term_y(Fb, seen_by_b, yb)]}

    specs = [KernelSpec(
        "printed_body_wall", "printed wall summands of f_i,2m+3 and f_i,2m+4 of one body",
        (("centre", 2), ("radius", 1), ("eta", 2), ("alpha", 4), ("weight", 1)),
        (("printed", 2),), wall)]
    if shape.q:
        specs.append(KernelSpec(
            "printed_body_ellipse", "printed ellipse summands of f_i,2m+3 and f_i,2m+4",
            (("centre", 2), ("radius", 1), ("ellipse", 5), ("frame", 2), ("gamma", 1), ("weight", 1)),
            (("printed", 2),), ellipse))
    if shape.z:
        specs.append(KernelSpec(
            "printed_body_rod", "printed rod summands of f_i,2m+3 and f_i,2m+4",
            (("centre", 2), ("radius", 1), ("rod", 4), ("sigma", 1), ("weight", 1)),
            (("printed", 2),), rod))
    if shape.N > 1:
        specs.append(KernelSpec(
            "printed_body_pair", "printed other-robot summands of f_i,2m+3, f_i,2m+4 for both bodies",
            (("centre_a", 2), ("radius_a", 1), ("centre_b", 2), ("radius_b", 1),
             ("phi_ab", 1), ("phi_ba", 1), ("weight_a", 1), ("weight_b", 1)),
            (("printed_a", 2), ("printed_b", 2)), pair))
    return specs


def _printed_closure(ops, shape: Shape, a, F, U, S, terms):
    """(controls, named terms) of one robot from the printed equations.

    ``a['barrier']`` is the robot's sum_s alpha/W + sum_m (gamma/EO + sigma/RO
    + phi/MO), ``a['printed_adjoint']`` its printed f_i,2m+3, f_i,2m+4 per body.
    """
    n, B = shape.n, shape.bodies
    state = a["state"]
    q, nu = state[: n + 3], state[n + 3:]
    view = printed.RobotView(q[0], q[1], list(q[2:]), nu[0], list(nu[1:]), a["target"], F,
                             a["link_length"], [], a["beta"], U, a["xi"], S, a["delta"])
    joints, speeds = model.inverse_sum(a["xi"], S), model.inverse_sum(a["beta"], U)
    f1 = printed.f_i1(q[0], a["target"][0], a["barrier"][0], 0, joints, speeds)
    f2 = printed.f_i2(q[1], a["target"][1], a["barrier"][0], 0, joints, speeds)
    f_x = [a["printed_adjoint"][2 * m] for m in range(B)]
    f_y = [a["printed_adjoint"][2 * m + 1] for m in range(B)]
    g = printed.g_theta(ops, view)
    g_v = printed.g_i_n1(F, a["beta"][0], U[0])
    g_w = [printed.g_i_nm2(F, a["beta"][m + 1], U[m + 1]) for m in range(B)]
    out = printed.composed_terms(ops, view, f1, f2, f_x, f_y, g, g_v, g_w)
    named = [0] * terms.size
    named[terms["f_1"].offset] = f1
    named[terms["f_2"].offset] = f2
    for m in range(B):
        named[terms["f_body"].index(m, 0)] = f_x[m]
        named[terms["f_body"].index(m, 1)] = f_y[m]
        named[terms["g_theta"].offset + m] = g[m]
        named[terms["g_omega"].offset + m] = g_w[m]
        named[terms["G_omega"].offset + m] = out["G_omega"][m]
    named[terms["g_v"].offset] = g_v
    named[terms["G_1"].offset] = out["G_1"]
    return out["controls"], named


def kinetic_of_state(shape: Shape, state):
    """e = nu^2/2 from a robot's state symbols (the robot kernel's elimination)."""
    return model.kinetic_variables(state[shape.n + 3:])
