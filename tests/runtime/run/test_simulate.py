"""The integrators over the generated rhs: accuracy, the domain of L, reports, interruption, the account.

Every claim is checked against something computed independently: a tight
scipy DOP853 solution of the compiled rhs, the model evaluated with plain
floats (mmgen.model with FloatOps), or plain solve_ivp showing that the case
at hand really is one where an unchecked integrator goes wrong.
"""
from __future__ import annotations

import dataclasses
import math
import subprocess

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mmgen
from mmgen import model
from mmgen.layout import AVOIDANCE_FAMILIES, avoidance_layout, parameter_layout
from mmgen.mathops import FloatOps
from mmgen.runtime.run import simulate as sim
from mmgen.runtime.result import RunAccount, load_result
from mmgen.runtime.run.c_stretch import CIntegrator
from mmgen.runtime.solvers import load_solver
from mmgen.runtime.run.restarts import run_in_stretches

import oracle
from support import (CROSSING, SMALL, account_by_brute_force, assert_account_matches, ctrl_c_before, make_scenario,
                     run_mmgen, stuck_scenario)

RunAccountArrays = RunAccount.ARRAYS


def model_avoidance(scenario, x):
    return np.array(model.avoidance_values(FloatOps, scenario.shape, [float(v) for v in x],
                                           [float(v) for v in scenario.parameters]))


def model_lyapunov(scenario, x):
    return model.lyapunov(FloatOps, scenario.shape, [float(v) for v in x],
                          [float(v) for v in scenario.parameters])


# ------------------------------------------------------------------ accuracy

def test_c_integrator_matches_a_tight_reference_and_converges(small, solver_dir, make_solver):
    scenario, result = small
    assert result.status == "arrived", result.message
    solver = make_solver(*SMALL)
    p = scenario.parameters
    grid = result.t
    reference = solve_ivp(lambda t, x: solver.rhs(x, p), (0.0, grid[-1]), scenario.initial_state,
                          method="DOP853", rtol=1e-12, atol=1e-13, t_eval=grid).y.T
    errors = []
    for rtol in (1e-6, 1e-9):
        tight = dataclasses.replace(scenario, settings=dataclasses.replace(
            scenario.settings, rtol=rtol, atol=rtol * 1e-3, end_time=float(grid[-1])))
        run = sim.simulate(tight, "c", solver_output=solver_dir)
        n = min(len(run.t), len(grid)) - 1     # the grid samples both runs have
        np.testing.assert_allclose(run.t[:n], grid[:n], rtol=0, atol=1e-12)
        errors.append(np.abs(run.states[:n] - reference[:n]).max())
    # measured: 3.1e-5 and 2.8e-7 (a 5th-order method's error scales like tol^(5/6)...tol)
    assert errors[0] < 2e-4
    assert errors[1] < errors[0] / 30


def test_c_and_scipy_paths_agree(small, solver_dir):
    scenario, c_run = small
    scipy_run = sim.simulate(scenario, "scipy", solver_output=solver_dir)
    assert scipy_run.status == c_run.status == "arrived"
    n = min(len(c_run.t), len(scipy_run.t)) - 1
    np.testing.assert_allclose(scipy_run.t[:n], c_run.t[:n], atol=1e-12)
    assert np.abs(scipy_run.states[:n] - c_run.states[:n]).max() < 2e-4
    np.testing.assert_allclose(scipy_run.arrival_time, c_run.arrival_time, atol=0.05)


def test_recorded_outputs_are_the_model_at_the_recorded_states(small, make_solver):
    scenario, result = small
    solver = make_solver(*SMALL)
    p = scenario.parameters
    layout = avoidance_layout(scenario.shape)
    for k in range(0, len(result.t), 7):
        x = result.states[k]
        assert result.lyapunov[k] == pytest.approx(model_lyapunov(scenario, x), rel=1e-12)
        np.testing.assert_allclose(result.controls[k], solver.controls(x, p), rtol=1e-12, atol=1e-12)
        values = model_avoidance(scenario, x)
        for family, series in result.clearance.items():
            f = layout[family]
            assert series[k] == pytest.approx(values[f.offset:f.offset + f.size].min(), rel=1e-10, abs=1e-12)
    assert set(result.clearance) == {f for f in AVOIDANCE_FAMILIES if layout[f].size}


