"""A campaign folder replays its random layouts as they were made, whatever the defaults of new scenarios now are.

Issue 20 gave new random scenarios limit floor 0.01 and detours 2; the folders
begun before it (the committed science tables among them) were made with the
paper's L.  A folder records what its random layouts got; one without the record
is from before, and `campaign show` or `--resume` must rebuild those layouts
with limit floor 0 and no detours, not with today's defaults.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from mmgen.layout import parameter_layout
from mmgen.runtime.campaign import CampaignError, StoreError, campaign_from_toml
from mmgen.runtime.campaign.store import MANIFEST, load_campaign_folder, open_campaign_folder

from tests.support import run_mmgen

NEW_FLOOR, NEW_DETOURS = 0.01, 2          # docs/analysis.md: what new scenarios get


def text(random_extra: str = "") -> str:
    return (f'name = "defaults"\nseed = 0\n[base]\nrandom = {{ robots = 2, links = 1, ellipses = 1, rods = 1'
            f'{random_extra} }}\n[vary]\nseed = {{ range = [5, 7] }}\n')


def floor_and_detours(scenario) -> tuple[float, int]:
    floors = np.asarray(scenario.parameters)[parameter_layout(scenario.shape)["limit_floor"].slice()]
    assert np.all(floors == floors.flat[0])
    return float(floors.flat[0]), scenario.settings.detours


def test_a_new_folder_records_and_replays_the_defaults_of_new_scenarios(tmp_path):
    spec, _ = open_campaign_folder(tmp_path / "new", campaign_from_toml(text()), resume=False)
    assert floor_and_detours(spec.runs()[0].scenario()) == (NEW_FLOOR, NEW_DETOURS)
    manifest = json.loads((tmp_path / "new" / MANIFEST).read_text())
    assert manifest["random_defaults"] == {"limit_floor": NEW_FLOOR, "detours": NEW_DETOURS}
    replayed, _ = load_campaign_folder(tmp_path / "new")
    assert floor_and_detours(replayed.runs()[1].scenario()) == (NEW_FLOOR, NEW_DETOURS)


def folder_from_before_the_record(tmp_path):
    open_campaign_folder(tmp_path / "old", campaign_from_toml(text()), resume=False)
    path = tmp_path / "old" / MANIFEST
    manifest = json.loads(path.read_text())
    del manifest["random_defaults"]
    path.write_text(json.dumps(manifest))
    return tmp_path / "old"


def test_a_folder_without_the_record_replays_the_papers_L(tmp_path):
    folder = folder_from_before_the_record(tmp_path)
    shown, _ = load_campaign_folder(folder)
    assert floor_and_detours(shown.runs()[0].scenario()) == (0.0, 0)
    resumed, _ = open_campaign_folder(folder, campaign_from_toml(text()), resume=True)
    assert [floor_and_detours(r.scenario()) for r in resumed.runs()] == [(0.0, 0), (0.0, 0)]
    # the layouts themselves are the same draws: only the two settings differ
    today = campaign_from_toml(text()).runs()[0].scenario()
    before = shown.runs()[0].scenario()
    np.testing.assert_array_equal(today.initial_state, before.initial_state)


def test_campaign_show_writes_an_old_folders_run_with_the_papers_L(tmp_path):
    folder = folder_from_before_the_record(tmp_path)
    proc = run_mmgen("campaign", "show", str(folder), "1", "-o", str(tmp_path / "run1.toml"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    written = (tmp_path / "run1.toml").read_text()
    assert "limit_floor = 0.0" in written and "detours = 2" not in written


def test_the_random_table_sets_what_its_layouts_get():
    spec = campaign_from_toml(text(", limit_floor = 0.0, detours = 0"))
    assert floor_and_detours(spec.runs()[0].scenario()) == (0.0, 0)
    spec = campaign_from_toml(text(", limit_floor = 0.1, detours = 1"))
    assert floor_and_detours(spec.runs()[0].scenario()) == (0.1, 1)


@pytest.mark.parametrize("extra, line", [
    (", limit_floor = -1.0", "[base] random limit_floor: expected a finite number >= 0"),
    (", limit_floor = nan", "[base] random limit_floor: expected a finite number >= 0"),
    (', detours = "two"', "[base] random detours: expected an integer >= 0"),
    (", detours = 1.5", "[base] random detours: expected an integer >= 0"),
])
def test_bad_random_defaults_are_one_line_each(extra, line):
    with pytest.raises(CampaignError) as caught:
        campaign_from_toml(text(extra))
    assert any(p.startswith(line) for p in caught.value.problems), caught.value.problems


@pytest.mark.parametrize("record", [{"limit_floor": -1, "detours": 0}, {"limit_floor": 0.0}, "paper",
                                    {"limit_floor": 0.0, "detours": True}])
def test_a_damaged_record_is_one_line(tmp_path, record):
    open_campaign_folder(tmp_path / "f", campaign_from_toml(text()), resume=False)
    path = tmp_path / "f" / MANIFEST
    manifest = json.loads(path.read_text())
    manifest["random_defaults"] = record
    path.write_text(json.dumps(manifest))
    with pytest.raises(StoreError, match="random_defaults: expected"):
        load_campaign_folder(tmp_path / "f")
