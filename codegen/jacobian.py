"""The closed loop's exact Jacobian d xdot / dx: tangent kernels and its sparsity pattern.

No second copy of the physics: each tangent kernel wraps one kernel of
:mod:`mmgen.kernels` (built from :mod:`mmgen.model`) and adds the
directional derivative of the outputs the closed loop reads, by the
backend's own exact differentiation (forward mode written as a gradient
dotted with a seed, so both backends run it unchanged).  The C driver
(templates/jacobian.c.j2) runs the rhs loops once for the nominal values,
then one tangent sweep per state column: a column of robot j's
configuration seeds robot j's body centres and F_j, so only robot j's
obstacle terms, the pair terms that read robot j and the robots' closure
kernels run; a speed column seeds only robot j's closure kernel, because
speeds enter L through robot j's own kinetic terms only.

Eliminated kernel inputs (the kinetic variables e = nu^2/2 of the closure,
the rod's saturated lambda) are independent symbols while the kernel is
built; their tangents are the directional derivatives of their
replacements, so the chain rule goes through them too (lambda's matters:
the rod gradient holds lambda fixed, its derivative does not).
"""
from __future__ import annotations

from dataclasses import replace

from .kernels import KernelSpec, kernel_specs
from .shape import Shape

# kernel -> (inputs that carry a tangent, outputs whose tangent the loops read)
TANGENTS = {
    "robot_kinematics": (("state",), ("centres", "attraction")),
    "body_wall": (("centre", "weight"), ("value", "adjoint")),
    "body_ellipse": (("centre", "weight"), ("value", "adjoint")),
    "body_rod": (("centre", "weight"), ("value", "adjoint")),
    "body_pair": (("centre_a", "weight_a", "centre_b", "weight_b"),
                  ("value_a", "value_b", "adjoint_a", "adjoint_b")),
    "robot_closure": (("state", "barrier", "adjoint"), ("xdot",)),
}

# The kernels whose nominal values the Jacobian's first pass needs (all but the closure's).
NOMINAL = ("radii", "ellipse_frame", "ellipse_scale", "rod_frame", "robot_kinematics",
           "body_wall", "body_ellipse", "body_rod", "body_pair")


def base_name(name: str) -> str:
    """A kernel's name without the _n<k> of a mixed fleet's robot kernels (kernels._per_link_count)."""
    head, _, tail = name.rpartition("_n")
    return head if head and tail.isdigit() else name


def tangent_spec(spec: KernelSpec) -> KernelSpec:
    """``spec`` with seeds d_<input> and outputs d_<output>, the directional derivatives."""
    seeded, wanted = TANGENTS[base_name(spec.name)]
    sizes = dict(spec.inputs)
    out_sizes = dict(spec.outputs)

    def build(ops, grad, a):
        outputs = spec.build(ops, grad, a)
        variables = [v for name in seeded for v in a[name]]
        seeds = [v for name in seeded for v in a["d_" + name]]
        for name, replacement in spec.eliminate:       # their tangents: through their replacements
            tangent = [_directional(grad, r, variables, seeds) for r in replacement(ops, a)]
            variables = variables + list(a[name])
            seeds = seeds + tangent
        return {"d_" + name: [_directional(grad, v, variables, seeds) for v in outputs[name]]
                for name in wanted}

    return replace(
        spec, name="tangent_" + spec.name,
        doc=f"directional derivative of {spec.name}'s {', '.join(wanted)} along d_{', d_'.join(seeded)}",
        inputs=spec.inputs + tuple(("d_" + name, sizes[name]) for name in seeded),
        outputs=tuple(("d_" + name, out_sizes[name]) for name in wanted),
        build=build)


def _directional(grad, expr, variables, seeds):
    """sum_k d expr / d variables_k * seeds_k (a number when expr is one: its derivative is 0)."""
    if isinstance(expr, (int, float)):
        return 0.0
    total = 0
    for derivative, seed in zip(grad(expr, variables), seeds):
        total = total + derivative * seed
    return total


def jacobian_specs(shape: Shape) -> list[KernelSpec]:
    """The tangent kernels of the exact controller's closed loop."""
    return [tangent_spec(spec) for spec in kernel_specs(shape, "exact") if base_name(spec.name) in TANGENTS]


def _robot_rows(shape: Shape, i, rows):
    return [shape.robot_state_starts[i] + r for r in rows]


def jacobian_sparsity(shape: Shape):
    """(colind, row) of d xdot / dx in compressed column storage (CasADi's layout).

    Column c = robot j's state coordinate k holds, in increasing row order:
    - a configuration coordinate (x, y, th_0..th_n): the rows x_dot, y_dot of
      robot j when k is an angle (they are J(th) nu), every control row of
      robot j (L reads all of q_j), and with N > 1 every control row of every
      other robot (its pair terms read robot j's body centres and F_j);
    - a speed (v, w_0..w_n): the rows x_dot, y_dot and, for w_m, th_m_dot of
      robot j, and every control row of robot j (g and G read all of e_j).
    Everything else is a structural zero: no other robot's speeds reach a
    robot's controls.  Each robot's block is its own (n_i, ragged state).
    """
    N = shape.N
    controls = [list(range(n + 3, 2 * n + 5)) for n in shape.link_counts]      # robot i's control rows
    colind, rows = [0], []
    for j in range(N):
        n = shape.robot_links(j)
        for k in range(2 * n + 5):
            if k < n + 3:
                own = ([0, 1] if k >= 2 else []) + controls[j]
                column = []
                for i in range(N):
                    column += _robot_rows(shape, i, own if i == j else controls[i])
            else:
                c = k - (n + 3)                  # 0: v, 1 + m: w_m
                own = [0, 1] + ([2 + c - 1] if c >= 1 else []) + controls[j]
                column = _robot_rows(shape, j, own)
            rows += column
            colind.append(len(rows))
    return colind, rows


def jacobian_work_size(shape: Shape) -> int:
    """Doubles of scratch one Jacobian call uses (the layout in templates/jacobian.c.j2).

    The nominal tables of the rhs, their tangents (centres, F, barrier sums
    and adjoints of every robot), one seed, one zero seed and one column.
    """
    # a mixed fleet: its blocks padded to the largest robot, the scratch state of the largest
    B, N, RS = shape.max_links + 1, shape.N, 2 * shape.max_links + 5
    nominal = shape.table_size + N * (4 * B + 2)
    return nominal + N * (4 * B + 2) + 2 * RS + 2 * B + 1 + shape.state_size
