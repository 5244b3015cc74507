"""Campaigns without a cluster: files, expansion, the store, the CLI as a user runs it."""
from __future__ import annotations

import math
import textwrap

import numpy as np
import pyarrow.parquet as pq
import pytest

from support import canonical, field_values, run_mmgen, small_campaign
from mmgen.runtime.campaign import (CampaignError, Store, campaign_from_toml, make_runs, run_campaign,
                                    untimed)
from mmgen.runtime.campaign.report import wilson
from mmgen.runtime.result import load_result
from mmgen.runtime.scenario import NEW_SCENARIO_DEFAULTS, PAPER_L
from mmgen.runtime.scenario.random import random_scenario
from mmgen.shape import Shape

SMALL = Shape(1, 1, 1, 0)


@pytest.fixture
def cache_env(solver_dir, monkeypatch):
    monkeypatch.setenv("MMGEN_CACHE_DIR", str(solver_dir))
    return solver_dir


# ------------------------------------------------------------ the file

def test_grid_and_replicates_expand_in_order_with_ids():
    spec = campaign_from_toml(small_campaign(3, "[sampling]\nreplicates = 2\n"))
    runs = spec.runs()
    assert len(runs) == 3 * 2 * 2
    assert [r.run_id for r in runs[:3]] == ["000000", "000001", "000002"]
    cells = [(dict(r.values)["seed"], dict(r.values)["limit_floor"], r.replicate) for r in runs]
    assert cells[:4] == [(0, 0.0, 0), (0, 0.0, 1), (0, 0.5, 0), (0, 0.5, 1)]
    assert all(r.seed == dict(r.values)["seed"] for r in runs)


def test_draws_depend_on_the_run_id_only():
    text = textwrap.dedent("""\
        seed = 3
        [base]
        random = { robots = 1, links = 1 }
        [vary]
        vmax = { log_uniform = [2.0, 8.0] }
        alpha = { uniform = [0.01, 0.1] }
        [sampling]
        replicates = 50
        """)
    runs = campaign_from_toml(text).runs()
    again = campaign_from_toml(text).runs()
    vmax = [dict(r.values)["vmax"] for r in runs]
    assert vmax == [dict(r.values)["vmax"] for r in again]
    assert all(2.0 <= v <= 8.0 for v in vmax) and len(set(vmax)) == 50
    # run k draws from SeedSequence(3, spawn_key=(k,)) whatever else the campaign holds
    k = 17
    draw = np.random.default_rng(np.random.SeedSequence(3, spawn_key=(k,)).spawn(2)[1])
    assert vmax[k] == math.exp(draw.uniform(math.log(2.0), math.log(8.0)))
    # layout seeds are drawn per run too (the seed is not varied): distinct layouts
    assert len({r.seed for r in runs}) == 50


@pytest.mark.parametrize("runs, workers", [(200, 2), (200, 1), (4800, 2), (7, 3), (1, 2), (0, 2)])
def test_default_batches_shrink_so_no_worker_idles_at_the_end(runs, workers):
    from mmgen.runtime.campaign.dask import batches

    todo = list(range(runs))
    groups = batches(todo, workers)
    assert [k for g in groups for k in g] == todo                     # every run once, in order
    sizes = [len(g) for g in groups]
    assert all(1 <= s <= 64 for s in sizes)
    assert sizes == sorted(sizes, reverse=True)                       # largest first
    if runs >= 4 * workers:
        # the tail: the last batches are single runs, so the last worker to finish waits at most one run
        assert sizes[-workers:] == [1] * workers
        # guided: each batch is 1/(2 workers) of what is left, rounded up (64 at most)
        left = runs
        for size in sizes:
            assert size == min(64, math.ceil(left / (2 * workers)))
            left -= size


def test_a_given_batch_size_is_kept():
    from mmgen.runtime.campaign.dask import batches

    assert [len(g) for g in batches(list(range(11)), 2, batch_size=4)] == [4, 4, 3]


