"""Detours ([run] detours, mmgen.runtime.run.detours): a robot at rest against a rod goes round it.

The stalling layout is the random (1, 1, 1, 2) layout of test_tuning, built with
the paper's L (defaults=PAPER_L: no floor, no detours unless a test sets them):
with its own weights the robot rests against rod 1, 4.6 from its target (asserted in the
fixture, so these tests cannot pass on a run that never stalled).  The
waypoint, the rest rule and the switch times are checked against the step rows
and the layout's numbers, computed here from the rule in the module docstring.
"""
from __future__ import annotations

import json
import math
import textwrap
from types import SimpleNamespace

import numpy as np
import pytest

from mmgen.layout import AVOIDANCE_FAMILIES, parameter_layout
from mmgen.shape import Shape
from mmgen.runtime.scenario.random import random_scenario
from mmgen.runtime.run.restarts import EarlierStretches
from mmgen.runtime.campaign import Store, campaign_from_toml, run_campaign
from mmgen.runtime.run.detours import DETOUR_REST, REST_SPEED, WAYPOINT_REACHED, DetourPlanner
from mmgen.runtime.run.integration import SimulationError
from mmgen.runtime.scenario import PAPER_L, RunSettings, ScenarioError
from mmgen.runtime.run.simulate import simulate
from mmgen.runtime.solvers import load_solver
from mmgen.runtime.scenario.toml_format import scenario_from_toml, scenario_to_toml

from support import field_values

SHAPE, SEED = Shape(1, 1, 1, 2), 2


@pytest.fixture(scope="module")
def runs(solver_dir):
    scenario = random_scenario(SHAPE, SEED, defaults=PAPER_L)
    without = simulate(scenario, solver_output=solver_dir)
    assert without.status == "stalled" and "against rod 1" in without.message, without.message
    with_detours = simulate(scenario.with_settings(detours=1), solver_output=solver_dir)
    return scenario, without, with_detours


def _admissible(scenario, w, length) -> bool:
    """The waypoint rule: inside the workspace by the robot's length, clear of rods and ellipses by half."""
    eta = field_values(scenario, "eta")
    if not (length <= w[0] <= eta[0] - length and length <= w[1] <= eta[1] - length):
        return False
    for a1, b1, a2, b2 in field_values(scenario, "rod").reshape(-1, 4):
        # distance to the segment, sampled finely (an oracle, not the closed form)
        s = np.linspace(0.0, 1.0, 20001)[:, None]
        points = np.array([a1, b1]) + s * np.array([a2 - a1, b2 - b1])
        if np.min(np.linalg.norm(points - w, axis=1)) < 0.5 * length - 1e-4:
            return False
    for o1, o2, A, B, psi in field_values(scenario, "ellipse").reshape(-1, 5):
        local = np.array([[math.cos(psi), math.sin(psi)], [-math.sin(psi), math.cos(psi)]]) @ (w - [o1, o2])
        if (local[0] / (A + 0.5 * length)) ** 2 + (local[1] / (B + 0.5 * length)) ** 2 <= 1.0:
            return False
    return True


def _switches(steps):
    """Times at which the step rows hold two rows (a start of the integrator inside the run)."""
    t = np.asarray(steps["t"])
    return sorted(set(t[1:][np.diff(t) == 0.0]))


def test_a_robot_at_rest_against_a_rod_goes_round_it_and_arrives(runs):
    scenario, without, result = runs
    assert result.status == "arrived", result.message
    assert np.isfinite(result.account.arrival_time[0])
    (record,) = result.statistics["detours"]
    assert record.robot == 1 and record.obstacle == "rod 1" and record.how == "reached the waypoint"
    assert record.held_by == "robot 1 link 1 (gripper) against rod 1"
    assert result.statistics["stretches"] == 3
    assert f"detours: robot 1 round rod 1 by ({record.waypoint[0]:.3f}, {record.waypoint[1]:.3f})" \
        in result.message
    # the waypoint from the rule: beyond an end of rod 1, along it, by the robot's length, on the
    # shorter way from where the end-effector was to the target
    a, b = field_values(scenario, "rod").reshape(-1, 4)[0].reshape(2, 2)
    length = float(field_values(scenario, "link_length").sum())
    target = field_values(scenario, "target")
    k = int(np.searchsorted(result.steps["t"], record.time))
    where = result.steps["x"][k, :2]
    ways = []
    for end, other in ((a, b), (b, a)):
        w = end + length * (end - other) / np.linalg.norm(end - other)
        ways.append((np.linalg.norm(where - end) + np.linalg.norm(end - target), w))
    ways.sort(key=lambda o: o[0])
    expected = next(w for _, w in ways if _admissible(scenario, w, length))
    assert np.allclose(record.waypoint, expected, rtol=0, atol=1e-12)
    if not _admissible(scenario, ways[0][1], length):
        assert np.allclose(expected, ways[1][1])                # the shorter way's waypoint did not fit
    # the switches are the record's times, and the rows hold the state twice there
    assert _switches(result.steps) == [record.time, record.ended]
    # it went back to its target when the end-effector came within WAYPOINT_REACHED lengths
    k = int(np.searchsorted(result.steps["t"], record.ended))
    assert np.linalg.norm(result.steps["x"][k, :2] - expected) <= WAYPOINT_REACHED * length


