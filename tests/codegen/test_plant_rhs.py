"""<prefix>_plant_rhs: system (1) with the accelerations given, against closed-form kinematics.

A robot with held accelerations is a unicycle carrying a rigid chain: its rear reference point R
(the end-effector minus sum_k l_k (cos S_k, sin S_k)) moves with v along th_0, and every S_k turns
at the sum of the rates below it.  With u = 0 and w_0 != 0 that is a circle, with w_0 = 0 and
u_v != 0 a straight line at constant acceleration: both integrate in closed form, written here from
those two facts and not from mmgen.model.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from support import one_arm

LINKS = 2


@pytest.fixture(scope="module")
def arm(make_solver):
    P, scenario = one_arm([3.0, 4.0, 0.3, 0.4, 0.5, 0.0, 0.0, 0.0, 0.0], 1e-9, 5.0)
    return make_solver(1, LINKS), P, np.asarray(scenario.parameters, float)


def integrate(solver, p, x0, u, t_end):
    sol = solve_ivp(lambda t, x: solver.plant_rhs(x, u, p), (0.0, t_end), x0, method="DOP853",
                    rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


def chain(P, theta):
    """sum_k l_k (cos S_k, sin S_k): from the rear reference point to the end-effector."""
    S = np.cumsum(theta)
    return np.array([np.sum(P.l * np.cos(S)), np.sum(P.l * np.sin(S))])


def closed_form(P, x0, u, t):
    """The state at t from x0 with held u when w_0 = u_w0 = 0 (a line) or u = 0 (a circle)."""
    n = LINKS
    theta0, nu0 = np.asarray(x0[2:n + 3]), np.asarray(x0[n + 3:])
    u = np.asarray(u)
    nu = nu0 + u * t
    theta = theta0 + nu0[1:] * t + 0.5 * u[1:] * t * t
    rear0 = np.asarray(x0[:2]) - chain(P, theta0)
    v0, w0 = nu0[0], nu0[1]
    if w0 == 0.0 and u[1] == 0.0:
        travelled = v0 * t + 0.5 * u[0] * t * t
        rear = rear0 + travelled * np.array([math.cos(theta0[0]), math.sin(theta0[0])])
    else:
        assert not u[:2].any(), "no closed form for a turning, accelerating platform"
        h0, h1 = theta0[0], theta0[0] + w0 * t
        rear = rear0 + v0 / w0 * np.array([math.sin(h1) - math.sin(h0), math.cos(h0) - math.cos(h1)])
    return np.concatenate([rear + chain(P, theta), theta, nu])


@pytest.mark.parametrize("case", ["line", "turn", "turn with moving links"])
def test_held_input_matches_closed_form_kinematics(arm, case):
    solver, P, p = arm
    if case == "line":
        nu, u = [0.3, 0.0, 0.0, 0.0], [0.2, 0.0, 0.1, -0.3]
    elif case == "turn":
        nu, u = [0.4, 0.25, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]
    else:
        nu, u = [0.4, -0.3, 0.2, 0.15], [0.0, 0.0, 0.0, 0.0]
    x0 = np.array([3.0, 4.0, 0.3, 0.4, -0.5] + nu)
    for t in (0.5, 2.0, 4.0):
        got = integrate(solver, p, x0, np.array(u), t)
        np.testing.assert_allclose(got, closed_form(P, x0, u, t), rtol=0, atol=1e-9)


def test_plant_with_the_controls_is_the_closed_loop(arm):
    """plant_rhs(x, u(x)) = rhs(x): the two share system (1), so a kinematics slip in either shows."""
    solver, P, p = arm
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = np.array([3.0, 4.0, 0.3, 0.4, -0.5, 0.3, 0.1, -0.2, 0.25]) + rng.normal(0, 0.05, 9)
        np.testing.assert_allclose(solver.plant_rhs(x, solver.controls(x, p), p), solver.rhs(x, p),
                                   rtol=1e-13, atol=1e-13)


def test_batches_and_refusals(arm):
    solver, P, p = arm
    x = np.array([[3.0, 4.0, 0.3, 0.4, -0.5, 0.3, 0.1, -0.2, 0.25]] * 3)
    u = np.arange(12.0).reshape(3, 4)
    batch = solver.plant_rhs(x, u, p)
    for s in range(3):
        np.testing.assert_array_equal(batch[s], solver.plant_rhs(x[s], u[s], p))
    np.testing.assert_array_equal(batch[:, -4:], u)
    with pytest.raises(ValueError, match="accelerations u must match the states"):
        solver.plant_rhs(x, u[0], p)
    with pytest.raises(ValueError, match="accelerations u must have"):
        solver.plant_rhs(x[0], u[0, :3], p)