def test_samples_lie_on_the_output_grid_and_arrival_is_real(small):
    scenario, result = small
    dt = scenario.settings.output_interval
    on_grid = result.t[:-1]
    np.testing.assert_allclose(on_grid, dt * np.arange(len(on_grid)), atol=1e-12)
    assert result.t[-1] > on_grid[-1]          # the arrival state, off the grid
    shape, p = scenario.shape, model.ParameterView(scenario.shape, list(scenario.parameters))
    rs, n = shape.robot_state_size, shape.n
    x = result.states[-1]
    for i in range(shape.N):
        distance = math.hypot(x[i * rs] - p.target(i)[0], x[i * rs + 1] - p.target(i)[1])
        assert distance < scenario.target_radius[i]
        assert result.final_error[i] == pytest.approx(distance)
        assert np.all(np.abs(x[i * rs + n + 3:(i + 1) * rs]) < scenario.settings.arrival_speed)
        assert 0 < result.arrival_time[i] <= result.t[-1]
    # the last robot arrived inside the last accepted step, where the run stopped
    assert result.steps["t"][-2] < result.arrival_time.max() <= result.steps["t"][-1] == result.t[-1]


# ------------------------------------------------------------------ the domain of L

@pytest.mark.parametrize("shape_tuple,seed", [((3, 2, 2, 2), 1), ((2, 3, 2, 1), 5), ((1, 3, 0, 2), 2)])
def test_random_feasible_scenario_stays_inside_the_domain(shape_tuple, seed, solver_dir):
    scenario = make_scenario(shape_tuple, seed, end_time=30.0)
    result = sim.simulate(scenario, "c", solver_output=solver_dir)
    # measured: all three arrive (t = 6.35, 5.64, 3.67); the arrival is checked against the saved state
    assert result.status == "arrived", result.message
    assert len(result.t) > 10
    P = oracle.unpack(scenario.shape.as_tuple(), scenario.parameters)
    final = result.states[-1]
    for i in range(P.N):
        xe, ye, _, v, omega = oracle.robot_state(P, final, i)
        assert math.hypot(xe - P.target[i, 0], ye - P.target[i, 1]) < scenario.target_radius[i]
        assert max(abs(v), *map(abs, omega)) < scenario.settings.arrival_speed
    for x in result.states:
        assert model_avoidance(scenario, x).min() > 0.0
        assert oracle.flat_avoidance(P, x).min() > 0.0
    for series in result.clearance.values():
        assert np.all(series > 0.0)
    assert result.lyapunov_non_increasing()
    # independently: L from the model is non-increasing along the samples
    L = np.array([model_lyapunov(scenario, x) for x in result.states])
    assert np.all(np.diff(L) <= 1e-12 * L[:-1] * 100)


def test_a_step_beyond_a_limit_is_never_accepted_and_the_failure_is_reported(solver_dir, make_solver):
    shape_tuple, seed = CROSSING
    scenario = make_scenario(shape_tuple, seed, end_time=30.0)
    solver = make_solver(*shape_tuple)
    p = scenario.parameters
    # plain solve_ivp does step across the barrier here: the case is real
    plain = solve_ivp(lambda t, x: solver.rhs(x, p), (0.0, 4.0), scenario.initial_state, rtol=1e-6, atol=1e-9)
    assert max(solver.outside_count(x, p) for x in plain.y.T) > 0
    for method in ("c", "scipy"):
        result = sim.simulate(scenario, method, solver_output=solver_dir)
        assert result.status == "step_collapse", result.message
        for x in result.states:
            assert model_avoidance(scenario, x).min() > 0.0
        assert result.lyapunov_non_increasing()
        failure = result.failure
        assert failure["family"] == "speed" and failure["robots"] == [2]
        assert failure["where"] == "robot 2 speed limit on w_0 (platform turning rate)"
        assert failure["distance_to_target"][1] < 1e-3 < failure["distance_to_target"][0]
        assert failure["time"] == pytest.approx(2.114, abs=0.01)
        assert "robot 2 speed limit on w_0" in result.message and "min_step" in result.message
        assert f"robot 2 {failure['distance_to_target'][1]:.3g}" in result.message
        assert result.statistics["rejected_domain"] > 0


