"""The model of the paper, written once.

Kinematics (system (1)), body centres (equations (2)-(3)), protective radii,
every avoidance function and the Lyapunov function L(x) of Section IV.A.
Each function takes an ``ops`` object from :mod:`mmgen.mathops` and scalars
(floats, CasADi SX or sympy expressions), so the symbolic backends, the
emitted C kernels, the printed-equation check, the scenario validation and
the plots all evaluate this one copy of the physics.

Conventions (see ../shared/paper/NOTES.md):
- robot state x_i = (x, y, th_0..th_n, v, w_0..w_n); (x, y) is the
  end-effector; th_m (m >= 1) is relative to body m-1;
- body m = 0 is the platform, m = 1..n the links;
- the kinetic variables e = (v^2/2, w_0^2/2, ..., w_n^2/2): L depends on the
  speeds only through them, which is what makes dL/dv = g_i,n+1 v exact with
  g_i,n+1 = dL/de_v (the paper's g terms).
"""
from __future__ import annotations

import math

from .layout import parameter_layout, robot_pairs
from .shape import Shape


# --------------------------------------------------------------- kinematics

def absolute_angles(theta):
    """S_k = th_0 + ... + th_k, the absolute angle of body k."""
    angles = [theta[0]]
    for th in theta[1:]:
        angles.append(angles[-1] + th)
    return angles


def velocity_map(ops, link_length, theta):
    """J(q) with qdot = J(q) (v, w_0..w_n), q = (x, y, th_0..th_n) (system (1)).

    Returned as a list of n+3 rows of n+2 entries.
    """
    n = len(theta) - 1
    S = absolute_angles(theta)
    sin_s = [ops.sin(s) for s in S]
    cos_s = [ops.cos(s) for s in S]
    # a_m = sum_{k>=m} l_k sin S_k, b_m = sum_{k>=m} l_k cos S_k (tail sums)
    a = [None] * (n + 1)
    b = [None] * (n + 1)
    a[n] = link_length[n] * sin_s[n]
    b[n] = link_length[n] * cos_s[n]
    for m in range(n - 1, -1, -1):
        a[m] = a[m + 1] + link_length[m] * sin_s[m]
        b[m] = b[m + 1] + link_length[m] * cos_s[m]
    row_x = [cos_s[0]] + [-a[m] for m in range(n + 1)]
    row_y = [sin_s[0]] + [b[m] for m in range(n + 1)]
    rows = [row_x, row_y]
    for m in range(n + 1):
        rows.append([0] * (m + 1) + [1] + [0] * (n - m))
    return rows


def body_centres(ops, x, y, link_length, theta):
    """(x_im, y_im) for m = 0..n, equations (2) and (3).

    Body m's centre lies half of body m plus all of bodies m+1..n back from
    the end-effector: the paper's factor 1/2^floor((m+1)/(k+1)).
    """
    n = len(theta) - 1
    S = absolute_angles(theta)
    cos_s = [ops.cos(s) for s in S]
    sin_s = [ops.sin(s) for s in S]
    centres = []
    for m in range(n + 1):
        cx, cy = x, y
        for k in range(m, n + 1):
            factor = 0.5 if k == m else 1.0
            cx = cx - factor * link_length[k] * cos_s[k]
            cy = cy - factor * link_length[k] * sin_s[k]
        centres.append((cx, cy))
    return centres


def protective_radii(ops, link_length, platform_width, clearance):
    """r_0 for the platform, r_k = l_k/2 for links, r_n = l_n/2 + e3 (gripper)."""
    n = len(link_length) - 1
    e1, e2, e3 = clearance
    r = [0.5 * ops.sqrt((link_length[0] + 2 * e1) ** 2 + (platform_width + 2 * e2) ** 2)]
    for k in range(1, n + 1):
        r.append(0.5 * link_length[k] + (e3 if k == n else 0))
    return r


# ----------------------------------------------------- avoidance functions

def wall_avoidance(x_c, y_c, r, eta1, eta2):
    """W_i,4m+1..4m+4: left, lower, right and upper boundary of the workspace."""
    return [x_c - r, y_c - r, eta1 - (r + x_c), eta2 - (r + y_c)]


def ellipse_frame(ops, psi):
    """(cos psi, sin psi) of an ellipse: per obstacle, not per body."""
    return ops.cos(psi), ops.sin(psi)


def ellipse_scales(A, B, r):
    """(1/(A_l + r_m)^2, 1/(B_l + r_m)^2): one pair per ellipse and body, shared by all robots."""
    return 1 / (A + r) ** 2, 1 / (B + r) ** 2


