"""``mmgen verify``: the paper's printed equations against the exact derivative of L.

For one problem shape the check draws seeded random states inside the domain
of L (:func:`mmgen.sampling.random_problem`) and compares, term by term and
index by index, two generated solvers of that shape:

- the exact one (``--controller exact``): the named terms of
  :func:`mmgen.layout.terms_layout` are partial derivatives of L;
- the printed one (``--controller printed``): the same terms as Section IV.B
  prints them (:mod:`mmgen.printed`), composed into G and the controls of
  Theorem 1 exactly as printed.

Where a term differs the check says where: which obstacle family carries the
difference (the weights of the others are set to zero), whether a composed
term (G, u, Ldot) inherits it from its inputs or differs on its own, and,
for G_i(m+2), which chain-rule parts the printed formula lacks (sympy).
Theorem 2 is checked along RK4 solutions of both closed loops.  With
``--symbolic`` each f and g term is also compared with sympy (the difference
simplifies to zero, or a witness shows it does not).

The printed terms are the paper's for ``limit_floor`` = 0, which the check
uses.  The Python entry point is :func:`run_check`.
"""
from __future__ import annotations

import itertools
import math
import tempfile
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from . import model, printed
from .layout import parameter_layout, terms_layout
from .mathops import FloatOps, SympyOps
from .shape import Shape, ShapeError

DEFAULT_SAMPLES = 200
DEFAULT_STEPS = 40
DEFAULT_DT = 0.05
DEFAULT_TOLERANCE = 1e-8
# --symbolic compares full sympy expressions of L; beyond this it takes minutes.
SYMBOLIC_LIMITS = {"robots": 2, "links": 3, "ellipses": 2, "rods": 2}

# Obstacle families of L and the weights that switch each on.
FAMILIES = {
    "walls": ("alpha",),
    "ellipses": ("gamma",),
    "rods": ("sigma",),
    "other robots": ("phi",),
    "limits": ("beta", "xi"),
}


@dataclass
class Row:
    """One line of the report: one printed term at one index, or one Ldot check."""

    term: str
    m: int | None
    index: str
    check: str                    # "printed term" or "Theorem 2"
    verdict: str                  # "match" or "mismatch"
    max_abs_error: float
    max_rel_error: float
    samples: int                  # states compared
    mismatching_samples: int = 0
    robots: list = field(default_factory=list)     # 1-based robots where it differs
    transcription: str = "printed"     # or "reconstructed" (lost in the OCR, rebuilt by analogy)
    reading: str | None = None         # how a reconstructed term was read
    diagnosis: list = field(default_factory=list)
    cause: str = ""               # a few words on where a mismatch comes from
    symbolic: str | None = None   # "zero", "nonzero", "undecided" or None (not run)
    loop: str | None = None       # Theorem 2 rows: "exact" or "printed"
    max_ldot: float | None = None
    violations: int | None = None

    def as_dict(self) -> dict:
        return {k: (_finite(v) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def _finite(value):
    """JSON has no inf/nan: they are written as strings."""
    if value is None or math.isfinite(value):
        return value
    return str(value)


@dataclass
class Report:
    shape: Shape
    samples: int
    seed: int
    tolerance: float
    rows: list
    seconds: float
    conclusion: str = ""

    @property
    def mismatches(self) -> list:
        return [r for r in self.rows if r.verdict != "match"]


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


def _errors(candidate, exact):
    """Absolute and relative errors; the relative floor is 1e-12 of the term's largest value."""
    candidate, exact = np.asarray(candidate, float), np.asarray(exact, float)
    diff = np.abs(candidate - exact)
    scale = np.max(np.abs(exact)) if exact.size else 0.0
    floor = 1e-12 * scale if scale > 0 else 1e-300
    rel = diff / np.maximum(np.abs(exact), floor)
    bad = ~np.isfinite(candidate) | ~np.isfinite(exact)
    diff = np.where(bad, np.inf, diff)
    rel = np.where(bad, np.inf, rel)
    return diff, rel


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


# ------------------------------------------------------------- the check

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
                                            sc.link_length, [], sc.beta(i), [], sc.xi(i), [],
                                            sc.delta(i)))
        out.append(robots)
    return out


