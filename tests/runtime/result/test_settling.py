"""The status word "settling" (issue 23, item 7): every robot inside its target disk at the end time,
creeping faster than arrival_speed, is neither "arrived" nor a failure to get there.

The scenario is run 1 of the example campaign with its second limit floor set to 1 (the example
itself now keeps the measured floor 0.01, issue 20, under which the run arrives): its
robots end a few thousandths from their targets, moving at about 0.002 against arrival_speed 0.001.
Whether the robots are inside and still moving is read here from the saved states and the
scenario, not from the status.
"""
from __future__ import annotations

import numpy as np
import pytest

from mmgen.runtime.campaign import campaign_from_toml
from mmgen.runtime.commands.campaign import example_text
from mmgen.runtime.result import STATUS_WORDS, load_result
from mmgen.runtime.scenario import save_scenario

from support import run_mmgen


@pytest.fixture(scope="module")
def creeping(tmp_path_factory):
    """(folder, scenario file) of the example campaign's run 1 (limit_floor = 1)."""
    folder = tmp_path_factory.mktemp("settling")
    run = campaign_from_toml(creeping_campaign()).runs()[1]
    assert run.run_id == "000001"
    save_scenario(run.scenario(), folder / "creeping.toml")
    return folder, "creeping.toml"


def creeping_campaign() -> str:
    """The example campaign with limit_floor 1 in place of 0.01 (a floor that keeps the arms creeping)."""
    text = example_text()
    assert "limit_floor = [0.0, 0.01]" in text
    return text.replace("limit_floor = [0.0, 0.01]", "limit_floor = [0.0, 1.0]")


def _arrival_column(summary: str) -> list[str]:
    """The arrival column of the summary's robot rows (the lines after the "robot  arrival time" header)."""
    lines = summary.splitlines()
    start = next(k for k, line in enumerate(lines) if line.split()[:3] == ["robot", "arrival", "time"])
    column = []
    for line in lines[start + 1:]:
        words = line.split()
        if not words or not words[0].isdigit():
            break
        column.append("not arrived" if words[1:3] == ["not", "arrived"] else words[1])
    return column


def _end(result):
    """(distance of each end-effector to its target, largest speed of each robot) at the last state."""
    shape, x = result.scenario.shape, np.asarray(result.states[-1], float)
    rs, n = shape.robot_state_size, shape.n
    speeds = np.array([np.abs(x[i * rs + n + 3:(i + 1) * rs]).max() for i in range(shape.N)])
    return np.asarray(result.final_error, float), speeds


def test_a_run_that_creeps_inside_every_target_is_settling_in_the_summary_and_its_rows(creeping, solver_dir):
    folder, scenario = creeping
    proc = run_mmgen("simulate", scenario, "-o", "run.npz", "--solver-dir", solver_dir, cwd=folder, timeout=600)
    assert proc.returncode == 1, proc.stderr                    # not arrived: exit 1 as before
    result = load_result(folder / "run.npz")
    error, speed = _end(result)
    radius = np.broadcast_to(np.asarray(result.scenario.target_radius, float), error.shape)
    arrival_speed = result.scenario.settings.arrival_speed
    assert np.all(error < radius) and np.any(speed > arrival_speed)   # the situation, from the states
    assert result.status == "settling" and STATUS_WORDS["settling"] == "settling"
    assert "status: settling: time limit t = 100 reached with every robot inside its target disk" in proc.stdout
    assert _arrival_column(proc.stdout) == ["settling"] * result.scenario.shape.N     # no bare "-"
    assert "(settling: inside its target disk, still faster than arrival_speed = 0.001 at the end)" in proc.stdout


def test_the_same_run_cut_before_the_robots_are_inside_is_not_settling(creeping, solver_dir):
    folder, scenario = creeping
    proc = run_mmgen("simulate", scenario, "-o", "cut.npz", "--end-time", "3", "--solver-dir", solver_dir,
                     cwd=folder, timeout=600)
    assert proc.returncode == 1, proc.stderr
    result = load_result(folder / "cut.npz")
    error, _ = _end(result)
    assert np.any(error > np.asarray(result.scenario.target_radius, float))
    assert result.status != "settling" and "status: settling" not in proc.stdout
    column = _arrival_column(proc.stdout)
    assert "not arrived" in column and "-" not in column           # the robot rows say why there is no time


def test_a_campaign_row_report_and_failure_map_say_settling(tmp_path, solver_dir, monkeypatch):
    from matplotlib.figure import Figure

    from mmgen.runtime.campaign import Store, read_runs, run_campaign
    from mmgen.runtime.campaign import report

    spec = campaign_from_toml(creeping_campaign())
    runs = spec.runs()[:2]                            # seed 0 with limit_floor 0 and 1
    run_campaign(runs, Store(tmp_path / "c", spec.columns), solver_output=solver_dir)
    table = read_runs(tmp_path / "c")                 # a DataFrame with pandas, else a pyarrow Table
    column = (lambda name: list(table[name])) if hasattr(table, "iloc") else (lambda name: table[name].to_pylist())
    statuses = dict(zip(column("run_id"), column("status")))
    assert statuses == {"000000": "arrived", "000001": "settling"}
    rows = Store(tmp_path / "c").rows()
    drawn = {}
    monkeypatch.setattr(report, "_save", lambda figure, path: drawn.setdefault("figure", figure))
    report.failure_map(rows, tmp_path / "map.png")
    figure = drawn["figure"]
    assert isinstance(figure, Figure)
    labels = [text.get_text() for text in figure.axes[0].get_legend().get_texts()]
    assert labels == ["start of a robot that did not arrive", "where it ended, inside its target (settling)"]
    lines = report.summary_lines(spec, rows, tmp_path / "c")
    assert "| settling | 1 | 50.0% |" in lines
    assert any(line.startswith("settling: at end_time every robot was inside its target disk") for line in lines)