def ellipse_avoidance_scaled(x_c, y_c, o1, o2, cos_psi, sin_psi, scale_a, scale_b):
    """EO_iml with the grown semi-axes given as ellipse_scales."""
    dx, dy = x_c - o1, y_c - o2
    along = dx * cos_psi + dy * sin_psi
    across = -dx * sin_psi + dy * cos_psi
    return 0.5 * (along ** 2 * scale_a + across ** 2 * scale_b - 1)


def ellipse_avoidance(x_c, y_c, r, o1, o2, A, B, cos_psi, sin_psi):
    """EO_iml: > 0 outside the ellipse grown by the body radius."""
    return ellipse_avoidance_scaled(x_c, y_c, o1, o2, cos_psi, sin_psi, *ellipse_scales(A, B, r))


def rod_frame(a1, b1, a2, b2):
    """(a_k2 - a_k1, b_k2 - b_k1, q_k1, q_k2): direction and direction / squared length, per rod."""
    da, db = a2 - a1, b2 - b1
    length_sq = da ** 2 + db ** 2
    return da, db, da / length_sq, db / length_sq


def rod_parameter(ops, x_c, y_c, a1, b1, q1, q2):
    """lambda_imk, saturated to [0, 1]: where on the rod the closest point lies."""
    return ops.clip01((x_c - a1) * q1 + (y_c - b1) * q2)


def rod_point(a1, b1, da, db, lam):
    """(c_imk, d_imk) = (a_k1, b_k1) + lambda (a_k2 - a_k1, b_k2 - b_k1)."""
    return a1 + lam * da, b1 + lam * db


def rod_distance(x_c, y_c, r, c, d):
    """RO_imk from the closest point (c, d)."""
    return 0.5 * ((x_c - c) ** 2 + (y_c - d) ** 2 - r ** 2)


def rod_closest_point_in_frame(ops, x_c, y_c, a1, b1, da, db, q1, q2):
    """(c_imk, d_imk): the rod's point closest to (x_c, y_c), with the saturated lambda."""
    return rod_point(a1, b1, da, db, rod_parameter(ops, x_c, y_c, a1, b1, q1, q2))


def rod_closest_point(ops, x_c, y_c, a1, b1, a2, b2):
    """(c_imk, d_imk, q_k1, q_k2): the rod's point closest to (x_c, y_c), saturated lambda.

    q_k = direction / squared length; exposed because the printed f terms read them.
    """
    da, db, q1, q2 = rod_frame(a1, b1, a2, b2)
    c, d = rod_closest_point_in_frame(ops, x_c, y_c, a1, b1, da, db, q1, q2)
    return c, d, q1, q2


def rod_avoidance_in_frame(ops, x_c, y_c, r, a1, b1, da, db, q1, q2):
    """RO_imk with the rod's rod_frame computed once for every body."""
    c, d = rod_closest_point_in_frame(ops, x_c, y_c, a1, b1, da, db, q1, q2)
    return rod_distance(x_c, y_c, r, c, d)


def rod_avoidance(ops, x_c, y_c, r, a1, b1, a2, b2):
    """RO_imk by the minimum distance technique with the saturated lambda."""
    return rod_avoidance_in_frame(ops, x_c, y_c, r, a1, b1, *rod_frame(a1, b1, a2, b2))


def pair_avoidance(x_a, y_a, r_a, x_b, y_b, r_b):
    """MO_muij between body m of robot i and body u of robot j."""
    return 0.5 * ((x_a - x_b) ** 2 + (y_a - y_b) ** 2 - (r_a + r_b) ** 2)


def speed_limits(ops, vmax, phi_max, l0, wmax):
    """The bounds of v, w_0, w_1..w_n: U_i2 bounds |w_0| by vmax / rho_min with rho_min = l_0 / tan(phi_max)."""
    w0_max = vmax * ops.tan(phi_max) / l0
    return [vmax, w0_max] + list(wmax)


def speed_avoidance(ops, kinetic, vmax, phi_max, l0, wmax):
    """U_i1, U_i2, U_i,m+2 written in the kinetic variables e = nu^2/2."""
    limits = speed_limits(ops, vmax, phi_max, l0, wmax)
    return [0.5 * lim ** 2 - e for lim, e in zip(limits, kinetic)]


