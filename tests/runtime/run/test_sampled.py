"""The sampled loop ([implementation]): what a robot running the emitted controller does.

Each test names the planted bug it catches: a held input that is not held, a sample instant
stepped across, an input acting before its delay, a clip not applied, an ideal loop that changed.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import mmgen.runtime.scenario
import oracle
from support import one_arm

from mmgen.runtime.run.integration import SimulationError
from mmgen.runtime.run.sampled import SampledLoop
from mmgen.runtime.run.simulate import simulate
from mmgen.runtime.scenario import ScenarioError
from mmgen.runtime.scenario.toml_format import load_scenario, scenario_from_toml, scenario_to_toml

EXAMPLE = Path(mmgen.runtime.scenario.__file__).parent / "two_robots.toml"


def short_arm(end_time=3.0, tol=1e-9):
    return one_arm([3.0, 4.0, 0.3, 0.4, 0.5, 0.0, 0.0, 0.0, 0.0], tol, end_time)


def homing_arm():
    """A start from which the sampled loop with noise comes home (measured: arrives near t = 14)."""
    return one_arm([8.0, 8.0, 0.3, 0.4, 0.5, 0.0, 0.0, 0.0, 0.0], 1e-7, 100.0, target=(11.0, 9.0))


def test_the_ideal_loop_is_unchanged_bit_for_bit():
    """control_period = 0 (written in the file or not) runs today's continuous loop, same bytes; a
    scenario without effects writes no [implementation] table (its files stay as they were)."""
    scenario = load_scenario(EXAMPLE).with_settings(end_time=5.0)
    text = scenario_to_toml(scenario)
    assert "[implementation]" not in text
    written = scenario_from_toml(text.replace("\n[[robot]]", "\n[implementation]\ncontrol_period = 0.0\n\n"
                                              "[[robot]]", 1))
    assert written.implementation.ideal and not written.implementation.sampled
    a, b = simulate(scenario), simulate(written)
    assert a.method == b.method and "sampled" not in a.method
    for key in ("t", "x", "controls", "lyapunov"):
        np.testing.assert_array_equal(a.steps[key], b.steps[key])
    np.testing.assert_array_equal(a.states, b.states)


def test_halving_the_period_halves_the_deviation_from_the_continuous_loop():
    """First order in T (a zero-order hold): the deviation at t = 3 at T, T/2, T/4 falls by ~2 each time."""
    _, scenario = short_arm()
    ideal = simulate(scenario).steps["x"][-1]
    deviation = []
    for T in (0.02, 0.01, 0.005):
        run = simulate(scenario.with_implementation(control_period=T))
        assert run.steps["t"][-1] == 3.0
        deviation.append(np.max(np.abs(run.steps["x"][-1] - ideal)))
    ratios = np.array(deviation[:-1]) / np.array(deviation[1:])
    assert np.all((1.7 < ratios) & (ratios < 2.3)), (deviation, ratios)


def test_every_sample_instant_is_a_step_boundary_and_the_input_is_held_between():
    """No step crosses k T; the saved input is the controller's at the last sample, on the state there."""
    _, scenario = short_arm(end_time=0.5)
    T = 0.03
    run = simulate(scenario.with_implementation(control_period=T))
    t = run.steps["t"]
    instants = np.arange(17) * T                     # k T as the loop computes it
    assert np.all(np.isin(instants, t)), "a sample instant is not a step end"
    from mmgen.runtime.solvers import load_solver

    solver = load_solver(scenario.shape)
    p = np.asarray(scenario.parameters, float)
    for k, tk in enumerate(instants):
        row = int(np.flatnonzero(t == tk)[0])
        expected = solver.controls(run.steps["x"][row], p)
        inside = (t >= tk) & (t < instants[k + 1]) if k + 1 < len(instants) else t >= tk
        np.testing.assert_array_equal(run.steps["controls"][inside], np.broadcast_to(expected,
                                                                                     run.steps["controls"][inside].shape))


def test_a_delayed_input_starts_after_the_delay():
    """delay d: zero input until d, then the input computed at t_k acts from t_k + d."""
    _, scenario = short_arm(end_time=0.2)
    run = simulate(scenario.with_implementation(control_period=0.02, delay=0.05))
    t, u = run.steps["t"], run.steps["controls"]
    assert np.all(u[t < 0.05] == 0.0) and np.any(u[t >= 0.05] != 0.0)
    assert 0.05 in t and 0.07 in t          # actuation instants are step boundaries
    undelayed = simulate(scenario.with_implementation(control_period=0.02))
    first = undelayed.steps["controls"][0]
    np.testing.assert_array_equal(u[int(np.flatnonzero(t == 0.05)[0])], first)


