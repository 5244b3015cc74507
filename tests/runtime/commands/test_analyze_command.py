"""``mmgen analyze`` run as a user runs it: the numbers it prints against independent computations
(numpy's eigenvalues of central differences of the rhs, distances from the saved state), its
states (a saved run, a time of a run, on target), and bad input in one line with exit status 2."""
from __future__ import annotations

import re

import numpy as np
import pytest

from mmgen.layout import parameter_layout
from support import SMALL, make_scenario, run_mmgen


@pytest.fixture(scope="module")
def saved(tmp_path_factory, solver_dir):
    """(folder, scenario file, saved run file) of the SMALL scenario run by ``mmgen simulate``."""
    from mmgen.runtime.scenario import save_scenario

    folder = tmp_path_factory.mktemp("analyze")
    scenario_file = folder / "small.toml"
    save_scenario(make_scenario(SMALL, seed=0), scenario_file)
    run_file = folder / "small.npz"
    proc = run_mmgen("simulate", scenario_file, "--output", run_file, "--quiet", "--solver-dir", solver_dir)
    assert proc.returncode == 0, proc.stderr
    return folder, scenario_file, run_file


def robot_blocks(stdout: str) -> list[str]:
    return re.split(r"\n(?=robot \d+: )", stdout)[1:]


def slowest_rates(block: str) -> dict:
    """eps -> the slowest decay rate printed for it."""
    return {float(eps): float(rate) for eps, rate in
            re.findall(r"eps = (\S+)\s+slowest decay rate (\S+) /s", block)}


def central_rate(solver, x, p, robot, rs, h=1e-6):
    """The slowest decay rate of robot ``robot``'s block of a central-difference Jacobian."""
    own = slice(robot * rs, (robot + 1) * rs)
    block = np.empty((rs, rs))
    for k in range(rs):
        e = np.zeros(x.size)
        e[robot * rs + k] = h
        block[:, k] = ((solver.rhs(x + e, p) - solver.rhs(x - e, p)) / (2 * h))[own]
    values = np.linalg.eigvals(block)
    return min(-v.real for v in values if -v.real > 1e-6 * np.max(np.abs(block)))


def test_a_saved_run_is_analysed_at_its_final_state(saved, solver_dir):
    from mmgen.runtime.result import load_result
    from mmgen.runtime.scenario import NEW_SCENARIO_DEFAULTS
    from mmgen.runtime.solvers import load_solver

    folder, scenario_file, run_file = saved
    proc = run_mmgen("analyze", scenario_file, "--state", run_file, "--solver-dir", solver_dir)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    result = load_result(run_file)
    x = result.steps["x"][-1]
    assert f"t = {result.steps['t'][-1]:.6g}, the final state of {run_file} (arrived)" in proc.stdout
    shape = result.scenario.shape
    blocks = robot_blocks(proc.stdout)
    assert len(blocks) == shape.N
    solver = load_solver(shape, solver_dir)
    rs = shape.robot_state_size
    targets = np.asarray(result.scenario.parameters)[parameter_layout(shape)["target"].slice()]
    for i, block in enumerate(blocks):
        distance = float(re.search(r"end-effector (\S+) from its target", block).group(1))
        assert distance == pytest.approx(np.hypot(*(x[i * rs:i * rs + 2] - targets[2 * i:2 * i + 2])), rel=1e-2)
        rates = slowest_rates(block)
        # the scenario's own floor is 0, so eps > 0 is the default of new scenarios
        assert sorted(rates) == [0.0, NEW_SCENARIO_DEFAULTS.limit_floor]
        for floor, rate in rates.items():
            p = np.array(result.scenario.parameters, float)
            p[parameter_layout(shape)["limit_floor"].slice()] = floor
            assert rate == pytest.approx(central_rate(solver, x, p, i, rs), rel=1e-2)


def test_without_a_state_the_scenario_runs_to_its_end_or_to_at(saved, solver_dir):
    from mmgen.runtime.run.simulate import simulate
    from mmgen.runtime.scenario import load_scenario

    folder, scenario_file, run_file = saved
    at_end = run_mmgen("analyze", scenario_file, "--solver-dir", solver_dir, "--floor", "0.5")
    from_file = run_mmgen("analyze", scenario_file, "--state", run_file, "--solver-dir", solver_dir,
                          "--floor", "0.5")
    assert at_end.returncode == 0 == from_file.returncode, at_end.stderr + from_file.stderr
    # the run it makes is the saved one (deterministic): the same numbers below the first line
    assert at_end.stdout.split("\n", 1)[1] == from_file.stdout.split("\n", 1)[1]
    assert "eps = 0.5 " in at_end.stdout
    proc = run_mmgen("analyze", scenario_file, "--at", "2", "--solver-dir", solver_dir)
    assert proc.returncode == 0, proc.stderr
    assert "at t = 2 of a run" in proc.stdout
    scenario = load_scenario(scenario_file)
    x = simulate(scenario.with_settings(end_time=2.0), solver_output=solver_dir).states[-1]
    rs = scenario.shape.robot_state_size
    speeds = [float(v) for v in re.findall(r"speeds up to (\S+),", proc.stdout)]
    assert speeds == pytest.approx([np.max(np.abs(x[i * rs + SMALL[1] + 3:(i + 1) * rs])) for i in range(2)],
                                   rel=1e-2)
    beyond = run_mmgen("analyze", scenario_file, "--at", "500", "--solver-dir", solver_dir)
    assert beyond.returncode == 0, beyond.stderr
    assert "before t = 500: its final state" in beyond.stdout