def test_bad_campaign_lists_every_problem_at_once(tmp_path, cache_env):
    bad = tmp_path / "bad.toml"
    bad.write_text(textwrap.dedent("""\
        seeed = 1
        [base]
        random = { robots = 0, links = 1 }
        [vary]
        seed = { range = [0, 0] }
        speed = [1, 2]
        limit_floor = { log_uniform = [-1.0, 2.0] }
        [run]
        end_time = "long"
        method = "euler"
        """))
    result = run_mmgen("campaign", bad, "--output", tmp_path / "out")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    for expected in ("unknown key 'seeed'", "[base] random robots: expected an integer >= 1",
                     "[vary] seed range: [0, 0] holds no value", "[vary] speed: unknown key",
                     "[vary] limit_floor log_uniform: low must be > 0", "[run] end_time: expected a number > 0, got the string",
                     "[run] method: expected one of c,"):
        assert any(expected in line for line in lines), (expected, lines)
    assert lines[-1].endswith("7 problems") and "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


# The campaign file is read by the scenario file's rules (runtime/base/toml_read.py): the same
# fault gets the same one line, with "campaign" for "scenario".
CAMPAIGN_BYTES = {
    "latin1": ("# Deux robots \u00e0 2 bras\n".encode("latin-1") + small_campaign().encode(),
               "is not UTF-8 text: byte 0xE0 at line 1, column 15 (Latin-1 or another encoding?); save it as UTF-8"),
    "utf16": (small_campaign().encode("utf-16"), "is UTF-16 text (it starts with the byte-order mark FF FE); "
              "save it as UTF-8"),
    "binary": (bytes(range(256)), "is not a text file (a NUL byte at offset 0); a campaign is UTF-8 TOML text"),
    "deep-array": (b"x = " + b"[" * 5000 + b"]" * 5000 + b"\n", "not valid TOML here: arrays or inline tables "
                   "nested too deeply (a campaign nests at most 16 levels)"),
    "deep-but-parsable": (b"name = " + b"[" * 200 + b"1" + b"]" * 200 + b"\n",
                          "name" + "[0]" * 15 + ": nested more than 16 levels deep (a campaign needs 6: "
                          "[vary.scale] key = {form = [...]})"),
}


@pytest.mark.parametrize("kind", sorted(CAMPAIGN_BYTES))
def test_a_campaign_file_that_is_not_utf8_toml_is_one_line(tmp_path, kind):
    from mmgen.runtime.campaign import read_campaign

    data, line = CAMPAIGN_BYTES[kind]
    path = tmp_path / "c.toml"
    path.write_bytes(data)
    with pytest.raises(CampaignError) as caught:
        read_campaign(path)
    assert caught.value.problems == [line] and caught.value.exit_status == 2
    assert str(caught.value) == f"{path}: {line}"
    with pytest.raises(CampaignError) as caught:              # the same from its bytes
        campaign_from_toml(data, "c.toml")
    assert caught.value.problems == [line]


def test_a_campaign_path_that_is_not_a_readable_file_is_one_line(tmp_path):
    from mmgen.runtime.campaign import read_campaign

    for path, line in {tmp_path: "is a folder, expected a campaign TOML file",
                       tmp_path / "missing.toml": "the campaign file does not exist"}.items():
        with pytest.raises(CampaignError) as caught:
            read_campaign(path)
        assert caught.value.problems == [line] and caught.value.exit_status == 2


def test_a_campaign_file_with_a_utf8_bom_is_read(tmp_path):
    from mmgen.runtime.campaign import read_campaign

    path = tmp_path / "c.toml"
    path.write_bytes(b"\xef\xbb\xbf" + small_campaign(2).encode())
    assert read_campaign(path).name == "small" and len(read_campaign(path).runs()) == 4


def test_unknown_campaign_keys_are_listed_as_scenario_keys_are():
    text = small_campaign(2, "[sampling]\nreplicate = 2\n[record]\nresult = \"all\"\n").replace(
        "end_time = 20.0", "end_time = 20.0\ntarget_radius = -1")
    with pytest.raises(CampaignError) as caught:
        campaign_from_toml(text)
    assert caught.value.problems == [
        "[sampling]: unknown key 'replicate' (did you mean 'replicates'? expected one of: replicates)",
        "[run] target_radius: expected a number > 0, got -1",
        "[record]: unknown key 'result' (did you mean 'results'? expected one of: results)"]