def test_no_saved_input_beyond_the_accel_limit_and_the_saturated_time_is_counted():
    _, scenario = short_arm(end_time=2.0)
    run = simulate(scenario.with_implementation(control_period=0.01, accel_limit=0.3))
    assert np.max(np.abs(run.controls)) <= 0.3 and np.max(np.abs(run.steps["controls"])) <= 0.3
    effort = run.statistics["effort"]
    assert max(effort["peak"]) == 0.3 and max(effort["saturated_time"]) > 0.0
    # independent: the integral of u^2 of the piecewise constant saved input, step row by step row
    t, u = run.steps["t"], run.steps["controls"]
    np.testing.assert_allclose(effort["square_integral"], ((u[:-1] ** 2) * np.diff(t)[:, None]).sum(axis=0),
                               rtol=1e-12)


def test_a_robot_coasting_at_a_wall_ends_in_a_contact_at_its_closed_form_time(tmp_path):
    """accel_limit 1e-12: the loop coasts at v; the first body to touch the left wall does so at
    (x_m - r_m) / v (the oracle's centres and radii); the run ends there, its samples too."""
    v = 0.5
    P, scenario = one_arm([6.0, 8.0, math.pi, 0.6, 0.4, v, 0.0, 0.0, 0.0], 1e-10, 40.0)
    x0 = np.asarray(scenario.initial_state)
    r = oracle.radii(P)
    times = [(c[0] - r[m]) / v for m, c in enumerate(oracle.body_centres(P, x0[0], x0[1], x0[2:5]))]
    run = simulate(scenario.with_implementation(control_period=0.01, accel_limit=1e-12))
    assert run.status == "contact", run.message
    event = run.statistics["event"]
    assert abs(event["time"] - min(times)) < 1e-9, (event, min(times))
    assert "against the left wall" in event["where"] and event["closing_speed"] == pytest.approx(v, rel=1e-6)
    assert run.t[-1] == event["time"] and run.steps["t"][-1] == event["time"]
    summary = run.summary()
    assert "status: contact: robot 1 " in summary and "against the left wall at t = " in summary, summary
    assert "the contact that ended the run" in summary and "WARNING" not in summary, summary
    # the figure marks the body that touched, at the last state (the located contact)
    assert event["bodies"] == [[0, int(np.argmin(times))]]
    from mmgen.runtime.plots import plot_workspace

    assert plot_workspace(run, tmp_path / "workspace.png").stat().st_size > 10_000


def test_outside_its_domain_the_controller_brakes():
    """A measured speed above its limit (outside the domain of L): u = -speeds / T, then clipped."""
    _, scenario = short_arm()
    scenario = scenario.with_implementation(control_period=0.1, accel_limit=3.0)
    from mmgen.runtime.solvers import load_solver

    loop = SampledLoop(load_solver(scenario.shape), scenario)
    x = np.array(scenario.initial_state, float)
    x[5:] = [1.5, 0.2, -0.1, 0.05]                   # v = 1.5 > vmax = 1
    u, clipped, braking = loop.command(x)
    assert braking
    np.testing.assert_array_equal(u, np.clip(-x[5:] / 0.1, -3.0, 3.0))
    np.testing.assert_array_equal(clipped, [True, False, False, False])


def test_a_run_that_brakes_says_how_often_in_its_message_and_summary():
    """Speed noise above vmax puts the measured state outside the domain at many samples: the run's
    message and summary count them (it would otherwise read as the controller's own stall)."""
    _, scenario = short_arm(end_time=1.0)
    braking = simulate(scenario.with_implementation(control_period=0.05, noise_speed=2.0, noise_seed=3))
    braked, samples = braking.statistics["braking_samples"], braking.statistics["control_samples"]
    assert 0 < braked <= samples
    assert f"the controller braked at {braked} of {samples} samples" in braking.message
    assert f"{samples} control samples, {braked} braking;" in braking.summary()
    calm = simulate(scenario.with_implementation(control_period=0.05))
    assert calm.statistics["braking_samples"] == 0
    assert "braked" not in calm.message and "braking" not in calm.summary()


def test_noise_is_reproducible_by_seed_and_a_noisy_run_comes_home_by_the_dwell_rule():
    P, scenario = homing_arm()
    noisy = dict(control_period=0.01, noise_position=1e-3, noise_angle=1e-3, noise_speed=1e-3, arrival_dwell=0.5)
    a = simulate(scenario.with_implementation(noise_seed=3, **noisy))
    b = simulate(scenario.with_implementation(noise_seed=3, **noisy))
    c = simulate(scenario.with_implementation(noise_seed=4, **noisy))
    np.testing.assert_array_equal(a.steps["x"], b.steps["x"])
    assert a.steps["x"].shape != c.steps["x"].shape or np.any(a.steps["x"] != c.steps["x"])
    assert a.status == "arrived", a.message
    # the definition, checked on the saved step rows: from the arrival time for the dwell, the true
    # end effector (x, y) inside the disk and every speed below arrival_speed
    t0 = a.arrival_time[0]
    rows = (a.steps["t"] >= t0) & (a.steps["t"] <= t0 + 0.5)
    assert a.steps["t"][-1] >= t0 + 0.5 and rows.sum() > 10
    for x in a.steps["x"][rows]:
        assert math.dist(x[:2], P.target[0]) < 0.2 and np.max(np.abs(x[5:])) < scenario.settings.arrival_speed