def test_the_detour_starts_after_the_rest_rule_holds_and_not_before(runs):
    scenario, without, result = runs
    (record,) = result.statistics["detours"]
    view = scenario.view().robot(record.robot - 1)           # the resting robot's own limits
    n = SHAPE.n
    limits = REST_SPEED * np.array([view.vmax, view.vmax * math.tan(view.phi_max) / view.link_length[0],
                                    *view.wmax])
    t, x = without.steps["t"], without.steps["x"]
    window = (t >= record.time - DETOUR_REST) & (t <= record.time)
    assert np.all(np.abs(x[window, n + 3:]) < limits)          # at rest over the whole window
    # before the first switch the run is the paper's closed loop, step for step
    before = result.steps["t"] < record.time
    assert np.array_equal(result.steps["x"][before], without.steps["x"][:before.sum()])
    assert np.array_equal(result.steps["t"][before], without.steps["t"][:before.sum()])


def test_each_stretch_keeps_l_from_rising_and_the_account_covers_every_stretch(runs, solver_dir):
    scenario, without, result = runs
    (record,) = result.statistics["detours"]
    steps = result.steps
    t, L, scale = steps["t"], steps["lyapunov"], steps["lyapunov_scale"]
    # along each stretch L (of the targets in force) does not rise beyond round-off
    cuts = [0] + [int(np.searchsorted(t, s, side="right")) - 1 for s in _switches(steps)] + [len(t)]
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        rise = np.diff(L[lo:hi]) / np.maximum(scale[lo:hi][1:], scale[lo:hi][:-1])
        assert rise.max() <= result.statistics["lyapunov_rtol"]
    # on the detour, the rows' L is L with the waypoint as the target
    k = int(np.searchsorted(t, record.time, side="right"))
    p = np.array(scenario.parameters, float)
    f = parameter_layout(SHAPE)["target"]
    p[f.offset:f.offset + 2] = record.waypoint
    solver = load_solver(SHAPE, solver_dir)
    assert float(np.ravel(solver.evaluate(steps["x"][k], p)["lyapunov"])[0]) == pytest.approx(L[k], rel=1e-13)
    # the account: L at the very start, minima no larger than any row of any stretch
    account = result.account
    assert account.lyapunov_start == without.account.lyapunov_start
    for c, family in enumerate(AVOIDANCE_FAMILIES):
        if np.isfinite(steps["clearance"][:, c]).any():
            assert account.clearance_minimum[:, c].min() <= steps["clearance"][:, c].min()
            assert account.clearance_minimum[:, c].min() >= steps["clearance"][:, c].min() - 1e-3
    assert account.steps_accepted == result.statistics["accepted"]
    assert account.steps_accepted > without.account.steps_accepted * (record.time / without.account.final_time)


def test_detours_zero_is_the_paper_closed_loop(runs, solver_dir):
    scenario, without, _ = runs
    again = simulate(scenario.with_settings(detours=0), solver_output=solver_dir)
    assert "detours" not in again.statistics and "detours" not in again.message
    assert np.array_equal(again.steps["x"], without.steps["x"])


