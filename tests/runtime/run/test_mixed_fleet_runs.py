"""Runs of robots with different numbers of links (issue 21 item 2): the runtime reads every robot's
own block of the ragged state and controls and of the padded parameters and avoidance values.

Checked against what is computed independently of the runtime's indexing: the scipy integrator's
Python account beside the C integrator's, the account against the saved solution evaluated by brute
force (tests/support.py, each robot's block found from its own link count), files written and read
back, and the CLI run as a user runs it.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mmgen.shape import Shape
from mmgen.runtime.result import load_result
from mmgen.runtime.run import simulate as sim
from mmgen.runtime.scenario import scenario_from_toml, scenario_to_toml
from mmgen.runtime.scenario.random import random_scenario
from mmgen.runtime.solvers import load_solver

from support import account_by_brute_force, assert_account_matches, run_mmgen

MIXED = Shape(3, (3, 1, 2), 3, 2)


@pytest.fixture(scope="module")
def mixed(solver_dir):
    scenario = random_scenario(MIXED, seed=11)
    scenario = dataclasses.replace(scenario, settings=scenario.settings.replace(end_time=40.0, arrival_speed=0.01,
                                                                                  detours=0))
    return scenario, sim.simulate(scenario, "c", solver_output=solver_dir)


def test_a_random_mixed_fleet_has_each_robots_own_arm_and_arrives(mixed):
    scenario, result = mixed
    assert scenario.shape == MIXED and scenario.initial_state.size == 11 + 7 + 9
    view = scenario.view()
    assert [len(view.robot(i).link_length) - 1 for i in range(3)] == [3, 1, 2]
    assert result.status == "arrived", result.message
    assert result.controls.shape[1] == 5 + 3 + 4


def test_the_c_account_of_a_mixed_fleet_matches_its_solution_by_brute_force(mixed, solver_dir):
    scenario, result = mixed
    solver = load_solver(MIXED, solver_output=solver_dir)
    assert_account_matches(result.account, account_by_brute_force(result, solver))


def test_the_python_integrator_accounts_a_mixed_fleet_as_the_c_one_does(mixed, solver_dir):
    """scipy's RK45 with the runtime's Python account against the C integrator's: the same arrival
    and, per robot, the same peaks (two integrators: to their tolerance)."""
    scenario, c_run = mixed
    py_run = sim.simulate(scenario, "scipy", solver_output=solver_dir)
    assert py_run.status == "arrived", py_run.message
    np.testing.assert_allclose(py_run.arrival_time, c_run.arrival_time, rtol=1e-4)
    for i in range(MIXED.N):
        for peak in ("peak_control", "peak_speed"):
            a, b = getattr(py_run.account, peak)(i), getattr(c_run.account, peak)(i)
            assert a.text == b.text and a.value == pytest.approx(b.value, rel=1e-3), (i, peak, a, b)


def test_a_sampled_run_of_a_mixed_fleet_clips_each_robots_own_controls(mixed, solver_dir):
    scenario, continuous = mixed
    sampled = dataclasses.replace(scenario, implementation=scenario.implementation.replace(
        control_period=0.002, accel_limit=(50.0, 1e9, 1e9)))
    run = sim.simulate(sampled, "c", solver_output=solver_dir)
    assert run.status == "arrived", run.message
    np.testing.assert_allclose(run.arrival_time, continuous.arrival_time, rtol=0.05)
    peaks = [run.account.peak_control(i).value for i in range(3)]
    assert peaks[0] <= 50.0 * (1 + 1e-12)                 # robot 1's limit, on its 5 controls only
    saturated = run.account.saturated_time
    assert saturated[0] > 0 and saturated[1] == 0 and saturated[2] == 0     # the limit bites robot 1 only


def test_a_mixed_fleet_run_is_saved_and_read_back(mixed, tmp_path):
    scenario, result = mixed
    path = result.save_npz(tmp_path / "run.npz")
    again = load_result(path)
    assert again.scenario.shape == MIXED
    assert np.array_equal(again.states, result.states) and np.array_equal(again.controls, result.controls)
    assert np.array_equal(again.scenario.parameters, scenario.parameters)
    result.save_csv(tmp_path / "csv")
    columns = (tmp_path / "csv" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert "robot2.th1" in columns and "robot2.th2" not in columns and "robot3.w2" in columns


def test_the_cli_builds_checks_and_runs_a_mixed_fleet(tmp_path):
    made = run_mmgen("scenario", "--random", "-N", "3", "-n", "3,1,2", "-q", "3", "-z", "2", "--seed", "11",
                     "-o", "fleet.toml", cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    assert "n=3,1,2" in made.stdout
    scenario = scenario_from_toml((tmp_path / "fleet.toml").read_text())
    assert scenario.shape == MIXED
    assert scenario_to_toml(scenario) == (tmp_path / "fleet.toml").read_text()
    checked = run_mmgen("scenario", "--check", "fleet.toml", cwd=tmp_path)
    assert checked.returncode == 0, checked.stderr
    run = run_mmgen("simulate", "fleet.toml", "--end-time", "40", "-o", "run.npz", cwd=tmp_path)
    # the file's arrival_speed 0.001: at t = 40 the robots are inside their targets, still creeping in
    assert run.returncode == 1, run.stderr
    assert "N=3, n=3,1,2" in run.stdout and "status: settling" in run.stdout
    assert load_result(tmp_path / "run.npz").scenario.shape == MIXED
    exported = run_mmgen("export-params", "fleet.toml", "-o", "fleet.params", cwd=tmp_path)
    assert exported.returncode == 2 and exported.stderr.count("\n") == 1 and "3,1,2" in exported.stderr


@pytest.mark.parametrize("vary, line", [
    ('links = [1, 2]', "[vary] links: [base] random links is a mix (one link count per robot); a campaign does "
                       "not vary a mix yet: give links one integer to vary robots or links"),
    ('robots = [2, 3]', "[vary] robots: [base] random links is a mix (one link count per robot); a campaign does "
                        "not vary a mix yet: give links one integer to vary robots or links"),
])
def test_a_campaign_does_not_silently_replace_a_mix(tmp_path, vary, line):
    (tmp_path / "c.toml").write_text(f"""name = "mix"
