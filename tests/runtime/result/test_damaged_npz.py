"""A saved run whose arrays do not have its shape's sizes is refused in one line, not read into an IndexError.

Found by a hostile pass: `mmgen analyze --state` on a file with scenario_parameters cut short, or
steps_x emptied, ended in IndexError tracebacks deep in the model; a complex steps_x was read.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmgen.shape import Shape
from mmgen.runtime.result import load_result
from mmgen.runtime.run.simulate import simulate
from mmgen.runtime.scenario.random import random_scenario

from tests.support import run_mmgen


@pytest.fixture(scope="module")
def saved(tmp_path_factory, solver_dir):
    folder = tmp_path_factory.mktemp("damaged")
    scenario = random_scenario(Shape(1, 1, 0, 0), 1).with_settings(end_time=2.0)
    path = folder / "r.npz"
    simulate(scenario, solver_output=solver_dir).save_npz(path)
    return path


def damaged(saved, tmp_path, **changes):
    with np.load(saved) as data:
        arrays = {name: data[name] for name in data.files}
    arrays.update(changes)
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize("change, line", [
    (lambda a: {"scenario_parameters": a["scenario_parameters"][:5]},
     "scenario_parameters has shape (5,), mm_N1_n1_q0_z0 needs (33,)"),
    (lambda a: {"scenario_initial_state": a["scenario_initial_state"][:3]}, "scenario_initial_state has shape (3,)"),
    (lambda a: {"steps_x": a["steps_x"][:0]}, "steps_x has no rows"),
    (lambda a: {"steps_x": a["steps_x"][:, :4]}, "steps_x has shape"),
    (lambda a: {"steps_x": a["steps_x"].astype(complex)}, "steps_x holds complex128 values"),
    (lambda a: {"states": a["states"].astype(str)}, "states holds <U"),
])
def test_arrays_of_the_wrong_size_or_kind_are_one_line(saved, tmp_path, change, line):
    with np.load(saved) as data:
        path = damaged(saved, tmp_path, **change({k: data[k] for k in data.files}))
    with pytest.raises(ValueError) as caught:
        load_result(path)
    assert line in str(caught.value) and "\n" not in str(caught.value)
    proc = run_mmgen("analyze", "--state", str(path), cwd=tmp_path)
    assert proc.returncode == 2 and line in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_the_undamaged_file_is_read(saved):
    assert load_result(saved).scenario.shape == Shape(1, 1, 0, 0)


def test_analyze_at_a_time_whose_samples_would_not_fit_is_one_line(saved, tmp_path):
    from mmgen.runtime.scenario.toml_format import scenario_to_toml

    (tmp_path / "s.toml").write_text(scenario_to_toml(load_result(saved).scenario))
    proc = run_mmgen("analyze", "s.toml", "--at", "1e6", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith("mmgen analyze: error: --at 1e+06: settings output_interval")


FORMAT2 = Path(__file__).parent / "data" / "format2_two_robots.npz"


# Found by the hostile pass of session 4: each of these was read (exit 0) as something else, or
# refused under the wrong name: a version 0 or -1 passed every 'since' test and 2.5 read as 2, a
# shape of three entries read with z = 0 and 2.5 robots as 2, a target_radius of three for two robots
# was taken as it came, a nan in p read as 'the state is outside the domain of L', and a string p of
# an old file as 'numpy cannot read it'.
@pytest.mark.parametrize("source, change, line", [
    ("saved", {"format_version": np.array(0)}, "format_version is 0, not a file format (an integer >= 1)"),
    ("saved", {"format_version": np.array(-1)}, "format_version is -1, not a file format"),
    ("old", {"format_version": np.array(2.5)}, "format_version is 2.5, not a file format"),
    ("old", {"scenario_shape": np.array([2, 2, 1])}, "scenario_shape is [2, 2, 1], not a shape (four integers"),
    ("old", {"scenario_shape": np.array([2.5, 2, 1, 1])}, "scenario_shape is [2.5, 2.0, 1.0, 1.0], not a shape"),
    ("old", {"scenario_target_radius": np.array([0.2, 0.2, 0.2])},
     "the saved scenario: target_radius: expected 2 values, got shape (3,)"),
    ("saved", {"scenario_target_radius": np.array([-0.2])},
     "the saved scenario: robot 1 target_radius must be > 0, got -0.2"),
    ("old", {"scenario_parameters": np.array(["a"] * 121)}, "scenario_parameters holds <U1 values, not real numbers"),
    ("old", {"scenario_parameters": np.where(np.arange(121) == 3, np.nan, 1.0)},
     "the saved scenario: parameter link_length must be > 0"),
])
def test_values_no_run_could_have_had_are_one_line(saved, tmp_path, source, change, line):
    path = damaged(saved if source == "saved" else FORMAT2, tmp_path, **change)
    proc = run_mmgen("analyze", "--state", str(path), cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1 and line in proc.stderr, proc.stderr


def test_the_old_file_undamaged_is_still_read(tmp_path):
    proc = run_mmgen("analyze", "--state", str(FORMAT2), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