def test_a_detour_is_refused_when_no_waypoint_fits_and_not_asked_again(solver_dir):
    scenario = random_scenario(SHAPE, SEED, defaults=PAPER_L).with_settings(detours=3)
    solver = load_solver(SHAPE, solver_dir)
    planner = DetourPlanner(SHAPE, scenario, solver, 3)
    planner.rods[:] = [[-50.0, -50.0, -49.0, -49.0]] * len(planner.rods)   # waypoints beyond the rods: outside
    x = np.array(scenario.initial_state, float)
    p = np.array(scenario.parameters, float)
    assert not planner.after_chunk(0.0, x, p)                           # at rest from t = 0
    assert not planner.after_chunk(DETOUR_REST - 1e-9, x, p)            # not long enough
    # what pushes hardest at the start is a rod or an ellipse of this layout, with no admissible waypoint
    planner.ellipses[:, :2] = -100.0                                   # waypoints beside the ellipse: outside
    assert not planner.after_chunk(DETOUR_REST, x, p)
    (record,) = planner.records
    assert record.waypoint is None and record.how.startswith("no detour: ")
    assert np.array_equal(p, scenario.parameters)
    assert not planner.after_chunk(DETOUR_REST + 10.0, x, p) and len(planner.records) == 1   # same rest


def test_at_most_k_detours_per_robot(solver_dir):
    scenario = random_scenario(SHAPE, SEED, defaults=PAPER_L)
    solver = load_solver(SHAPE, solver_dir)
    planner = DetourPlanner(SHAPE, scenario, solver, 1)
    x = np.array(scenario.initial_state, float)
    p = np.array(scenario.parameters, float)
    t = 0.0
    planner.after_chunk(t, x, p)
    taken = planner.after_chunk(t + DETOUR_REST, x, p)
    if not taken:
        pytest.skip(f"no waypoint fits this layout's start: {planner.records}")
    assert not np.array_equal(p, scenario.parameters)                 # the target in p is the waypoint
    assert planner.after_chunk(t + DETOUR_REST + 0.1, x, p) is False   # resting anew, too soon
    assert planner.after_chunk(t + 2 * DETOUR_REST + 0.2, x, p)        # rested on the way: back
    assert planner.records[0].how == "rested on the way"
    assert np.array_equal(p, scenario.parameters)
    planner.after_chunk(t + 3 * DETOUR_REST, x, p)
    assert not planner.after_chunk(t + 5 * DETOUR_REST, x, p) and len(planner.records) == 1


def test_an_arrival_carried_across_a_start_keeps_its_time():
    shape = Shape(2, 1, 0, 0)
    stretches = EarlierStretches(shape)
    size = 1
    value, time, index = np.zeros(size), np.zeros(size), np.zeros(size, dtype=np.int64)
    # stretch 1 (0 to 10): robot 1 arrived at 3, robot 2 on a waypoint, arrived there
    first = SimpleNamespace(t0=0.0, t=10.0, arrived=[1, 1], arrival_time=[3.0, 9.0], lyapunov_start=5.0,
                            largest_rise=-1.0, accepted=1, **{n: 1 for n in ("rejected", "rejected_error",
                            "rejected_domain", "rejected_lyapunov", "evaluations", "located_evaluations",
                            "searches", "attempts")})
    stretches.add(first, np.array([False, True]), value, time, index)
    # the last stretch (from 10): both arrived since its start
    last = SimpleNamespace(t0=10.0, t=20.0, arrived=[1, 1], arrival_time=[10.0, 10.0])
    stretches.merge_into(last, np.array([False, False]), value, time, index)
    assert last.arrival_time == [3.0, 10.0]       # robot 1 since 3; robot 2 arrived at its target at 10
    # a robot on a waypoint in the last stretch has not arrived
    last = SimpleNamespace(t0=10.0, t=20.0, arrived=[1, 1], arrival_time=[10.0, 12.0])
    assert stretches.merge_into(last, np.array([False, True]), value, time, index)
    assert last.arrived == [1, 0]


def test_detours_setting_is_checked_and_read(tmp_path):
    assert RunSettings().detours == 0 and RunSettings(detours=2).detours == 2
    for bad, kind in ((-1, "the number -1"), (1.5, "the number 1.5"), (True, "a boolean (true)")):
        with pytest.raises(ScenarioError) as caught:
            RunSettings(detours=bad)
        assert str(caught.value) == f"settings detours: expected an integer >= 0, got {kind}"
    scenario = random_scenario(SHAPE, SEED, defaults=PAPER_L).with_settings(detours=2)
    text = scenario_to_toml(scenario)
    assert "detours = 2" in text
    assert scenario_from_toml(text).settings.detours == 2
    with pytest.raises(ScenarioError, match=r"\[run\] detours: expected an integer >= 0, got the number -2"):
        scenario_from_toml(text.replace("detours = 2", "detours = -2"))


