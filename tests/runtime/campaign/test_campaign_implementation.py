"""Campaigns of the sampled loop: [implementation] for every run, its fields in [vary], noise per run.

Planted bugs caught: noise drawn from a generator shared by the runs of a worker (rows then depend
on the worker count), replicates measuring the same noise, a varied field not reaching the run.
"""
from __future__ import annotations

import textwrap

import pytest

from mmgen.runtime.campaign import Store, campaign_from_toml
from support import canonical, run_mmgen

@pytest.fixture
def cache_env(solver_dir, monkeypatch):
    monkeypatch.setenv("MMGEN_CACHE_DIR", str(solver_dir))
    return solver_dir


CAMPAIGN = textwrap.dedent("""\
    name = "noisy"
    seed = 11
    [base]
    random = { robots = 1, links = 1, ellipses = 1, rods = 0 }
    [vary]
    control_period = [0.01, 0.02]
    [sampling]
    replicates = 2
    [implementation]
    noise_position = 0.002
    noise_angle = 0.002
    noise_speed = 0.002
    accel_limit = 2.0
    [run]
    end_time = 8.0
    detours = 0
    """)


def test_the_rows_do_not_depend_on_the_number_of_workers(tmp_path, cache_env):
    (tmp_path / "c.toml").write_text(CAMPAIGN)
    rows = {}
    for workers in ("0", "2"):
        out = tmp_path / f"w{workers}"
        proc = run_mmgen("campaign", tmp_path / "c.toml", "-o", out, "-w", workers, "-q")
        assert proc.returncode in (0, 1), proc.stderr
        rows[workers] = canonical(Store(out).rows())
    assert rows["0"] == rows["2"]
    assert [r["control_period"] for r in rows["0"]] == [0.01, 0.01, 0.02, 0.02]
    assert all(r["status"] != "error" for r in rows["0"]), [r["message"] for r in rows["0"]]
    # the limit acted: every robot spent time saturated, and its effort is counted
    assert all(r["saturated_time"][0] > 0 and r["effort"][0] > 0 for r in rows["0"]), rows["0"]


def test_each_run_measures_its_own_noise_and_a_given_seed_is_kept():
    spec = campaign_from_toml(CAMPAIGN)
    seeds = [dict(run.implementation)["noise_seed"] for run in spec.runs()]
    assert len(set(seeds)) == len(seeds)
    assert seeds == [dict(run.implementation)["noise_seed"] for run in campaign_from_toml(CAMPAIGN).runs()]
    fixed = campaign_from_toml(CAMPAIGN.replace("accel_limit = 2.0", "accel_limit = 2.0\nnoise_seed = 5"))
    assert {dict(run.implementation)["noise_seed"] for run in fixed.runs()} == {5}
    scenario = spec.runs()[2].scenario()
    assert scenario.implementation.control_period == 0.02 and scenario.implementation.accel_limit == 2.0


def test_bad_implementation_values_are_refused_every_one_at_once():
    from mmgen.runtime.campaign import CampaignError

    text = CAMPAIGN.replace("accel_limit = 2.0", "accel_limit = -1\ndelay = \"soon\"\nlatency = 3")
    try:
        campaign_from_toml(text)
    except CampaignError as exc:
        message = str(exc)
    else:
        raise AssertionError("accepted")
    assert "accel_limit: expected a number > 0" in message and "delay: expected" in message
    assert "latency" in message
    negative = CAMPAIGN.replace("control_period = [0.01, 0.02]", "control_period = [0.01, -0.02]")
    try:
        campaign_from_toml(negative)
    except CampaignError as exc:
        assert "control_period" in str(exc) and "-0.02" in str(exc), str(exc)
    else:
        raise AssertionError("accepted a negative period")


def test_a_bad_varied_value_is_said_once_under_the_value_that_caused_it():
    """The base probe takes every varied implementation field's first extreme, so a bad first value
    showed under [base], under its own [vary] line and under every other axis's probe."""
    from mmgen.runtime.campaign import CampaignError

    text = CAMPAIGN.replace("control_period = [0.01, 0.02]",
                            "accel_limit = [-1.0, 5.0]\narrival_speed = [0.001, 0.01]").replace(
        "accel_limit = 2.0", "control_period = 0.01")
    with pytest.raises(CampaignError) as caught:
        campaign_from_toml(text)
    problems = caught.value.problems
    assert [p for p in problems if "accel_limit" in p] == [
        "[vary] accel_limit = -1.0: [implementation] accel_limit: expected a number > 0 (inf: no limit), got -1"]
    assert len(problems) == 1, problems
    fixed = CAMPAIGN.replace("noise_speed = 0.002", "noise_speed = 0.002\ndelay = -1.0")
    with pytest.raises(CampaignError) as caught:              # a fixed bad value: once, as the table's
        campaign_from_toml(fixed)
    assert len([p for p in caught.value.problems if "delay" in p]) == 1, caught.value.problems


def test_a_campaign_of_long_periods_reports_contacts_by_family(tmp_path, cache_env):
    """At T = 0.5 the held inputs drive robots into what they avoid: the rows and the report say into what."""
    text = CAMPAIGN.replace("control_period = [0.01, 0.02]", "control_period = [0.5]").replace(
        "replicates = 2", "replicates = 6")
    (tmp_path / "c.toml").write_text(text)
    out = tmp_path / "out"
    proc = run_mmgen("campaign", tmp_path / "c.toml", "-o", out, "-w", "0", "-q")
    assert proc.returncode in (0, 1), proc.stderr
    rows = Store(out).rows()
    ended = [r for r in rows if r["status"] in ("contact", "speed limit", "joint limit")]
    assert ended, [r["status"] for r in rows]
    for r in ended:
        assert r["event_family"] in ("wall", "ellipse", "rod", "robot_pair", "speed", "joint")
        assert r["event_time"] == r["final_time"] and r["event_time"] < 8.0
    report = (out / "report.md").read_text()
    assert "## Effort" in report
    contacts = [r for r in ended if r["status"] == "contact"]
    if contacts:
        assert "contact (" in report
