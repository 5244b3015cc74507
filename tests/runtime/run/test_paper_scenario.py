"""The built-in reconstruction of the paper's Section V converges, collision-free.

The run is checked against the model evaluated independently with plain
floats (mmgen.model, FloatOps) at every saved sample, not only against the
integrator's own bookkeeping.  The last tests keep docs/paper-scenario.md's account of
the tuning honest: what the chosen weights avoid is measured, not asserted.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import mmgen
from mmgen import model
from mmgen.layout import parameter_layout
from mmgen.mathops import FloatOps
from mmgen.runtime.run import simulate as sim
from mmgen.runtime.scenario.paper import PAPER_SEED, paper_scenario
from mmgen.runtime.scenario import validate


@pytest.fixture(scope="module")
def paper_run(solver_dir):
    scenario = paper_scenario()
    return scenario, sim.simulate(scenario, "c", solver_output=solver_dir)


def field(scenario, name):
    f = parameter_layout(scenario.shape)[name]
    return scenario.parameters[f.offset:f.offset + f.size]


def test_the_scenario_is_the_papers_description():
    scenario = paper_scenario()
    assert scenario.shape == mmgen.Shape(4, 3, 7, 7) and scenario.name == "paper"
    assert validate(scenario) == []
    for name in ("gamma", "sigma"):                  # randomized in (0, 1), one value per robot, body, obstacle
        values = field(scenario, name)
        assert values.size == 4 * 4 * 7
        assert values.min() > 0 and values.max() < 1 and len(np.unique(values)) == values.size
        assert values.min() < 0.05 and values.max() > 0.95     # spread over the interval
    # random positions and sizes, reproducible from the seed
    ellipses = field(scenario, "ellipse").reshape(7, 5)
    assert len(np.unique(ellipses[:, 2:4])) == 14
    np.testing.assert_array_equal(paper_scenario().parameters, scenario.parameters)
    assert not np.array_equal(paper_scenario(PAPER_SEED + 1).parameters, scenario.parameters)
    assert field(scenario, "limit_floor")[0] == 0.0          # the paper's exact L


def test_every_robot_converges_to_its_target(paper_run):
    scenario, result = paper_run
    assert result.status == "arrived", result.message
    assert np.all(np.isfinite(result.arrival_time))
    assert np.all(result.final_error < scenario.target_radius)
    rs, n = scenario.shape.robot_state_size, scenario.shape.n
    final = result.states[-1].reshape(scenario.shape.N, rs)
    assert np.abs(final[:, n + 3:]).max() < scenario.settings.arrival_speed
    # the controls vanish with the speeds (measured 2.1e-4 at arrival)
    assert np.abs(result.controls[-1]).max() < 1e-3
    assert np.abs(result.controls[0]).max() > 1.0             # ... from a real start


def test_no_body_ever_touches_an_obstacle_a_wall_a_robot_or_a_limit(paper_run):
    scenario, result = paper_run
    p = [float(v) for v in scenario.parameters]
    smallest = min(min(model.avoidance_values(FloatOps, scenario.shape, [float(v) for v in x], p))
                   for x in result.states)
    assert smallest > 0.05                                   # measured 0.066 (robot 3 platform, rod 7)
    for family, values in result.clearance.items():
        assert values.min() > 0, family


def test_lyapunov_function_decreases_along_the_run(paper_run):
    scenario, result = paper_run
    p = [float(v) for v in scenario.parameters]
    L = np.array([model.lyapunov(FloatOps, scenario.shape, [float(v) for v in x], p) for x in result.states])
    np.testing.assert_allclose(result.lyapunov, L, rtol=1e-12)
    assert np.all(np.diff(L) < 0)
    assert L[-1] < 1e-6 * L[0]


def test_the_robots_go_around_obstacles_and_each_other(paper_run):
    scenario, result = paper_run
    view, rs = scenario.view(), scenario.shape.robot_state_size
    for i in range(scenario.shape.N):
        path = result.states[:, i * rs:i * rs + 2]
        length = np.hypot(*np.diff(path, axis=0).T).sum()
        assert length > 1.15 * math.dist(path[0], view.target(i))     # measured 1.21 .. 1.41
    # close passes (avoidance values, 0 = contact): measured 0.07 ellipses, 0.066 rods, 0.145 robots
    assert result.clearance["ellipse"].min() < 0.2
    assert result.clearance["rod"].min() < 0.2
    assert result.clearance["robot_pair"].min() < 0.5


def test_a_tight_scipy_reference_agrees(paper_run, solver_dir):
    scenario, result = paper_run
    tight = dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings, rtol=1e-9, atol=1e-12))
    reference = sim.simulate(tight, "scipy", scipy_method="DOP853", solver_output=solver_dir)
    assert reference.status == "arrived"
    np.testing.assert_allclose(reference.arrival_time, result.arrival_time, atol=0.1)
    np.testing.assert_allclose(reference.states[-1], result.states[-1], atol=1e-4)


def test_limit_floor_variant_only_slows_the_final_approach(solver_dir):
    """Why the default is limit_floor = 0: eps = 1 also arrives, but the robots creep (measured t = 190)."""
    floored = paper_scenario().with_parameters(limit_floor=1.0)
    result = sim.simulate(floored, "c", solver_output=solver_dir)
    assert result.status == "arrived", result.message
    assert np.nanmax(result.arrival_time) > 150


def test_underdamped_exact_form_collapses_at_the_first_arrival(solver_dir):
    """Why delta is large: with delta = 1.5 the first robot to arrive runs into a speed limit."""
    underdamped = paper_scenario().with_parameters(delta=1.5)
    result = sim.simulate(underdamped, "c", solver_output=solver_dir)
    assert result.status == "step_collapse"
    assert result.failure["family"] == "speed"
    robot = result.failure["robots"][0] - 1
    assert result.failure["distance_to_target"][robot] < 0.1      # measured 0.016, at t = 17.2
    assert np.all(np.isnan(result.arrival_time))


def test_reported_extrema_are_those_of_a_brute_force_evaluation_of_the_solution(paper_run, make_solver):
    """The closest approaches and peaks the summary prints, against the saved solution evaluated every 1e-3
    (and every 1e-5 near each extremum) with the compiled model; the 0.1 samples are far off."""
    from support import account_by_brute_force, assert_account_matches

    scenario, result = paper_run
    assert_account_matches(result.account, account_by_brute_force(result, make_solver(4, 3, 7, 7)))
    closest = result.account.family_minimum()
    # measured: the ellipse minimum is 0.015236 at t = 4.9327, the 0.1 samples say 0.0697 at t = 5.3
    assert np.min(result.clearance["ellipse"]) > 4 * closest["ellipse"].value
    assert closest["ellipse"].text == "robot 1 link 3 (gripper) against ellipse 4"