def test_the_scipy_path_refuses_detours_in_words(solver_dir):
    scenario = random_scenario(SHAPE, SEED, defaults=PAPER_L).with_settings(detours=1)
    with pytest.raises(SimulationError, match=r"\[run\] detours = 1: detours are taken by the C integrator only"):
        simulate(scenario, "scipy", solver_output=solver_dir)


def test_a_campaign_varies_detours_and_its_rows_count_them(tmp_path, solver_dir):
    spec = campaign_from_toml(textwrap.dedent(f"""\
        name = "detours"
        seed = 0
        [base]
        random = {{ robots = {SHAPE.N}, links = {SHAPE.n}, ellipses = {SHAPE.q}, rods = {SHAPE.z} }}
        [vary]
        seed = [{SEED}]
        detours = [0, 1]
        """))
    rows = sorted(run_campaign(spec.runs(), Store(tmp_path / "s"), solver_output=solver_dir).rows(),
                  key=lambda r: r["detours"])
    assert [(r["detours"], r["detours_taken"], r["status"], r["success"]) for r in rows] == [
        (0, 0, "stalled", False), (1, 1, "arrived", True)]
    with pytest.raises(Exception, match=r"expected an integer >= 0"):
        campaign_from_toml('name = "x"\n[base]\nrandom = { robots = 1, links = 1 }\n[vary]\ndetours = [-1]\n')


def test_the_command_line_takes_detours_as_a_user_runs_it(tmp_path, solver_dir):
    from support import run_mmgen

    path = tmp_path / "stalls.toml"
    path.write_text(scenario_to_toml(random_scenario(SHAPE, SEED, defaults=PAPER_L)))
    stalled = run_mmgen("simulate", path, "--solver-dir", solver_dir, cwd=tmp_path)
    assert stalled.returncode == 1 and "status: stalled" in stalled.stdout, stalled.stdout + stalled.stderr
    home = run_mmgen("simulate", path, "--detours", "1", "--solver-dir", solver_dir, cwd=tmp_path)
    assert home.returncode == 0, home.stdout + home.stderr
    assert "status: arrived" in home.stdout and "detours: robot 1 round rod 1 by (" in home.stdout
    bad = run_mmgen("simulate", path, "--detours", "-1", "--solver-dir", solver_dir, cwd=tmp_path)
    assert bad.returncode == 2 and "argument --detours: expected an integer >= 0, got -1" in bad.stderr
    assert "Traceback" not in bad.stderr
    scipy = run_mmgen("simulate", path, "--detours", "1", "--method", "scipy", "--solver-dir", solver_dir,
                      cwd=tmp_path)
    assert scipy.returncode == 2 and "detours are taken by the C integrator only" in scipy.stderr
    assert "Traceback" not in scipy.stderr


def test_the_summary_says_l_is_non_increasing_per_stretch_not_over_the_run(runs):
    _, without, result = runs
    assert "L non-increasing along each of the 3 stretches between target changes" in result.summary()
    assert "L non-increasing: yes" in without.summary()


def test_a_jump_of_l_at_a_target_change_is_not_a_rise(runs):
    _, _, result = runs
    (record,) = result.statistics["detours"]
    assert list(result.target_changes()) == [record.time, record.ended]
    # L of the waypoint target is larger at the switch back: the samples jump up there ...
    t, L = np.asarray(result.t), np.asarray(result.lyapunov)
    k = int(np.searchsorted(t, record.ended, side="right")) - 1   # the start sample of the next stretch
    assert t[k - 1] == t[k] and L[k] > 10 * L[k - 1]                 # after the end sample of the detour
    # ... and that is not L rising along a stretch
    assert result.lyapunov_rise()[0] <= 1.0


def test_max_steps_holds_over_every_stretch(runs, solver_dir):
    """max_steps caps the step attempts of the whole run, not of each stretch: a stretch that used
    the last attempt at the chunk where a detour ends must not be followed by a start with one
    more (seen: max_steps = 600, 601 attempts)."""
    scenario, _, result = runs
    (record,) = result.statistics["detours"]
    capped = simulate(scenario.with_settings(detours=1, max_steps=600), solver_output=solver_dir)
    assert capped.statistics["attempts"] <= 600, capped.statistics
    assert capped.status == "step_collapse" and "max_steps = 600" in capped.message
    # the cap was hit where the detour would have ended (the case above): the robot is still on it
    assert capped.account.final_time == record.ended
    (capped_record,) = capped.statistics["detours"]
    assert capped_record.ended is None and "still on it" in capped.message