def _split_terms(shape: Shape, terms):
    """Named terms of one robot from its terms row (layout order)."""
    T = terms_layout(shape)
    B = shape.bodies

    def get(name):
        f = T[name]
        return list(terms[f.offset:f.offset + f.size])

    body = get("f_body")
    return {"f_1": get("f_1")[0], "f_2": get("f_2")[0], "f_x": body[0::2], "f_y": body[1::2],
            "g_theta": get("g_theta"), "g_v": get("g_v")[0], "g_omega": get("g_omega"),
            "G_1": get("G_1")[0], "G_omega": get("G_omega"), "bodies": B}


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
    from .layout import avoidance_layout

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


# ---------------------------------------------------------- Ldot rows

def _centre_rates_function(shape: Shape):
    """CasADi (q_i, link lengths, qdot_i) -> (xdot_im, ydot_im) for m = 0..n, from model.body_centres."""
    import casadi as ca

    from .mathops import CasadiOps

    n, B = shape.n, shape.bodies
    q = ca.SX.sym("q", n + 3)
    ll = ca.SX.sym("l", B)
    qdot = ca.SX.sym("qdot", n + 3)
    centres = model.body_centres(CasadiOps(), q[0], q[1], [ll[k] for k in range(B)],
                                 [q[2 + k] for k in range(B)])
    flat = ca.vertcat(*[c for pair in centres for c in pair])
    return ca.Function("centre_rates", [q, ll, qdot], [ca.jtimes(flat, q, qdot)])


def _printed_ldot(shape, states, xdot, term_sets, p, rates_fn):
    """The printed Ldot (proof of Theorem 2) at each state, with the given named terms."""
    sc = model.ParameterView(shape, p)
    n, rs = shape.n, shape.robot_state_size
    values = np.zeros(len(states))
    for s, x in enumerate(states):
        total = 0.0
        for i in range(shape.N):
            block, rate = x[i * rs:(i + 1) * rs], xdot[s][i * rs:(i + 1) * rs]
            t = _split_terms(shape, term_sets[s, i])
            c = np.asarray(rates_fn(block[:n + 3], sc.link_length, rate[:n + 3])).ravel()
            total += printed.ldot_robot(t["f_1"], t["f_2"], t["g_theta"], t["f_x"], t["f_y"], t["g_v"],
                                        t["g_omega"], list(rate[:n + 3]),
                                        [(c[2 * m], c[2 * m + 1]) for m in range(n + 1)],
                                        block[n + 3], rate[n + 3], list(block[n + 4:]), list(rate[n + 4:]))
        values[s] = total
    return values


def _theorem2_targets(shape, states, p):
    sc = model.ParameterView(shape, p)
    out = np.zeros(len(states))
    for s, x in enumerate(states):
        for i in range(shape.N):
            _, _, _, v, omega = model.split_robot_state(shape, x, i)
            out[s] += printed.theorem2_rate(sc.delta(i), v, omega)
    return out


def _rk4_visits(solver, states, p, steps, dt, halvings=10):
    """States visited by RK4 solutions of a closed loop from each sampled state.

    Each solution takes ``steps`` accepted steps of at most ``dt``; a step
    that would leave the domain of L (or give a non-finite state) is retried
    at half the size, and a solution that still leaves at dt / 2^halvings
    is cut there.  Returns (visited states, the avoidance family each cut
    solution left through).
    """
    x = np.array(states, dtype=float)
    h = np.full(len(x), float(dt))
    done = np.zeros(len(x), dtype=int)
    alive = np.ones(len(x), dtype=bool)
    visited = [x.copy()]
    exits = []
    while True:
        idx = np.nonzero(alive & (done < steps))[0]
        if not len(idx):
            break
        xs, hs = x[idx], h[idx][:, None]
        k1 = solver.rhs(xs, p)
        k2 = solver.rhs(xs + 0.5 * hs * k1, p)
        k3 = solver.rhs(xs + 0.5 * hs * k2, p)
        k4 = solver.rhs(xs + hs * k3, p)
        nxt = xs + hs / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        finite = np.all(np.isfinite(nxt), axis=1)
        outside = np.ones(len(idx), dtype=np.int64)
        if finite.any():
            outside[finite] = solver._run(nxt[finite], p)[1]
        ok = finite & (outside == 0)
        good, bad = idx[ok], idx[~ok]
        x[good] = nxt[ok]
        done[good] += 1
        h[good] = np.minimum(2 * h[good], dt)
        visited.append(nxt[ok])
        h[bad] /= 2
        cut = h[bad] < dt / 2 ** halvings
        alive[bad[cut]] = False
        exits += _exit_families(solver, nxt[~ok][cut], p)
    return np.concatenate(visited), exits