def test_values_the_model_refuses_are_reported_by_the_scenario_validation():
    text = small_campaign(2).replace("limit_floor = [0.0, 0.5]", "limit_floor = [-1.0, 0.5]\nvmax = [0.0]")
    with pytest.raises(CampaignError) as caught:
        campaign_from_toml(text)
    problems = caught.value.problems
    assert any(p.startswith("[vary] limit_floor = -1.0") and "parameter limit_floor must be >= 0" in p
               for p in problems), problems
    assert any(p.startswith("[vary] vmax = 0.0") and "parameter vmax must be > 0" in p for p in problems), problems


def test_a_scenario_base_reports_the_scenario_files_problems(tmp_path):
    from mmgen.runtime.commands.scenario import example_text

    text = example_text()
    assert "size = [20.0, 12.0]" in text
    (tmp_path / "base.toml").write_text(text.replace("size = [20.0, 12.0]", "size = [20.0, -1.0]"))
    with pytest.raises(CampaignError) as caught:
        campaign_from_toml('[base]\nscenario = "base.toml"\n', base_dir=tmp_path)
    assert any("[base] scenario base.toml:" in p and "size[1]" in p for p in caught.value.problems)


def test_every_status_of_a_run_has_its_word():
    from mmgen.runtime.campaign.schema import STATUS_WORDS
    from mmgen.runtime.result import STATUSES

    # an interrupted run is never a row (run_one raises instead)
    assert set(STATUSES) - {"interrupted"} <= set(STATUS_WORDS)
    assert set(STATUS_WORDS.values()) == {"arrived", "stalled", "settling", "time limit", "left the domain",
                                          "step collapse", "error",
                                          # a sampled run's ends ([implementation], issue 19)
                                          "contact", "speed limit", "joint limit"}


def test_wilson_interval_closed_forms():
    # p = 0: the upper end is z^2 / (n + z^2); p = 1/2 is symmetric about 1/2
    z = 1.959963984540054
    assert wilson(0, 20) == (0.0, pytest.approx(z * z / (20 + z * z), rel=1e-12))
    low, high = wilson(10, 20)
    assert low + high == pytest.approx(1.0, abs=1e-12)
    assert wilson(0, 0) == (0.0, 1.0)


# ------------------------------------------------------------ runs and the store

def test_resume_runs_only_the_missing_and_never_duplicates(tmp_path, solver_dir):
    runs = make_runs([random_scenario(SMALL, s) for s in range(5)], settings={"end_time": 10.0})
    store = Store(tmp_path / "s")                  # varied columns taken from the first rows
    run_campaign(runs[:2], store, solver_output=solver_dir)
    seen = []
    run_campaign(runs, store, solver_output=solver_dir, on_rows=lambda rows: seen.extend(r["run_id"] for r in rows))
    assert seen == [r.run_id for r in runs[2:]]
    run_campaign(runs, store, solver_output=solver_dir)              # nothing left
    table = Store(tmp_path / "s").table()
    assert sorted(table.column("run_id").to_pylist()) == [r.run_id for r in runs]
    assert table.column("end_time").to_pylist() == [10.0] * 5
    assert store.write(store.rows()) == 0                               # a row is stored once


