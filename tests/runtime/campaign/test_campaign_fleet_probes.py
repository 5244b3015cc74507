"""Campaign probes on a fleet file (robots of their own sizes and limits): each bad [vary] value is said
once, in one line, under its own label, and the command exits 2 before any run.

The hostile pass of session 4: a varied value sets every robot's entry, so the probe's line listed four
slot names ('vmax[robot=0] = -1, vmax[robot=1] = -1, vmax[robot=2] = -1 and 1 more') for one number.
"""
from __future__ import annotations

import pytest

from support import REPO, run_mmgen

FLEET = REPO / "examples" / "mixed_fleet.toml"


def campaign(vary: str) -> str:
    return f'name = "probes"\nseed = 0\n[base]\nscenario = "{FLEET}"\n[vary]\n{vary}\n[run]\nend_time = 0.2\n'


@pytest.mark.parametrize("vary, lines", [
    # several bad values on several axes, one in the middle of its list, one at its start
    ("vmax = [4.0, -1.0, 6.0, 0.0]\nphi_max = [2.0, 0.5]",
     ["[vary] vmax = -1.0: parameter vmax must be > 0, got -1 (every one of its 4 entries)",
      "[vary] vmax = 0.0: parameter vmax must be > 0, got 0 (every one of its 4 entries)",
      "[vary] phi_max = 2.0: parameter phi_max must be in (0, pi/2), got 2 (every one of its 4 entries)"]),
    # the only value of its axis (the base probe took it too: said once, under its label)
    ("wmax = [-3.0]", ["[vary] wmax = -3.0: parameter wmax must be > 0, got -3 (every one of its 12 entries)"]),
    # distributions: their extremes are probed
    ("limit_floor = { uniform = [-1.0, 0.5] }",
     ["[vary] limit_floor = -1.0: parameter limit_floor must be >= 0, got -1 (every one of its 4 entries)"]),
])
def test_each_bad_varied_value_is_one_line_under_its_label(tmp_path, vary, lines):
    (tmp_path / "c.toml").write_text(campaign(vary))
    proc = run_mmgen("campaign", "c.toml", "--output", "out", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    said = proc.stderr.strip().splitlines()
    assert said == [f"c.toml: {line}" for line in lines] + [f"c.toml: {len(lines)} problem" + "s" * (len(lines) > 1)]
    assert not (tmp_path / "out").exists()


def test_one_robots_bad_value_is_still_named_by_its_slot(tmp_path):
    """A per-robot list with one bad entry (vary.scale keeps the per-robot values): the slot names stay."""
    (tmp_path / "c.toml").write_text(campaign("[vary.scale]\nvmax = [1.0, -1.0]"))
    proc = run_mmgen("campaign", "c.toml", "--output", "out", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert ("[vary.scale] vmax = -1.0: parameter vmax must be > 0: vmax[robot=0] = -5, vmax[robot=1] = -5, "
            "vmax[robot=2] = -4 and 1 more") in proc.stderr
