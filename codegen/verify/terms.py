"""Each printed term against the exact derivative at the sampled states, and where a mismatch comes from.

Both solvers are evaluated at every sampled state (:class:`_Context`), each
printed term and index is compared with its exact counterpart, and a
mismatch is diagnosed: which obstacle family carries it (the weights of the
others set to zero), whether a composed term (G, u) inherits it from its
inputs or differs on its own, and, for G_i(m+2), which chain-rule parts the
printed formula lacks (:class:`CompositionGaps`, sympy on abstract f and g
symbols; Theorem 2's rows and the ``--symbolic`` verdicts read it too, as the
object :func:`mmgen.verify.run_check` hands them).
"""
from __future__ import annotations

import numpy as np

from .. import model, printed
from ..layout import parameter_layout, terms_layout
from ..mathops import FloatOps
from ..shape import Shape
from .common import FAMILIES, _errors, _split_terms
from .report import Row


# ------------------------------------------------------------ evaluation

class _Side:
    """One solver's outputs at every sampled state, shaped per robot."""

    def __init__(self, solver, shape: Shape, states, p):
        out = solver._run(states, p, xdot=True, gradient=True, controls=True, terms=True,
                          avoidance=True)[0]
        N = shape.N
        self.terms = out["terms"].reshape(len(states), N, -1)
        self.controls = out["controls"].reshape(len(states), N, -1)
        self.xdot = out["xdot"]
        self.gradient = out["gradient"]
        self.avoidance = out["avoidance"]


def _term_getters(shape: Shape):
    """(term, m, index text, getter(side) -> (K, N) array) for every printed term and index."""
    T = terms_layout(shape)
    n, B = shape.n, shape.bodies

    def slot(name, *idx):
        k = T[name].index(*idx) if idx else T[name].offset
        return lambda side: side.terms[:, :, k]

    def control(c):
        return lambda side: side.controls[:, :, c]

    rows = [("f_i1", None, "-", slot("f_1")), ("f_i2", None, "-", slot("f_2"))]
    rows += [("f_i(2m+3)", m, f"m={m}", slot("f_body", m, 0)) for m in range(B)]
    rows += [("f_i(2m+4)", m, f"m={m}", slot("f_body", m, 1)) for m in range(B)]
    rows.append(("g_i0", 0, "m=0", slot("g_theta", 0)))
    rows.append(("g_i1", 1, "m=1", slot("g_theta", 1)))
    rows += [("g_im", m, f"m={m}", slot("g_theta", m)) for m in range(2, n + 1)]
    rows.append(("g_i(n+1)", None, "-", slot("g_v")))
    rows += [("g_i(n+m+2)", m, f"m={m}", slot("g_omega", m)) for m in range(B)]
    rows.append(("G_i1", None, "-", slot("G_1")))
    rows += [("G_i(m+2)", m, f"m={m}", slot("G_omega", m)) for m in range(B)]
    rows.append(("u_i1", None, "-", control(0)))
    rows += [("u_i(m+2)", m, f"m={m}", control(1 + m)) for m in range(B)]
    return rows


def _compare(term, m, index, candidate, exact, tolerance, check="printed term"):
    diff, rel = _errors(candidate, exact)
    bad = rel > tolerance
    robots = sorted({int(i) + 1 for i in np.nonzero(bad)[1]}) if bad.ndim == 2 else []
    samples_bad = int(np.count_nonzero(bad.reshape(bad.shape[0], -1).any(axis=1)))
    reading = printed.RECONSTRUCTED.get(term) if check == "printed term" else None
    return Row(term, m, index, check, "mismatch" if bad.any() else "match",
               float(np.max(diff)) if diff.size else 0.0, float(np.max(rel)) if rel.size else 0.0,
               int(candidate.shape[0]), samples_bad, robots,
               "reconstructed" if reading else "printed", reading)


def _masked(p, shape: Shape, keep: str):
    """p with the weights of every family but ``keep`` set to zero."""
    P = parameter_layout(shape)
    q = np.array(p, dtype=float)
    for family, fields in FAMILIES.items():
        if family != keep:
            for name in fields:
                f = P[name]
                q[f.offset:f.offset + f.size] = 0.0
    return q


