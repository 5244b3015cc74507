"""An independent oracle for mmgen's model, written from the paper, not from codegen/model.py.

Sources, in the order the paper gives them (Singh, Sharma, Vanualailai, Prasad,
Sections II-IV; restated in ../shared/paper/NOTES.md):
- system (1): end-effector velocity of an n-link arm on a car-like platform;
- equations (2)-(3): body centres with the factor 1/2^floor((m+1)/(k+1)) taken
  literally (the OCR's floor(l/(k+1)) and floor((n+1)/(k+1)) read as NOTES.md does);
- the protective circles r_0, r_k = l_k/2, r_n = l_n/2 + e3;
- the avoidance functions W (walls), EO (ellipses), RO (rods, minimum distance
  with the saturated lambda), MO (other robots), U (speed limits, written as the
  paper's products (vmax - v)(vmax + v)/2), S (joints);
- F_i, V_i and L of Section IV.A; the controllers of Theorem 1,
  u = -(delta nu + G) / g with G the coefficients of nu in dL/dt through q.

Where mmgen departs from the paper on purpose, the oracle follows the
documented definition (README, the parameter table of the header):
- ``limit_floor`` eps: the speed- and joint-limit barriers are weighted by
  F_i + eps instead of F_i (eps = 0 is the paper's L).  The paper's own
  F_i weighting makes those barriers vanish at the target; mmgen documents eps
  as an opt-in variant, so the oracle implements F_i + eps.
- the saturated lambda: the paper saturates lambda to [0, 1]; L is then a
  function of x alone and its exact gradient is what the oracle differentiates
  (by the complex step, through the saturation as a function of x).  mmgen
  differentiates with lambda held fixed; by the envelope property the two agree
  (interior: (x - c, y - d) is orthogonal to the rod; saturated: lambda is
  constant), so no special case is needed here.
- the paper's phi_muij is indexed here as phi[i, j, m, u]: body m of robot i
  against body u of robot j, as the header documents; the j == i slots are unused.
- per-robot geometry and limits (issue 21; the paper assumes one robot type "for
  simplicity"): every robot i has its own l, b0, e, vmax, phimax, wmax and eps, so
  its own radii r_im, speed limits and limit floor; MO pairs r_im with r_ju. A
  Problem holds each either once (every robot the same) or per robot (leading axis N).
- robots with different numbers of links (issue 21, item 2): ``n`` is then a tuple
  (n_1, ..., n_N) and robot i has n_i links, n_i + 1 bodies, n_i + 2 speeds and 2 n_i - 1
  joints, all its sums running over its own. The arrays hold the largest robot's
  extents (B = max n_i + 1), as the header documents the padded layout; robot i's
  entries past its own count are padding, never read here, written 0 by
  random_problem, and +inf in flat_avoidance (the header's value for them).

Everything is plain Python/numpy on scalars that may be complex, so that
``gradient`` is the complex-step derivative (exact to rounding, no step-size
trade-off); ``central_gradient`` is the finite-difference cross-check of it.
The parameter vector is packed here from the layout the generated header
documents (field order and index order), not from mmgen.layout.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field, replace

import numpy as np

PI = math.pi
COMPLEX_STEP = 1e-30


# ---------------------------------------------------------------- problem data

@dataclass
class Problem:
    """One problem, every quantity named as in the paper (0-based indices)."""

    N: int
    n: int | tuple             # links of every robot, or (n_1, ..., n_N)
    eta: tuple                 # (eta1, eta2)
    # geometry and limits: one value for every robot, or one per robot (leading axis N)
    l: np.ndarray              # (n+1,) or (N, n+1): l_0 platform length, l_1..l_n link lengths
    b0: float                  # platform width, or (N,)
    e: tuple                   # (e1, e2, e3), or (N, 3)
    vmax: float                # or (N,)
    phimax: float              # or (N,)
    wmax: np.ndarray           # (n,) links 1..n, or (N, n)
    eps: float                 # limit_floor, or (N,)
    target: np.ndarray         # (N, 2)
    ellipses: np.ndarray       # (q, 5): o1, o2, A, B, psi
    rods: np.ndarray           # (z, 4): a1, b1, a2, b2
    alpha: np.ndarray          # (N, B, 4): left, lower, right, upper wall of body m
    gamma: np.ndarray          # (N, B, q)
    sigma: np.ndarray          # (N, B, z)
    phi: np.ndarray            # (N, N, B, B)
    beta: np.ndarray           # (N, n+2)
    xi: np.ndarray             # (N, 2n-1)
    delta: np.ndarray          # (N, n+2)
    name: str = field(default="oracle problem")

    @property
    def counts(self):
        """n_i of every robot."""
        return tuple(self.n) if isinstance(self.n, (tuple, list)) else (self.n,) * self.N

    def links(self, i):
        return self.counts[i]

    @property
    def nmax(self):
        return max(self.counts)

    @property
    def B(self):
        """Bodies of the largest robot: the extent of the (padded) per-body arrays."""
        return self.nmax + 1

    @property
    def starts(self):
        """Where robot i's 2 n_i + 5 state values start."""
        out, start = [], 0
        for n in self.counts:
            out.append(start)
            start += 2 * n + 5
        return out

    @property
    def q(self):
        return len(self.ellipses)

    @property
    def z(self):
        return len(self.rods)

    @property
    def shape(self):
        return (self.N, self.n, self.q, self.z)

    @property
    def robot_size(self):
        if len(set(self.counts)) > 1:
            raise TypeError("robots of different sizes: use P.starts and P.links(i)")
        return 2 * self.n + 5

    def with_(self, **changes):
        return replace(self, **changes)

    def robot(self, i) -> "Robot":
        """Robot i's geometry and limits (a per-robot field's row i, a uniform one as it is),
        cut to its own n_i links."""
        R = Robot(**{key: _row(getattr(self, key), ndim, i) for key, ndim in ROBOT_FIELDS.items()})
        n = self.links(i)
        R.l, R.wmax = R.l[:n + 1], R.wmax[:n]
        return R


