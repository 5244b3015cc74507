"""The controller terms as the paper prints them (Section IV.B, Theorems 1 and 2).

Every function here is a transcription of one printed equation, or of one
sum inside it, written over the ``ops`` math interface (:mod:`mmgen.mathops`)
so that CasADi builds it for the ``--controller printed`` solver, sympy
builds it for the symbolic check and plain floats evaluate it.  Nothing here
is repaired: where the printed term and the derivative of L part, the
difference is what ``mmgen verify`` reports.  Where the OCR of the paper
(../shared/paper/*.txt) is damaged, each function says in one comment how it
was read; where the OCR lost a term altogether, the function says so and
what it was rebuilt from (``RECONSTRUCTED`` lists those terms).

Section IV.B prints, in this order: f_i1, f_i2, g_i1, g_i,n+1 (twice),
f_i,2m+3, f_i,2m+4, then g_im for m = 2..n, G_i1, G_i,m+2; Theorem 1 prints
u_i1, u_i,m+2, and the proof of Theorem 2 the dot product Ldot.  "Display k"
below counts the displayed equations of Section IV.B in that order (1-9,
the repeated g_i,n+1 line counted once); the OCR carries no equation numbers.

The body-level quantities the printed terms read (F_i, the body centres and
radii, W, EO, RO, MO, U, S, the rod's closest point c, d and q_k) are never
re-derived here: :func:`robot_views` evaluates them with :mod:`mmgen.model`.
Indices are zero-based in code: robot i, body m = 0..n, ellipse l, rod k.
The printed terms use F_i where L uses F_i + eps in the limit barriers: they
are the paper's terms for ``limit_floor`` eps = 0.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from . import model
from .layout import robot_pairs
from .shape import Shape

# Printed terms whose OCR text is lost (in full or in part), with what the
# transcription rebuilt them from.  mmgen verify prints this with the verdict.
RECONSTRUCTED = {
    "f_i(2m+3)": "OCR line cut after the first ellipse sum and the '-' of the second; "
                 "the rest mirrored from the printed f_i(2m+4) (x<->y, c<->d, a<->b, q_k2->q_k1)",
    "g_i(n+m+2)": "not in the OCR (the g_i(n+1) line is printed twice in its place); "
                  "read as g_i(n+1) with beta_i(m+2), U_i(m+2)",
}


# ------------------------------------------------------------ inputs

@dataclass
class EllipseView:
    """What the printed terms read of ellipse l for one body."""
    gamma: object
    EO: object
    o1: object
    o2: object
    A: object
    B: object
    cos_psi: object
    sin_psi: object


@dataclass
class RodView:
    """What the printed terms read of rod k for one body."""
    sigma: object
    RO: object
    c: object
    d: object
    a1: object
    b1: object
    a2: object
    b2: object
    q1: object
    q2: object


@dataclass
class PartnerView:
    """Body u of another robot j, as seen from body m of robot i."""
    F_j: object
    x: object
    y: object
    phi_muij: object      # robot i's weight (multiplies F_i in L)
    phi_umji: object      # robot j's weight for the same pair (multiplies F_j)
    MO: object


@dataclass
class BodyView:
    x: object
    y: object
    radius: object
    alpha: list           # alpha_i,4m+1..4m+4
    W: list               # W_i,4m+1..4m+4
    ellipses: list = field(default_factory=list)
    rods: list = field(default_factory=list)
    partners: list = field(default_factory=list)


@dataclass
class RobotView:
    x: object
    y: object
    theta: list
    v: object
    omega: list
    target: list
    F: object
    link_length: list
    bodies: list
    beta: list
    U: list               # U_i1, U_i2, U_i,m+2
    xi: list
    S: list               # S_i1..S_i,2n-1
    delta: list


def robot_views(ops, shape: Shape, x, p, centres=None):
    """One :class:`RobotView` per robot, every quantity evaluated by the model.

    ``centres[i][m]``, if given, are used as the body centres (independent
    symbols for the symbolic check); otherwise equations (2)-(3) give them.
    """
    N, n = shape.N, shape.n
    sc = model.ParameterView(shape, p)
    q_state, nu = model.split_state(shape, x)
    kinetic = [model.kinetic_variables(s) for s in nu]
    _, values = model.lyapunov_parts(ops, shape, q_state, kinetic, p, centres=centres)
    robots = sc.robots()
    radii = [robot.radii(ops) for robot in robots]
    frames = [model.ellipse_frame(ops, sc.ellipse(l)[4]) for l in range(shape.q)]
    if centres is None:
        centres = [model.body_centres(ops, q[0], q[1], robots[i].link_length, q[2:])
                   for i, q in enumerate(q_state)]
    F = [model.target_attraction(q[0], q[1], sc.target(i)) for i, q in enumerate(q_state)]
    views = []
    for i in range(N):
        bodies = []
        for m in range(n + 1):
            cx, cy = centres[i][m]
            body = BodyView(cx, cy, radii[i][m], list(sc.alpha(i, m)), list(values["wall"][i][m]))
            for l in range(shape.q):
                o1, o2, A, B, _psi = sc.ellipse(l)
                body.ellipses.append(EllipseView(sc.gamma(i, m, l), values["ellipse"][i][m][l],
                                                 o1, o2, A, B, *frames[l]))
            for k in range(shape.z):
                a1, b1, a2, b2 = sc.rod(k)
                c, d, q1, q2 = model.rod_closest_point(ops, cx, cy, a1, b1, a2, b2)
                body.rods.append(RodView(sc.sigma(i, m, k), values["rod"][i][m][k],
                                         c, d, a1, b1, a2, b2, q1, q2))
            bodies.append(body)
        views.append(RobotView(q_state[i][0], q_state[i][1], list(q_state[i][2:]), nu[i][0],
                               list(nu[i][1:]), sc.target(i), F[i], robots[i].link_length, bodies,
                               sc.beta(i), values["speed"][i], sc.xi(i), values["joint"][i],
                               sc.delta(i)))
    for pair, (i, j) in enumerate(robot_pairs(N)):
        for m in range(n + 1):
            for u in range(n + 1):
                MO = values["robot_pair"][pair][m][u]
                a, b = views[i].bodies[m], views[j].bodies[u]
                a.partners.append(PartnerView(F[j], b.x, b.y, sc.phi(i, j, m, u),
                                              sc.phi(j, i, u, m), MO))
                b.partners.append(PartnerView(F[i], a.x, a.y, sc.phi(j, i, u, m),
                                              sc.phi(i, j, m, u), MO))
    return views


# ------------------------------------------------- f_i1, f_i2 (displays 1-2)

def bracket_sums(view: RobotView):
    """The sums inside the bracket of f_i1 and f_i2, in the order printed.

    (sum_s alpha_is/W_is, sum_m (sum_l gamma/EO + sum_k sigma/RO + sum_j sum_u phi/MO),
     sum_p xi_ip/S_ip, sum_r beta_ir/U_ir).
    """
    walls, obstacles = 0, 0
    for body in view.bodies:
        walls = walls + model.inverse_sum(body.alpha, body.W)
        for e in body.ellipses:
            obstacles = obstacles + e.gamma / e.EO
        for r in body.rods:
            obstacles = obstacles + r.sigma / r.RO
        for o in body.partners:
            obstacles = obstacles + o.phi_muij / o.MO
    return walls, obstacles, model.inverse_sum(view.xi, view.S), model.inverse_sum(view.beta, view.U)


def f_i1(x_i, p_i1, walls, obstacles, joints, speeds):
    """Section IV.B display 1: f_i1 = [1 + sum alpha/W + sum_m(...) + sum xi/S + sum beta/U](x_i - p_i1).

    OCR: the subscripts 'ind', 'maj' read as iml, muij; '\\zeta_ip/\\zeta_ip' read
    as xi_ip/S_ip (NOTES: a stray zeta for xi; the S is garbled the same way).
    """
    return (1 + walls + obstacles + joints + speeds) * (x_i - p_i1)


def f_i2(y_i, p_i2, walls, obstacles, joints, speeds):
    """Section IV.B display 2: f_i2, the same bracket times (y_i - p_i2).

    OCR: as f_i1; 'beta_ip/U_ir' read as beta_ir/U_ir, 'MO_muj' as MO_muij.
    """
    return (1 + walls + obstacles + joints + speeds) * (y_i - p_i2)


# ------------------------------------- f_i,2m+3 and f_i,2m+4 (displays 5-6)
# Each printed f is  -F_i { walls + ellipse sums } - F_i sum_k ... + F_i sum_k ...
# + sum_j sum_u [...]; the helpers below are the printed summands, so the
# generated C can run them inside its obstacle loops and sum them there.

def wall_brace_x(alpha, W):
    """Inside the brace of f_i,2m+3: alpha_i,4m+1/W^2_i,4m+1 - alpha_i,4m+3/W^2_i,4m+3."""
    return alpha[0] / W[0] ** 2 - alpha[2] / W[2] ** 2


def wall_brace_y(alpha, W):
    """Inside the brace of f_i,2m+4: alpha_i,4m+2/W^2_i,4m+2 - alpha_i,4m+4/W^2_i,4m+4."""
    return alpha[1] / W[1] ** 2 - alpha[3] / W[3] ** 2


def ellipse_brace_x(e: EllipseView, x_im, y_im, r_m):
    """Inside the brace of f_i,2m+3, ellipse l: the two printed sums' summands.

    gamma/EO^2 [((x-o1)cos psi + (y-o2)sin psi)/(A+r)^2] cos psi
    - gamma/EO^2 [((y-o2)cos psi - (x-o1)sin psi)/(B+r)^2] sin psi.
    OCR: the sum limit '2' read as q (NOTES); the line is cut after
    '- sum gamma_iml/EO_im': the second summand is mirrored from f_i,2m+4,
    keeping the printed '-' (RECONSTRUCTED).
    """
    along = (x_im - e.o1) * e.cos_psi + (y_im - e.o2) * e.sin_psi
    across = (y_im - e.o2) * e.cos_psi - (x_im - e.o1) * e.sin_psi
    return (e.gamma / e.EO ** 2 * (along / (e.A + r_m) ** 2) * e.cos_psi
            - e.gamma / e.EO ** 2 * (across / (e.B + r_m) ** 2) * e.sin_psi)


def ellipse_brace_y(e: EllipseView, x_im, y_im, r_m):
    """Inside the brace of f_i,2m+4, ellipse l, as printed:

    gamma/EO^2 [((x-o1)cos psi + (y-o2)sin psi)/(A+r)^2] sin psi
    - gamma/EO^2 [((y-o2)cos psi - (x-o1)sin psi)/(B+r)^2] cos psi.
    OCR: the garbled first sum sign '\\sum_{i_{4m+4}}^2' read as sum_{l=1}^q.
    """
    along = (x_im - e.o1) * e.cos_psi + (y_im - e.o2) * e.sin_psi
    across = (y_im - e.o2) * e.cos_psi - (x_im - e.o1) * e.sin_psi
    return (e.gamma / e.EO ** 2 * (along / (e.A + r_m) ** 2) * e.sin_psi
            - e.gamma / e.EO ** 2 * (across / (e.B + r_m) ** 2) * e.cos_psi)


def rod_term_x(F_i, r: RodView, x_im, y_im):
    """The rod sums of f_i,2m+3, rod k (RECONSTRUCTED: lost in the OCR).

    Mirrored from f_i,2m+4: -F_i sigma/RO^2 {(x-c)[1 - (a_k2-a_k1) q_k1]}
    + F_i sigma/RO^2 {(y-d)[1 - (b_k2-b_k1) q_k1]}.
    """
    w = F_i * r.sigma / r.RO ** 2
    return -w * ((x_im - r.c) * (1 - (r.a2 - r.a1) * r.q1)) + w * ((y_im - r.d) * (1 - (r.b2 - r.b1) * r.q1))


def rod_term_y(F_i, r: RodView, x_im, y_im):
    """The rod sums of f_i,2m+4, rod k, as printed:

    -F_i sigma/RO^2 {(y-d)[1 - (b_k2-b_k1) q_k2]} + F_i sigma/RO^2 {(x-c)[1 - (a_k2-a_k1) q_k2]}.
    OCR: legible; 'sigma_imk', 'RO_imk' carry the paper's k-tilde.
    """
    w = F_i * r.sigma / r.RO ** 2
    return -w * ((y_im - r.d) * (1 - (r.b2 - r.b1) * r.q2)) + w * ((x_im - r.c) * (1 - (r.a2 - r.a1) * r.q2))


def partner_term_x(F_i, o: PartnerView, x_im):
    """The other-robot sum of f_i,2m+3, body u of robot j (RECONSTRUCTED, mirrored):

    F_j phi_umji/MO^2 (x_ju - x_im) - F_i phi_muij/MO^2 (x_im - x_ju).
    """
    return o.F_j * o.phi_umji / o.MO ** 2 * (o.x - x_im) - F_i * o.phi_muij / o.MO ** 2 * (x_im - o.x)


def partner_term_y(F_i, o: PartnerView, y_im):
    """The other-robot sum of f_i,2m+4, body u of robot j, as printed:

    F_j phi_umji/MO^2_umji (y_ju - y_im) - F_i phi_muij/MO^2_muij (y_im - y_ju).
    OCR: 'phi_imji/MO_imji' read as phi_umji/MO_umji (MO is symmetric in the pair).
    """
    return o.F_j * o.phi_umji / o.MO ** 2 * (o.y - y_im) - F_i * o.phi_muij / o.MO ** 2 * (y_im - o.y)


def f_i_2m3(F_i, body: BodyView):
    """Section IV.B display 5: f_i,2m+3, the printed partial in x_im (partly RECONSTRUCTED)."""
    brace = wall_brace_x(body.alpha, body.W)
    for e in body.ellipses:
        brace = brace + ellipse_brace_x(e, body.x, body.y, body.radius)
    total = -F_i * brace
    for r in body.rods:
        total = total + rod_term_x(F_i, r, body.x, body.y)
    for o in body.partners:
        total = total + partner_term_x(F_i, o, body.x)
    return total


def f_i_2m4(F_i, body: BodyView):
    """Section IV.B display 6: f_i,2m+4, the printed partial in y_im.

    The OCR leaves the brace '-F_i {' unclosed; it is read as closing before
    '- F_i sum_k' (the rod sums carry their own F_i, so they cannot be inside).
    """
    brace = wall_brace_y(body.alpha, body.W)
    for e in body.ellipses:
        brace = brace + ellipse_brace_y(e, body.x, body.y, body.radius)
    total = -F_i * brace
    for r in body.rods:
        total = total + rod_term_y(F_i, r, body.x, body.y)
    for o in body.partners:
        total = total + partner_term_y(F_i, o, body.y)
    return total


# ------------------------------------------------------------ g terms

def g_i1(F_i, xi_2n1, S_2n1, theta_i1):
    """Section IV.B display 3: g_i1 = xi_i,2n-1 F_i / S_i,2n-1 theta_i1.

    OCR: '\\zeta_{i2n-1}F_i / \\zeta_{i2n-1}' read as xi_i,2n-1 F_i / S_i,2n-1 (the
    f_i1 garbling); no exponent is legible on the denominator, and none is added.
    """
    return xi_2n1 * F_i / S_2n1 * theta_i1


def g_im(ops, F_i, xi_2m3, xi_2m2, S_2m3, S_2m2, theta_im):
    """Section IV.B display 7 (m = 2..n): -F_i (xi_2m-3/S^2_2m-3 - xi_2m-2/S^2_2m-2) |th_im|/th_im.

    OCR: legible.
    """
    return -F_i * (xi_2m3 / S_2m3 ** 2 - xi_2m2 / S_2m2 ** 2) * ops.fabs(theta_im) / theta_im


def g_i_n1(F_i, beta_i1, U_i1):
    """Section IV.B display 4: g_i,n+1 = 1 + beta_i1 F_i / U_i1^2 (printed twice). OCR: legible."""
    return 1 + beta_i1 * F_i / U_i1 ** 2


def g_i_nm2(F_i, beta_im2, U_im2):
    """g_i,n+m+2 = 1 + beta_i,m+2 F_i / U_i,m+2^2 (RECONSTRUCTED).

    Used in Theorem 1 and the proof of Theorem 2 but not in the OCR, which
    repeats the g_i,n+1 line where it would stand; read by analogy with it.
    """
    return 1 + beta_im2 * F_i / U_im2 ** 2


def g_theta(ops, view: RobotView):
    """(g_i0, g_i1, ..., g_in): 'Letting g_i0 = 0' (before display 8), g_i1, g_im (m >= 2)."""
    n = len(view.theta) - 1
    values = [0, g_i1(view.F, view.xi[2 * n - 2], view.S[2 * n - 2], view.theta[1])]
    for m in range(2, n + 1):
        # S_i,2m-3 and S_i,2m-2 sit at zero-based 2m-4 and 2m-3.
        values.append(g_im(ops, view.F, view.xi[2 * m - 4], view.xi[2 * m - 3],
                           view.S[2 * m - 4], view.S[2 * m - 3], view.theta[m]))
    return values


# ------------------------------------------------ G terms (displays 8-9)

def G_i1(ops, f1, f2, f_x, f_y, theta_i0):
    """Section IV.B display 8: (f_i1 + sum_m f_i,2m+3) cos th_i0 + (f_i2 + sum_m f_i,2m+4) sin th_i0.

    OCR: legible.
    """
    return (f1 + model.sum_list(f_x)) * ops.cos(theta_i0) + (f2 + model.sum_list(f_y)) * ops.sin(theta_i0)


def G_i_m2(ops, m, f1, f2, f_x, f_y, link_length, theta, g_m):
    """Section IV.B display 9: G_i,m+2 for body m, as printed:

    -l_m (f_i1 + f_i,2m+3/2) sin S_m + l_m (f_i2 + f_i,2m+4/2) cos S_m
    - l_m sum_{k=m+1}^n f_i,2k+3 sin S_m + l_m sum_{k=m+1}^n f_i,2k+4 cos S_m + g_im,
    with S_m = th_i0 + ... + th_im (every sine and cosine is of S_m, as printed).
    OCR: legible.
    """
    n = len(theta) - 1
    S_m = model.absolute_angles(theta)[m]
    sin_m, cos_m = ops.sin(S_m), ops.cos(S_m)
    lm = link_length[m]
    tail_x = model.sum_list([f_x[k] for k in range(m + 1, n + 1)])
    tail_y = model.sum_list([f_y[k] for k in range(m + 1, n + 1)])
    return (-lm * (f1 + 0.5 * f_x[m]) * sin_m + lm * (f2 + 0.5 * f_y[m]) * cos_m
            - lm * tail_x * sin_m + lm * tail_y * cos_m + g_m)


# ------------------------------------------- controls (Theorem 1)

def u_i1(delta_i1, v_i, G1, g_n1):
    """Theorem 1: u_i1 = -(delta_i1 v_i + G_i1) / g_i,n+1. OCR: legible."""
    return -(delta_i1 * v_i + G1) / g_n1


def u_i_m2(delta_im2, omega_im, G_m2, g_nm2):
    """Theorem 1: u_i,m+2 = -(delta_i,m+2 w_im + G_i,m+2) / g_i,n+(m+2). OCR: legible."""
    return -(delta_im2 * omega_im + G_m2) / g_nm2


# ---------------------------------------------- Ldot (proof of Theorem 2)

def ldot_robot(f1, f2, g, f_x, f_y, g_n1, g_nm2, rates, centre_rates, v, vdot, omega, omegadot):
    """Robot i's summand of the printed Ldot (proof of Theorem 2):

    f_i1 xdot_i + f_i2 ydot_i + sum_{m=1}^n g_im thdot_im
    + sum_{m=0}^n (f_i,2m+3 xdot_im + f_i,2m+4 ydot_im) + g_i,n+1 v vdot + sum_m g_i,n+m+2 w wdot.
    ``rates`` = (xdot_i, ydot_i, thdot_i0..thdot_in), ``centre_rates[m]`` = (xdot_im, ydot_im).
    OCR: 'xdot_{i1}, ydot_{i1}' read as the end-effector's xdot_i, ydot_i.
    """
    n = len(g) - 1
    total = f1 * rates[0] + f2 * rates[1]
    for m in range(1, n + 1):
        total = total + g[m] * rates[2 + m]
    for m in range(n + 1):
        total = total + f_x[m] * centre_rates[m][0] + f_y[m] * centre_rates[m][1]
    total = total + g_n1 * v * vdot
    for m in range(n + 1):
        total = total + g_nm2[m] * omega[m] * omegadot[m]
    return total


def theorem2_rate(delta, v, omega):
    """Theorem 2's claimed value of robot i's summand: -(delta_i1 v^2 + sum_m delta_i,m+2 w_im^2)."""
    total = delta[0] * v ** 2
    for m, w in enumerate(omega):
        total = total + delta[m + 1] * w ** 2
    return -total


# ------------------------------------------------ everything of one robot

def robot_terms(ops, view: RobotView):
    """Every printed term of one robot, named as in :func:`mmgen.layout.terms_layout`.

    Returns a dict: f_1, f_2, f_x[m], f_y[m], g_theta[m] (g_i0 = 0), g_v,
    g_omega[m], G_1, G_omega[m], controls (u_i1, u_i2, ..., u_i,n+2).
    """
    n = len(view.theta) - 1
    sums = bracket_sums(view)
    f1 = f_i1(view.x, view.target[0], *sums)
    f2 = f_i2(view.y, view.target[1], *sums)
    f_x = [f_i_2m3(view.F, body) for body in view.bodies]
    f_y = [f_i_2m4(view.F, body) for body in view.bodies]
    g = g_theta(ops, view)
    g_v = g_i_n1(view.F, view.beta[0], view.U[0])
    g_w = [g_i_nm2(view.F, view.beta[m + 1], view.U[m + 1]) for m in range(n + 1)]
    return composed_terms(ops, view, f1, f2, f_x, f_y, g, g_v, g_w)


def composed_terms(ops, view: RobotView, f1, f2, f_x, f_y, g, g_v, g_w):
    """G_i1, G_i,m+2 and the controls of Theorem 1 from given f and g terms.

    Separate from :func:`robot_terms` so that the check can feed the printed
    compositions with the exact f and g terms (is a mismatch inherited?).
    """
    n = len(view.theta) - 1
    G1 = G_i1(ops, f1, f2, f_x, f_y, view.theta[0])
    G = [G_i_m2(ops, m, f1, f2, f_x, f_y, view.link_length, view.theta, g[m]) for m in range(n + 1)]
    controls = [u_i1(view.delta[0], view.v, G1, g_v)]
    controls += [u_i_m2(view.delta[m + 1], view.omega[m], G[m], g_w[m]) for m in range(n + 1)]
    return {"f_1": f1, "f_2": f2, "f_x": f_x, "f_y": f_y, "g_theta": g, "g_v": g_v,
            "g_omega": g_w, "G_1": G1, "G_omega": G, "controls": controls}
