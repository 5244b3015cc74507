"""mmgen tune --accel-limit A: weights under which every robot arrives with every |u| <= A rank first.

Planted bugs caught: the limit not reaching the objective (a run over it ranks as arrived and
clear), the excess counted the wrong way round, the campaign row's peak not read.
"""
from __future__ import annotations

import math

import pytest

from mmgen.runtime.run.simulate import simulate
from mmgen.runtime.scenario.random import random_scenario
from mmgen.runtime.scenario.toml_format import load_scenario, scenario_to_toml
from mmgen.runtime.tuning.objective import RunOutcome, reference_clearances, run_cost, run_tier
from mmgen.shape import Shape
from support import run_mmgen


def arrived(peak):
    return RunOutcome(status="arrived", end_time=100.0, arrival_time=(10.0,), final_error=(0.01,),
                      initial_error=(5.0,), minima={"wall": 1.0}, peak_control=peak)


def test_a_run_above_the_limit_ranks_below_every_run_within_it_by_its_excess_in_decades():
    reference = reference_clearances(arrived(3.0), accel_limit=10.0)
    assert run_tier(arrived(9.0), reference) == 0 and run_cost(arrived(9.0), reference) == 0.1
    s = math.log10(20.0 / 10.0)
    assert run_cost(arrived(20.0), reference) == pytest.approx(1 + s / (1 + s), rel=1e-15)
    assert run_cost(arrived(20.0), reference) < run_cost(arrived(40.0), reference) < 2.0
    assert run_cost(arrived(1e6), reference_clearances(arrived(3.0))) == 0.1        # no limit: no term
    back = RunOutcome.from_dict(arrived(20.0).as_dict())
    assert back.peak_control == 20.0


def test_cli_finds_weights_that_arrive_under_the_limit(solver_dir, tmp_path, monkeypatch):
    """The layout's own weights peak at about 15 (measured 15.3); a search of 24 finds weights that
    arrive peaking below 12 (measured 8.5), checked by simulating the tuned file; a limit no weight
    of a short search meets (1) exits 1 and says so."""
    monkeypatch.setenv("MMGEN_CACHE_DIR", str(solver_dir))
    scenario = random_scenario(Shape(1, 1, 1, 0), 1)
    given = simulate(scenario, solver_output=solver_dir)
    assert given.status == "arrived" and given.account.peak_control(0).value > 12.0
    (tmp_path / "s.toml").write_text(scenario_to_toml(scenario))
    proc = run_mmgen("tune", tmp_path / "s.toml", "--accel-limit", "12", "--budget", "24", "-o", tmp_path / "t.toml",
                     "-q", "--solver-dir", solver_dir)
    assert proc.returncode == 0, proc.stderr
    tuned = simulate(load_scenario(tmp_path / "t.toml"), solver_output=solver_dir)
    assert tuned.status == "arrived" and tuned.account.peak_control(0).value <= 12.0
    short = run_mmgen("tune", tmp_path / "s.toml", "--accel-limit", "1", "--budget", "4", "-o", tmp_path / "v.toml",
                      "-q", "--solver-dir", solver_dir)
    assert short.returncode == 1 and "> --accel-limit 1" in short.stderr, short.stderr
    refused = run_mmgen("tune", tmp_path / "s.toml", "--accel-limit", "-1", "-o", tmp_path / "u.toml")
    assert refused.returncode == 2 and "--accel-limit" in refused.stderr and refused.stderr.count("\n") == 1