[base]
random = {{ robots = 2, links = [3, 1], ellipses = 1, rods = 1 }}
[vary]
seed = [1, 2]
{vary}
""")
    proc = run_mmgen("campaign", "c.toml", "-o", "out", "-w", "0", "-q", cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert line in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_a_campaign_of_a_fixed_mix_runs_and_shows_each_run_again(tmp_path):
    (tmp_path / "c.toml").write_text("""name = "mix"
[base]
random = { robots = 3, links = [3, 1, 2], ellipses = 3, rods = 2, detours = 2 }
[vary]
seed = [11, 12]
[run]
end_time = 40.0
arrival_speed = 0.01
""")
    proc = run_mmgen("campaign", "c.toml", "-o", "out", "-w", "0", "-q", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    import pandas as pd

    rows = pd.read_parquet(tmp_path / "out" / "runs")
    assert rows["n"].tolist() == [3, 3] and rows["N"].tolist() == [3, 3]
    assert "n=3,1,2" in (tmp_path / "out" / "report.md").read_text()
    shown = run_mmgen("campaign", "show", "out", "000000", "-o", "again.toml", cwd=tmp_path)
    assert shown.returncode == 0, shown.stderr
    again = scenario_from_toml((tmp_path / "again.toml").read_text())
    assert again.shape == MIXED
    rerun = sim.simulate(again, "c")
    first = rows.sort_values("run_index").iloc[0]
    assert rerun.status == first["status"] and np.array_equal(
        np.asarray(rerun.arrival_time, float), np.asarray(first["arrival_time"], float))