def test_read_runs_gives_every_row_in_run_id_order_as_pandas_or_arrow(tmp_path, solver_dir, monkeypatch):
    """The README's loader: the rows written, sorted, as a DataFrame with pandas and a Table without."""
    import builtins

    import pyarrow as pa

    from mmgen.runtime.campaign import StoreError, read_runs

    runs = make_runs([random_scenario(SMALL, s) for s in range(3)], settings={"end_time": 5.0})
    store = Store(tmp_path / "s")
    run_campaign([runs[2], runs[0]], store, solver_output=solver_dir)    # written out of order
    run_campaign(runs, store, solver_output=solver_dir)
    stored = {r["run_id"]: r["status"] for r in Store(tmp_path / "s").rows()}
    real_import = builtins.__import__

    def without_pandas(name, *args, **kwargs):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("no pandas here")
        return real_import(name, *args, **kwargs)
    monkeypatch.setattr(builtins, "__import__", without_pandas)
    table = read_runs(tmp_path / "s")
    assert isinstance(table, pa.Table)
    assert table.column("run_id").to_pylist() == sorted(stored)
    assert table.column("status").to_pylist() == [stored[k] for k in sorted(stored)]
    monkeypatch.setattr(builtins, "__import__", real_import)
    pandas = pytest.importorskip("pandas", reason="the DataFrame branch needs pandas ('.[analysis]')")
    frame = read_runs(tmp_path / "s")
    assert isinstance(frame, pandas.DataFrame) and list(frame["run_id"]) == sorted(stored)
    with pytest.raises(StoreError, match="not a campaign folder"):
        read_runs(tmp_path)


def test_a_run_that_raises_is_an_error_row_and_the_campaign_goes_on(tmp_path, solver_dir):
    good = make_runs([random_scenario(SMALL, 0), random_scenario(SMALL, 1)], settings={"end_time": 5.0})
    # the paper's L: no detours, so that the method is what breaks (scipy methods take no detours)
    broken = make_runs([random_scenario(SMALL, 2, defaults=PAPER_L)], method="nonsense", ids=["broken"])
    store = run_campaign([good[0], broken[0], good[1]], Store(tmp_path / "s"), solver_output=solver_dir)
    rows = {r["run_id"]: r for r in store.rows()}
    assert set(rows) == {"000000", "000001", "broken"}
    assert rows["broken"]["status"] == "error" and "nonsense" in rows["broken"]["message"]
    assert rows["000000"]["status"] != "error" and rows["000001"]["status"] != "error"


def test_overrides_reach_the_run_array_ones_too(tmp_path, solver_dir):
    scenario = random_scenario(Shape(2, 1, 1, 0), 0)
    block = np.full((2, 1), 0.25)                       # one robot's gamma block (bodies x ellipses)
    runs = make_runs([scenario], parameters={"gamma": block, "limit_floor": 0.5}, scales={"delta": 2.0},
                     settings={"end_time": 4.0}, id_prefix="t1-")
    built = runs[0].scenario()
    view, base = built.view(), scenario.view()
    assert runs[0].run_id == "t1-000000" and built.settings.end_time == 4.0
    assert [robot.limit_floor for robot in view.robots()] == [0.5, 0.5]
    assert np.array_equal(field_values(built, "gamma"), np.full(4, 0.25))
    assert np.array_equal(field_values(built, "delta"),
                          2.0 * field_values(scenario, "delta"))
    row = run_campaign(runs, Store(tmp_path / "s"), solver_output=solver_dir).rows()[0]
    assert row["limit_floor"] == 0.5 and row["scale.delta"] == 2.0 and "gamma" not in row
    assert [robot.limit_floor for robot in base.robots()] == [NEW_SCENARIO_DEFAULTS.limit_floor] * 2  # left as it was


