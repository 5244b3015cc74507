"""A saved run whose arrays do not have its shape's sizes is refused in one line, not read into an IndexError.

Found by a hostile pass: `mmgen analyze --state` on a file with scenario_parameters cut short, or
steps_x emptied, ended in IndexError tracebacks deep in the model; a complex steps_x was read.
"""
from __future__ import annotations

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