def _exit_families(solver, states, p):
    """The avoidance family with the smallest value at each state (where a solution left the domain)."""
    from .layout import AVOIDANCE_FAMILIES

    names = []
    for x in states:
        if not np.all(np.isfinite(x)):
            names.append("non-finite state")
            continue
        values = solver.avoidance(x, p)
        offsets = [solver.module.AVOIDANCE[f][0] for f in AVOIDANCE_FAMILIES]
        k = int(np.argmin(values))
        names.append(AVOIDANCE_FAMILIES[max(j for j, o in enumerate(offsets) if o <= k)])
    return names


def _theorem2_row(loop, solver, exact_solver, states, p, shape, steps, dt, tolerance):
    visits, exits = _rk4_visits(solver, states, p, steps, dt)
    cut = len(exits)
    out = solver._run(visits, p, xdot=True)[0]
    gradient = exact_solver._run(visits, p, gradient=True)[0]["gradient"]
    ldot = np.sum(gradient * out["xdot"], axis=1)
    target = _theorem2_targets(shape, visits, p)
    row = _ldot_row(f"Theorem 2, {loop} loop", ldot, target, gradient * out["xdot"],
                    tolerance, "Theorem 2")
    row.loop = loop
    row.max_ldot = float(np.max(ldot))
    row.violations = int(np.count_nonzero(ldot > 0))
    row.diagnosis.append(f"{len(visits)} states on RK4 solutions ({steps} steps of {dt} from each of "
                         f"{len(states)} sampled states, a step that would leave the domain of L is "
                         f"halved; {cut} solution{'s' if cut != 1 else ''} still left it at {dt}/2^10 "
                         f"and {'were' if cut != 1 else 'was'} cut there); "
                         f"largest Ldot {row.max_ldot:.3g}, "
                         f"Ldot > 0 at {row.violations} of them")
    row.cause = f"max Ldot {row.max_ldot:.3g}; Ldot > 0 at {row.violations} states"
    if exits:
        counted = {name: exits.count(name) for name in sorted(set(exits))}
        row.diagnosis.append("cut solutions left the domain through: "
                             + ", ".join(f"{name} ({k})" for name, k in counted.items())
                             + (" (Ldot <= 0 held up to the cut: the exact loop is stiff where F_i is"
                                " small and the barrier it multiplies is weak)" if loop == "exact" else ""))
    return row


def _ldot_row(index, value, target, products, tolerance, check):
    """Ldot against a target; the error is relative to sum_k |dL/dx_k xdot_k| (the dot product's size)."""
    diff = np.abs(value - target)
    scale = np.sum(np.abs(products), axis=1)
    rel = diff / np.maximum(scale, 1e-300)
    bad = ~(rel <= tolerance)
    return Row("Ldot", None, index, check, "mismatch" if bad.any() else "match", float(np.max(diff)),
               float(np.max(rel)), int(len(value)), int(np.count_nonzero(bad)), [])