# field -> its number of dimensions for one robot
ROBOT_FIELDS = {"l": 1, "b0": 0, "e": 1, "vmax": 0, "phimax": 0, "wmax": 1, "eps": 0}


def _row(value, ndim, i):
    array = np.asarray(value, dtype=float)
    if array.ndim == ndim + 1:
        array = array[i]
    return float(array) if ndim == 0 else array.copy()


@dataclass
class Robot:
    """One robot's geometry and limits, named as in the paper."""

    l: np.ndarray
    b0: float
    e: np.ndarray
    vmax: float
    phimax: float
    wmax: np.ndarray
    eps: float

    @property
    def n(self):
        return len(self.l) - 1


def _one(R) -> Robot:
    """The geometry functions take a Robot; a Problem is accepted when its robots are all alike."""
    if isinstance(R, Robot):
        return R
    first = R.robot(0)
    for i in range(1, R.N):
        other = R.robot(i)
        if any(np.any(np.asarray(getattr(first, k)) != np.asarray(getattr(other, k))) for k in ROBOT_FIELDS):
            raise ValueError("the robots of this problem differ: pass P.robot(i)")
    return first


def pack(P: Problem) -> np.ndarray:
    """The parameter vector p in the field order the generated header documents."""
    N = P.N

    def per_robot(key, ndim):
        return np.array([np.asarray(_row(getattr(P, key), ndim, i), float) for i in range(N)])

    parts = [P.eta, per_robot("l", 1), per_robot("b0", 0), per_robot("e", 1), per_robot("vmax", 0),
             per_robot("phimax", 0), per_robot("wmax", 1), per_robot("eps", 0), P.target,
             P.ellipses, P.rods, P.alpha, P.gamma, P.sigma, P.phi, P.beta, P.xi, P.delta]
    return np.concatenate([np.asarray(part, dtype=float).ravel() for part in parts])


