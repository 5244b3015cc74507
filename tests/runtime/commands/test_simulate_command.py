"""mmgen simulate as a user runs it: files saved, exit statuses, one-line errors, Ctrl-C at every stage."""
from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

import mmgen

from mmgen.runtime.result import SimulationResult, load_result
from mmgen.runtime.run import simulate as sim

from support import SMALL, CROSSING, ctrl_c_before, make_scenario, run_mmgen, stuck_scenario, write_toml


def _simulate_here(tmp_path, solver_dir, capsys, *options):
    from mmgen.runtime.commands.main import main

    scenario_file = write_toml(make_scenario(SMALL, seed=0, end_time=3.0), tmp_path / "small.toml")
    status = main(["simulate", str(scenario_file), "-o", str(tmp_path / "run.npz"), "--solver-dir",
                   str(solver_dir), *options])
    return status, capsys.readouterr().err


def test_command_runs_a_scenario_file_and_saves(solver_dir, tmp_path):
    scenario_file = write_toml(make_scenario(SMALL, seed=0), tmp_path / "small.toml")
    proc = run_mmgen("simulate", scenario_file, "--output", tmp_path / "out.npz", "--csv", tmp_path / "csv",
                     "--solver-dir", solver_dir, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "status: arrived" in proc.stdout and "L non-increasing: yes" in proc.stdout
    result = load_result(tmp_path / "out.npz")
    assert result.status == "arrived" and result.scenario.shape == mmgen.Shape(*SMALL)
    # the CSV files hold the saved run: every sample row, every robot's arrival
    table = np.loadtxt(tmp_path / "csv" / "trajectory.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 0], result.t)
    np.testing.assert_array_equal(table[:, 1:1 + result.states.shape[1]], result.states)
    robots = (tmp_path / "csv" / "robots.csv").read_text().splitlines()[1:]
    assert len(robots) == SMALL[0]
    for i, line in enumerate(robots):
        cells = line.split(",")
        assert cells[0] == str(i + 1)
        assert float(cells[2]) == pytest.approx(result.arrival_time[i], rel=1e-12)
        assert float(cells[3]) == pytest.approx(result.final_error[i], rel=1e-12)


def test_command_reports_a_collapse_and_exits_1(solver_dir, tmp_path):
    shape_tuple, seed = CROSSING
    scenario_file = write_toml(make_scenario(shape_tuple, seed, end_time=30.0), tmp_path / "crossing.toml")
    proc = run_mmgen("simulate", scenario_file, "--solver-dir", solver_dir, cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "status: step size collapse: step size fell below min_step" in proc.stdout
    assert "robot 2 speed limit on w_0" in proc.stdout
    saved = sorted(tmp_path.glob("*.npz"))
    assert len(saved) == 1 and load_result(saved[0]).status == "step_collapse"


def test_command_bad_input_is_one_line_exit_2(tmp_path):
    proc = run_mmgen("simulate", tmp_path / "missing.toml", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"mmgen simulate: error: {tmp_path / 'missing.toml'}: the scenario file does not exist"
    proc = run_mmgen("simulate", "--method", "fortran", cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "Traceback" not in proc.stderr


def test_command_bad_scenario_lists_every_problem(tmp_path):
    scenario = make_scenario(SMALL, seed=0)
    x0 = scenario.initial_state.copy()
    n = scenario.shape.n
    x0[n + 3] = 5.0                                     # robot 1 far above vmax
    x0[scenario.shape.robot_state_size + 1] = -50.0    # robot 2 outside the workspace
    scenario_file = write_toml(dataclasses.replace(scenario, initial_state=x0), tmp_path / "bad.toml")
    proc = run_mmgen("simulate", scenario_file, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) >= 2 and all(line.startswith("mmgen simulate: error: ") for line in lines)
    assert "Traceback" not in proc.stderr


def test_command_ctrl_c_writes_the_run_so_far(solver_dir, tmp_path):
    import signal

    from support import OnTerminal

    scenario_file = write_toml(stuck_scenario(), tmp_path / "stuck.toml")
    command = [sys.executable, "-m", "mmgen.runtime.commands", "simulate", str(scenario_file), "--method", "scipy",
               "--end-time", "20000", "--output", str(tmp_path / "stopped.npz"), "--solver-dir", str(solver_dir)]
    # on a terminal, as a user runs it: the progress bar moving says the run has taken steps
    proc = OnTerminal(command, cwd=tmp_path)
    try:
        assert proc.read_until(lambda text: "simulating stuck" in text, "the run started")
        proc.bar_moved(beyond=1.0)                      # past several output samples
        proc.process.send_signal(signal.SIGINT)
        status, stderr, _ = proc.finish()
    finally:
        proc.kill()
    assert status == 130, stderr
    assert "interrupted at t = " in stderr and "stopped.npz" in stderr
    result = load_result(tmp_path / "stopped.npz")
    assert result.status == "interrupted" and 0 < result.t[-1] < 20000
    assert np.all(np.diff(result.t) > 0)


@pytest.mark.parametrize("owner, name", [(sim, "build_result"), (SimulationResult, "save_npz")])
def test_command_ctrl_c_while_accounting_or_saving_finishes_the_save(tmp_path, solver_dir, capsys, sigint_default,
                                                                     monkeypatch, owner, name):
    ctrl_c_before(monkeypatch, owner, name)
    status, stderr = _simulate_here(tmp_path, solver_dir, capsys, "-q")
    assert status == 130, stderr
    assert f"interrupted as the run ended; the run so far is in {tmp_path / 'run.npz'}" in stderr
    assert load_result(tmp_path / "run.npz").status == "end_time"      # whole, and as it ended
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz", "small.toml"]


def test_command_ctrl_c_after_the_save_says_where_the_run_is(tmp_path, solver_dir, capsys, sigint_default,
                                                             monkeypatch):
    ctrl_c_before(monkeypatch, SimulationResult, "summary")      # printed after the save
    status, stderr = _simulate_here(tmp_path, solver_dir, capsys)
    assert status == 130, stderr
    assert stderr.strip().splitlines()[-1] == f"mmgen simulate: interrupted; the run is in {tmp_path / 'run.npz'}"
    assert load_result(tmp_path / "run.npz").status == "end_time"


def test_a_command_run_in_process_leaves_the_signal_handlers_as_it_found_them(tmp_path, solver_dir, capsys,
                                                                            sigint_default, monkeypatch):
    """Issue 24 H: a stopped command leaves SIGINT and SIGTERM ignored on its way out, for the process
    that exits with its status; main() called from Python (a notebook's second run, the next test)
    must find Ctrl-C and SIGTERM handled as before."""
    import signal

    hook = sys.unraisablehook
    ctrl_c_before(monkeypatch, SimulationResult, "summary")
    status, stderr = _simulate_here(tmp_path, solver_dir, capsys)
    assert status == 130, stderr
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    assert sys.unraisablehook is hook
    with pytest.raises(KeyboardInterrupt):          # handled as documented again
        signal.raise_signal(signal.SIGINT)


def test_command_interrupt_inside_the_save_leaves_no_partial_file(tmp_path, solver_dir, capsys, monkeypatch):
    """A KeyboardInterrupt that is no signal (raised by a library mid-write) cannot be held off."""
    from mmgen.runtime.result import files as result_files

    def torn(handle, **arrays):
        handle.write(b"PK\x03\x04 half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(result_files.np, "savez", torn)
    status, stderr = _simulate_here(tmp_path, solver_dir, capsys, "-q")
    assert status == 130, stderr
    assert stderr.strip().splitlines()[-1] == (f"mmgen simulate: interrupted while saving; {tmp_path / 'run.npz'} "
                                               "was not written (no partial file)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml"]


def test_command_plots_and_animation(solver_dir, tmp_path):
    scenario_file = write_toml(make_scenario(SMALL, seed=0), tmp_path / "small.toml")
    proc = run_mmgen("simulate", "--animate", scenario_file, "--plots", tmp_path / "figures", "--quiet",
                     "--solver-dir", solver_dir, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    names = sorted(path.name for path in (tmp_path / "figures").iterdir())
    assert names == sorted(["animation.gif", "workspace.png", "lyapunov.png", "clearances.png", "overview.png"] + [
        f"robot{r}_{kind}.png" for r in (1, 2) for kind in ("platform_velocities", "link_velocities", "orientations",
                                                            "platform_controls", "link_controls")])
    # what the command drew is the figure of the run it saved (plots are deterministic)
    from mmgen.runtime import plots

    saved = load_result(sorted(tmp_path.glob("*.npz"))[0])
    again = plots.plot_workspace(saved, tmp_path / "again.png")
    assert again.read_bytes() == (tmp_path / "figures" / "workspace.png").read_bytes()


def test_default_command_runs_the_paper_scenario_and_scipy_agrees(solver_dir, tmp_path):
    proc = run_mmgen("simulate", "--quiet", "--output", tmp_path / "paper.npz", "--solver-dir", solver_dir,
                     cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    c_run = load_result(tmp_path / "paper.npz")
    assert c_run.status == "arrived" and c_run.scenario.name == "paper"
    scipy_run = sim.simulate(c_run.scenario, "scipy", solver_output=solver_dir)
    assert scipy_run.status == "arrived"
    n = min(len(c_run.t), len(scipy_run.t)) - 1
    np.testing.assert_allclose(scipy_run.t[:n], c_run.t[:n], atol=1e-9)
    assert np.abs(scipy_run.states[:n] - c_run.states[:n]).max() < 1e-3
    np.testing.assert_allclose(scipy_run.arrival_time, c_run.arrival_time, atol=0.05)