def test_a_run_that_ends_on_a_detour_reports_no_target_change_at_its_end(runs, solver_dir):
    """end_time while a robot is on a detour: no start follows, so its end is no target change
    (target_changes() would hide a rise of L over the last samples, the L figure mark one)."""
    scenario, _, result = runs
    (record,) = result.statistics["detours"]
    end = 0.5 * (record.time + record.ended)
    cut = simulate(scenario.with_settings(detours=1, end_time=end), solver_output=solver_dir)
    assert cut.status != "arrived" and not np.isfinite(cut.account.arrival_time[0])
    (cut_record,) = cut.statistics["detours"]
    assert cut_record.time == record.time and cut_record.ended is None
    assert list(cut.target_changes()) == [record.time]
    assert cut.statistics["stretches"] == 2
    assert "still on it when the run ended (end_time)" in cut.message


def test_the_samples_stay_on_the_grid_after_a_start(runs):
    """docs/simulation.md's grid k * output_interval holds over every stretch: a start at a target change
    adds its start sample at the switch time, and the samples after it are on the grid again (they
    were at switch time + k * output_interval)."""
    scenario, without, result = runs
    dt = scenario.settings.output_interval
    t = np.asarray(result.t, float)
    changes = set(result.target_changes())
    off = [s for s in t[:-1] if abs(s - round(s / dt) * dt) > 1e-9 and s not in changes]
    assert off == [], off[:5]
    # every grid point of the run is a sample, once
    grid = np.round(t[np.isin(t, list(changes), invert=True)][:-1] / dt).astype(int)
    assert np.array_equal(grid, np.arange(grid.size))
    # before the first change the samples are those of the run without detours
    first = min(changes)
    assert np.array_equal(t[t < first], np.asarray(without.t)[np.asarray(without.t) < first])


def test_an_integer_setting_beyond_64_bits_is_refused_in_one_line(tmp_path):
    """TOML integers are 64-bit: a larger detours or max_steps was taken (max_steps then wrapped in
    the C integrator's long), and a campaign varying one died with pyarrow's OverflowError."""
    huge = 2 ** 63
    for name in ("detours", "max_steps"):
        with pytest.raises(ScenarioError, match=rf"settings {name}: expected an integer >= \d and < 2\*\*63"):
            RunSettings(**{name: huge})
        assert getattr(RunSettings(**{name: huge - 1}), name) == huge - 1
    text = scenario_to_toml(random_scenario(SHAPE, SEED, defaults=PAPER_L)).replace("detours = 0", f"detours = {10 ** 20}")
    with pytest.raises(ScenarioError, match=r"\[run\] detours: expected an integer >= 0 and < 2\*\*63"):
        scenario_from_toml(text)
    for where in (f"[vary]\ndetours = [1, {10 ** 20}]\n", f"[vary]\nmax_steps = [{10 ** 20}]\n",
                  f"[run]\ndetours = {10 ** 20}\n"):
        with pytest.raises(Exception, match=r"< 2\*\*63"):
            campaign_from_toml('name = "x"\n[base]\nrandom = { robots = 1, links = 1 }\n' + where)


def test_the_samples_hold_both_values_at_a_target_change(runs):
    """docs/detours.md: at a start L and the controls jump, and the samples and step rows hold both
    values at that time (the samples held only the new stretch's start)."""
    _, _, result = runs
    t, L = np.asarray(result.t), np.asarray(result.lyapunov)
    steps = result.steps
    for when in result.target_changes():
        rows = np.flatnonzero(t == when)
        step_rows = np.flatnonzero(steps["t"] == when)
        assert rows.size == 2 and step_rows.size == 2, (when, rows, step_rows)
        assert np.array_equal(L[rows], steps["lyapunov"][step_rows])
        assert np.array_equal(np.asarray(result.states)[rows], steps["x"][step_rows])
        assert np.array_equal(np.asarray(result.controls)[rows], steps["controls"][step_rows])