def _views(shape: Shape, states, p):
    return [printed.robot_views(FloatOps, shape, [float(v) for v in x], [float(v) for v in p])
            for x in states]


# ------------------------------------------------------- diagnoses (f terms)
# Derivative-side formulas of single summands, used only to say *what* a
# mismatch is: a printed summand and the derivative of the same potential.

def _ellipse_y_derivative(F, e, x, y, r):
    """d/dy_im of F gamma/EO: the across-axis summand enters with '+'."""
    along = (x - e.o1) * e.cos_psi + (y - e.o2) * e.sin_psi
    across = (y - e.o2) * e.cos_psi - (x - e.o1) * e.sin_psi
    return -F * e.gamma / e.EO ** 2 * (along / (e.A + r) ** 2 * e.sin_psi
                                        + across / (e.B + r) ** 2 * e.cos_psi)


def _rod_derivative(F, rod, x, y, axis):
    """d/d(x_im or y_im) of F sigma/RO through the closest point (lambda saturated or not)."""
    lam = (x - rod.a1) * rod.q1 + (y - rod.b1) * rod.q2
    inside = 1.0 if 0.0 < lam < 1.0 else 0.0
    da, db = rod.a2 - rod.a1, rod.b2 - rod.b1
    if axis == 0:
        dRO = (x - rod.c) * (1 - inside * da * rod.q1) - (y - rod.d) * inside * db * rod.q1
    else:
        dRO = (y - rod.d) * (1 - inside * db * rod.q2) - (x - rod.c) * inside * da * rod.q2
    return -F * rod.sigma / rod.RO ** 2 * dRO


# (term, family) -> (what the derivative says, summand function(view, body) of the derivative)
_F_EXPLANATIONS = {
    ("f_i(2m+4)", "ellipses"): (
        "the across-axis (B_l) summand has the wrong sign: d/dy_im of EO_iml carries "
        "+[((y_im-o_l2)cos psi_l - (x_im-o_l1)sin psi_l)/(B_l+r_m)^2] cos psi_l, the paper prints '-'",
        lambda v, b: sum(_ellipse_y_derivative(v.F, e, b.x, b.y, b.radius) for e in b.ellipses)),
    ("f_i(2m+4)", "rods"): (
        "the second rod sum is not the chain rule through the closest point: printed "
        "+F_i sigma/RO^2 (x_im-c)[1-(a_k2-a_k1)q_k2], derivative +F_i sigma/RO^2 (x_im-c)(a_k2-a_k1)q_k2 "
        "while 0 < lambda < 1 and no q_k terms at all when lambda is saturated",
        lambda v, b: sum(_rod_derivative(v.F, r, b.x, b.y, 1) for r in b.rods)),
    ("f_i(2m+3)", "rods"): (
        "(in the reconstructed part) the second rod sum, mirrored from f_i(2m+4), has the same slip: "
        "+F_i sigma/RO^2 (y_im-d)[1-(b_k2-b_k1)q_k1] where the chain rule gives "
        "+F_i sigma/RO^2 (y_im-d)(b_k2-b_k1)q_k1 (0 < lambda < 1) or nothing (saturated)",
        lambda v, b: sum(_rod_derivative(v.F, r, b.x, b.y, 0) for r in b.rods)),
}


def _family_breakdown(ctx, row, getter, tolerance):
    """Which obstacle families carry a mismatch of an f or g term, and whether it is explained."""
    notes, parts = [], []
    for family in FAMILIES:
        exact, candidate = ctx.masked(family)
        diff, rel = _errors(getter(candidate), getter(exact))
        if np.max(rel) > tolerance:
            parts.append(f"{family} (max rel {np.max(rel):.2g})")
            key = (row.term, family)
            if key in _F_EXPLANATIONS:
                text, derivative = _F_EXPLANATIONS[key]
                notes.append(_explained(ctx, row, family, getter, derivative, text, tolerance))
    if parts:
        row.cause = "in " + ", ".join(part.split(" (")[0] for part in parts)
        agree = [f for f in FAMILIES if not any(p.startswith(f + " ") for p in parts)]
        notes.insert(0, "differs in the " + ", ".join(parts) + " part"
                     + ("s" if len(parts) > 1 else "") + (f"; {', '.join(agree)} agree" if agree else ""))
    return notes