def unpack(shape, p, name="unpacked") -> Problem:
    """The inverse of pack for shape (N, n, q, z): a Problem (geometry per robot) from a parameter vector."""
    N, links, q, z = shape
    n = max(links) if isinstance(links, (tuple, list)) else links       # the padded extents
    B = n + 1
    sizes = [("eta", (2,)), ("l", (N, B)), ("b0", (N,)), ("e", (N, 3)), ("vmax", (N,)), ("phimax", (N,)),
             ("wmax", (N, n)), ("eps", (N,)), ("target", (N, 2)), ("ellipses", (q, 5)), ("rods", (z, 4)),
             ("alpha", (N, B, 4)),
             ("gamma", (N, B, q)), ("sigma", (N, B, z)), ("phi", (N, N, B, B)), ("beta", (N, n + 2)),
             ("xi", (N, 2 * n - 1)), ("delta", (N, n + 2))]
    p = np.asarray(p, dtype=float)
    values, start = {}, 0
    for key, dims in sizes:
        size = int(np.prod(dims)) if dims else 1
        chunk = p[start:start + size]
        values[key] = float(chunk[0]) if not dims else chunk.reshape(dims).copy()
        start += size
    if start != p.size:
        raise ValueError(f"parameter vector of {p.size} values, the documented layout of {shape} holds {start}")
    values["eta"] = tuple(values["eta"])
    return Problem(N=N, n=links, name=name, **values)


def robot_state(P: Problem, x, i):
    """(x_i, y_i, [th_i0..th_in], v_i, [w_i0..w_in]) from the flat state (robot i's own n)."""
    n = P.links(i)
    start = P.starts[i]
    r = list(x[start:start + 2 * n + 5])
    return r[0], r[1], r[2:n + 3], r[n + 3], r[n + 4:2 * n + 5]


# ---------------------------------------------------------------- small helpers

def _abs(value):
    """|value| that the complex step passes through (sign of the real part)."""
    return value if value.real >= 0 else -value


def _saturate(value):
    """The paper's saturation function of lambda onto [0, 1]."""
    if value.real < 0:
        return 0.0
    if value.real > 1:
        return 1.0
    return value


def _cos(value):
    return cmath.cos(value) if isinstance(value, complex) else math.cos(value)


def _sin(value):
    return cmath.sin(value) if isinstance(value, complex) else math.sin(value)


# ---------------------------------------------------------------- geometry (Section II)

def absolute_angles(theta):
    """S_k = sum_{p=0..k} th_p."""
    out, total = [], 0.0
    for th in theta:
        total = total + th
        out.append(total)
    return out


