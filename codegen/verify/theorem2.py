"""Theorem 2: the printed Ldot identity at the sampled states, and grad L . xdot along RK4 solutions of both closed loops.

The RK4 is this package's own, not the runtime's integrator: code generation
sits below the runtime and may not import it, and a few fixed steps from each
sampled state (halved where a step would leave the domain of L) are all the
check needs to visit states the closed loops reach.  The visited states are
summarised as the steps go (:class:`_LdotSummary`: the largest errors and
Ldot, the counts), not kept: memory does not grow with ``--steps``.
"""
from __future__ import annotations

import numpy as np

from .. import model, printed
from ..shape import Shape
from .common import _errors, _split_terms
from .report import Row


def _centre_rates_function(shape: Shape):
    """CasADi (q_i, link lengths, qdot_i) -> (xdot_im, ydot_im) for m = 0..n, from model.body_centres."""
    import casadi as ca

    from ..mathops import CasadiOps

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
            c = np.asarray(rates_fn(block[:n + 3], sc.robot(i).link_length, rate[:n + 3])).ravel()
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


def _rk4_visits(solver, states, p, steps, dt, visit, halvings=10):
    """Visit the states of RK4 solutions of a closed loop from each sampled state.

    Each solution takes ``steps`` accepted steps of at most ``dt``; a step
    that would leave the domain of L (or give a non-finite state) is retried
    at half the size, and a solution that still leaves at dt / 2^halvings
    is cut there.  ``visit(batch)`` is called with the sampled states and
    then with the states each round of steps reached; none is kept here, so
    memory is that of the sampled states whatever ``steps`` is.  Returns the
    avoidance family each cut solution left through.
    """
    x = np.array(states, dtype=float)
    h = np.full(len(x), float(dt))
    done = np.zeros(len(x), dtype=np.int64)
    alive = np.ones(len(x), dtype=bool)
    visit(x.copy())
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
        if ok.any():
            visit(nxt[ok])
        h[bad] /= 2
        cut = h[bad] < dt / 2 ** halvings
        alive[bad[cut]] = False
        exits += _exit_families(solver, nxt[~ok][cut], p)
    return exits


class _LdotSummary:
    """What an Ldot row reports about a set of states, gathered batch by batch (the states are not kept).

    The same numbers as :func:`_ldot_row` on all the batches at once: the
    largest differences (nan if any is nan, as numpy's max), the counts, the
    largest Ldot and the states where Ldot > 0.
    """

    def __init__(self, tolerance):
        self.tolerance = tolerance
        self.count = self.bad = self.violations = 0
        self.max_diff = self.max_rel = 0.0
        self.max_ldot = -np.inf

    def add(self, value, target, products):
        diff = np.abs(value - target)
        scale = np.sum(np.abs(products), axis=1)
        rel = diff / np.maximum(scale, 1e-300)
        self.count += len(value)
        self.bad += int(np.count_nonzero(~(rel <= self.tolerance)))
        self.max_diff = float(np.max([self.max_diff, np.max(diff)]))
        self.max_rel = float(np.max([self.max_rel, np.max(rel)]))
        self.max_ldot = float(np.max([self.max_ldot, np.max(value)]))
        self.violations += int(np.count_nonzero(value > 0))

    def row(self, index, check):
        return Row("Ldot", None, index, check, "mismatch" if self.bad else "match", self.max_diff,
                   self.max_rel, self.count, self.bad, [])


def _exit_families(solver, states, p):
    """The avoidance family with the smallest value at each state (where a solution left the domain)."""
    from ..layout import AVOIDANCE_FAMILIES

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
    summary = _LdotSummary(tolerance)

    def visit(batch):
        xdot = solver._run(batch, p, xdot=True)[0]["xdot"]
        products = exact_solver._run(batch, p, gradient=True)[0]["gradient"] * xdot
        summary.add(np.sum(products, axis=1), _theorem2_targets(shape, batch, p), products)

    exits = _rk4_visits(solver, states, p, steps, dt, visit)
    cut = len(exits)
    row = summary.row(f"Theorem 2, {loop} loop", "Theorem 2")
    row.loop = loop
    row.max_ldot = summary.max_ldot
    row.violations = summary.violations
    row.diagnosis.append(f"{summary.count} states on RK4 solutions ({steps} steps of {dt} from each of "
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
    summary = _LdotSummary(tolerance)
    summary.add(value, target, products)
    return summary.row(index, check)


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
