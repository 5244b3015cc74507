"""The generated Jacobian d xdot / dx against independent computations.

- central differences of the generated rhs (the derivative the tangents claim);
- CasADi's own jacobian of the fully unrolled reference graph
  (mmgen.reference: the whole closed loop as one expression, differentiated by
  CasADi rather than through the kernel loops and their tangents), values and
  structural pattern;
- the pattern the library reports, the header's macros and the layout JSON.
"""
from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from mmgen import reference, sampling
from mmgen.layout import parameter_layout
from mmgen.shape import Shape

# One robot, no obstacles; pairs with a rod and an ellipse; three one-link robots with rods only;
# the paper's shape (every family, N > 2, n = 3).
SHAPES = [(1, 1, 0, 0), (2, 2, 1, 1), (3, 1, 0, 2), (4, 3, 7, 7)]
FLOORS = [0.0, 0.01]


def with_floor(shape, p, floor):
    p = np.array(p, float)
    # each robot its own floor (robot i: floor (1 + i/4)), so a robot reading another's shows
    p[parameter_layout(shape)["limit_floor"].slice()] = floor * (1 + 0.25 * np.arange(shape.N))
    return p


def central_differences(solver, x, p, relative_step=1e-6):
    J = np.empty((x.size, x.size))
    for k in range(x.size):
        h = relative_step * max(1.0, abs(x[k]))
        e = np.zeros(x.size)
        e[k] = h
        J[:, k] = (solver.rhs(x + e, p) - solver.rhs(x - e, p)) / (2 * h)
    return J


def reference_jacobian(shape):
    """(function (x, p) -> dense d xdot / dx, its sparsity) of the unrolled CasADi graph."""
    rhs = reference.full_functions(shape)["rhs"]
    x = ca.SX.sym("x", shape.state_size)
    p = ca.SX.sym("p", parameter_layout(shape).size)
    J = ca.jacobian(rhs(x, p), x)
    return ca.Function("J", [x, p], [J]), J.sparsity()


@pytest.fixture(scope="module")
def references():
    cache = {}

    def get(shape_tuple):
        if shape_tuple not in cache:
            cache[shape_tuple] = reference_jacobian(Shape(*shape_tuple))
        return cache[shape_tuple]

    return get


@pytest.mark.parametrize("floor", FLOORS)
@pytest.mark.parametrize("shape_tuple", SHAPES, ids=str)
def test_jacobian_matches_casadi_and_central_differences(make_solver, references, shape_tuple, floor):
    shape = Shape(*shape_tuple)
    solver = make_solver(*shape_tuple)
    function, _ = references(shape_tuple)
    p, states = sampling.random_problem(shape, seed=11, states=3, fleet=True)
    p = with_floor(shape, p, floor)
    for x in states:
        J = solver.jacobian(x, p)
        exact = np.array(function(x, p))
        scale = np.max(np.abs(exact))
        # Same mathematics by two routes: agreement to round-off.
        assert np.max(np.abs(J - exact)) <= 1e-10 * scale
        # Central differences: truncation error O(h^2) plus round-off / h; 1e-5 of the largest entry.
        assert np.max(np.abs(J - central_differences(solver, x, p))) <= 1e-5 * scale


@pytest.mark.parametrize("shape_tuple", [(1, 2, 1, 1), (2, 2, 1, 1)], ids=str)
def test_sympy_backend_jacobian_matches_casadis(make_solver, references, shape_tuple):
    """The sympy backend differentiates its own kernels (sign's derivative printed as 0): the same J."""
    shape = Shape(*shape_tuple)
    solver = make_solver(*shape_tuple, backend="sympy")
    function, _ = references(shape_tuple)
    p, states = sampling.random_problem(shape, seed=23, states=2, fleet=True)
    for floor in FLOORS:
        p = with_floor(shape, p, floor)
        for x in states:
            exact = np.array(function(x, p))
            assert np.max(np.abs(solver.jacobian(x, p) - exact)) <= 1e-10 * np.max(np.abs(exact))


@pytest.mark.parametrize("shape_tuple", SHAPES, ids=str)
def test_sparsity_is_casadis_structural_pattern(make_solver, references, shape_tuple):
    solver = make_solver(*shape_tuple)
    _, sparsity = references(shape_tuple)
    colind, row = solver.jacobian_sparsity()
    assert list(colind) == list(sparsity.colind())
    assert list(row) == list(sparsity.row())


def test_layout_json_and_header_describe_the_library_pattern(make_solver):
    solver = make_solver(2, 2, 1, 1)
    folder = solver.report.directory
    layout = json.loads((folder / f"{solver.name}_layout.json").read_text())["jacobian"]
    colind, row = solver.jacobian_sparsity()
    assert layout["format"] == "csc"
    assert (layout["nrow"], layout["ncol"]) == (solver.state_size, solver.state_size)
    assert layout["colind"] == list(colind) and layout["row"] == list(row)
    assert layout["nnz"] == len(row) == solver.module.JACOBIAN_NNZ
    header = (folder / f"{solver.name}_jacobian.h").read_text()
    assert f"#define {solver.name.upper()}_JACOBIAN_NNZ {len(row)}\n" in header
    assert f"#define {solver.name.upper()}_JACOBIAN_WORK_SIZE {layout['work_size']}\n" in header


@pytest.mark.parametrize("shape_tuple", [(1, 1, 0, 0), (1, 5, 0, 0), (8, 3, 14, 14), (32, 1, 56, 0), (2, 4, 0, 9)],
                         ids=str)
def test_jacobian_work_holds_the_evaluate_it_calls(shape_tuple):
    """The Jacobian first calls <prefix>_evaluate with its own work array: it must hold what one
    state's evaluation uses (the batch's larger share of WORK_SIZE is not touched by evaluate)."""
    from mmgen.emit import single_state_work_size
    from mmgen.jacobian import jacobian_work_size

    shape = Shape(*shape_tuple)
    assert jacobian_work_size(shape) >= single_state_work_size(shape, "exact")


def test_nonzeros_batches_and_structural_zeros(make_solver):
    shape = Shape(3, 1, 0, 2)
    solver = make_solver(3, 1, 0, 2)
    p, states = sampling.random_problem(shape, seed=5, states=2)
    batch = solver.jacobian(np.array(states), p)
    assert batch.shape == (2, shape.state_size, shape.state_size)
    for k, x in enumerate(states):
        assert np.array_equal(batch[k], solver.jacobian(x, p))
        values = solver.jacobian_nonzeros(x, p)
        colind, row = solver.jacobian_sparsity()
        columns = np.repeat(np.arange(shape.state_size), np.diff(colind))
        assert np.array_equal(values, batch[k][row, columns])
    # Robot 0's speeds never reach robot 1's rows: the tangent sweep and the pattern agree.
    rs = shape.robot_state_size
    assert not batch[:, rs:2 * rs, shape.n + 3:rs].any()


def test_jacobian_refuses_a_bad_state_in_one_line(make_solver):
    solver = make_solver(1, 1)
    p, _ = sampling.random_problem(Shape(1, 1, 0, 0), seed=0)
    with pytest.raises(ValueError, match=r"^state x must have shape \(7,\) or \(K, 7\), got \(3,\)$"):
        solver.jacobian(np.zeros(3), p)


def test_printed_controller_has_no_jacobian(make_solver):
    solver = make_solver(1, 1, controller="printed")
    assert not hasattr(solver, "jacobian")
    assert not list(solver.report.directory.glob("*_jacobian.*"))