def _ldot_rows(ctx, tolerance, steps, dt, gaps, loop_names=("exact", "printed")):
    sh, p, X = ctx.shape, ctx.p, ctx.states
    rates = _centre_rates_function(sh)
    products = ctx.exact.gradient * ctx.exact.xdot
    truth = np.sum(products, axis=1)
    rows = []
    # The printed dot product with the printed terms, along the exact loop.
    value = _printed_ldot(sh, X, ctx.exact.xdot, ctx.candidate.terms, p, rates)
    row = _ldot_row("formula, exact loop", value, truth, products, tolerance, "printed term")
    with_exact = _printed_ldot(sh, X, ctx.exact.xdot, ctx.exact.terms, p, rates)
    _, rel = _errors(with_exact, truth)
    row.diagnosis.append(
        "the printed dot product with the printed f and g terms against grad L . xdot along the exact "
        "closed loop; " + ("inherited: " if rel.max() <= tolerance else "the dot product itself differs: ")
        + f"with the exact f and g terms it equals grad L . xdot to max rel {rel.max():.2g}"
        + ("; the difference comes from the f and g terms" if rel.max() <= tolerance else ""))
    if row.verdict == "mismatch":
        row.cause = "inherited from f and g" if rel.max() <= tolerance else "own formula"
    rows.append(row)
    # The proof's own algebra: printed Ldot with printed terms along the printed loop.
    target = _theorem2_targets(sh, X, p)
    value = _printed_ldot(sh, X, ctx.candidate.xdot, ctx.candidate.terms, p, rates)
    row = _ldot_row("formula, printed loop", value, target,
                    ctx.exact.gradient * ctx.candidate.xdot, tolerance, "printed term")
    row.diagnosis.append("the proof's own algebra: the printed dot product with the printed terms "
                         "along the printed closed loop against -sum(delta v^2 + delta w^2)")
    if row.verdict == "mismatch" and gaps is not None:
        row.diagnosis.append(gaps.describe_proof())
        row.cause = "G_i(m+2) formula (+ its inputs)"
    rows.append(row)
    for loop, solver in zip(loop_names, (ctx.exact_solver, ctx.candidate_solver)):
        rows.append(_theorem2_row(loop, solver, ctx.exact_solver, X, p, sh, steps, dt, tolerance))
    return rows


# ----------------------------------------------- symbolic: compositions
# G, u and Ldot are compositions of the f and g terms with system (1); with
# the f and g terms as abstract symbols the printed compositions can be set
# against the chain rule exactly, for any n, in a fraction of a second.

class CompositionGaps:
    """sympy: (chain rule - printed) of G_i1 and G_i(m+2), linear in abstract f and g symbols."""

    def __init__(self, n: int, g_terms=None):
        import sympy as sp

        from .mathops import SympyOps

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


# ------------------------------------------------- symbolic: f and g terms

class RegionOps(SympyOps):
    """SympyOps with the saturation and |.| resolved to one branch (one region of the state space).

    ``rod_branch`` maps a symbol of rod k (its a_k1) to "low" (lambda < 0),
    "high" (lambda > 1) or "inside"; ``signs`` maps an angle symbol to +-1.
    """

    def __init__(self, rod_branch: dict, signs: dict):
        super().__init__()
        self.rod_branch, self.signs = rod_branch, signs

    def clip01(self, x):
        for key, branch in self.rod_branch.items():
            if key in x.free_symbols:
                return {"low": 0, "high": 1, "inside": x}[branch]
        return super().clip01(x)

    def fabs(self, x):
        if x in self.signs:
            return self.signs[x] * x
        return super().fabs(x)