def body_centres(R, x, y, theta):
    """Equations (2)-(3): x_im = x_i - sum_{k=m..n} l_k / 2^floor((m+1)/(k+1)) cos S_k (R: the robot)."""
    P = _one(R)
    S = absolute_angles(theta)
    centres = []
    for m in range(P.n + 1):
        cx, cy = x, y
        for k in range(m, P.n + 1):
            factor = 1.0 / 2 ** ((m + 1) // (k + 1))
            cx = cx - P.l[k] * factor * _cos(S[k])
            cy = cy - P.l[k] * factor * _sin(S[k])
        centres.append((cx, cy))
    return centres


def radii(R):
    """r_0 = sqrt((l_0 + 2 e1)^2 + (b_0 + 2 e2)^2) / 2, r_k = l_k / 2, r_n = l_n / 2 + e3 (R: the robot)."""
    P = _one(R)
    e1, e2, e3 = P.e
    r = [0.5 * math.sqrt((P.l[0] + 2 * e1) ** 2 + (P.b0 + 2 * e2) ** 2)]
    r += [P.l[k] / 2 for k in range(1, P.n)]
    r.append(P.l[P.n] / 2 + e3)
    return r


def walls(P: Problem, c, r):
    """W_4m+1..4m+4: left, lower, right, upper."""
    eta1, eta2 = P.eta
    return [c[0] - r, c[1] - r, eta1 - (r + c[0]), eta2 - (r + c[1])]


def ellipse_value(c, r, ellipse):
    """EO = ([(x-o1)cos psi + (y-o2)sin psi]^2/(A+r)^2 + [-(x-o1)sin psi + (y-o2)cos psi]^2/(B+r)^2 - 1)/2."""
    o1, o2, A, B, psi = ellipse
    a_hat = ((c[0] - o1) * math.cos(psi) + (c[1] - o2) * math.sin(psi)) ** 2 / (A + r) ** 2
    b_hat = (-(c[0] - o1) * math.sin(psi) + (c[1] - o2) * math.cos(psi)) ** 2 / (B + r) ** 2
    return 0.5 * (a_hat + b_hat - 1)


def rod_value(c, r, rod):
    """RO = ((x - c)^2 + (y - d)^2 - r^2)/2 at the closest point, lambda saturated."""
    a1, b1, a2, b2 = rod
    length_sq = (a2 - a1) ** 2 + (b2 - b1) ** 2
    q1, q2 = (a2 - a1) / length_sq, (b2 - b1) / length_sq
    lam = _saturate((c[0] - a1) * q1 + (c[1] - b1) * q2)
    cx, cy = a1 + lam * (a2 - a1), b1 + lam * (b2 - b1)
    return 0.5 * ((c[0] - cx) ** 2 + (c[1] - cy) ** 2 - r ** 2)


def pair_value(c_a, r_a, c_b, r_b):
    """MO = ((x_im - x_ju)^2 + (y_im - y_ju)^2 - (r_m + r_u)^2)/2."""
    return 0.5 * ((c_a[0] - c_b[0]) ** 2 + (c_a[1] - c_b[1]) ** 2 - (r_a + r_b) ** 2)


def speed_values(R, v, omega):
    """U_i1, U_i2 (w_0 under vmax / rho_min, rho_min = l_0 / tan phi_max), U_i,m+2 (R: the robot)."""
    P = _one(R)
    w0max = P.vmax / (P.l[0] / math.tan(P.phimax))
    values = [0.5 * (P.vmax - v) * (P.vmax + v), 0.5 * (w0max - omega[0]) * (w0max + omega[0])]
    values += [0.5 * (P.wmax[m - 1] - omega[m]) * (P.wmax[m - 1] + omega[m]) for m in range(1, P.n + 1)]
    return values


def joint_values(P: Problem, theta):
    """S_2m-3 = |th_m|, S_2m-2 = pi - |th_m| for m = 2..n; S_2n-1 = (pi/2 - th_1)(pi/2 + th_1)/2."""
    values = []
    n = len(theta) - 1              # the robot's own links
    for m in range(2, n + 1):
        values += [_abs(theta[m]), PI - _abs(theta[m])]
    values.append(0.5 * (PI / 2 - theta[1]) * (PI / 2 + theta[1]))
    return values


# ---------------------------------------------------------------- all avoidance values

def robot_pairs(N):
    return [(i, j) for i in range(N) for j in range(i + 1, N)]


def avoidance(P: Problem, x, centres=None):
    """Every avoidance value by family (dict of nested lists), and the body centres used."""
    r = [radii(P.robot(i)) for i in range(P.N)]          # each robot its own r_im
    if centres is None:
        centres = []
        for i in range(P.N):
            xi_, yi_, theta, _, _ = robot_state(P, x, i)
            centres.append(body_centres(P.robot(i), xi_, yi_, theta))
    out = {"wall": [], "ellipse": [], "rod": [], "robot_pair": [], "speed": [], "joint": []}
    for i in range(P.N):
        _, _, theta, v, omega = robot_state(P, x, i)
        bodies = P.links(i) + 1
        out["wall"].append([walls(P, centres[i][m], r[i][m]) for m in range(bodies)])
        out["ellipse"].append([[ellipse_value(centres[i][m], r[i][m], e) for e in P.ellipses]
                               for m in range(bodies)])
        out["rod"].append([[rod_value(centres[i][m], r[i][m], k) for k in P.rods] for m in range(bodies)])
        out["speed"].append(speed_values(P.robot(i), v, omega))
        out["joint"].append(joint_values(P, theta))
    for i, j in robot_pairs(P.N):
        out["robot_pair"].append([[pair_value(centres[i][m], r[i][m], centres[j][u], r[j][u])
                                   for u in range(P.links(j) + 1)] for m in range(P.links(i) + 1)])
    return out, centres


FAMILIES = ("wall", "ellipse", "rod", "robot_pair", "speed", "joint")


def flat_avoidance(P: Problem, x):
    """The avoidance values in the header's order (families as above, row-major; the slots
    of bodies, speeds and joints a smaller robot does not have are +inf)."""
    values, _ = avoidance(P, x)
    B, n, inf = P.B, P.nmax, math.inf

    def pad(rows, size, empty):
        return list(rows) + [empty] * (size - len(rows))

    padded = {
        "wall": [pad(W, B, [inf] * 4) for W in values["wall"]],
        "ellipse": [pad(E, B, [inf] * P.q) for E in values["ellipse"]],
        "rod": [pad(R, B, [inf] * P.z) for R in values["rod"]],
        "robot_pair": [pad([pad(row, B, inf) for row in block], B, [inf] * B) for block in values["robot_pair"]],
        "speed": [pad(U, n + 2, inf) for U in values["speed"]],
        "joint": [pad(S, 2 * n - 1, inf) for S in values["joint"]],
    }
    return np.array([v.real if isinstance(v, complex) else v
                     for family in FAMILIES for v in np.ravel(np.asarray(padded[family], dtype=complex))]).real


def family_slices(P: Problem):
    sizes = {"wall": P.N * P.B * 4, "ellipse": P.N * P.B * P.q, "rod": P.N * P.B * P.z,
             "robot_pair": len(robot_pairs(P.N)) * P.B * P.B, "speed": P.N * (P.nmax + 2),
             "joint": P.N * (2 * P.nmax - 1)}
    out, start = {}, 0
    for family in FAMILIES:
        out[family] = slice(start, start + sizes[family])
        start += sizes[family]
    return out


# ---------------------------------------------------------------- the Lyapunov function

def lyapunov(P: Problem, x, centres=None, parts=False):
    """L(x) of Section IV.A with the documented limit_floor:

    L = sum_i { V_i + F_i [sum alpha/W + sum gamma/EO + sum sigma/RO + sum_{j != i} sum phi/MO]
                + (F_i + eps) [sum beta/U + sum xi/S] }.
    ``centres`` replaces equations (2)-(3) (independent body centres: the paper's f terms);
    ``parts`` returns per robot (F_i, repulsion R_i, limit barriers R_i^lim) as well.
    """
    values, centres = avoidance(P, x, centres)
    repulsion = [0.0] * P.N
    for i in range(P.N):
        for m in range(P.links(i) + 1):
            repulsion[i] += sum(P.alpha[i, m, s] / values["wall"][i][m][s] for s in range(4))
            repulsion[i] += sum(P.gamma[i, m, l] / values["ellipse"][i][m][l] for l in range(P.q))
            repulsion[i] += sum(P.sigma[i, m, k] / values["rod"][i][m][k] for k in range(P.z))
    for pair, (i, j) in enumerate(robot_pairs(P.N)):
        for m in range(P.links(i) + 1):
            for u in range(P.links(j) + 1):
                MO = values["robot_pair"][pair][m][u]
                repulsion[i] += P.phi[i, j, m, u] / MO      # body m of i against body u of j
                repulsion[j] += P.phi[j, i, u, m] / MO      # and the same pair seen from j
    total, F_all, R_lim_all = 0.0, [], []
    for i in range(P.N):
        xe, ye, _, v, omega = robot_state(P, x, i)
        F = 0.5 * ((xe - P.target[i, 0]) ** 2 + (ye - P.target[i, 1]) ** 2)
        V = F + 0.5 * (v ** 2 + sum(w ** 2 for w in omega))
        n = P.links(i)
        R_lim = sum(P.beta[i, r] / values["speed"][i][r] for r in range(n + 2))
        R_lim += sum(P.xi[i, s] / values["joint"][i][s] for s in range(2 * n - 1))
        total += V + F * repulsion[i] + (F + P.robot(i).eps) * R_lim
        F_all.append(F)
        R_lim_all.append(R_lim)
    if parts:
        return total, F_all, repulsion, R_lim_all
    return total


def complex_step(function, point, h=COMPLEX_STEP):
    """d function / d point (a flat list of reals) by the complex step: Im f(x + ih e_k) / h."""
    point = [complex(v) for v in point]
    grad = np.empty(len(point))
    for k in range(len(point)):
        probe = list(point)
        probe[k] = probe[k] + 1j * h
        grad[k] = complex(function(probe)).imag / h
    return grad


def gradient(P: Problem, x):
    """grad_x L, exact to rounding."""
    return complex_step(lambda z: lyapunov(P, z), list(map(float, x)))


def central_gradient(P: Problem, x, relative_step=1e-6):
    x = np.asarray(x, dtype=float)
    grad = np.empty(x.size)
    for k in range(x.size):
        h = relative_step * max(1.0, abs(x[k]))
        up, down = x.copy(), x.copy()
        up[k] += h
        down[k] -= h
        grad[k] = (lyapunov(P, list(up)) - lyapunov(P, list(down))) / (2 * h)
    return grad


# ---------------------------------------------------------------- system (1) and Theorem 1

def velocity_map(R, theta):
    """Rows (x, y, th_0..th_n) of qdot = J (v, w_0..w_n), system (1) (R: the robot)."""
    P = _one(R)
    n = P.n
    S = absolute_angles(theta)
    J = np.zeros((n + 3, n + 2))
    J[0, 0], J[1, 0] = math.cos(theta[0]), math.sin(theta[0])
    for m in range(n + 1):
        J[0, 1 + m] = -sum(P.l[k] * math.sin(S[k]) for k in range(m, n + 1))
        J[1, 1 + m] = sum(P.l[k] * math.cos(S[k]) for k in range(m, n + 1))
        J[2 + m, 1 + m] = 1.0
    return J


def g_terms(P: Problem, x):
    """(g_i,n+1, g_i,n+2.., g_i,2n+2) per robot: dL/dv = g v, dL/dw_m = g w_m, in closed form.

    L holds v only in V_i (v^2/2) and (F_i + eps) beta_i1 / U_i1, dU_i1/dv = -v, so
    dL/dv = v (1 + (F_i + eps) beta_i1 / U_i1^2); likewise for every w_m.
    """
    out = []
    for i in range(P.N):
        xe, ye, _, v, omega = robot_state(P, x, i)
        F = 0.5 * ((xe - P.target[i, 0]) ** 2 + (ye - P.target[i, 1]) ** 2)
        U = speed_values(P.robot(i), v, omega)
        out.append(np.array([1 + (F + P.robot(i).eps) * P.beta[i, r] / U[r] ** 2
                             for r in range(P.links(i) + 2)]))
    return out


def controls_and_xdot(P: Problem, x, grad=None):
    """Theorem 1's u = -(delta nu + G) / g and the closed-loop xdot of system (1)."""
    grad = gradient(P, x) if grad is None else grad
    x = np.asarray(x, dtype=float)
    g = g_terms(P, x)
    u_all, xdot = [], np.empty(x.size)
    for i in range(P.N):
        n, s0 = P.links(i), P.starts[i]
        _, _, theta, v, omega = robot_state(P, x, i)
        nu = np.array([v] + list(omega))
        J = velocity_map(P.robot(i), theta)
        G = J.T @ grad[s0:s0 + n + 3]
        u = -(P.delta[i][:n + 2] * nu + G) / g[i]
        xdot[s0:s0 + n + 3] = J @ nu
        xdot[s0 + n + 3:s0 + 2 * n + 5] = u
        u_all.append(u)
    return np.concatenate(u_all), xdot


# ---------------------------------------------------------------- random problems near the obstacles

def random_problem(shape, seed, eps=None, uniform=False):
    """A feasible problem where every ellipse and rod sits close to some body (so it matters).

    Lengths, clearances, limits and every weight are distinct random numbers, each
    robot's own (``uniform``: one geometry and limits for all robots).  ``shape``'s n may
    be a tuple of link counts; a smaller robot's padding is 0.
    Returns (problem, state).
    """
    N, links, q, z = shape
    counts = tuple(links) if isinstance(links, (tuple, list)) else (links,) * N
    if len(set(counts)) == 1:
        links = counts[0]
    n = max(counts)
    rng = np.random.default_rng(seed)
    B = n + 1
    rows_of = 1 if uniform else N
    l = np.concatenate([rng.uniform(0.7, 1.1, (rows_of, 1)), rng.uniform(0.3, 0.7, (rows_of, n))], axis=1)
    reach = l.sum(axis=1).max() + 1.0
    cell = 2 * reach + 2.0
    columns = max(1, math.ceil(math.sqrt(N)))
    rows = math.ceil(N / columns)
    eta = (columns * cell + 1.0, rows * cell + 1.5)
    wmax = rng.uniform(0.8, 2.0, (rows_of, n))
    eps_values = rng.uniform(0.2, 1.5, rows_of) if eps is None else np.full(rows_of, float(eps))

    def own(values):      # per robot, or the one row of a uniform problem
        return values[0] if uniform else values

    base = Problem(
        N=N, n=links, eta=eta, l=own(l), b0=own(rng.uniform(0.4, 0.7, rows_of)),
        e=own(rng.uniform(0.02, 0.15, (rows_of, 3))),
        vmax=own(rng.uniform(1.0, 3.0, rows_of)), phimax=own(rng.uniform(0.4, 0.9, rows_of)), wmax=own(wmax),
        eps=own(eps_values),
        target=np.zeros((N, 2)), ellipses=np.zeros((0, 5)), rods=np.zeros((0, 4)),
        alpha=rng.uniform(0.01, 0.2, (N, B, 4)), gamma=rng.uniform(0.05, 1.0, (N, B, q)),
        sigma=rng.uniform(0.05, 1.0, (N, B, z)), phi=rng.uniform(0.01, 0.3, (N, N, B, B)),
        beta=rng.uniform(0.3, 3.0, (N, n + 2)), xi=rng.uniform(0.01, 0.3, (N, 2 * n - 1)),
        delta=rng.uniform(0.5, 3.0, (N, n + 2)))
    if uniform:
        base = base.with_(b0=float(base.b0), e=tuple(base.e), vmax=float(base.vmax),
                          phimax=float(base.phimax), eps=float(base.eps))
    if len(set(counts)) > 1:
        base = _zero_padding(base, counts)
    robots = [base.robot(i) for i in range(N)]
    r = [radii(robot) for robot in robots]
    for _attempt in range(500):
        x = []
        for i in range(N):
            robot = robots[i]
            w0max = robot.vmax * math.tan(robot.phimax) / robot.l[0]
            centre = np.array([(i % columns + 0.5) * cell, (i // columns + 0.5) * cell])
            theta = [rng.uniform(-PI, PI), rng.uniform(-1.2, 1.2)]
            theta += [rng.choice([-1, 1]) * rng.uniform(0.3, PI - 0.3) for _ in range(2, robot.n + 1)]
            xy = centre + rng.uniform(-0.5, 0.5, 2)
            nu = [rng.uniform(-0.7, 0.7) * robot.vmax, rng.uniform(-0.7, 0.7) * w0max]
            nu += list(rng.uniform(-0.7, 0.7) * robot.wmax)
            x += [xy[0], xy[1], *theta, *nu]
        x = np.array(x)
        centres = [body_centres(robots[i], *robot_state(base, x, i)[:3]) for i in range(N)]
        ellipses = []
        for _ in range(q):
            i = rng.integers(N)
            m = rng.integers(counts[i] + 1)
            A, Bs, psi = rng.uniform(0.3, 1.2), rng.uniform(0.3, 1.2), rng.uniform(-PI, PI)
            t, s = rng.uniform(-PI, PI), rng.uniform(1.15, 1.8)
            u_ax = np.array([math.cos(psi), math.sin(psi)])
            v_ax = np.array([-math.sin(psi), math.cos(psi)])
            offset = s * ((A + r[i][m]) * math.cos(t) * u_ax + (Bs + r[i][m]) * math.sin(t) * v_ax)
            o = np.array(centres[i][m]) - offset
            ellipses.append([o[0], o[1], A, Bs, psi])
        rods = []
        for _ in range(z):
            i = rng.integers(N)
            m = rng.integers(counts[i] + 1)
            angle, length = rng.uniform(-PI, PI), rng.uniform(0.5, 2.0)
            d = np.array([math.cos(angle), math.sin(angle)])
            normal = np.array([-d[1], d[0]])
            along = rng.choice([rng.uniform(0.15, 0.85), rng.uniform(-0.6, -0.1), rng.uniform(1.1, 1.6)])
            gap = rng.uniform(1.3, 2.2) * r[i][m]
            start = np.array(centres[i][m]) - along * length * d - gap * normal
            rods.append([*start, *(start + length * d)])
        targets = []
        for i in range(N):
            targets.append(np.array(centres[i][0]) + rng.uniform(2.0, 5.0) * np.array(
                [math.cos(a := rng.uniform(-PI, PI)), math.sin(a)]))
        P = base.with_(ellipses=np.array(ellipses).reshape(q, 5), rods=np.array(rods).reshape(z, 4),
                       target=np.array(targets))
        if flat_avoidance(P, x).min() > 1e-3:
            return P, x
    raise RuntimeError(f"no feasible oracle problem for shape {shape}, seed {seed}")


def _zero_padding(P: Problem, counts) -> Problem:
    """P with every entry past robot i's own n_i (the padding of a mixed fleet's arrays) set to 0."""
    out = {key: np.array(getattr(P, key), dtype=float) for key in
           ("l", "wmax", "alpha", "gamma", "sigma", "phi", "beta", "xi", "delta")}
    for i, n in enumerate(counts):
        if out["l"].ndim == 2:
            out["l"][i, n + 1:] = 0.0
            out["wmax"][i, n:] = 0.0
        out["alpha"][i, n + 1:] = 0.0
        out["gamma"][i, n + 1:] = 0.0
        out["sigma"][i, n + 1:] = 0.0
        out["phi"][i, :, n + 1:, :] = 0.0
        out["phi"][:, i, :, n + 1:] = 0.0
        out["beta"][i, n + 2:] = 0.0
        out["xi"][i, 2 * n - 1:] = 0.0
        out["delta"][i, n + 2:] = 0.0
    return P.with_(**out)


def single_robot(P: Problem, i) -> Problem:
    """Robot i of P as a problem of its own: its own geometry, weights and obstacles (no other robot,
    so no phi: the single-robot problem a fleet without coupling splits into)."""
    n = P.links(i)
    R = P.robot(i)
    return Problem(
        N=1, n=n, eta=P.eta, l=R.l, b0=R.b0, e=tuple(R.e), vmax=R.vmax, phimax=R.phimax, wmax=R.wmax, eps=R.eps,
        target=P.target[i:i + 1], ellipses=P.ellipses, rods=P.rods, alpha=P.alpha[i:i + 1, :n + 1],
        gamma=P.gamma[i:i + 1, :n + 1], sigma=P.sigma[i:i + 1, :n + 1],
        phi=np.zeros((1, 1, n + 1, n + 1)), beta=P.beta[i:i + 1, :n + 2], xi=P.xi[i:i + 1, :2 * n - 1],
        delta=P.delta[i:i + 1, :n + 2])
