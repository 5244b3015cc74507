"""Run settings whose saved samples cannot fit are refused before any work (issue 24, class D)."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings, strategies as st

from mmgen.runtime.commands.scenario import example_text
from mmgen.runtime.scenario import ScenarioError
from mmgen.runtime.scenario.checks import validate
from mmgen.runtime.scenario.data import MAX_SAMPLE_BYTES, RunSettings, sample_row_bytes, samples_problem
from mmgen.runtime.scenario.toml_format import scenario_from_toml

from support import run_mmgen

EXAMPLE = example_text()


@settings(max_examples=300, deadline=None)
@given(end_time=st.floats(1e-3, 1e9), interval=st.floats(1e-12, 1e3))
def test_the_bound_refuses_exactly_the_grids_that_do_not_fit(end_time, interval):
    scenario = scenario_from_toml(EXAMPLE)
    row = sample_row_bytes(scenario.shape)
    rows = math.floor(end_time / interval) + 1
    problem = samples_problem(scenario.shape, RunSettings(end_time=end_time, output_interval=interval))
    assert (problem is None) == (rows * row <= MAX_SAMPLE_BYTES)
    if problem is not None:
        assert f"{interval:.6g}" in problem and "output_interval must be at least" in problem
        copy = scenario.with_settings(end_time=end_time, output_interval=end_time)
        with pytest.raises(ScenarioError):
            copy.with_settings(output_interval=interval)


def test_the_science_settings_pass():
    scenario = scenario_from_toml(EXAMPLE)
    for end_time, interval in ((200.0, 0.1), (500.0, 0.05), (1e5, 0.1)):
        assert validate(scenario.with_settings(end_time=end_time, output_interval=interval)) == []


@pytest.mark.parametrize("command", [["scenario", "--check"], ["simulate", "-q", "-o", "r.npz"]])
def test_a_tiny_output_interval_is_refused_before_any_work(tmp_path, command):
    (tmp_path / "tiny.toml").write_text(EXAMPLE.replace("output_interval = 0.1", "output_interval = 1e-9"))
    assert "1e-9" in (tmp_path / "tiny.toml").read_text()
    cache = tmp_path / "cache"
    extra = ["--solver-dir", cache] if command[0] == "simulate" else []
    proc = run_mmgen(*command, "tiny.toml", *extra, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "output_interval: 1e-09" in lines[0] and "at most 1 GiB" in lines[0], lines
    assert "Traceback" not in proc.stderr and not cache.exists() and not (tmp_path / "r.npz").exists()