def speed_margin(limit: float, value: float) -> float:
    """How far a speed is below its limit, in its own unit, from U = limit^2/2 - speed^2/2 = value
    (U is half a difference of squares: a summary reports the margin a user reads instead)."""
    return limit - math.sqrt(max(limit * limit - 2.0 * value, 0.0))


def joint_avoidance(ops, theta):
    """S_i,1..S_i,2n-1: links m = 2..n neither stretched nor folded; link 1 in (-pi/2, pi/2)."""
    n = len(theta) - 1
    values = []
    for m in range(2, n + 1):
        values.append(ops.fabs(theta[m]))
        values.append(ops.pi - ops.fabs(theta[m]))
    values.append(0.5 * (ops.pi / 2 - theta[1]) * (ops.pi / 2 + theta[1]))
    return values


def joint_margin(n: int, k: int, value: float) -> float:
    """The angle (rad) between a joint and its limit, from joint-limit value S_i,k+1 = value: the
    values for links 2..n are that angle already; link 1's is (pi/2 - th_1)(pi/2 + th_1)/2."""
    if k < 2 * n - 2:
        return value
    return math.pi / 2 - math.sqrt(max(math.pi ** 2 / 4 - 2.0 * value, 0.0))


def target_attraction(x, y, target):
    """F_i = ((x - p_i1)^2 + (y - p_i2)^2) / 2, the auxiliary function."""
    return 0.5 * ((x - target[0]) ** 2 + (y - target[1]) ** 2)


def kinetic_variables(nu):
    return [0.5 * s ** 2 for s in nu]


def inverse_sum(weights, values):
    """sum_k weight_k / value_k, the repulsive potential of one family."""
    total = 0
    for w, a in zip(weights, values):
        total = total + w / a
    return total


def limit_barriers(ops, kinetic, theta, geometry, beta, xi):
    """sum_r beta_ir/U_ir + sum_p xi_ip/S_ip: the robot's dynamic-constraint potential."""
    U = speed_avoidance(ops, kinetic, geometry.vmax, geometry.phi_max,
                        geometry.link_length[0], geometry.wmax)
    S = joint_avoidance(ops, theta)
    return inverse_sum(beta, U) + inverse_sum(xi, S), U, S


# ----------------------------------------------------- parameter access

class RobotGeometry:
    """One robot's geometry and limits: the per-robot fields of p, read together.

    A plain object (not a dataclass) so that its entries may be floats or
    symbols of any backend.
    """

    __slots__ = ("link_length", "platform_width", "clearance", "vmax", "phi_max", "wmax", "limit_floor")

    def __init__(self, link_length, platform_width, clearance, vmax, phi_max, wmax, limit_floor):
        self.link_length = link_length      # l_0 (platform length), l_1..l_n
        self.platform_width = platform_width
        self.clearance = clearance          # e1, e2, e3
        self.vmax = vmax
        self.phi_max = phi_max
        self.wmax = wmax                    # links 1..n
        self.limit_floor = limit_floor

    def radii(self, ops):
        return protective_radii(ops, self.link_length, self.platform_width, self.clearance)

    def speed_limits(self, ops):
        """The bounds of v, w_0, w_1..w_n of this robot."""
        return speed_limits(ops, self.vmax, self.phi_max, self.link_length[0], self.wmax)