def test_limit_floor_variant_arrives_where_the_exact_form_collapses(solver_dir):
    shape_tuple, seed = CROSSING
    scenario = make_scenario(shape_tuple, seed, end_time=30.0)
    p = scenario.parameters.copy()
    p[parameter_layout(scenario.shape)["limit_floor"].slice()] = 0.01
    result = sim.simulate(dataclasses.replace(scenario, parameters=p), "c", solver_output=solver_dir)
    assert result.status == "arrived", result.message


def test_initial_state_outside_the_domain_is_reported(solver_dir):
    scenario = make_scenario(SMALL, seed=0)
    x0 = scenario.initial_state.copy()
    n = scenario.shape.n
    vmax = scenario.parameters[parameter_layout(scenario.shape)["vmax"].offset]
    x0[n + 3] = 1.01 * vmax                      # robot 1 faster than vmax
    for method in ("c", "scipy"):
        result = sim.simulate(dataclasses.replace(scenario, initial_state=x0), method, solver_output=solver_dir)
        assert result.status == "left_domain"
        assert "robot 1 speed limit on v (platform speed)" in result.message
        assert len(result.t) == 1


def test_a_robot_in_a_local_minimum_is_reported_as_stalled(solver_dir):
    scenario = stuck_scenario()
    result = sim.simulate(scenario, "c", solver_output=solver_dir)
    assert result.status == "stalled", result.message
    x = result.states[-1]
    assert 4.0 < x[0] < 10.0 - 1.5 and abs(x[1] - 5.0) < 1e-9
    assert result.failure["stalled"] == [1]
    assert "robot 1 stalled at (" in result.message
    assert f"{result.final_error[0]:.3g} from its target" in result.message
    assert "ellipse 1" in result.message and "local minimum" in result.message
    assert math.isnan(result.arrival_time[0])


def test_a_robot_swinging_back_past_its_target_is_not_called_stalled(solver_dir):
    """Robot 2 of this problem passes its target at t ~ 2.6, swings 0.33 away and comes back
    (underdamped); the same run continued arrives at t = 6.93.  Cut anywhere before that, the
    verdict must not be "stalled" (it was for end times 3.7 to 3.9: "no closer over the last 1
    time unit", while it was closing in at 0.24 per time unit)."""
    full = sim.simulate(make_scenario(SMALL, seed=0, end_time=40.0), "c", solver_output=solver_dir)
    assert full.status == "arrived" and 6.9 < full.account.final_time < 7.0
    verdicts, farthest = {}, {}
    for end in np.round(np.arange(1.0, 6.9, 0.1), 1):
        cut = sim.simulate(make_scenario(SMALL, seed=0, end_time=float(end)), "c", solver_output=solver_dir)
        verdicts[float(end)], farthest[float(end)] = cut.status, float(np.max(cut.final_error))
        if end in (3.7, 3.8, 3.9):
            assert "time limit t = " in cut.message and "reached while the robots were still moving" in cut.message
            assert "robot 2 (" in cut.message and "closing in again after its closest approach 0.0" in cut.message
    # never stalled; "settling" (issue 23, item 7) exactly where both robots have been inside their
    # 0.2 target disks at every cut of the last time unit (the cuts 0.1 apart: robot 2 swings through
    # its target at 2.6 and is back inside for good from 4.0), "time limit" before
    radius = float(np.max(make_scenario(SMALL, seed=0).target_radius))
    inside = {e: all(farthest[round(e - k / 10, 1)] < radius for k in range(11) if round(e - k / 10, 1) in farthest)
              and e > 1.0 for e in farthest}          # a run no longer than the window cannot tell
    expected = {e: "settling" if inside[e] else "end_time" for e in verdicts}
    assert verdicts == expected, {e: (v, expected[e]) for e, v in verdicts.items() if v != expected[e]}
    assert "settling" in verdicts.values() and verdicts[2.6] == "end_time"    # passing through is not settling
    # a robot at rest in a true local minimum is still stalled
    assert sim.simulate(stuck_scenario(), "c", solver_output=solver_dir).status == "stalled"