def test_the_l_figure_keeps_both_values_at_a_target_change_and_sees_no_rise(runs):
    """plots.timeline merges samples and step rows, one row per time: at a target change it must
    keep the detour's end and the next start, else the jump of L reads as a rise along a stretch
    (the figure said 'L rose at some samples, max +458')."""
    from mmgen.runtime.plots import timeline
    from mmgen.runtime.result import across_changes

    _, _, result = runs
    line = timeline(result)
    steps = result.steps
    changes = result.target_changes()
    for when in changes:
        rows = np.flatnonzero(line.t == when)
        assert np.array_equal(line.lyapunov[rows], steps["lyapunov"][steps["t"] == when])
    L = line.lyapunov
    rising = (np.diff(L) > 1e-9 * np.maximum(np.abs(L[:-1]), 1e-300)) & ~across_changes(line.t, changes)
    assert not rising.any(), line.t[1:][rising]


@pytest.mark.parametrize("settings", [dict(output_interval=0.01), dict(output_interval=1.0), dict(end_time=90.0)])
def test_the_detours_do_not_depend_on_the_output_grid(runs, solver_dir, settings):
    """The rest rule is checked every CHUNK_STEPS step attempts of a stretch, not whenever a call
    into C returns: a call also returns when the sample buffer is full, which depends on
    output_interval and end_time (seen: output_interval = 0.01 filled it before every 200th
    attempt, so the rule was never checked and the run stalled with no detour)."""
    scenario, _, result = runs
    again = simulate(scenario.with_settings(detours=1, **settings), solver_output=solver_dir)
    assert again.status == "arrived", again.message
    assert again.statistics["detours"] == result.statistics["detours"]
    assert np.array_equal(again.steps["t"], result.steps["t"])
    assert np.array_equal(again.steps["x"], result.steps["x"])


# ------------------------------------------------------------ the planner's rules, one at a time

def _planner(scenario, solver_dir, limit=1):
    return DetourPlanner(scenario.shape, scenario, load_solver(scenario.shape, solver_dir), limit)


def _rest_limits(scenario):
    """REST_SPEED of each speed limit, from the paper's constraints: vmax, vmax / rho_min with
    rho_min = l_0 / tan(phi_max), wmax_m."""
    view = scenario.view().robot(0)         # every robot of these scenarios has the same limits
    rho_min = view.link_length[0] / math.tan(view.phi_max)
    return REST_SPEED * np.array([view.vmax, view.vmax / rho_min, *view.wmax])


def test_pushing_hardest_is_the_largest_weight_over_value():
    from mmgen.layout import avoidance_layout
    from mmgen.runtime.result.terms import pushing_hardest

    scenario = random_scenario(SHAPE, SEED, defaults=PAPER_L)
    p = np.array(scenario.parameters, float)
    rods = avoidance_layout(SHAPE)["rod"]
    sigma = parameter_layout(SHAPE)["sigma"]
    values = np.full(avoidance_layout(SHAPE).size, 1e6)
    # rod entries (robot 1, body 0, rod 1) and (robot 1, body 1, rod 2): weight / value 2 and 3
    a, b = rods.offset + 0, rods.offset + SHAPE.z + 1
    values[a], values[b] = 0.5, 0.1
    p[sigma.offset:sigma.offset + sigma.size] = 1.0
    p[sigma.offset + SHAPE.z + 1] = 0.3
    assert pushing_hardest(SHAPE, values, p, 0) == b
    values[b] = 0.2                                   # 1.5 < 2 now
    assert pushing_hardest(SHAPE, values, p, 0) == a
    values[b] = -1.0                                   # a value outside the domain pushes no way
    assert pushing_hardest(SHAPE, values, p, 0) == a
    assert pushing_hardest(SHAPE, values, np.where(np.arange(p.size) >= 0, 0.0, p), 0) == -1


@pytest.mark.parametrize("component", range(SHAPE.n + 2))
def test_a_robot_rests_only_with_every_speed_below_its_limit_share(component, solver_dir):
    # l_0 = 1.6, not 1, so that rho_min = l_0 / tan(phi_max) is told from l_0 tan(phi_max)
    scenario = random_scenario(SHAPE, SEED, defaults=PAPER_L).with_parameters(link_length=[1.6, 0.5])
    limits = _rest_limits(scenario)
    for factor, rests in ((0.99, True), (1.01, False)):
        planner = _planner(scenario, solver_dir)
        x = np.array(scenario.initial_state, float)
        x[SHAPE.n + 3 + component] = factor * limits[component]
        p = np.array(scenario.parameters, float)
        planner.after_chunk(0.0, x, p)
        planner.after_chunk(DETOUR_REST, x, p)
        assert (len(planner.records) == 1) is rests, (factor, planner.records)