class SymbolicCheck:
    """Each printed f and g term against sympy's derivative of L, region by region.

    ``without`` names weight families (keys of FAMILIES) set to zero.
    L is built once per region with the body centres as independent symbols
    (so f_i,2m+3 = dL/dx_im is the partial the paper means), the rod
    saturations and |th_im| fixed to one branch.  The avoidance values and
    the radius square roots are replaced by symbols on both sides (a zero
    after that is a zero before it); then the difference is expanded.  A
    difference that does not vanish is evaluated at a sampled state: a
    nonzero value there is the witness.
    """

    def __init__(self, shape: Shape, p_value, x_value, without=()):
        import sympy as sp

        self.sp, self.shape = sp, shape
        N, n, B = shape.N, shape.n, shape.bodies
        self.P = parameter_layout(shape)
        self.x = list(sp.symbols(f"x0:{shape.state_size}", real=True))
        self.p = list(sp.symbols(f"p0:{self.P.size}", real=True))
        self.p[self.P["limit_floor"].offset] = sp.Integer(0)     # the paper's L
        for family in without:                                  # weight families switched off
            for name in FAMILIES[family]:
                f = self.P[name]
                self.p[f.offset:f.offset + f.size] = [sp.Integer(0)] * f.size
        self.C = [[(sp.Symbol(f"X{i}_{m}", real=True), sp.Symbol(f"Y{i}_{m}", real=True))
                   for m in range(B)] for i in range(N)]
        self.e = [[sp.Symbol(f"e{i}_{r}", real=True) for r in range(n + 2)] for i in range(N)]
        q_state, nu = model.split_state(shape, self.x)
        self.q_state, self.nu = q_state, nu
        self.kinetic = {self.e[i][r]: nu[i][r] ** 2 / 2 for i in range(N) for r in range(n + 2)}
        # the witness point: a sampled state, its body centres, its parameters
        sc = model.ParameterView(shape, list(p_value))
        point = {s: sp.Rational(float(v)) for s, v in zip(self.p, p_value) if s.is_Symbol}
        point.update({s: sp.Rational(float(v)) for s, v in zip(self.x, x_value)})
        qv, _ = model.split_state(shape, list(x_value))
        for i in range(N):
            for m, (cx, cy) in enumerate(model.body_centres(FloatOps, qv[i][0], qv[i][1],
                                                            sc.link_length, qv[i][2:])):
                point[self.C[i][m][0]], point[self.C[i][m][1]] = sp.Rational(cx), sp.Rational(cy)
        self.point = point
        self._regions = {}

    @staticmethod
    def _rational(sp, expr):
        expr = sp.sympify(expr)
        return expr.xreplace({f: sp.Rational(str(f)) for f in expr.atoms(sp.Float)})

    def _region(self, key):
        """(L, printed terms per robot, atom map) for one region key."""
        if key in self._regions:
            return self._regions[key]
        sp, sh = self.sp, self.shape
        rod_branch, sign = key
        rods = {self.p[self.P["rod"].index(k, 0)]: b for k, b in zip(range(sh.z), rod_branch)}
        signs = {}
        for i in range(sh.N):
            for m, s in zip(range(2, sh.n + 1), sign):
                signs[self.q_state[i][2 + m]] = s
        ops = RegionOps(rods, signs)
        L, _ = model.lyapunov_parts(ops, sh, self.q_state, self.e, self.p, centres=self.C)
        L = self._rational(sp, L)
        views = printed.robot_views(ops, sh, self.x, self.p, centres=self.C)
        terms = [{k: self._rational_tree(v) for k, v in printed.robot_terms(ops, view).items()}
                 for view in views]
        atoms = {}
        for view in views:
            values = list(view.U) + list(view.S)
            for body in view.bodies:
                values += body.W + [e.EO for e in body.ellipses] + [r.RO for r in body.rods]
                values += [o.MO for o in body.partners]
            for value in values:
                value = self._rational(sp, value)
                if value not in atoms and not value.is_Number:
                    atoms[value] = sp.Symbol(f"A{len(atoms)}", real=True)
        roots = {a: sp.Symbol(f"R{k}", positive=True)
                 for k, a in enumerate(sorted(L.atoms(sp.Pow), key=str)) if a.exp == sp.Rational(1, 2)}
        atoms = {a.xreplace(roots): s for a, s in atoms.items()}
        self._regions[key] = (L, terms, atoms, roots)
        return self._regions[key]

    def _rational_tree(self, value):
        if isinstance(value, list):
            return [self._rational(self.sp, v) for v in value]
        return self._rational(self.sp, value)

    def regions(self, rods_matter: bool, signs_matter: bool):
        sh = self.shape
        rod_options = list(itertools.product(("inside", "low", "high"), repeat=sh.z)) if rods_matter \
            else [("inside",) * sh.z]
        sign_options = list(itertools.product((1, -1), repeat=sh.n - 1)) if signs_matter \
            else [(1,) * (sh.n - 1)]
        if rods_matter and signs_matter:
            return [(r, sign_options[0]) for r in rod_options] + [(rod_options[0], s) for s in sign_options[1:]]
        return [(r, s) for r in rod_options for s in sign_options]

    def _exact(self, L, term, i, m):
        sp = self.sp
        q = self.q_state[i]
        if term == "f_i1":
            d = sp.diff(L, q[0])
        elif term == "f_i2":
            d = sp.diff(L, q[1])
        elif term == "f_i(2m+3)":
            d = sp.diff(L, self.C[i][m][0])
        elif term == "f_i(2m+4)":
            d = sp.diff(L, self.C[i][m][1])
        elif term in ("g_i0", "g_i1", "g_im"):
            d = sp.diff(L, q[2 + m])
        elif term == "g_i(n+1)":
            d = sp.diff(L, self.e[i][0])
        elif term == "g_i(n+m+2)":
            d = sp.diff(L, self.e[i][1 + m])
        else:
            raise KeyError(term)
        return d.xreplace(self.kinetic)

    @staticmethod
    def _printed(terms, term, m):
        return {"f_i1": lambda: terms["f_1"], "f_i2": lambda: terms["f_2"],
                "f_i(2m+3)": lambda: terms["f_x"][m], "f_i(2m+4)": lambda: terms["f_y"][m],
                "g_i0": lambda: terms["g_theta"][0], "g_i1": lambda: terms["g_theta"][1],
                "g_im": lambda: terms["g_theta"][m], "g_i(n+1)": lambda: terms["g_v"],
                "g_i(n+m+2)": lambda: terms["g_omega"][m]}[term]()

    def compare(self, term, i, m):
        """'zero', 'nonzero' (with a witness) or 'undecided' over every region that matters."""
        sp = self.sp
        rods_matter = term in ("f_i(2m+3)", "f_i(2m+4)") and self.shape.z > 0
        signs_matter = term in ("g_im",) and self.shape.n >= 2
        verdict = "zero"
        for key in self.regions(rods_matter, signs_matter):
            L, terms, atoms, roots = self._region(key)
            difference = sp.sympify(self._printed(terms[i], term, m)) - self._exact(L, term, i, m)
            reduced = sp.expand(difference.xreplace(roots).xreplace(atoms))
            if reduced == 0:
                continue
            value = abs(complex(difference.xreplace(self.point).evalf(30)))
            if value > 1e-20:
                return "nonzero"
            verdict = "undecided"
        return verdict


