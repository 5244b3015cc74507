"""The defaults of new scenarios (runtime/scenario/defaults.py): every way a new scenario is made gets
them, the paper's scenario keeps the paper's L, the old behaviour is one setting away, and the
choice is the one the committed evidence (benchmarks/results/defaults_table.json) supports."""
from __future__ import annotations

import json

import numpy as np
import pytest

import mmgen
from mmgen.layout import parameter_layout
from mmgen.runtime.scenario import (NEW_SCENARIO_DEFAULTS, PAPER_L, load_scenario, paper_scenario,
                                    random_scenario)
from support import REPO, field_values, run_mmgen

EVIDENCE = REPO / "benchmarks" / "results" / "defaults_table.json"


def floor_and_detours(scenario):
    return float(field_values(scenario, "limit_floor")[0]), scenario.settings.detours


def test_the_defaults_are_a_floor_above_zero_and_detours():
    assert NEW_SCENARIO_DEFAULTS.limit_floor > 0 and NEW_SCENARIO_DEFAULTS.detours > 0
    assert (PAPER_L.limit_floor, PAPER_L.detours) == (0.0, 0)


@pytest.mark.parametrize("shape_tuple", [(1, 1, 0, 0), (4, 3, 7, 7), (8, 2, 14, 14)], ids=str)
def test_random_builder_gets_the_defaults_and_the_paper_l_is_one_setting_away(shape_tuple):
    shape = mmgen.Shape(*shape_tuple)
    new, old = random_scenario(shape, 5), random_scenario(shape, 5, defaults=PAPER_L)
    assert floor_and_detours(new) == (NEW_SCENARIO_DEFAULTS.limit_floor, NEW_SCENARIO_DEFAULTS.detours)
    assert floor_and_detours(old) == (0.0, 0)
    # the same layout and weights: only the floor and the detours differ
    np.testing.assert_array_equal(new.initial_state, old.initial_state)
    floor = np.arange(parameter_layout(shape)["limit_floor"].slice().start,
                      parameter_layout(shape)["limit_floor"].slice().stop)      # every robot's floor
    assert np.array_equal(np.delete(new.parameters, floor), np.delete(old.parameters, floor))
    assert new.settings.replace(detours=0) == old.settings


def test_the_paper_scenario_keeps_the_paper_l():
    scenario = paper_scenario()
    assert floor_and_detours(scenario) == (0.0, 0)
    assert "limit_floor = 0) with the paper's closed loop (no detours)" in " ".join(scenario.description.split())


def test_scenario_command_writes_the_defaults(tmp_path):
    for args, name in ((["--random", "--robots", 2, "--links", 2, "--seed", 3], "random.toml"),
                       (["--example"], "example.toml")):
        proc = run_mmgen("scenario", *args, "-o", tmp_path / name)
        assert proc.returncode == 0, proc.stderr
        text = (tmp_path / name).read_text()
        assert f"detours = {NEW_SCENARIO_DEFAULTS.detours}" in text
        assert floor_and_detours(load_scenario(tmp_path / name)) == (NEW_SCENARIO_DEFAULTS.limit_floor,
                                                                    NEW_SCENARIO_DEFAULTS.detours)


def test_campaign_bases_and_tuning_starts_get_the_defaults():
    from mmgen.runtime.campaign.spec_file import campaign_from_toml
    from mmgen.runtime.tuning.space import parse_space

    text = """name = "d"\n[base]\nrandom = { robots = 2, links = 2, ellipses = 1, rods = 1 }
[vary]\nseed = [0, 1]\n"""
    paper = """name = "p"\n[base]\npaper = true\n[vary]\nseed = [4]\n"""
    for run in campaign_from_toml(text).runs():
        assert floor_and_detours(run.scenario()) == (NEW_SCENARIO_DEFAULTS.limit_floor,
                                                     NEW_SCENARIO_DEFAULTS.detours)
    assert floor_and_detours(campaign_from_toml(paper).runs()[0].scenario()) == (0.0, 0)
    # a search over the floor starts from the scenario's own: the default, for a new scenario
    space = parse_space({}, mmgen.Shape(2, 2, 1, 1))
    scenario = random_scenario(mmgen.Shape(2, 2, 1, 1), 0)
    dimension = [d for d in space.dimensions if d.name == "limit_floor"][0]
    start = space.start(scenario)[space.dimensions.index(dimension)]
    assert dimension.value(start) == pytest.approx(NEW_SCENARIO_DEFAULTS.limit_floor)


def test_a_scipy_campaign_on_a_random_base_is_told_to_set_detours_0(tmp_path):
    """Scipy methods take no detours: a campaign that would error in every row is refused up front."""
    campaign = tmp_path / "c.toml"
    text = """name = "s"\n[base]\nrandom = { robots = 1, links = 1 }\n[vary]\nseed = [0]\n[run]\nmethod = "RK45"\n"""
    campaign.write_text(text)
    proc = run_mmgen("campaign", campaign, "--output", tmp_path / "out", "--workers", 0)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "[run] method = 'RK45' takes no detours, but the runs have detours = 2" in proc.stderr
    assert "set [run] detours = 0" in proc.stderr
    campaign.write_text(text + "detours = 0\nend_time = 1.0\n")
    proc = run_mmgen("campaign", campaign, "--output", tmp_path / "out", "--workers", 0, "--quiet")
    assert proc.returncode == 0, proc.stderr


def test_simulate_with_scipy_runs_a_new_scenario_without_its_detours_and_says_so(tmp_path):
    """A new scenario has detours, which only the C integrator takes: --method scipy runs it without
    them and notes it; an explicit --detours K with scipy is still refused in one line."""
    scenario = tmp_path / "example.toml"
    assert run_mmgen("scenario", "--example", "-o", scenario).returncode == 0
    proc = run_mmgen("simulate", scenario, "--method", "scipy", "--end-time", 0.5, "-o", tmp_path / "r.npz",
                     "--quiet", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr             # ran (not arrived by t = 0.5)
    assert f"running without the scenario's [run] detours = {NEW_SCENARIO_DEFAULTS.detours}" in proc.stderr
    from mmgen.runtime.result import load_result

    assert load_result(tmp_path / "r.npz").scenario.settings.detours == 0
    refused = run_mmgen("simulate", scenario, "--method", "scipy", "--detours", 1, "--end-time", 0.5,
                        "-o", tmp_path / "s.npz", cwd=tmp_path)
    assert refused.returncode == 2 and "detours are taken by the C integrator only" in refused.stderr
    assert "Traceback" not in refused.stderr


def test_the_committed_evidence_supports_the_defaults():
    """Per shape of the defaults campaign: the chosen cell arrives as often as any (within one run),
    has no step collapse and no run at a limit, and arrives within 5% of the fastest such cell."""
    table = json.loads(EVIDENCE.read_text())
    chosen = (NEW_SCENARIO_DEFAULTS.limit_floor, NEW_SCENARIO_DEFAULTS.detours)
    for shape in sorted({row["shape"] for row in table}):
        cells = [row for row in table if row["shape"] == shape]
        mine = next(row for row in cells if (row["limit_floor"], row["detours"]) == chosen)
        assert mine["runs"] >= 40
        assert mine["arrived"] >= max(row["arrived"] for row in cells) - 1, shape
        assert mine["step_collapse"] == 0 and mine["at_a_limit"] == 0, shape
        rivals = [row for row in cells if row["arrived"] >= mine["arrived"]]
        assert mine["median_last_arrival"] <= 1.05 * min(row["median_last_arrival"] for row in rivals), shape