def _explained(ctx, row, family, getter, derivative, text, tolerance):
    """Confirm an explanation: the derivative-side summands reproduce the exact term."""
    exact, _ = ctx.masked(family)
    views = ctx.masked_views(family)
    values = np.array([[derivative(v, v.bodies[row.m]) for v in robots] for robots in views])
    _, rel = _errors(values, getter(exact)[:len(views)])
    verdict = "confirmed" if np.max(rel) <= tolerance else f"NOT confirmed (max rel {np.max(rel):.2g})"
    return f"{family}: {text} [{verdict} on {len(views)} states]"


# ------------------------------------------------------- the comparison

class _Context:
    """Everything the rows are computed from, with lazily evaluated masked problems."""

    def __init__(self, shape, p, states, exact_solver, candidate_solver, hypothesis_states):
        self.shape, self.p, self.states = shape, p, states
        self.exact_solver, self.candidate_solver = exact_solver, candidate_solver
        self.exact = _Side(exact_solver, shape, states, p)
        self.candidate = _Side(candidate_solver, shape, states, p)
        self.hypothesis_states = hypothesis_states
        self._masked, self._views = {}, {}

    def masked(self, family):
        if family not in self._masked:
            q = _masked(self.p, self.shape, family)
            self._masked[family] = (_Side(self.exact_solver, self.shape, self.states, q),
                                    _Side(self.candidate_solver, self.shape, self.states, q))
        return self._masked[family]

    def masked_views(self, family):
        if family not in self._views:
            q = _masked(self.p, self.shape, family)
            self._views[family] = _views(self.shape, self.states[:self.hypothesis_states], q)
        return self._views[family]


def _lite_views(shape: Shape, states, p):
    """RobotViews with only what G and u read (angles, speeds, link lengths, delta)."""
    sc = model.ParameterView(shape, p)
    out = []
    for x in states:
        robots = []
        for i in range(shape.N):
            xe, ye, theta, v, omega = model.split_robot_state(shape, x, i)
            robots.append(printed.RobotView(xe, ye, list(theta), v, list(omega), sc.target(i), None,
                                            sc.robot(i).link_length, [], sc.beta(i), [], sc.xi(i), [],
                                            sc.delta(i)))
        out.append(robots)
    return out


def _composed_with_exact_inputs(ctx, lite):
    """The printed formulas fed with exact inputs: G from the exact f and g, u from the exact G and g."""
    K, N, B = len(ctx.states), ctx.shape.N, ctx.shape.bodies
    G1 = np.zeros((K, N))
    G = np.zeros((K, N, B))
    u = np.zeros((K, N, ctx.shape.n + 2))
    for s in range(K):
        for i in range(N):
            t = _split_terms(ctx.shape, ctx.exact.terms[s, i])
            view = lite[s][i]
            out = printed.composed_terms(FloatOps, view, t["f_1"], t["f_2"], t["f_x"], t["f_y"],
                                         t["g_theta"], t["g_v"], t["g_omega"])
            G1[s, i], G[s, i] = out["G_1"], out["G_omega"]
            u[s, i, 0] = printed.u_i1(view.delta[0], view.v, t["G_1"], t["g_v"])
            for m in range(B):
                u[s, i, 1 + m] = printed.u_i_m2(view.delta[1 + m], view.omega[m], t["G_omega"][m],
                                                t["g_omega"][m])
    return G1, G, u


# The printed terms each composed term is built from (for "its inputs differ too").
_INPUTS = {"G_i1": ("f_i1", "f_i2", "f_i(2m+3)", "f_i(2m+4)"),
           "G_i(m+2)": ("f_i1", "f_i2", "f_i(2m+3)", "f_i(2m+4)", "g_i0", "g_i1", "g_im"),
           "u_i1": ("G_i1", "g_i(n+1)"), "u_i(m+2)": ("G_i(m+2)", "g_i(n+m+2)")}


