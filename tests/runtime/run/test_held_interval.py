"""<prefix>_held_interval: the plant over one held interval, and contact located as an outcome.

The planted contact: one robot coasting at constant speed straight at the left wall with u = 0 (a
rigid translation), so each body centre moves at -v in x and body m touches the wall when
x_m(t) - r_m = 0, at t_m = (x_m(0) - r_m) / v; the first of them is the contact, written here from
the oracle's body centres and radii (tests/oracle.py, from the paper), not from the generated code.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

import mmgen
import oracle
from support import one_arm

from mmgen.runtime.run import c_held
from mmgen.runtime.run.contact import describe_event


@pytest.fixture(scope="module")
def arm(make_solver):
    solver = make_solver(1, 2)
    return solver, c_held.HeldPlant(solver, mmgen.Shape(1, 2, 0, 0))


def coasting(v=0.5, x_end=6.0):
    P, scenario = one_arm([x_end, 8.0, math.pi, 0.6, 0.4, v, 0.0, 0.0, 0.0], 1e-9, 20.0)
    return P, np.asarray(scenario.parameters, float), np.array(scenario.initial_state, float)


def test_a_coasting_robot_touches_the_wall_at_the_closed_form_time(arm):
    solver, plant = arm
    v = 0.5
    P, p, x = coasting(v)
    centres = oracle.body_centres(P, x[0], x[1], x[2:5])
    r = oracle.radii(P)
    times = [(c[0] - r[m]) / v for m, c in enumerate(centres)]
    first = int(np.argmin(times))
    code, t, index = plant.interval(0.0, 20.0, x, np.zeros(4), p, 1e-10, 1e-12)
    assert code == c_held.EVENT
    assert abs(t - times[first]) < 1e-9, (t, times[first])
    event = describe_event(solver, plant.shape, p, index, t, x, np.zeros(4))
    body = "platform" if first == 0 else f"link {first}"
    assert event["status"] == "contact", event
    assert re.fullmatch(f"robot 1 {body}( \\(gripper\\))? against the left wall", event["where"]), event
    assert event["closing_speed"] == pytest.approx(v, rel=1e-6)
    # the rows end at the contact, and their interpolant reaches it (the cut step's coefficients)
    from mmgen.runtime.result.solution import Solution

    t_rows, x_rows, dense = plant.rows()
    assert t_rows[-1] == t
    np.testing.assert_allclose(x_rows[-1], x, atol=0)
    solution = Solution({"t": np.concatenate([[0.0], t_rows]), "dense": np.vstack([np.full((1, dense.shape[1]),
                                                                                            np.nan), dense])})
    np.testing.assert_allclose(solution(t), x, atol=1e-12)
    mid = 0.5 * (t_rows[-2] + t)
    exact = coasting(v)[2]
    exact[0] -= v * mid
    np.testing.assert_allclose(solution(mid), exact, atol=1e-9)


def test_a_held_interval_that_meets_nothing_reaches_its_end(arm):
    solver, plant = arm
    P, p, x = coasting(0.5, x_end=12.0)
    code, t, index = plant.interval(0.0, 1.0, x, np.zeros(4), p, 1e-10, 1e-12)
    assert (code, t, index) == (c_held.REACHED, 1.0, -1)
    assert x[0] == pytest.approx(12.0 - 0.5, abs=1e-10)


def test_a_speed_limit_is_an_event_too(arm):
    """Accelerating at 0.5 from v = 0.5 towards vmax = 1: U_1 = 0 when v = vmax, at t = 1."""
    solver, plant = arm
    P, p, x = coasting(0.5, x_end=12.0)
    x[2] = 0.0                                       # heading +x, into the open
    code, t, index = plant.interval(0.0, 5.0, x, np.array([0.5, 0, 0, 0]), p, 1e-10, 1e-12)
    event = describe_event(solver, plant.shape, p, index, t, x, np.array([0.5, 0, 0, 0]))
    assert code == c_held.EVENT and event["status"] == "speed_limit", event
    assert abs(t - (P.vmax - 0.5) / 0.5) < 1e-9
    assert event["closing_speed"] == pytest.approx(0.5, rel=1e-6)


def test_bad_arguments_are_refused_in_words(arm):
    solver, plant = arm
    P, p, x = coasting()
    with pytest.raises(ValueError, match="refused"):
        plant.interval(1.0, 1.0, x, np.zeros(4), p, 1e-10, 1e-12)


def test_the_steps_do_not_depend_on_how_many_rows_the_buffer_holds(make_solver):
    """A buffer of 2 rows returns NEED_ROOM after every step; the steps must be those of one call
    (the step-size control kept across the returns), bit for bit."""
    solver = make_solver(1, 2)
    shape = mmgen.Shape(1, 2, 0, 0)
    P, p, x0 = coasting(0.5, x_end=12.0)
    x0[5:] = [0.3, 0.2, -0.4, 0.6]                    # turning, links moving: steps of varying size
    runs = []
    for rows in (2, 5, c_held.ROWS):
        plant, x = c_held.HeldPlant(solver, shape, rows=rows), x0.copy()
        code, t, _ = plant.interval(0.0, 6.0, x, np.array([0.05, 0.1, -0.2, 0.1]), p, 1e-12, 1e-14)
        runs.append((code, t, x, *plant.rows()))
    for other in runs[1:]:
        assert other[:2] == runs[0][:2] and other[3].size > 20
        for a, b in zip(runs[0][2:], other[2:]):
            np.testing.assert_array_equal(a, b)


def test_the_dense_rows_derivative_at_a_step_end_is_the_plant_there(arm):
    """(r2 - r3 - r4) / h = f(x_end, u): what the sampled loop reads its peak rates from."""
    solver = arm[0]
    plant = c_held.HeldPlant(solver, mmgen.Shape(1, 2, 0, 0))
    P, p, x = coasting(0.5, x_end=12.0)
    x[5:] = [0.3, 0.2, -0.4, 0.6]
    u = np.array([0.05, 0.1, -0.2, 0.1])
    plant.interval(0.0, 2.0, x, u, p, 1e-10, 1e-12)
    t, rows, dense = plant.rows()
    nx = rows.shape[1]
    h = np.diff(np.concatenate([[0.0], t]))
    rates = (dense[:, nx:2 * nx] - dense[:, 2 * nx:3 * nx] - dense[:, 3 * nx:4 * nx]) / h[:, None]
    exact = np.array([solver.plant_rhs(r, u, p) for r in rows])
    np.testing.assert_allclose(rates, exact, rtol=1e-9, atol=1e-12)


def _plant_rhs_test_module():
    """tests/codegen/test_plant_rhs.py: its closed-form kinematics (written from the unicycle facts)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "codegen" / "test_plant_rhs.py"
    spec = importlib.util.spec_from_file_location("closed_form_kinematics", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("case", ["line", "turn", "turn with moving links"])
def test_the_held_interval_integrator_follows_closed_form_kinematics(arm, case):
    """One robot, a constant held input, integrated by <prefix>_held_interval over [0, 4] at the
    runtime's tolerances: the straight line at constant acceleration and the constant turns."""
    solver, plant = arm
    closed = _plant_rhs_test_module()
    P, _ = one_arm([3.0, 4.0, 0.3, 0.4, 0.5, 0.0, 0.0, 0.0, 0.0], 1e-9, 5.0)
    p = oracle.pack(P)
    nu, u = {"line": ([0.3, 0.0, 0.0, 0.0], [0.2, 0.0, 0.1, -0.3]),
             "turn": ([0.4, 0.25, 0.0, 0.0], [0.0] * 4),
             "turn with moving links": ([0.4, -0.3, 0.2, 0.15], [0.0] * 4)}[case]
    x0 = np.array([3.0, 4.0, 0.3, 0.4, -0.5] + nu)
    for t_end in (0.5, 2.0, 3.0):
        x = x0.copy()
        code, t, _ = c_held.HeldPlant(solver, plant.shape).interval(0.0, t_end, x, np.array(u), p, 1e-10, 1e-12)
        assert (code, t) == (c_held.REACHED, t_end)
        np.testing.assert_allclose(x, closed.closed_form(P, x0, u, t_end), rtol=0, atol=1e-8)
    # held on to t = 4, two of them meet a limit at a closed-form time: v = 0.3 + 0.2 t reaches
    # vmax at 3.5; th_2 = -0.5 + 0.15 t reaches 0 (a joint limit) at 10/3
    expected = {"line": ("speed_limit", "v (platform speed)", (P.vmax - 0.3) / 0.2),
                "turn with moving links": ("joint_limit", "th_2", 0.5 / 0.15)}.get(case)
    if expected:
        x = x0.copy()
        code, t, index = c_held.HeldPlant(solver, plant.shape).interval(0.0, 4.0, x, np.array(u), p, 1e-10, 1e-12)
        event = describe_event(solver, plant.shape, p, index, t, x, np.array(u))
        assert code == c_held.EVENT and event["status"] == expected[0] and expected[1] in event["where"], event
        assert abs(t - expected[2]) < 1e-9, (t, expected)