def test_a_slow_robot_still_closing_in_gets_no_detour(solver_dir):
    scenario = random_scenario(SHAPE, SEED, defaults=PAPER_L)
    target = field_values(scenario, "target")
    radius = float(scenario.target_radius[0])
    planner = _planner(scenario, solver_dir)
    x = np.array(scenario.initial_state, float)
    x[SHAPE.n + 3:] = 0.0
    p = np.array(scenario.parameters, float)

    def moved(fraction_of_the_way):
        """x with the end-effector that fraction of the distance left (outside the disk) closer."""
        y = x.copy()
        towards = target - y[:2]
        d = np.linalg.norm(towards)
        y[:2] += fraction_of_the_way * (d - radius) * towards / d
        return y

    start = 100.0                                   # rest windows measured from when they begin
    planner.after_chunk(start, x, p)
    planner.after_chunk(start + DETOUR_REST - 0.01, x, p)
    assert not planner.records
    x = moved(0.02)                                  # 2% closer over the window: still closing in
    planner.after_chunk(start + DETOUR_REST, x, p)
    assert not planner.records and planner.resting_since[0] == start + DETOUR_REST
    x = moved(0.005)                                 # 0.5%: at rest
    planner.after_chunk(start + 2 * DETOUR_REST, x, p)
    assert len(planner.records) == 1 and planner.records[0].time == start + 2 * DETOUR_REST


def test_nothing_pushing_gets_no_detour_in_words(solver_dir):
    scenario = random_scenario(SHAPE, SEED, defaults=PAPER_L)
    layout = parameter_layout(SHAPE)
    p = np.array(scenario.parameters, float)
    for name in ("alpha", "gamma", "sigma", "phi"):
        p[layout[name].offset:layout[name].offset + layout[name].size] = 0.0
    planner = _planner(scenario, solver_dir)
    x = np.array(scenario.initial_state, float)
    planner.after_chunk(0.0, x, p)
    planner.after_chunk(DETOUR_REST, x, p)
    (record,) = planner.records
    assert record.how == "no detour: held by nothing, not by a rod or an ellipse"
    assert record.held_by == "nothing" and record.waypoint is None


def test_the_admissible_waypoint_on_the_shorter_way_is_taken(solver_dir):
    planner = _planner(random_scenario(SHAPE, SEED, defaults=PAPER_L), solver_dir)
    planner.rods[:] = [-50.0, -50.0, -49.0, -49.0]    # nothing near the points below
    planner.ellipses[:, :2], planner.ellipses[:, 2:4] = -100.0, 0.1
    near, far = np.array([6.0, 5.0]), np.array([9.0, 5.0])
    position, target = np.array([5.0, 5.0]), np.array([5.0, 6.0])
    length = planner.lengths[0]                      # robot 1's length
    assert np.array_equal(planner._shortest_admissible([far, near], position, target, length), near)
    assert np.array_equal(planner._shortest_admissible([near, far], position, target, length), near)
    outside = np.array([0.5, 5.0])                   # closer to the wall than the robot's length
    assert np.array_equal(planner._shortest_admissible([outside, far], position, target, length), far)


def test_a_robot_at_rest_before_an_ellipse_gets_a_waypoint_beside_it(solver_dir):
    """stuck_scenario of test_simulate: one robot on the axis through an ellipse and its target."""
    from support import stuck_scenario

    scenario = stuck_scenario()
    at_rest = simulate(scenario.with_settings(end_time=200.0), solver_output=solver_dir)
    assert at_rest.status == "stalled", at_rest.message
    x = np.array(at_rest.states[-1], float)
    planner = _planner(scenario, solver_dir)
    p = np.array(scenario.parameters, float)
    planner.after_chunk(0.0, x, p)
    assert planner.after_chunk(DETOUR_REST, x, p)
    (record,) = planner.records
    assert record.obstacle == "ellipse 1" and "against ellipse 1" in record.held_by
    # beside the ellipse (centre (10, 5), semi-axes 1.5), across the axis to the target (17, 5), by
    # the larger semi-axis plus the robot's length 0.8 + 0.5; both sides are as short: the first
    assert record.waypoint == pytest.approx((10.0, 5.0 + 1.5 + 1.3), abs=1e-12)
    f = parameter_layout(scenario.shape)["target"]
    assert list(p[f.offset:f.offset + 2]) == pytest.approx([10.0, 7.8], abs=1e-12)