def test_on_target_eps0_prints_the_uncontrolled_angles(saved, solver_dir):
    folder, scenario_file, run_file = saved
    proc = run_mmgen("analyze", scenario_file, "--state", run_file, "--on-target", "--solver-dir", solver_dir)
    assert proc.returncode == 0, proc.stderr
    for block in robot_blocks(proc.stdout):
        lines = block.splitlines()
        zero = lines[lines.index(next(l for l in lines if "eps = 0 " in l)) + 1]
        assert re.search(r"zero or positive real part: 3 \(0 growing;.*spanning th_\d 1.00, th_\d 1.00, th_\d 1.00$",
                         zero), zero


@pytest.mark.parametrize("case", ["missing", "garbage", "folder", "other shape", "both", "floor 0", "bad scenario",
                                  "outside"])
def test_bad_input_is_one_line_and_exit_2(saved, solver_dir, tmp_path, case):
    from mmgen.runtime.result import load_result

    folder, scenario_file, run_file = saved
    garbage = tmp_path / "garbage.npz"
    garbage.write_text("not a zip file\n")
    bad_scenario = tmp_path / "bad.toml"
    bad_scenario.write_text(re.sub(r"(?m)^limit_floor = .*$", "limit_floor = -1.0", scenario_file.read_text()))
    args = {"missing": ["--state", tmp_path / "none.npz"],
            "garbage": ["--state", garbage],
            "folder": ["--state", tmp_path],
            "both": ["--state", run_file, "--at", "3"],
            "floor 0": [scenario_file, "--floor", "0"],
            "bad scenario": [bad_scenario]}
    expected = {"missing": "the saved run does not exist", "garbage": "not a saved run",
                "folder": "is a folder", "other shape": "is a run of mm_N2_n2_q1_z1, but",
                "both": "not allowed with argument", "floor 0": "--floor", "bad scenario": "limit_floor",
                "outside": "outside the domain of L"}
    if case == "other shape":
        from mmgen.runtime.scenario import paper_scenario, save_scenario

        save_scenario(paper_scenario(), tmp_path / "paper.toml")
        args[case] = [tmp_path / "paper.toml", "--state", run_file]
    if case == "outside":
        result = load_result(run_file)
        result.steps["x"][-1, 0] = -1e3                # robot 1's end-effector far beyond the left wall
        result.save_npz(tmp_path / "outside.npz")
        args[case] = ["--state", tmp_path / "outside.npz"]
    proc = run_mmgen("analyze", *args[case], "--solver-dir", solver_dir)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert proc.stdout == "" or case == "both"
    lines = [line for line in proc.stderr.splitlines() if not line.startswith("usage:") and line.strip()]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert expected[case] in lines[0]


def test_a_fleets_own_floors_are_each_robots_eps(saved, solver_dir, tmp_path):
    """limit_floor = [0, 0.3]: robot 2 is analysed at its own 0.3 and robot 1 at the default of new
    scenarios (its own is 0), each rate against central differences of the rhs with those floors.
    Found by the hostile pass of session 4: the largest floor was given to every robot (robot 1 printed
    'eps = 0.3', a floor it does not have)."""
    from mmgen.runtime.result import load_result
    from mmgen.runtime.scenario import NEW_SCENARIO_DEFAULTS, load_scenario, save_scenario
    from mmgen.runtime.solvers import load_solver

    folder, scenario_file, run_file = saved
    fleet = load_scenario(scenario_file).with_parameters(limit_floor=[0.0, 0.3])
    save_scenario(fleet, tmp_path / "fleet.toml")
    proc = run_mmgen("analyze", tmp_path / "fleet.toml", "--state", run_file, "--solver-dir", solver_dir)
    assert proc.returncode == 0, proc.stderr
    default = NEW_SCENARIO_DEFAULTS.limit_floor
    blocks = robot_blocks(proc.stdout)
    assert [sorted(slowest_rates(block)) for block in blocks] == [[0.0, default], [0.0, 0.3]]
    shape = fleet.shape
    solver, rs = load_solver(shape, solver_dir), shape.robot_state_size
    x = load_result(run_file).steps["x"][-1]
    p = np.array(fleet.parameters, float)
    p[parameter_layout(shape)["limit_floor"].slice()] = [default, 0.3]
    for i, block in enumerate(blocks):
        rate = slowest_rates(block)[[default, 0.3][i]]
        assert rate == pytest.approx(central_rate(solver, x, p, i, rs), rel=1e-2)