def test_the_scipy_path_and_detours_refuse_a_sampled_loop_in_words():
    _, scenario = short_arm()
    with pytest.raises(SimulationError, match="held-interval integrator only"):
        simulate(scenario.with_implementation(control_period=0.01), method="scipy")
    with pytest.raises(SimulationError, match="detours"):
        simulate(scenario.with_implementation(control_period=0.01).with_settings(detours=1))


def test_effects_without_a_period_are_refused_every_problem_at_once():
    text = EXAMPLE.read_text().replace("\n[[robot]]", "\n[implementation]\nnoise_speed = 0.1\n"
                                              "delay = -1\naccel_limit = [1, 2, 3]\n\n[[robot]]", 1)
    with pytest.raises(ScenarioError) as caught:
        scenario_from_toml(text)
    message = str(caught.value)
    assert "delay: expected a number >= 0" in message and "a list of 3" in message, message
    with pytest.raises(ScenarioError, match="noise_speed: needs control_period > 0"):
        scenario_from_toml(text.replace("delay = -1\naccel_limit = [1, 2, 3]\n", ""))


def test_effort_is_in_the_account_the_npz_and_the_summary(tmp_path):
    """The continuous loop's integral of u^2 against an independent fine trapezoid over its dense
    samples; the sampled one's is exact (checked above); both survive the npz."""
    from mmgen.runtime.result import load_result

    _, scenario = short_arm(end_time=2.0)
    ideal = simulate(scenario)
    t = np.linspace(0.0, 2.0, 4001)
    from mmgen.runtime.solvers import load_solver

    solver = load_solver(scenario.shape)
    from mmgen.runtime.result.solution import Solution

    states = Solution(ideal.steps)(t)
    u = solver.controls(states, np.asarray(scenario.parameters, float))
    fine = np.trapezoid(u ** 2, t, axis=0) if hasattr(np, "trapezoid") else np.trapz(u ** 2, t, axis=0)
    np.testing.assert_allclose(ideal.account.control_square_integral, fine, rtol=2e-2)
    sampled = simulate(scenario.with_implementation(control_period=0.01, accel_limit=0.3))
    assert sampled.account.saturated_time[0] > 0 and np.all(ideal.account.saturated_time == 0)
    path = tmp_path / "run.npz"
    sampled.save_npz(path)
    back = load_result(path)
    np.testing.assert_array_equal(back.account.control_square_integral, sampled.account.control_square_integral)
    np.testing.assert_array_equal(back.account.saturated_time, sampled.account.saturated_time)
    assert "int |u|^2" in sampled.summary() and "int |u|^2" not in ideal.summary()


def test_the_command_line_sets_the_implementation_and_refuses_in_one_line(tmp_path):
    from support import run_mmgen

    proc = run_mmgen("simulate", str(EXAMPLE), "--control-period", "0.02", "--accel-limit", "0.5",
                     "--end-time", "1", "-o", str(tmp_path / "r.npz"), cwd=tmp_path)
    assert proc.returncode == 1 and "c sampled (T = 0.02" in proc.stdout and "int |u|^2" in proc.stdout, \
        proc.stdout + proc.stderr
    from mmgen.runtime.result import load_result

    saved = load_result(tmp_path / "r.npz")
    assert saved.scenario.implementation.accel_limit == 0.5 and np.max(np.abs(saved.controls)) <= 0.5
    refused = run_mmgen("simulate", str(EXAMPLE), "--noise-speed", "0.1", "-o", str(tmp_path / "s.npz"),
                        cwd=tmp_path)
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1 and "needs control_period > 0" in \
        refused.stderr, refused.stderr


def test_max_steps_ends_a_sampled_run_too():
    _, scenario = short_arm(end_time=3.0)
    # 30 samples (fewer than max_steps: a run with more is refused before it starts), 57 steps unbounded
    run = simulate(scenario.with_implementation(control_period=0.1).with_settings(max_steps=40))
    assert run.status == "step_collapse" and "max_steps = 40" in run.message, run.message
    assert 40 <= run.statistics["accepted"] + run.statistics["rejected"] < 50