def test_ellipse_waypoints_lie_across_the_way_to_the_target(solver_dir):
    planner = _planner(random_scenario(SHAPE, SEED, defaults=PAPER_L), solver_dir)
    o1, o2, A, B, _ = planner.ellipses[0]
    centre = np.array([o1, o2])
    for towards in (np.array([3.0, 4.0]), np.array([-0.6, 0.8]), np.array([1.0, 0.0])):
        options = planner._ellipse_waypoints(0, centre + towards, 1.3)
        assert len(options) == 2
        for w in options:
            offset = w - centre
            assert abs(np.dot(offset, towards)) < 1e-12                       # across the way
            assert np.linalg.norm(offset) == pytest.approx(max(A, B) + 1.3, rel=1e-14)
        assert np.allclose(options[0] - centre, centre - options[1])         # one on each side
    assert planner._ellipse_waypoints(0, centre, 1.3) == []                  # no way to be across


def test_a_run_that_takes_no_detour_is_the_same_run(solver_dir):
    """The paper's scenario never rests away from its targets: with detours allowed it is the
    same solution, step for step, with the same account."""
    from mmgen.runtime.scenario.paper import paper_scenario

    scenario = paper_scenario()
    plain = simulate(scenario, solver_output=solver_dir)
    allowed = simulate(scenario.with_settings(detours=2), solver_output=solver_dir)
    assert plain.status == allowed.status == "arrived"
    assert allowed.statistics["detours"] == [] and allowed.statistics["stretches"] == 1
    for name in ("t", "x", "controls", "lyapunov"):
        assert np.array_equal(plain.steps[name], allowed.steps[name])
    assert np.array_equal(plain.t, allowed.t) and np.array_equal(plain.states, allowed.states)
    assert plain.account.row() == allowed.account.row()


def test_a_detour_record_is_declared_and_reads_back_from_its_plain_form():
    import dataclasses

    from mmgen.runtime.result.detour import (DetourRecord, statistics_from_json, statistics_to_json,
                                             taken_detours)

    taken = DetourRecord(robot=2, time=3.5, held_by="robot 2 link 1 (gripper) against rod 1", obstacle="rod 1",
                         waypoint=(1.0, 2.5), ended=9.0, how="reached the waypoint")
    refused = DetourRecord(robot=1, time=4.0, held_by="nothing", how="no detour: held by nothing, not by a rod "
                                                                       "or an ellipse")
    assert [f.name for f in dataclasses.fields(DetourRecord)] == ["robot", "time", "held_by", "obstacle",
                                                                 "waypoint", "ended", "how"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        taken.how = "changed"
    assert taken.taken and not refused.taken
    assert taken_detours({"detours": [refused, taken]}) == [taken] and taken_detours(None) == []
    plain = taken.as_dict()
    assert plain == {"robot": 2, "time": 3.5, "held_by": taken.held_by, "obstacle": "rod 1", "waypoint": [1.0, 2.5],
                     "ended": 9.0, "how": "reached the waypoint"}
    assert DetourRecord.from_dict(plain) == taken and DetourRecord.from_dict(refused.as_dict()) == refused
    with pytest.raises(ValueError, match="unknown fields"):
        DetourRecord.from_dict({**plain, "colour": "red"})
    statistics = {"accepted": 3, "detours": [taken, refused]}
    assert statistics_from_json(json.loads(json.dumps(statistics_to_json(statistics)))) == statistics
    assert taken.with_end("rested on the way", ended=5.0) == dataclasses.replace(taken, how="rested on the way",
                                                                                 ended=5.0)


def test_the_workspace_figure_of_a_run_that_took_a_detour_marks_its_waypoint(runs, tmp_path, monkeypatch):
    """The figure reads the run's detour records (it raised on them once: records are not dicts)."""
    from matplotlib.axes import Axes

    from mmgen.runtime.plots import figures
    from mmgen.runtime.result.detour import taken_detours

    _, _, with_detours = runs
    taken = taken_detours(with_detours.statistics)
    assert taken
    labels = []
    annotate = Axes.annotate
    monkeypatch.setattr(Axes, "annotate", lambda ax, text, xy, *a, **k: (labels.append((text, tuple(xy))),
                                                                          annotate(ax, text, xy, *a, **k))[1])
    path = figures.plot_workspace(with_detours, tmp_path / "workspace.png")
    assert path.stat().st_size > 10_000
    assert [(f"W{r.robot}", tuple(r.waypoint)) for r in taken] == [l for l in labels if l[0].startswith("W")]
