"""The generated solver against independent computations of the same mathematics.

- central finite differences of L evaluated with plain floats (FloatOps);
- the fully unrolled CasADi graph of L (reverse mode on the whole problem);
- the sympy backend (a second derivation of every kernel);
- Theorem 2's identity along the closed loop.
"""
from __future__ import annotations

import numpy as np
import pytest

import mmgen
from mmgen import model, reference, sampling
from mmgen.layout import parameter_layout, terms_layout
from mmgen.mathops import FloatOps
from support import central_differences, relative

SHAPES = [(1, 1, 0, 0), (2, 2, 1, 1), (3, 1, 2, 2), (4, 3, 7, 7)]


def dm(value):
    """A CasADi DM as a flat numpy array."""
    return value.full().ravel()


def float_lyapunov(shape, x, p):
    return model.lyapunov(FloatOps, shape, list(map(float, x)), list(map(float, p)))


def speeds_and_delta(shape, x, p):
    n = shape.n
    rs = shape.robot_state_size
    nu = np.concatenate([x[i * rs + n + 3:(i + 1) * rs] for i in range(shape.N)])
    delta_field = parameter_layout(shape)["delta"]
    delta = p[delta_field.offset:delta_field.offset + delta_field.size]
    return nu, delta


def with_floor(shape, p, floor):
    """p with limit_floor = floor: eps > 0 weights R^lim by F + eps (sampling.random_problem draws eps = 0)."""
    p = np.array(p, float)
    # each robot its own floor (robot i: floor (1 + i/4)), so a robot reading another's shows
    p[parameter_layout(shape)["limit_floor"].slice()] = floor * (1 + 0.25 * np.arange(shape.N))
    return p


FLOORS = [0.0, 0.37]


@pytest.mark.parametrize("floor", FLOORS)
@pytest.mark.parametrize("shape_tuple", SHAPES)
def test_gradient_matches_central_differences_of_float_model(make_solver, shape_tuple, floor):
    shape = mmgen.Shape(*shape_tuple)
    solver = make_solver(*shape_tuple)
    p, states = sampling.random_problem(shape, seed=11, states=3, fleet=True)
    p = with_floor(shape, p, floor)
    for x in states:
        grad = solver.gradient(x, p)
        fd = central_differences(lambda z: float_lyapunov(shape, z, p), x)
        # Central differences carry O(h^2) truncation and O(eps L / h) round-off.
        assert relative(grad, fd) < 1e-6, (shape_tuple, relative(grad, fd))
        assert solver.lyapunov(x, p) == pytest.approx(float_lyapunov(shape, x, p), rel=1e-13)


@pytest.mark.parametrize("floor", FLOORS)
@pytest.mark.parametrize("shape_tuple", SHAPES)
def test_compiled_c_matches_unrolled_reference_to_1e12(make_solver, shape_tuple, floor):
    shape = mmgen.Shape(*shape_tuple)
    solver = make_solver(*shape_tuple)
    full = reference.full_functions(shape)
    p, states = sampling.random_problem(shape, seed=5, states=4, fleet=True)
    p = with_floor(shape, p, floor)
    for x in states:
        out = solver.evaluate(x, p)
        assert out["outside"] == 0
        assert relative(out["xdot"], dm(full["rhs"](x, p))) < 1e-12
        assert relative(out["gradient"], dm(full["gradient"](x, p))) < 1e-12
        assert relative(out["controls"], dm(full["controls"](x, p))) < 1e-12
        assert relative(out["lyapunov"], dm(full["lyapunov"](x, p))) < 1e-12
        assert relative(out["avoidance"], dm(full["avoidance"](x, p))) < 1e-12


def test_speed_gradient_equals_nu_times_g(make_solver):
    """dL/dnu = nu * g is exact: compare with L differentiated in the speeds directly."""
    import casadi as ca

    shape = mmgen.Shape(2, 2, 1, 1)
    solver = make_solver(2, 2, 1, 1)
    L, xs, ps = reference.lyapunov_of_state(shape)
    direct = ca.Function("g", [xs, ps], [ca.gradient(L(xs, ps), xs)])
    p, states = sampling.random_problem(shape, seed=2, states=3)
    for x in states:
        assert relative(solver.gradient(x, p), dm(direct(x, p))) < 1e-12