def test_row_is_the_whole_run(tmp_path, solver_dir):
    """Row numbers against the same run's exact account and its samples (which can only miss extremes)."""
    from mmgen.runtime.run.simulate import simulate

    scenario = random_scenario(Shape(2, 2, 1, 1), 3)
    run = make_runs([scenario], settings={"end_time": 30.0})[0]
    row = run_campaign([run], Store(tmp_path / "s"), solver_output=solver_dir).rows()[0]
    result = simulate(run.scenario(), solver_output=solver_dir)
    account = result.account
    assert row["accounting"] == "exact"
    assert row["steps"] == account.steps_accepted == result.statistics["accepted"]
    assert row["rhs_calls"] == account.rhs_evaluations
    assert row["lyapunov_start"] == account.lyapunov_start == result.lyapunov[0]
    assert row["lyapunov_end"] == account.lyapunov_end and row["lyapunov_rise"] == account.lyapunov_largest_rise
    minima = account.family_minimum()
    for family in ("wall", "ellipse", "rod", "robot_pair", "speed", "joint"):
        e = minima[family]
        assert (row[f"min_{family}"], row[f"min_{family}_time"], row[f"min_{family}_pair"]) == (e.value, e.time,
                                                                                                 e.text)
        assert row[f"min_{family}"] <= result.clearance[family].min()
    assert row["min_clearance"] == min(minima[f].value for f in ("wall", "ellipse", "rod", "robot_pair"))
    u = np.abs(result.controls).reshape(len(result.t), 2, 4)
    assert row["peak_control"] == [account.peak_control(i).value for i in range(2)]
    assert all(row["peak_control"][i] >= u[:, i].max() for i in range(2))
    assert row["peak_speed"] == [account.peak_speed(i).value for i in range(2)]
    assert np.array_equal(row["arrival_time"], account.arrival_time, equal_nan=True)
    assert row["final_x"] == [result.states[-1][0], result.states[-1][9]]     # 2n + 5 = 9 per robot
    assert row["success"] == (result.status == "arrived")
    # the campaign drops the dense output (record "none"): every column but the timings is the same
    from mmgen.runtime.campaign.schema import TIMING, row_from_result

    full = row_from_result(run, result, 0.0, "", 0.0)
    assert set(full) == set(row)
    for key in set(row) - set(TIMING):
        assert np.array_equal(np.asarray(row[key], dtype=object), np.asarray(full[key], dtype=object)), key


# ------------------------------------------------------------ the command

def test_campaign_command_then_show_reproduces_a_row_bit_for_bit(tmp_path, cache_env):
    (tmp_path / "c.toml").write_text(small_campaign(2, '[record]\nresults = "all"\n'))
    out = tmp_path / "out"
    result = run_mmgen("campaign", tmp_path / "c.toml", "--output", out, "--workers", "0")
    assert result.returncode == 0, result.stderr
    assert "success" in result.stdout and (out / "report.md").is_file()
    assert (out / "figures" / "success_vs_limit_floor.png").is_file()
    rows = {r["run_id"]: r for r in pq.read_table(out / "runs").to_pylist()}
    assert sorted(rows) == ["000000", "000001", "000002", "000003"]
    row = rows["000003"]
    shown = run_mmgen("campaign", "show", out, "3", "-o", tmp_path / "run3.toml")
    assert shown.returncode == 0, shown.stderr
    sim = run_mmgen("simulate", tmp_path / "run3.toml", "-o", tmp_path / "run3.npz", "-q")
    assert sim.returncode == (0 if row["success"] else 1), sim.stderr      # the row's verdict, again
    again = load_result(tmp_path / "run3.npz")
    kept = load_result(out / "results" / "000003.npz")
    for result_ in (again, kept):
        assert list(result_.arrival_time) == pytest.approx(row["arrival_time"], abs=0, nan_ok=True)
        assert list(result_.final_error) == row["final_error"]
        assert result_.statistics["accepted"] == row["steps"]
        assert float(result_.t[-1]) == row["final_time"]
    assert np.array_equal(again.states, kept.states)