class ParameterView:
    """Typed view of a flat parameter vector p (floats or symbols).

    Slicing goes through the one parameter layout, so the model, the
    generator and the wrapper can never disagree about an offset.
    """

    def __init__(self, shape: Shape, p, layout=None):
        self.shape = shape
        self.layout = layout or parameter_layout(shape)
        self.p = p

    def _get(self, name, *idx):
        return self.p[self.layout[name].index(*idx)]

    def _vec(self, name, *prefix):
        block = self.layout[name].slice(*prefix)     # row-major: the last index is contiguous
        return [self.p[k] for k in range(block.start, block.stop)]

    @property
    def eta(self):
        return self._vec("eta")

    def robot(self, i) -> "RobotGeometry":
        """Robot i's own geometry and limits (every robot of a fleet may differ).

        Its own n_i: l_0..l_{n_i} and wmax_1..wmax_{n_i}, the padding of a smaller
        robot's blocks (layout.py) left out."""
        n = self.shape.robot_links(i)
        return RobotGeometry(
            link_length=self._vec("link_length", i)[:n + 1],
            platform_width=self._get("platform_width", i),
            clearance=self._vec("clearance", i),
            vmax=self._get("vmax", i),
            phi_max=self._get("phi_max", i),
            wmax=self._vec("wmax", i)[:n],
            limit_floor=self._get("limit_floor", i),
        )

    def robots(self) -> list["RobotGeometry"]:
        return [self.robot(i) for i in range(self.shape.N)]

    def target(self, i):
        return self._vec("target", i)

    def ellipse(self, l):
        return self._vec("ellipse", l)

    def rod(self, k):
        return self._vec("rod", k)

    def alpha(self, i, m):
        return self._vec("alpha", i)[4 * m:4 * m + 4]

    def gamma(self, i, m, l):
        return self._get("gamma", i, m, l)

    def sigma(self, i, m, k):
        return self._get("sigma", i, m, k)

    def phi(self, i, j, m, u):
        return self._get("phi", i, j, m, u)

    # robot i's own n_i + 2 (beta, delta) and 2 n_i - 1 (xi) weights, without the padding
    def beta(self, i):
        return self._vec("beta", i)[:self.shape.robot_links(i) + 2]

    def xi(self, i):
        return self._vec("xi", i)[:2 * self.shape.robot_links(i) - 1]

    def delta(self, i):
        return self._vec("delta", i)[:self.shape.robot_links(i) + 2]

    def radii(self, ops, i):
        """r_0..r_n of robot i's bodies, from its own geometry."""
        return self.robot(i).radii(ops)


def split_robot_state(shape: Shape, x, i):
    """(x, y, theta[0..n_i], v, omega[0..n_i]) of robot i from the flat state (its own block)."""
    n, block = shape.robot_links(i), shape.robot_state_slice(i)
    xs = [x[k] for k in range(block.start, block.stop)]
    return xs[0], xs[1], xs[2:n + 3], xs[n + 3], xs[n + 4:2 * n + 5]


# ------------------------------------------------------ Lyapunov function

def robot_obstacle_potential(ops, scenario, i, centres, radii, frames):
    """Walls, ellipses and rods of robot i (radii: its own r_0..r_n): (barrier sum, avoidance values)."""
    sh = scenario.shape
    eta1, eta2 = scenario.eta
    total = 0
    walls, ellipses, rods = [], [], []
    for m, (cx, cy) in enumerate(centres):
        W = wall_avoidance(cx, cy, radii[m], eta1, eta2)
        walls.append(W)
        total = total + inverse_sum(scenario.alpha(i, m), W)
        row = []
        for l in range(sh.q):
            o1, o2, A, B, _psi = scenario.ellipse(l)
            EO = ellipse_avoidance(cx, cy, radii[m], o1, o2, A, B, *frames[l])
            row.append(EO)
            total = total + scenario.gamma(i, m, l) / EO
        ellipses.append(row)
        row = []
        for k in range(sh.z):
            RO = rod_avoidance(ops, cx, cy, radii[m], *scenario.rod(k))
            row.append(RO)
            total = total + scenario.sigma(i, m, k) / RO
        rods.append(row)
    return total, walls, ellipses, rods


def lyapunov_parts(ops, shape: Shape, q_state, kinetic, p, centres=None):
    """L(q, e) and every avoidance value, with q and e as independent inputs.

    ``q_state[i]`` is robot i's (x, y, th_0..th_n), ``kinetic[i]`` its
    (v^2/2, w_0^2/2, ..., w_n^2/2).  Returns (L, values) where values maps
    each avoidance family of :func:`mmgen.layout.avoidance_layout` to nested
    lists.

    L = sum_i { V_i + F_i R_i + (F_i + eps) R_i^lim }, with R_i the walls,
    ellipses, rods and other robots, R_i^lim the speed and joint limits and
    eps = p.limit_floor (0 gives the paper's L exactly).

    ``centres[i][m]``, if given, replaces equations (2)-(3) for (x_im, y_im):
    L as a function of independent body centres, whose partials are the
    paper's f_i1, f_i2 (centres held fixed) and f_i,2m+3, f_i,2m+4.
    """
    sc = ParameterView(shape, p)
    N = shape.N
    robots = sc.robots()
    radii = [robot.radii(ops) for robot in robots]
    frames = [ellipse_frame(ops, sc.ellipse(l)[4]) for l in range(shape.q)]
    given = centres
    centres, attraction, barrier = [], [], []
    values = {"wall": [], "ellipse": [], "rod": [], "robot_pair": [], "speed": [], "joint": []}
    for i in range(N):
        x, y, theta = q_state[i][0], q_state[i][1], list(q_state[i][2:])
        c = body_centres(ops, x, y, robots[i].link_length, theta) if given is None else given[i]
        centres.append(c)
        attraction.append(target_attraction(x, y, sc.target(i)))
        total, W, E, R = robot_obstacle_potential(ops, sc, i, c, radii[i], frames)
        barrier.append(total)
        values["wall"].append(W)
        values["ellipse"].append(E)
        values["rod"].append(R)
    for i, j in robot_pairs(N):
        block = []       # body m of robot i (its n_i + 1) against body u of robot j (its n_j + 1)
        for m in range(shape.robot_bodies(i)):
            row = []
            for u in range(shape.robot_bodies(j)):
                MO = pair_avoidance(*centres[i][m], radii[i][m], *centres[j][u], radii[j][u])
                row.append(MO)
                barrier[i] = barrier[i] + sc.phi(i, j, m, u) / MO
                barrier[j] = barrier[j] + sc.phi(j, i, u, m) / MO
            block.append(row)
        values["robot_pair"].append(block)
    L = 0
    for i in range(N):
        theta = list(q_state[i][2:])
        lim, U, S = limit_barriers(ops, kinetic[i], theta, robots[i], sc.beta(i), sc.xi(i))
        values["speed"].append(U)
        values["joint"].append(S)
        L = L + robot_lyapunov(attraction[i], kinetic[i], barrier[i], lim, robots[i].limit_floor)
    return L, values