def _symbolic_verdicts(rows, shape, p, states, progress):
    """sympy verdict of every f and g row; for a mismatch, also family by family."""
    check = SymbolicCheck(shape, p, states[0])
    by_family = {}
    termwise = {}

    def verdict(chk, row):
        found = [chk.compare(row.term, i, row.m) for i in range(shape.N)]
        return "nonzero" if "nonzero" in found else "undecided" if "undecided" in found else "zero"

    for row in rows:
        if row.check != "printed term" or not (row.term.startswith("f_") or row.term.startswith("g_")):
            continue
        if progress:
            progress(f"sympy: {row.term} {row.index}")
        row.symbolic = verdict(check, row)
        termwise[(row.term, row.m)] = row.symbolic
        if row.symbolic != "zero":
            parts = []
            for family in FAMILIES:
                if family not in by_family:
                    by_family[family] = SymbolicCheck(shape, p, states[0],
                                                      without=[f for f in FAMILIES if f != family])
                parts.append(f"{family} {verdict(by_family[family], row)}")
            row.diagnosis.append("sympy, family by family (the others' weights set to 0): " + ", ".join(parts))
    return termwise


def _composite_symbolic(rows, termwise, gaps, shape):
    """G and u: zero if the composition is the chain rule and each input is zero.

    A composition that is not the chain rule, or an input that is not zero,
    gives "nonzero" when the numbers differ (they are the witness), else
    "undecided" (the parts might cancel).
    """
    B = shape.bodies
    f_keys = [("f_i1", None), ("f_i2", None)] + [(name, k) for k in range(B)
                                                 for name in ("f_i(2m+3)", "f_i(2m+4)")]
    g_key = {0: ("g_i0", 0), 1: ("g_i1", 1)}
    for row in rows:
        if row.check != "printed term":
            continue
        if row.term == "G_i1":
            keys, gap_zero = f_keys, gaps.is_zero(0)
        elif row.term == "G_i(m+2)":
            keys, gap_zero = f_keys + [g_key.get(row.m, ("g_im", row.m))], gaps.is_zero(1 + row.m)
        elif row.term == "u_i1":
            keys, gap_zero = [("G_i1", None), ("g_i(n+1)", None)], True
        elif row.term == "u_i(m+2)":
            keys, gap_zero = [("G_i(m+2)", row.m), ("g_i(n+m+2)", row.m)], True
        else:
            continue
        if gap_zero and all(termwise.get(k) == "zero" for k in keys):
            row.symbolic = "zero"
        else:
            row.symbolic = "nonzero" if row.verdict == "mismatch" else "undecided"
        termwise[(row.term, row.m)] = row.symbolic


