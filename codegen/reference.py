"""The fully unrolled reference: L(x) of a whole problem as one CasADi graph.

This is what a straightforward generator would emit and what the kernel
decomposition must equal.  It is used by the tests (exact derivative of the
full L), by ``mmgen verify`` and by the benchmark (CasADi's own codegen of
the same closed loop).  It grows like N^2 n^2 + N n (q + z), so use it on
small and medium shapes.
"""
from __future__ import annotations

import casadi as ca

from . import model
from .layout import parameter_layout
from .mathops import CasadiOps
from .shape import Shape


def full_functions(shape: Shape):
    """CasADi Functions of the full problem, all derived from one L(q, e).

    Returns a dict with
      'lyapunov'  (x, p) -> L
      'gradient'  (x, p) -> grad_x L (reverse mode)
      'rhs'       (x, p) -> xdot of the closed loop with the exact controls
      'controls'  (x, p) -> u
      'avoidance' (x, p) -> every avoidance value (avoidance layout order)
    """
    ops = CasadiOps()
    N, counts = shape.N, shape.link_counts
    x = ca.SX.sym("x", shape.state_size)
    p = ca.SX.sym("p", parameter_layout(shape).size)
    # e: robot i's n_i + 2 kinetic variables, one robot after the other (its own n_i)
    e_starts = [sum(n + 2 for n in counts[:i]) for i in range(N)]
    e = ca.SX.sym("e", sum(n + 2 for n in counts))
    q_state, nu = model.split_state(shape, [x[k] for k in range(shape.state_size)])
    kinetic = [[e[e_starts[i] + r] for r in range(counts[i] + 2)] for i in range(N)]
    p_list = [p[k] for k in range(p.shape[0])]
    L, values = model.lyapunov_parts(ops, shape, q_state, kinetic, p_list)
    sc = model.ParameterView(shape, p_list)
    q_index = [shape.robot_state_starts[i] + k for i in range(N) for k in range(counts[i] + 3)]
    q_starts = [sum(n + 3 for n in counts[:i]) for i in range(N)]
    q_vec = ca.vertcat(*[x[k] for k in q_index])
    grad_q = ca.gradient(L, q_vec)
    grad_e = ca.gradient(L, e)
    substitution = ca.vertcat(*[v for s in nu for v in model.kinetic_variables(s)])
    xdot, u_all, grad_x = [], [], []
    for i in range(N):
        n = counts[i]
        theta = q_state[i][2:]
        J = model.velocity_map(ops, sc.robot(i).link_length, theta)
        gq = [grad_q[q_starts[i] + r] for r in range(n + 3)]
        g = [grad_e[e_starts[i] + c] for c in range(n + 2)]
        G = [model.sum_list([J[r][c] * gq[r] for r in range(n + 3)]) for c in range(n + 2)]
        delta = sc.delta(i)
        u = [-(delta[c] * nu[i][c] + G[c]) / g[c] for c in range(n + 2)]
        qdot = [model.sum_list([J[r][c] * nu[i][c] for c in range(n + 2)]) for r in range(n + 3)]
        xdot += qdot + u
        u_all += u
        grad_x += gq + [nu[i][c] * g[c] for c in range(n + 2)]

    def close(expr):
        return ca.substitute(ca.vertcat(*[ca.SX(v) for v in expr]), e, substitution)

    avoid = close(model.flatten_avoidance(values, shape))
    return {
        "lyapunov": ca.Function("lyapunov", [x, p], [close([L])], ["x", "p"], ["L"]),
        "gradient": ca.Function("gradient", [x, p], [close(grad_x)], ["x", "p"], ["grad"]),
        "rhs": ca.Function("rhs", [x, p], [close(xdot)], ["x", "p"], ["xdot"]),
        "controls": ca.Function("controls", [x, p], [close(u_all)], ["x", "p"], ["u"]),
        "avoidance": ca.Function("avoidance", [x, p], [avoid], ["x", "p"], ["values"]),
    }


def lyapunov_of_state(shape: Shape):
    """L as a CasADi Function of the state with speeds entering directly (no e)."""
    ops = CasadiOps()
    x = ca.SX.sym("x", shape.state_size)
    p = ca.SX.sym("p", parameter_layout(shape).size)
    L = model.lyapunov(ops, shape, [x[k] for k in range(shape.state_size)],
                       [p[k] for k in range(p.shape[0])])
    return ca.Function("L", [x, p], [L]), x, p