def robot_lyapunov(attraction, kinetic, barrier, limit_barrier, limit_floor):
    """Robot i's share of L: V_i + F_i R_i + (F_i + eps) R_i^lim, with V_i = F_i + sum(e_i).

    The whole-problem L (lyapunov_parts) and the solver's per-robot kernel
    (kernels._robot_closure) both assemble it here, so they cannot differ.
    """
    return attraction * (1 + barrier) + (attraction + limit_floor) * limit_barrier + sum_list(kinetic)


def sum_list(items):
    total = 0
    for item in items:
        total = total + item
    return total


def split_state(shape: Shape, x):
    """(q per robot, nu per robot) from a flat state."""
    q_state, nu = [], []
    for i in range(shape.N):
        xe, ye, theta, v, omega = split_robot_state(shape, x, i)
        q_state.append([xe, ye] + list(theta))
        nu.append([v] + list(omega))
    return q_state, nu


def lyapunov(ops, shape: Shape, x, p):
    """L(x) of the paper for the flat state x and parameters p."""
    q_state, nu = split_state(shape, x)
    return lyapunov_parts(ops, shape, q_state, [kinetic_variables(s) for s in nu], p)[0]


def avoidance_values(ops, shape: Shape, x, p):
    """Every avoidance function, flattened in avoidance_layout order."""
    q_state, nu = split_state(shape, x)
    _, values = lyapunov_parts(ops, shape, q_state, [kinetic_variables(s) for s in nu], p)
    return flatten_avoidance(values, shape)


def pad_avoidance(values, shape: Shape):
    """lyapunov_parts' values padded to avoidance_layout's rectangular blocks: the bodies,
    speeds and joints a robot of a mixed fleet does not have get +inf (no constraint)."""
    B, n, inf = shape.max_links + 1, shape.max_links, math.inf

    def fill(rows, size, empty):
        return list(rows) + [empty() for _ in range(size - len(rows))]

    padded = {
        "wall": [fill(W, B, lambda: [inf] * 4) for W in values["wall"]],
        "ellipse": [fill(E, B, lambda: [inf] * shape.q) for E in values["ellipse"]],
        "rod": [fill(R, B, lambda: [inf] * shape.z) for R in values["rod"]],
        "robot_pair": [fill([fill(row, B, lambda: inf) for row in block], B, lambda: [inf] * B)
                       for block in values["robot_pair"]],
        "speed": [fill(U, n + 2, lambda: inf) for U in values["speed"]],
        "joint": [fill(S, 2 * n - 1, lambda: inf) for S in values["joint"]],
    }
    return padded


def flatten_avoidance(values, shape: Shape | None = None):
    """The avoidance values in avoidance_layout order (a mixed shape's padded with +inf)."""
    from .layout import AVOIDANCE_FAMILIES

    if shape is not None and not shape.uniform:
        values = pad_avoidance(values, shape)
    flat = []

    def walk(item):
        if isinstance(item, (list, tuple)):
            for sub in item:
                walk(sub)
        else:
            flat.append(item)

    for family in AVOIDANCE_FAMILIES:
        walk(values[family])
    return flat