@pytest.mark.parametrize("shape_tuple", [(1, 1, 0, 0), (2, 2, 1, 1), (2, 3, 1, 2)])
def test_sympy_and_casadi_backends_agree(make_solver, shape_tuple):
    shape = mmgen.Shape(*shape_tuple)
    by_casadi = make_solver(*shape_tuple, backend="casadi")
    by_sympy = make_solver(*shape_tuple, backend="sympy")
    assert by_casadi.library_path != by_sympy.library_path
    p, states = sampling.random_problem(shape, seed=3, states=4)
    for x in states:
        a, b = by_casadi.evaluate(x, p), by_sympy.evaluate(x, p)
        for key in ("xdot", "gradient", "controls", "terms", "lyapunov", "avoidance"):
            assert relative(a[key], b[key]) < 1e-12, key


@pytest.mark.parametrize("shape_tuple", [(1, 1, 0, 0), (2, 2, 1, 1), (4, 3, 7, 7)])
def test_theorem_2_identity_along_exact_closed_loop(make_solver, shape_tuple):
    """grad L . xdot = -sum_i (delta_i1 v_i^2 + sum_m delta_i,m+2 w_im^2)."""
    shape = mmgen.Shape(*shape_tuple)
    solver = make_solver(*shape_tuple)
    p, states = sampling.random_problem(shape, seed=17, states=5)
    for x in states:
        out = solver.evaluate(x, p)
        nu, delta = speeds_and_delta(shape, x, p)
        expected = -np.sum(delta * nu ** 2)
        ldot = out["gradient"] @ out["xdot"]
        # Relative to the size of the terms that cancel, so the check is meaningful
        # even when the sum is small.
        scale = np.abs(out["gradient"] * out["xdot"]).sum()
        assert abs(ldot - expected) <= 1e-9 * max(abs(expected), 1e-3 * scale), (ldot, expected)


def test_named_terms_are_consistent_with_the_gradient(make_solver):
    """G = J^T grad_q L, g_v v = dL/dv, and f_1 + sum_m f_body,x = dL/dx."""
    shape = mmgen.Shape(2, 2, 1, 1)
    solver = make_solver(2, 2, 1, 1)
    layout = terms_layout(shape)
    p, states = sampling.random_problem(shape, seed=8, states=3)
    sc = model.ParameterView(shape, p)
    n, rs = shape.n, shape.robot_state_size
    for x in states:
        terms = solver.terms(x, p).reshape(shape.N, layout.size)
        grad = solver.gradient(x, p).reshape(shape.N, rs)
        for i in range(shape.N):
            t = terms[i]
            q = x[i * rs:i * rs + n + 3]
            J = np.array(model.velocity_map(FloatOps, sc.robot(i).link_length, list(q[2:])), dtype=float)
            G = np.concatenate([[t[layout["G_1"].offset]],
                                t[layout["G_omega"].offset:][:shape.bodies]])
            assert relative(G, J.T @ grad[i, :n + 3]) < 1e-12
            body = t[layout["f_body"].offset:][:2 * shape.bodies].reshape(-1, 2)
            assert t[layout["f_1"].offset] + body[:, 0].sum() == pytest.approx(grad[i, 0], rel=1e-12)
            assert t[layout["f_2"].offset] + body[:, 1].sum() == pytest.approx(grad[i, 1], rel=1e-12)
            v = x[i * rs + n + 3]
            assert t[layout["g_v"].offset] * v == pytest.approx(grad[i, n + 3], rel=1e-12)
            assert t[layout["g_theta"].offset] == 0.0      # g_i0 = 0: no direct th_0 term


def test_batched_rhs_equals_single_calls(make_solver):
    shape = mmgen.Shape(4, 3, 7, 7)
    solver = make_solver(4, 3, 7, 7)
    p, states = sampling.random_problem(shape, seed=4, states=6)
    batch = solver.rhs(np.array(states), p)
    for row, x in zip(batch, states):
        np.testing.assert_array_equal(row, solver.rhs(x, p))


def test_state_outside_the_domain_is_reported(make_solver):
    """A body inside an ellipse makes every call say how many avoidance values are <= 0."""
    shape = mmgen.Shape(1, 1, 1, 0)
    solver = make_solver(1, 1, 1, 0)
    p, (x,) = sampling.random_problem(shape, seed=1)
    assert solver.outside_count(x, p) == 0
    sc = model.ParameterView(shape, p)
    centres = model.body_centres(FloatOps, x[0], x[1], sc.robot(0).link_length, list(x[2:4]))
    ellipse = parameter_layout(shape)["ellipse"]
    p_bad = p.copy()
    p_bad[ellipse.offset:ellipse.offset + 2] = centres[0]     # ellipse centred on the platform
    assert solver.outside_count(x, p_bad) >= 1
    avoid = solver.avoidance(x, p_bad)
    assert avoid[solver.module.AVOIDANCE["ellipse"][0]] < 0