def _numeric_rows(ctx, tolerance, gaps):
    rows = []
    lite = _lite_views(ctx.shape, ctx.states, ctx.p)
    G1_e, G_e, u_e = _composed_with_exact_inputs(ctx, lite)
    for term, m, index, getter in _term_getters(ctx.shape):
        row = _compare(term, m, index, getter(ctx.candidate), getter(ctx.exact), tolerance)
        if row.verdict == "mismatch":
            if term.startswith("f_") or term.startswith("g_"):
                row.diagnosis += _family_breakdown(ctx, row, getter, tolerance)
            if term == "g_i1":
                row.diagnosis.append(_g_i1_note(ctx, row, getter, tolerance))
            if term in ("G_i1", "G_i(m+2)", "u_i1", "u_i(m+2)"):
                own = {"G_i1": G1_e, "G_i(m+2)": G_e[:, :, m] if m is not None else None,
                       "u_i1": u_e[:, :, 0], "u_i(m+2)": u_e[:, :, 1 + m] if m is not None else None}[term]
                row.diagnosis += _composition_notes(row, own, getter(ctx.exact), tolerance, gaps)
                differing = [name for name in _INPUTS[term]
                             if any(r.term == name and r.verdict == "mismatch" for r in rows)]
                if differing and not row.diagnosis[0].startswith("inherited"):
                    row.diagnosis.append("its inputs differ too: " + ", ".join(differing))
                    row.cause += " + inputs"
        rows.append(row)
    return rows


def _g_i1_note(ctx, row, getter, tolerance):
    """Is the printed g_i1 the derivative divided by S_i,2n-1 (a missing square)?"""
    sh = ctx.shape
    from ..layout import avoidance_layout

    A = avoidance_layout(sh)["joint"]
    S = np.stack([ctx.exact.avoidance[:, A.index(i, 2 * sh.n - 2)] for i in range(sh.N)], axis=1)
    _, rel = _errors(getter(ctx.candidate) / S, getter(ctx.exact))
    if np.max(rel) <= tolerance:
        row.cause = "S_i,2n-1 where the derivative has S_i,2n-1^2"
        return ("printed g_i1 / S_i,2n-1 equals the derivative (max rel "
                f"{np.max(rel):.2g}): the derivative of xi/S_i,2n-1 has S_i,2n-1^2 in the denominator, "
                "the OCR shows S_i,2n-1 (if the printed page has the square, g_i1 matches)")
    return f"not a missing square of S_i,2n-1 either (max rel {np.max(rel):.2g})"


def _composition_notes(row, own, exact, tolerance, gaps):
    """Does a composed term differ on its own, or only through its inputs?"""
    term, m = row.term, row.m
    _, rel = _errors(own, exact)
    inputs = "G and g" if term.startswith("u_") else "f and g"
    if np.max(rel) <= tolerance:
        row.cause = "inherited from " + inputs
        return [f"inherited: the printed formula fed with the exact {inputs} terms matches "
                f"(max rel {np.max(rel):.2g}); the difference comes from its inputs"]
    notes = [f"the printed formula itself differs: fed with the exact {inputs} terms it is still off "
             f"by max rel {np.max(rel):.2g}"]
    row.cause = "own formula"
    if term == "G_i(m+2)" and gaps is not None:
        notes.append(gaps.describe(m))
        if gaps.only_later_bodies(m):
            later = f"body {m + 1}" if m + 1 == gaps.n else f"bodies {m + 1}..{gaps.n}"
            row.cause = f"chain rule through {later} missing"
    return notes


# ---------------------------------------- composition gaps (sympy)
# G, u and Ldot are compositions of the f and g terms with system (1); with
# the f and g terms as abstract symbols the printed compositions can be set
# against the chain rule exactly, for any n, in a fraction of a second.
# Here, not in .symbolic: it is the diagnosis of a composed term's numeric
# mismatch (_composition_notes) and runs without --symbolic; the Ldot rows and
# the sympy verdicts read the same object, which run_check makes once.