# ------------------------------------------------------------ the entry

def run_check(shape: Shape, samples: int = DEFAULT_SAMPLES, seed: int = 0, *,
              tolerance: float = DEFAULT_TOLERANCE, symbolic: bool = False,
              steps: int = DEFAULT_STEPS, dt: float = DEFAULT_DT,
              candidate=("casadi", "printed"), output=None, progress=None) -> Report:
    """Compare the solver ``candidate`` = (backend, controller) with the exact one.

    The default candidate is the printed controller; ``("sympy", "exact")``
    checks two derivations of L against each other (every row must match).
    """
    from . import api, sampling

    started = time.perf_counter()
    if progress:
        progress("drawing states")
    p, states = sampling.random_problem(shape, seed=seed, states=samples)
    p = np.array(p, dtype=float)
    p[parameter_layout(shape)["limit_floor"].offset] = 0.0     # the paper's L
    states = np.array(states)
    with tempfile.TemporaryDirectory(prefix="mmgen-verify-") as scratch:
        where = output or scratch
        if progress:
            progress("generating solvers")
        exact = api.solver(*shape.as_tuple(), output=where)
        other = api.solver(*shape.as_tuple(), backend=candidate[0], controller=candidate[1], output=where)
        ctx = _Context(shape, p, states, exact, other, min(samples, 50))
        gaps = CompositionGaps(shape.n) if candidate[1] == "printed" else None
        if progress:
            progress("comparing terms")
        rows = _numeric_rows(ctx, tolerance, gaps)
        if progress:
            progress("Theorem 2 along both closed loops")
        rows += _ldot_rows(ctx, tolerance, steps, dt, gaps,
                           ("exact", candidate[1] if candidate[1] != "exact" else
                            f"exact ({candidate[0]})"))
    if symbolic:
        termwise = _symbolic_verdicts(rows, shape, p, states, progress)
        _composite_symbolic(rows, termwise, gaps or CompositionGaps(shape.n), shape)
    report = Report(shape, samples, seed, tolerance, rows, time.perf_counter() - started)
    report.conclusion = conclusion(report)
    return report


# --------------------------------------------------------------- output

def _indices(rows) -> str:
    """'m=0..3' for a consecutive run of body indices, else the index texts."""
    ms = [r.m for r in rows]
    if len(rows) > 1 and None not in ms and ms == list(range(ms[0], ms[0] + len(ms))):
        return f" m={ms[0]}..{ms[-1]}"
    texts = [r.index for r in rows if r.index != "-"]
    return (" " + ", ".join(texts)) if texts else ""


