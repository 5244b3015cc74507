"""A run saved before per-robot geometry (file format 2) still reads, as the same uniform scenario.

data/format2_two_robots.npz was written by mmgen at 5c5a7ce (`mmgen simulate format2_two_robots.toml
-o format2_two_robots.npz`, the example scenario with end_time 0.5), whose p held one geometry and
limits block for all robots. Planted bugs caught: the old p refused for its size, the block given to
robot 1 only (or its fields shifted), a field that did not become per robot tiled anyway.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mmgen.runtime.result.files import read_npz
from mmgen.runtime.scenario.toml_format import load_scenario
from support import run_mmgen

DATA = Path(__file__).parent / "data"


def test_a_format_2_run_reads_as_the_uniform_scenario_it_was_made_from():
    saved = read_npz(DATA / "format2_two_robots.npz")
    scenario = load_scenario(DATA / "format2_two_robots.toml")
    np.testing.assert_array_equal(saved["scenario"].parameters, scenario.parameters)
    np.testing.assert_array_equal(saved["scenario"].initial_state, scenario.initial_state)
    assert saved["status"] and saved["t"][-1] == 0.5


def test_analyze_reads_a_format_2_run(tmp_path):
    proc = run_mmgen("analyze", "--state", str(DATA / "format2_two_robots.npz"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "slowest decay rate" in proc.stdout