def test_max_steps_ends_the_run_with_a_report(solver_dir):
    scenario = make_scenario(SMALL, seed=0, max_steps=25)
    result = sim.simulate(scenario, "c", solver_output=solver_dir)
    assert result.status == "step_collapse"
    assert result.statistics["attempts"] == 25
    assert "max_steps = 25" in result.message


def test_bad_settings_are_one_clear_error(solver_dir):
    from mmgen.runtime.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="settings output_interval: expected a number > 0, got 0"):
        make_scenario(SMALL, seed=0, output_interval=0.0)
    scenario = make_scenario(SMALL, seed=0)
    with pytest.raises(sim.SimulationError, match="initial_state: expected"):
        sim.simulate(dataclasses.replace(scenario, initial_state=scenario.initial_state[:-1]), "c",
                     solver_output=solver_dir)
    with pytest.raises(sim.SimulationError, match="unknown scipy method 'RK99'"):
        sim.simulate(make_scenario(SMALL, seed=0), "scipy", scipy_method="RK99", solver_output=solver_dir)


# ------------------------------------------------------------------ C properties

def test_runs_are_deterministic_and_reentrant(solver_dir):
    """Two runs interleaved chunk by chunk give the results of two runs alone."""
    a, b = make_scenario(SMALL, seed=0), make_scenario(SMALL, seed=3)
    alone = [sim.simulate(s, "c", solver_output=solver_dir) for s in (a, b)]
    solver = load_solver(a.shape, solver_dir)
    integrators = [CIntegrator(solver, a.shape) for _ in range(2)]
    import threading

    results = [None, None]

    def go(k, scenario):
        results[k] = run_in_stretches(integrators[k], scenario, chunk_steps=3)

    threads = [threading.Thread(target=go, args=(k, s)) for k, s in enumerate((a, b))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for run, reference in zip(results, alone):
        np.testing.assert_array_equal(run.states, reference.states)
        np.testing.assert_array_equal(run.lyapunov, reference.lyapunov)


@pytest.mark.parametrize("shape_tuple", [(1, 1, 0, 0), (2, 2, 1, 1), (3, 3, 0, 2)])
def test_integrator_source_compiles_without_warnings(shape_tuple, tmp_path):
    from mmgen.build import find_compiler

    report = mmgen.generate(*shape_tuple, output=tmp_path, compile=False)
    prefix = report.config.prefix
    source = report.directory / f"{prefix}_integrator.c"
    proc = subprocess.run([find_compiler(), "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2",
                           "-c", str(source), "-o", str(tmp_path / "integrator.o")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


# ------------------------------------------------------------------ interruption and saving

class InterruptAfter:
    """A progress object that presses Ctrl-C at its n-th update."""

    def __init__(self, n):
        self.n, self.values = n, []

    def update(self, value):
        self.values.append(value)
        if len(self.values) == self.n:
            raise KeyboardInterrupt


@pytest.mark.parametrize("method", ["c", "scipy"])
def test_ctrl_c_keeps_the_run_so_far(method, solver_dir, tmp_path):
    scenario = make_scenario(SMALL, seed=0)
    result = sim.simulate(scenario, method, progress=InterruptAfter(3), solver_output=solver_dir, chunk_steps=20)
    assert result.status == "interrupted"
    assert 0 < result.t[-1] < 6.0
    assert "interrupted at t = " in result.message
    full = sim.simulate(scenario, method, solver_output=solver_dir)
    n = len(result.t) - 1                        # the last row is the state where it stopped
    np.testing.assert_array_equal(result.states[:n], full.states[:n])
    loaded = load_result(result.save_npz(tmp_path / "run.npz"))
    assert loaded.status == "interrupted" and len(loaded.t) == len(result.t)


# A Ctrl-C after the integrator's last step: delivered for real (signal.raise_signal runs the
# handler before it returns) at the points where the run is accounted, saved, reported.


def test_ctrl_c_while_the_run_is_accounted_keeps_the_whole_run(solver_dir, sigint_default, monkeypatch):
    """From Python: the KeyboardInterrupt used to escape simulate() here, losing the finished run."""
    scenario = make_scenario(SMALL, seed=0, end_time=3.0)
    full = sim.simulate(scenario, "c", solver_output=solver_dir)
    ctrl_c_before(monkeypatch, sim, "build_result")
    try:
        result = sim.simulate(scenario, "c", solver_output=solver_dir)
    except KeyboardInterrupt:
        pytest.fail("the Ctrl-C escaped simulate(): the finished run is lost")
    assert result.status == "interrupted" and result.account.status == "interrupted"
    assert result.statistics["ended_as"] == full.status
    assert result.message.startswith("interrupted as the run ended") and full.message in result.message
    np.testing.assert_array_equal(result.t, full.t)
    np.testing.assert_array_equal(result.states, full.states)
    assert result.account.final_time == full.account.final_time


# ------------------------------------------------------------------ exact accounting


@pytest.mark.parametrize("shape_tuple,seed", [(SMALL, 0), ((3, 2, 2, 2), 1), ((2, 3, 2, 1), 5)])
def test_reported_extrema_are_those_of_a_brute_force_evaluation_of_the_solution(shape_tuple, seed, solver_dir,
                                                                                make_solver):
    scenario = make_scenario(shape_tuple, seed, end_time=12.0)
    result = sim.simulate(scenario, "c", solver_output=solver_dir)
    fine = sim.simulate(dataclasses.replace(scenario, settings=dataclasses.replace(
        scenario.settings, output_interval=1e-3)), "c", solver_output=solver_dir)
    # the output interval decides what is saved, never what is reported
    for name in RunAccountArrays:
        np.testing.assert_array_equal(getattr(result.account, name), getattr(fine.account, name))
    # the saved solution is the grid samples' solution too
    np.testing.assert_allclose(fine.solution()(fine.t), fine.states, rtol=0, atol=1e-13)
    assert_account_matches(result.account, account_by_brute_force(result, make_solver(*shape_tuple)))
    # what the 0.1 samples say is not what the run did (the reason for the account)
    assert any(np.min(result.clearance[f]) - e.value > 1e-3 * abs(e.value)
               for f, e in result.account.family_minimum().items())


def test_scipy_path_keeps_the_same_account(small, solver_dir):
    scenario, c_run = small
    scipy_run = sim.simulate(scenario, "scipy", solver_output=solver_dir)
    for family, e in c_run.account.family_minimum().items():
        other = scipy_run.account.family_minimum()[family]
        assert other.index == e.index and other.value == pytest.approx(e.value, rel=2e-3)
        assert other.time == pytest.approx(e.time, abs=0.05)      # flat minima: the time is loose
    np.testing.assert_allclose(scipy_run.account.control_peak, c_run.account.control_peak, rtol=5e-3, atol=1e-6)


def arrived_at(scenario, x, i):
    """The arrival test of robot i, from the scenario alone."""
    p = model.ParameterView(scenario.shape, list(scenario.parameters))
    rs, n = scenario.shape.robot_state_size, scenario.shape.n
    inside = math.hypot(x[i * rs] - p.target(i)[0], x[i * rs + 1] - p.target(i)[1]) < scenario.target_radius[i]
    return inside and bool(np.all(np.abs(x[i * rs + n + 3:(i + 1) * rs]) < scenario.settings.arrival_speed))


# arrival_speed 0.02: the speeds fall below it last, so they decide the arrival time; 1e3: the speeds
# always pass (above every limit), so entering the target disk decides it alone
@pytest.mark.parametrize("arrival_speed", [0.02, 1e3])
@pytest.mark.parametrize("method", ["c", "scipy"])
def test_arrival_times_agree_with_a_bisection_on_a_tight_reference(method, arrival_speed, solver_dir, make_solver):
    scenario = make_scenario(SMALL, seed=0, rtol=1e-11, atol=1e-13, arrival_speed=arrival_speed)
    result = sim.simulate(scenario, method, solver_output=solver_dir)
    assert result.status == "arrived"
    solver = make_solver(*SMALL)
    reference = solve_ivp(lambda t, x: solver.rhs(x, scenario.parameters), (0.0, result.t[-1]),
                          scenario.initial_state, method="DOP853", rtol=1e-13, atol=1e-14, dense_output=True).sol
    for i in range(scenario.shape.N):
        reported = result.arrival_time[i]
        lo, hi = reported - 0.05, reported + 0.05
        assert not arrived_at(scenario, reference(lo), i) and arrived_at(scenario, reference(hi), i)
        while hi - lo > 1e-10:
            middle = 0.5 * (lo + hi)
            lo, hi = (lo, middle) if arrived_at(scenario, reference(middle), i) else (middle, hi)
        assert abs(hi - reported) < 1e-6, (i, hi, reported)
        # and it is not a grid time: the 0.1 samples would say a multiple of 0.1
        assert abs(reported / 0.1 - round(reported / 0.1)) > 1e-3


def test_output_chunks_and_row_growth_do_not_change_the_run(small, solver_dir, monkeypatch):
    from mmgen.runtime.run import c_stretch as c_integrator

    scenario, reference = small
    monkeypatch.setattr(c_integrator, "INITIAL_ROWS", 3)       # drained and grown many times
    run = sim.simulate(scenario, "c", solver_output=solver_dir, chunk_steps=7)
    np.testing.assert_array_equal(run.t, reference.t)
    np.testing.assert_array_equal(run.states, reference.states)
    np.testing.assert_array_equal(run.steps["x"], reference.steps["x"])
    for name in RunAccountArrays:
        np.testing.assert_array_equal(getattr(run.account, name), getattr(reference.account, name))
    # a far end time allocates nothing up front: the run stops at arrival with what it recorded
    far = sim.simulate(dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings, end_time=1e5)),
                       "c", solver_output=solver_dir)
    assert far.status == "arrived" and len(far.t) == len(reference.t)


def misbehaving_library(integrator, fault, after=2):
    """integrator._integrate that works for ``after`` calls, then keeps breaking its contract:
    "room": NEED_ROOM for one row while the buffers have more; "stall": RUNNING without a step attempt.
    A driver without a watchdog would call it forever: past 1000 calls the test fails instead."""
    real, calls = integrator._integrate, []
    need_room, running = integrator.code["need_room"], integrator.code["running"]

    def integrate(settings, status, x, p, budget, samples, steps, extrema, work):
        calls.append(1)
        assert len(calls) < 1000, "the driver kept calling a library that made no progress"
        if len(calls) <= after:
            return real(settings, status, x, p, budget, samples, steps, extrema, work)
        status._obj.samples_needed, status._obj.steps_needed = 1, 1
        status._obj.code = need_room if fault == "room" else running
        return status._obj.code

    integrator._integrate = integrate
    return calls


@pytest.mark.parametrize("fault, message", [
    ("room", r"internal error in .*: the integrator asked for room \(NEED_ROOM: 1 sample rows, 1 step rows\) "
             r"with \d+ free sample rows( and \d+ free step rows)? at t = .*; calling it again would loop forever"),
    ("stall", r"internal error in .*: the integrator returned RUNNING without a step attempt at t = .*; "
              r"calling it again would loop forever")])
@pytest.mark.parametrize("account", [True, False])
def test_a_library_that_makes_no_progress_is_an_internal_error_not_an_endless_loop(small, solver_dir, fault,
                                                                                   message, account):
    from mmgen.runtime.run.c_stretch import IntegratorFault

    scenario, _ = small
    integrator = CIntegrator(load_solver(scenario.shape, solver_dir), scenario.shape)
    calls = misbehaving_library(integrator, fault)
    with pytest.raises(IntegratorFault, match=message):
        run_in_stretches(integrator, scenario, chunk_steps=5, account=account)
    assert len(calls) == 3                 # the first call that made no progress


def test_need_room_that_the_buffers_lack_is_drained_and_the_run_goes_on(small, solver_dir):
    """The watchdog's other side: a library that asks for more rows than the buffers have free
    (here: as many as they hold, after real progress) is served, not stopped."""
    scenario, reference = small
    integrator = CIntegrator(load_solver(scenario.shape, solver_dir), scenario.shape)
    real, asked = integrator._integrate, []

    def integrate(settings, status, x, p, budget, samples, steps, extrema, work):
        code = real(settings, status, x, p, budget, samples, steps, extrema, work)
        if code == integrator.code["running"] and not asked:
            # ask once for a full buffer: a legitimate request (the room is not there yet)
            asked.append(samples._obj.capacity)
            status._obj.samples_needed = samples._obj.capacity - samples._obj.count + 1
            status._obj.steps_needed = 2
            status._obj.code = integrator.code["need_room"]
            return status._obj.code
        return code

    integrator._integrate = integrate
    run = run_in_stretches(integrator, scenario, chunk_steps=5)
    assert asked and run.outcome == "arrived"
    np.testing.assert_array_equal(run.states, reference.states)


def test_a_run_cut_by_the_end_time_says_time_limit(solver_dir, tmp_path):
    proc = run_mmgen("simulate", "--end-time", "12", "--output", tmp_path / "cut.npz", "--solver-dir", solver_dir,
                     cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "status: time limit: time limit t = 12 reached while the robots still made progress" in proc.stdout
    assert "stalled" not in proc.stdout
    assert load_result(tmp_path / "cut.npz").account.status == "end_time"


def test_scipy_counts_its_own_rejected_steps(small, solver_dir, monkeypatch):
    from scipy.integrate._ivp import rk

    scenario, _ = small
    attempts = []
    original = rk.rk_step
    monkeypatch.setattr(rk, "rk_step", lambda *args: attempts.append(1) or original(*args))
    run = sim.simulate(scenario, "scipy", solver_output=solver_dir)
    stats = run.statistics
    # every rk_step call is one attempt: accepted, rejected by scipy's error control, or by our rules
    assert stats["accepted"] + stats["rejected"] == len(attempts)
    assert stats["rejected_error"] > 0 and stats["rejected"] == (
        stats["rejected_error"] + stats["rejected_domain"] + stats["rejected_lyapunov"])
    assert f"{stats['rejected']} rejected ({stats['rejected_error']} error" in run.summary()


def test_the_scipy_path_uses_the_header_constants(tmp_path):
    import re

    from mmgen.runtime.run import integration, scipy_stretch

    report = mmgen.generate(1, 1, output=tmp_path, compile=False)
    header = (report.directory / f"{report.config.prefix}_integrator.h").read_text()
    for name in ("EXTREMA_DEPTH", "EXTREMA_GAIN", "EXTREMA_EVALUATIONS", "EXTREMA_TOLERANCE", "EXTREMA_BRACKET",
                 "EXTREMA_SHALLOW",
                 "RATE_STEP", "ARRIVAL_TOLERANCE"):
        value = re.search(rf"#define \w+_{name} (\S+)", header).group(1)
        # the value where the scipy path reads it: its stepping module, or the dip search it shares
        reader = scipy_stretch if hasattr(scipy_stretch, name) else integration
        assert float(value) == getattr(reader, name), name