class CompositionGaps:
    """sympy: (chain rule - printed) of G_i1 and G_i(m+2), linear in abstract f and g symbols."""

    def __init__(self, n: int, g_terms=None):
        import sympy as sp

        from ..mathops import SympyOps

        ops = SympyOps()
        self.n, self.sp = n, sp
        S = sp.symbols(f"S0:{n + 1}", real=True)
        th = sp.symbols(f"th0:{n + 1}", real=True)
        l = sp.symbols(f"l0:{n + 1}", positive=True)
        self.f1, self.f2 = sp.Symbol("f_i1"), sp.Symbol("f_i2")
        self.fx = [sp.Symbol(f"f_i{2 * m + 3}") for m in range(n + 1)]
        self.fy = [sp.Symbol(f"f_i{2 * m + 4}") for m in range(n + 1)]
        self.g = [sp.Integer(0)] + [sp.Symbol(f"g_i{m}") for m in range(1, n + 1)]
        x, y = sp.symbols("x y", real=True)
        centres = model.body_centres(ops, x, y, list(l), list(th))
        # total dL/dq_r by the chain rule through the body centres (the exact composition)
        grad = [self.f1 + sum(self.fx), self.f2 + sum(self.fy)]
        for m in range(n + 1):
            grad.append(self.g[m] + sum(self.fx[k] * sp.diff(centres[k][0], th[m])
                                        + self.fy[k] * sp.diff(centres[k][1], th[m]) for k in range(n + 1)))
        J = model.velocity_map(ops, list(l), list(th))
        chain = [sum(J[r][c] * grad[r] for r in range(n + 3)) for c in range(n + 2)]
        printed_G = [printed.G_i1(ops, self.f1, self.f2, self.fx, self.fy, th[0])]
        printed_G += [printed.G_i_m2(ops, m, self.f1, self.f2, self.fx, self.fy, list(l), list(th), self.g[m])
                      for m in range(n + 1)]
        # th_m = S_m - S_(m-1): angles print as the absolute S_k of the paper's sums
        to_S = {th[0]: S[0], **{th[k]: S[k] - S[k - 1] for k in range(1, n + 1)}}
        self.gaps = [sp.nsimplify(sp.expand((a - b).xreplace(to_S)), rational=True)
                     for a, b in zip(chain, printed_G)]
        self.symbols = [self.f1, self.f2, *self.fx, *self.fy, *self.g[1:]]
        self.S = S

    def gap(self, index):
        """index 0: G_i1; index 1 + m: G_i(m+2)."""
        return self.gaps[index]

    def is_zero(self, index) -> bool:
        return self.gaps[index] == 0

    def text(self, index) -> str:
        sp = self.sp
        gap = sp.collect(self.gaps[index], self.symbols)
        return sp.sstr(gap).replace("*", "·")

    def only_later_bodies(self, m) -> bool:
        """Every missing part involves only angles S_k with k > m."""
        args = {a.args[0] for a in self.gaps[1 + m].atoms(self.sp.sin, self.sp.cos)}
        return all(a in self.S[m + 1:] for a in args)

    def describe(self, m) -> str:
        if self.is_zero(1 + m):
            return f"the printed G_i(m+2) formula is the chain rule for m={m} (sympy: difference 0)"
        text = (f"sympy, chain rule minus printed formula at m={m} (f_ik by the paper's index: "
                f"f_i(2k+3), f_i(2k+4) of body k): {self.text(1 + m)}")
        if self.only_later_bodies(m):
            text += (f" -- every missing part is the chain rule through S_k = th_i0+...+th_ik for k > {m}: "
                     f"turning body {m} also turns bodies {m + 1}..{self.n}, the printed formula keeps "
                     f"only l_{m}'s own terms (it would be right if th_ik were absolute angles)")
        return text

    def describe_proof(self) -> str:
        parts = [f"w_i{m}·ΔG_i({m}+2)" for m in range(self.n + 1) if not self.is_zero(1 + m)]
        if not parts:
            return "the printed compositions are the chain rule (sympy)"
        return ("substituting the printed controls into the printed Ldot leaves "
                f"Ldot + sum(delta v^2 + delta w^2) = sum_i ({' + '.join(parts)}), ΔG_i(m+2) = "
                "chain rule minus printed G_i(m+2) (sympy): Theorem 2's last step fails unless every "
                "w_im with m < n vanishes")