def test_a_second_run_into_the_same_folder_needs_resume(tmp_path, cache_env):
    (tmp_path / "c.toml").write_text(small_campaign(1, end_time=5.0))
    out = tmp_path / "out"
    assert run_mmgen("campaign", tmp_path / "c.toml", "-o", out, "-w", "0", "-q").returncode == 0
    refused = run_mmgen("campaign", tmp_path / "c.toml", "-o", out, "-w", "0", "-q")
    assert refused.returncode == 2 and "--resume" in refused.stderr
    (tmp_path / "d.toml").write_text(small_campaign(2, end_time=5.0))
    other = run_mmgen("campaign", tmp_path / "d.toml", "-o", out, "-w", "0", "-q", "--resume")
    assert other.returncode == 2 and "different campaign" in other.stderr
    resumed = run_mmgen("campaign", tmp_path / "c.toml", "-o", out, "-w", "0", "-q", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert len(pq.read_table(out / "runs")) == 2


def test_a_folder_of_results_schema_1_is_resumed_with_its_rows_kept(tmp_path, cache_env):
    """Schema 2 only added detours_taken (3: effort): a folder written before it resumes (the N = 16 science cells)."""
    import json

    from mmgen.runtime.campaign import SCHEMA_VERSION

    import pyarrow as pa

    (tmp_path / "c.toml").write_text(small_campaign(2, end_time=5.0))
    out = tmp_path / "out"
    assert run_mmgen("campaign", tmp_path / "c.toml", "-o", out, "-w", "0", "-q").returncode == 0
    # the folder as schema 1 left it, two of its four runs done: no detours_taken, manifest version 1
    table = pq.read_table(out / "runs")
    kept = table.filter(pa.compute.is_in(table["run_id"], pa.array(sorted(table["run_id"].to_pylist())[:2])))
    for part in (out / "runs").glob("part-*.parquet"):
        part.unlink()
    old = kept.drop_columns(["detours_taken"]).replace_schema_metadata({b"mmgen.campaign.schema_version": b"1"})
    pq.write_table(old, out / "runs" / "part-000000-0ld0ld00.parquet")
    manifest = json.loads((out / "manifest.json").read_text())
    (out / "manifest.json").write_text(json.dumps({**manifest, "schema_version": 1}))
    refused = run_mmgen("campaign", tmp_path / "c.toml", "-o", out, "-w", "0", "-q")
    assert refused.returncode == 2 and "--resume" in refused.stderr
    resumed = run_mmgen("campaign", tmp_path / "c.toml", "-o", out, "-w", "0", "-q", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    rows = sorted(Store(out).rows(), key=lambda r: r["run_id"])
    assert [r["run_id"] for r in rows] == sorted(table["run_id"].to_pylist())        # none lost, none twice
    assert [r["detours_taken"] for r in rows] == [None, None, 0, 0]                  # not recorded, then 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["schema_version"] == SCHEMA_VERSION and manifest["rows_of_older_schemas"] == [1]
    (out / "manifest.json").write_text(json.dumps({**manifest, "schema_version": 7}))
    future = run_mmgen("campaign", tmp_path / "c.toml", "-o", out, "-w", "0", "-q", "--resume")
    assert future.returncode == 2 and f"results schema 7, this mmgen writes {SCHEMA_VERSION}" in future.stderr


def test_example_campaign_is_valid(tmp_path):
    result = run_mmgen("campaign", "--example", "-o", tmp_path / "e.toml")
    assert result.returncode == 0, result.stderr
    spec = campaign_from_toml((tmp_path / "e.toml").read_text())
    assert len(spec.runs()) == 40


def test_started_with_ctrl_c_ignored_it_stops_on_sigterm_with_143_and_the_rows_kept(tmp_path, cache_env):
    """`mmgen campaign ... &` in a script: SIGINT stays ignored as the shell meant; `kill` stops it."""
    import signal
    import subprocess

    from support import mmgen_command, signal_ignored, sigint_ignored, start, wait_until

    (tmp_path / "c.toml").write_text(small_campaign(100))
    out = tmp_path / "out"
    process = start(mmgen_command("campaign", tmp_path / "c.toml", "-o", out, "-w", "0", "-q"),
                    preexec_fn=sigint_ignored, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_until(lambda: (out / "runs").is_dir() and any((out / "runs").glob("part-*.parquet")), process,
                   "the first part file")
        assert signal_ignored(process.pid, signal.SIGINT)
        process.send_signal(signal.SIGINT)           # ignored by the kernel: nothing happens
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=600)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 143, stderr
    assert "interrupted" in stderr and "--resume" in stderr and "Traceback" not in stderr
    ids = pq.read_table(out / "runs").column("run_id").to_pylist()
    assert 0 < len(ids) < 200 and len(ids) == len(set(ids))