def conclusion(report: Report) -> str:
    """One paragraph: what matches, what does not and why, and Theorem 2 along both loops."""
    sh = report.shape
    terms = [r for r in report.rows if r.check == "printed term"]
    bad = [r for r in terms if r.verdict != "match"]
    text = (f"For N={sh.N} robots with n={sh.n} links, q={sh.q} ellipses and z={sh.z} rods "
            f"({report.samples} seeded states, seed {report.seed}, relative tolerance {report.tolerance:g}), "
            f"{len(terms) - len(bad)} of {len(terms)} printed-term checks agree with the exact derivative "
            f"of L and {len(bad)} do not.")
    good = []
    for r in terms:
        if r.verdict == "match" and r.term not in good and not any(b.term == r.term for b in bad):
            good.append(r.term)
    if good:
        text += " Agreeing at every index: " + ", ".join(good) + "."
    if bad:
        # one clause per (term, cause), in the order of the table
        clauses, seen = [], {}
        for r in bad:
            seen.setdefault((r.term, r.cause), []).append(r)
        for (term, cause), group in seen.items():
            label = ("Ldot (" + ", ".join(r.index for r in group) + ")") if term == "Ldot" \
                else term + _indices(group)
            clauses.append(label + (f" [{cause}]" if cause else ""))
        text += " Differing: " + "; ".join(clauses) + "."
    recon = sorted({r.term for r in report.rows if r.transcription != "printed"})
    if recon:
        text += (" (" + ", ".join(recon) + " are partly or wholly lost in the OCR and were "
                 "rebuilt by analogy; their verdicts are about that reading.)")
    for r in report.rows:
        if r.check == "Theorem 2":
            text += (f" Along the {r.loop} closed loop Theorem 2's identity grad L . xdot = "
                     f"-sum(delta v^2 + delta w^2) " + ("holds" if r.verdict == "match" else "fails")
                     + f" (max rel error {r.max_rel_error:.2g} over {r.samples} states on RK4 solutions; "
                     f"largest Ldot {r.max_ldot:.3g}, Ldot > 0 at {r.violations} states).")
    return text


def _table(report: Report, symbolic: bool) -> str:
    header = ["term", "index", "max abs err", "max rel err", "verdict"]
    if symbolic:
        header.append("sympy")
    header.append("note")
    lines = []
    for r in report.rows:
        note = []
        if r.transcription != "printed":
            note.append("reconstructed")
        if r.cause and (r.verdict == "mismatch" or r.check == "Theorem 2"):
            note.append(r.cause)
        cells = [r.term, r.index, f"{r.max_abs_error:.3g}", f"{r.max_rel_error:.3g}", r.verdict]
        if symbolic:
            cells.append(r.symbolic or "-")
        cells.append("; ".join(note))
        lines.append(cells)
    widths = [max(len(str(c)) for c in col) for col in zip(header, *lines)]
    widths[-1] = 0
    fmt = lambda cells: "  ".join(str(c).ljust(w) for c, w in zip(cells, widths)).rstrip()
    out = [fmt(header), fmt(["-" * w for w in widths[:-1]] + ["----"])]
    out += [fmt(cells) for cells in lines]
    return "\n".join(out)


def format_report(report: Report, symbolic: bool = False) -> str:
    sh = report.shape
    parts = [f"mmgen verify: printed equations of Section IV.B vs the exact derivative of L, "
             f"N={sh.N} n={sh.n} q={sh.q} z={sh.z}, {report.samples} states (seed {report.seed})", "",
             _table(report, symbolic), ""]
    notes = [r for r in report.rows if r.diagnosis and (r.verdict == "mismatch" or r.check == "Theorem 2")]
    if notes:
        parts.append("Where they part:")
        # consecutive indices of one term with one cause are told once
        groups = []
        for r in notes:
            if groups and groups[-1][0].term == r.term and groups[-1][0].cause == r.cause \
                    and r.check == "printed term" and r.m is not None and groups[-1][-1].m is not None:
                groups[-1].append(r)
            else:
                groups.append([r])
        for group in groups:
            r = group[0]
            label = (r.term + _indices(group)) if len(group) > 1 else (
                f"{r.term} {r.index}" if r.index != "-" else r.term)
            robots = sorted({k for g in group for k in g.robots})
            counts = sorted({g.mismatching_samples for g in group})
            count = str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
            where = (f"robots {','.join(map(str, robots))}, " if robots else "") + f"{count} of {r.samples} states"
            lines = ([f"differs at {where}"] if r.verdict == "mismatch" else []) + r.diagnosis
            if len(group) > 1:
                lines.append(f"(figures above for {r.index}; the other indices alike)")
            for k, text in enumerate(lines):
                parts.append(f"  {label if k == 0 else ' ' * len(label)}: {text}")
        recon = sorted({r.term for r in report.rows if r.transcription != "printed"})
        for term in recon:
            parts.append(f"  {term}: transcription {printed.RECONSTRUCTED[term]}")
        parts.append("")
    parts.append(report.conclusion)
    parts.append(f"({report.seconds:.1f} s)")
    return "\n".join(parts)
