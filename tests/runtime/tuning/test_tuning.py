"""mmgen tune: the objective's order, the search space, the search (convergence, determinism, resume), the CLI.

The stalling scenario is a random (1, 1, 1, 2) layout whose robot, with the
layout's own weights, rests against rod 1 four units short of its target
(asserted below, so the tests cannot pass on a scenario that never stalled).
"""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from support import run_mmgen
from support import complete_lines, start, wait_until
from mmgen.layout import parameter_layout
from mmgen.shape import Shape
from mmgen.runtime.scenario.random import random_scenario
from mmgen.runtime.scenario import PAPER_L
from mmgen.runtime.scenario.toml_format import load_scenario, scenario_to_toml
from mmgen.runtime.run.simulate import simulate
from mmgen.runtime.tuning import (Journal, JournalError, ScenarioProblem, TuningError, apply_settings, parse_space,
                                  reference_clearances, tune)
from mmgen.runtime.tuning.evaluate import CampaignEvaluator, LocalEvaluator, run_outcome
from mmgen.runtime.tuning.objective import DEFAULT_CLEARANCE, RunOutcome, fleet_cost, run_cost

STALL_SHAPE, STALL_SEED = Shape(1, 1, 1, 2), 2


@pytest.fixture(scope="module")
def stalling(solver_dir):
    scenario = random_scenario(STALL_SHAPE, STALL_SEED, defaults=PAPER_L)
    result = simulate(scenario, solver_output=solver_dir)
    assert result.status == "stalled", result.message
    return scenario


@pytest.fixture
def stalling_file(stalling, tmp_path):
    path = tmp_path / "stalls.toml"
    path.write_text(scenario_to_toml(stalling))
    return path


def _problem(scenario, solver_dir):
    return ScenarioProblem(scenario, parse_space(None, scenario.shape),
                           reference_clearances(run_outcome(scenario, solver_dir)))


def _untimed(trials):
    return [(t.number, t.generation, t.x, t.cost, t.record) for t in trials]


# ------------------------------------------------------------ the objective

def _outcome(status="arrived", arrival=(10.0, 20.0), final=(0.01, 0.01), initial=(10.0, 10.0), minima=None):
    return RunOutcome(status=status, end_time=100.0, arrival_time=arrival, final_error=final,
                      initial_error=initial, minima=minima or {"wall": 1.0, "rod": 1.0})


def test_objective_ranks_arrival_then_clearance_then_progress():
    reference = {"wall": 0.5, "rod": 0.5}
    fast, slow = _outcome(arrival=(5.0, 30.0)), _outcome(arrival=(5.0, 60.0))
    assert run_cost(fast, reference) == 0.3 and run_cost(slow, reference) == 0.6   # last arrival / end time
    # a run 1 decade closer than the reference on rods: tier 1, s = 1 -> 1 + 1/2
    close = _outcome(arrival=(1.0, 2.0), minima={"wall": 1.0, "rod": 0.05})
    assert run_cost(close, reference) == pytest.approx(1.5, rel=1e-12)
    # not arrived: 2 + mean remaining fraction; robot 1 arrived (0), robot 2 at 4 of 10 -> 2.2
    stalled = _outcome(status="stalled", arrival=(3.0, math.nan), final=(0.0, 4.0))
    nearly = _outcome(status="stalled", arrival=(3.0, math.nan), final=(0.0, 1.0))
    assert run_cost(stalled, reference) == pytest.approx(2.2) and run_cost(nearly, reference) == pytest.approx(2.05)
    error = RunOutcome.failure("boom", 2, 100.0)
    order = sorted([error, stalled, close, slow, nearly, fast], key=lambda o: run_cost(o, reference))
    assert order == [fast, slow, close, nearly, stalled, error]
    # a fleet: fewer failures always wins, the mean cost breaks ties
    assert fleet_cost([fast, stalled], reference) < fleet_cost([slow, nearly, error], reference)
    assert fleet_cost([fast, fast], reference) < fleet_cost([fast, slow], reference) < 1.0
    # one failure costs more than any slowness: 1 + (0.3 + 2.05) / 2 / 3 against (0.6 + 0.6) / 2 / 3
    assert fleet_cost([fast, nearly], reference) == pytest.approx(1 + 2.35 / 6, rel=1e-12)
    assert fleet_cost([slow, slow], reference) == pytest.approx(0.2, rel=1e-12)


def test_reference_is_the_given_runs_clearance_or_the_default():
    arrived = _outcome(minima={"wall": 0.3, "ellipse": 0.2, "rod": 0.1, "robot_pair": 2.0, "speed": 1e-9})
    assert reference_clearances(arrived) == {"wall": 0.3, "ellipse": 0.2, "rod": 0.1, "robot_pair": 2.0}
    failed = _outcome(status="stalled")
    assert set(reference_clearances(failed).values()) == {DEFAULT_CLEARANCE}


# ------------------------------------------------------------ the search space

def test_settings_scale_exactly_their_family(stalling):
    space = parse_space({"alpha": "fixed", "xi": 0.5, "beta": [0.1, 10.0], "limit_floor": [1e-3, 1.0]},
                        stalling.shape)
    assert space.names == ("gamma", "sigma", "beta", "delta", "limit_floor")     # alpha, xi fixed; no phi
    settings = {"sigma": 0.25, "delta": 4.0, "limit_floor": 0.125}
    tuned = apply_settings(stalling, settings)
    layout = parameter_layout(stalling.shape)
    before, after = np.asarray(stalling.parameters), np.asarray(tuned.parameters)
    for f in layout:
        block = slice(f.offset, f.offset + f.size)
        if f.name in ("sigma", "delta"):
            np.testing.assert_array_equal(after[block], before[block] * settings[f.name])
        elif f.name == "limit_floor":
            assert after[block].tolist() == [0.125]
        else:
            np.testing.assert_array_equal(after[block], before[block])


def test_tuning_table_fixes_and_bounds(stalling):
    space = parse_space({"alpha": "fixed", "xi": 0.5, "beta": [0.1, 10.0], "limit_floor": [1e-3, 1.0]},
                        stalling.shape)
    assert "alpha" not in space.names and "xi" not in space.names
    beta = space.dimensions[space.names.index("beta")]
    assert (beta.low, beta.high) == (0.1, 10.0)
    assert beta.value(0.0) == pytest.approx(0.1) and beta.value(1.0) == pytest.approx(10.0)
    assert beta.value(beta.coordinate(1.0)) == pytest.approx(1.0)
    assert space.settings([0.5] * len(space))["xi"] == 0.5
    # phi has no terms for one robot: not searched
    assert "phi" not in space.names
    start = space.start(stalling)                            # the file's own setting: factor 1, eps at its floor
    assert space.settings(start)["beta"] == pytest.approx(1.0)
    assert space.settings(start)["limit_floor"] == pytest.approx(1e-3)


@pytest.mark.parametrize("table, words", [
    ({"alpa": "fixed"}, "unknown key 'alpa'"),
    ({"beta": [10.0, 1.0]}, "beta: expected low <= high"),
    ({"beta": [0.0, 1.0]}, "beta: expected [low, high] of numbers > 0"),
    ({"delta": "loose"}, "delta: expected \"fixed\", a number > 0 or [low, high], got 'loose'"),
    ({"xi": -1}, "xi: expected \"fixed\", a number > 0 or [low, high], got -1"),
    ({f: "fixed" for f in ("alpha", "gamma", "sigma", "beta", "xi", "delta", "limit_floor")}, "every family is fixed"),
])
def test_bad_tuning_tables(stalling, table, words):
    with pytest.raises(TuningError) as caught:
        parse_space(table, stalling.shape)
    assert len(caught.value.problems) == 1 and words in caught.value.problems[0]


# ------------------------------------------------------------ the search

def test_small_search_finds_a_converging_setting(stalling, solver_dir):
    run = tune(_problem(stalling, solver_dir), LocalEvaluator(solver_dir), budget=20, seed=0)
    best = run.best
    assert best.record["status"] == "arrived" and best.cost < 2.0
    # the tuned scenario, run on its own, arrives with the cost the search saw
    result = simulate(run.best_scenarios()[0], solver_output=solver_dir)
    assert result.status == "arrived"
    assert run_cost(run_outcome(run.best_scenarios()[0], solver_dir), run.problem.reference) == best.cost


def test_same_search_whatever_the_number_of_workers(stalling, solver_dir):
    distributed = pytest.importorskip("distributed")
    problem = _problem(stalling, solver_dir)
    here = tune(problem, LocalEvaluator(solver_dir), budget=12, seed=3)       # before any client exists
    other = tune(problem, LocalEvaluator(solver_dir), budget=12, seed=4)
    # two worker processes: the runs travel pickled, rows come back in completion order
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  silence_logs=50) as cluster, distributed.Client(cluster) as client:
        two = tune(problem, CampaignEvaluator(client, None, solver_dir), budget=12, seed=3)
        workers = len(client.scheduler_info()["workers"])
    assert workers == 2
    assert _untimed(here.trials) == _untimed(two.trials)
    assert len({t.cost for t in here.trials}) > 1                   # not a flat landscape: the order is tested
    assert _untimed(other.trials) != _untimed(here.trials)          # the seed matters


def test_given_setting_is_candidate_zero_and_wins_when_optimal():
    """A cost whose minimum is the given setting: the search ends on candidate 0, never below it."""
    from mmgen.runtime.tuning import StudySettings, search

    x0 = (0.3, 0.6, 0.45)
    handed = []

    def evaluate(xs, report, numbers):
        for j, x in enumerate(xs):
            handed.append(x)
            # None is the given setting: the best there is; every point costs more
            report(j, 0.0 if x is None else 1.0 + float(np.sum((np.asarray(x) - 0.5) ** 2)), {})

    trials = search(StudySettings(seed=5, dimension=3, x0=x0), evaluate, 30)
    assert handed[0] is None and handed.count(None) == 1           # only candidate 0 is the given one
    assert trials[0].given and trials[0].x == x0 and trials[0].generation == 0
    assert min(trials, key=lambda t: (t.cost, t.number)).number == 0
    # without it, the same search never sees the given setting and ends worse (what the injection buys)
    without = search(StudySettings(seed=5, dimension=3, x0=x0, given_first=False), evaluate, 30)
    assert not any(t.given for t in without) and min(t.cost for t in without) > 1.0


def test_candidate_zero_runs_the_layouts_own_weights(stalling, solver_dir):
    """Trial 0 is the scenario as given (limit_floor 0, which the log-space cube cannot hold), not x0."""
    problem = _problem(stalling, solver_dir)
    assert all(robot.limit_floor == 0.0 for robot in stalling.view().robots())
    assert problem.space.settings(problem.space.start(stalling))["limit_floor"] > 0    # x0 is clipped
    run = tune(problem, LocalEvaluator(solver_dir), budget=3, seed=0)
    first = run.trials[0]
    assert first.given and first.record["settings"] == {} and first.record["status"] == "stalled"
    assert first.cost == run_cost(run_outcome(stalling, solver_dir), problem.reference)
    assert not any(t.given for t in run.trials[1:])


def test_step_cap_ends_runs_as_step_limit_ranked_not_arrived(stalling, solver_dir):
    from dataclasses import replace

    free = tune(_problem(stalling, solver_dir), LocalEvaluator(solver_dir), budget=6, seed=0)
    capped_problem = replace(_problem(stalling, solver_dir), max_steps=40)
    capped = tune(capped_problem, LocalEvaluator(solver_dir), budget=6, seed=0)
    for trial in capped.trials:                                     # 40 step attempts bring no robot home
        assert trial.record["status"] == "step limit", trial.record
        assert "gave up after max_steps = 40 step attempts" in trial.record["message"]
        assert 2.0 <= trial.cost <= 3.0                             # tier 2: ranked by the way still to go
    assert all(t.record["status"] != "step limit" for t in free.trials)
    # a cap no run reaches changes nothing: the same search, bit for bit
    roomy = tune(replace(_problem(stalling, solver_dir), max_steps=10**6), LocalEvaluator(solver_dir), budget=6,
                 seed=0)
    assert [(t.x, t.cost) for t in roomy.trials] == [(t.x, t.cost) for t in free.trials]


class _Counting:
    """A local evaluator that counts runs and can be interrupted after a number of them."""

    def __init__(self, solver_dir, stop_after=None):
        self.inner, self.runs, self.stop_after = LocalEvaluator(solver_dir), 0, stop_after

    def __call__(self, requests, report):
        def counted(k, outcome):
            if self.stop_after is not None and self.runs >= self.stop_after:
                raise KeyboardInterrupt
            self.runs += 1
            report(k, outcome)

        self.inner(requests, counted)


def test_resume_continues_the_same_search(stalling, solver_dir, tmp_path):
    problem = _problem(stalling, solver_dir)
    whole = tune(problem, LocalEvaluator(solver_dir), budget=14, seed=1, journal=tmp_path / "whole.jsonl")
    journal = tmp_path / "cut.jsonl"
    first = _Counting(solver_dir, stop_after=6)                     # Ctrl-C in the middle of round 0
    cut = tune(problem, first, budget=14, seed=1, journal=journal)
    assert cut.interrupted and len(cut.trials) == 6
    with open(journal, "ab") as handle:                             # a crash mid-append: a torn line
        handle.write(b'{"kind": "trial", "numb')
    second = _Counting(solver_dir)
    resumed = tune(problem, second, budget=14, seed=1, journal=journal)
    assert not resumed.interrupted and second.runs == 14 - 6          # only what was missing ran
    assert _untimed(resumed.trials) == _untimed(whole.trials)
    assert resumed.trials[0].given and [t.given for t in resumed.trials].count(True) == 1
    assert len(Journal(journal).read()[1]) == 14
    # a journal of another search is refused
    with pytest.raises(JournalError, match="belongs to another search"):
        tune(problem, LocalEvaluator(solver_dir), budget=14, seed=2, journal=journal)


def test_stored_rows_are_read_back_not_rerun(stalling, solver_dir, tmp_path):
    """A search interrupted between a run's row and its trial's journal line finds the row on resume."""
    from mmgen.runtime.campaign import Store
    from mmgen.runtime.tuning.evaluate import Request

    requests = [Request(f"r{k}", 0, stalling, (("sigma", factor),)) for k, factor in enumerate((0.5, 0.01))]
    first, again = {}, {}
    CampaignEvaluator(None, Store(tmp_path), solver_dir)(requests, lambda k, o: first.__setitem__(k, o.as_dict()))
    parts = sorted((tmp_path / "runs").glob("part-*.parquet"))
    assert len(parts) == 2
    CampaignEvaluator(None, Store(tmp_path), solver_dir)(requests, lambda k, o: again.__setitem__(k, o.as_dict()))
    assert again == first and sorted((tmp_path / "runs").glob("part-*.parquet")) == parts
    assert first[0] != first[1]                                     # two different runs


# ------------------------------------------------------------ the command

def test_cli_tunes_a_stalling_scenario(stalling, stalling_file, solver_dir, tmp_path):
    tuned = tmp_path / "tuned.toml"
    with open(stalling_file, "a") as handle:
        handle.write('\n[tuning]\nalpha = "fixed"\nxi = 0.5\nbeta = [0.1, 10.0]\n')
    done = run_mmgen("tune", stalling_file, "-o", tuned, "--budget", 20, "--solver-dir", solver_dir, "-q")
    assert done.returncode == 0, done.stderr
    data = tomllib.loads(tuned.read_text())                         # valid TOML
    assert data["tuning"] == {"alpha": "fixed", "xi": "fixed", "beta": [0.1, 10.0]}   # xi's factor is baked in
    result = load_scenario(tuned)                                   # same format: mmgen reads it back
    assert result.shape == STALL_SHAPE
    layout = parameter_layout(STALL_SHAPE)
    given, got = np.asarray(stalling.parameters), np.asarray(result.parameters)
    alpha, xi = layout["alpha"], layout["xi"]
    np.testing.assert_array_equal(got[alpha.offset:alpha.offset + alpha.size],
                                  given[alpha.offset:alpha.offset + alpha.size])
    np.testing.assert_allclose(got[xi.offset:xi.offset + xi.size], 0.5 * given[xi.offset:xi.offset + xi.size],
                               rtol=1e-15)
    ran = run_mmgen("simulate", tuned, "-o", tmp_path / "run.npz", "--solver-dir", solver_dir, "-q")
    assert ran.returncode == 0, ran.stderr                          # every robot arrives
    report = tmp_path / "tuned.tuning"
    text = (report / "report.md").read_text()
    assert "## Best per round" in text and "status: arrived" in text and "status: stalled" in text
    from PIL import Image
    with Image.open(report / "objective.png") as image:     # a real PNG; what it draws: test_tuning_report.py
        assert image.format == "PNG" and min(image.size) > 100
    lines = (report / "trials.csv").read_text().splitlines()
    assert len(lines) == 21
    import csv
    rows = list(csv.DictReader(lines))
    assert [r["given"] for r in rows] == ["1"] + ["0"] * 19            # candidate 0 ran the file's own weights
    assert rows[0]["delta"] == rows[0]["sigma"] == "" and rows[1]["delta"] != ""
    # item 9 of issue 23: a best setting at an end of its range is named, in the report and on stderr
    best = min(rows, key=lambda r: (float(r["cost"]), int(r["number"])))
    bounds = {"beta": (0.1, 10.0), **{name: (0.01, 100.0) for name in ("gamma", "sigma", "phi", "delta")},
              "limit_floor": (1e-4, 1.0)}
    for name, (low, high) in bounds.items():
        if name not in best or best[name] == "":
            continue
        u = (np.log10(float(best[name])) - np.log10(low)) / (np.log10(high) - np.log10(low))
        at_edge = u <= 0.05 or u >= 0.95
        assert (f"mmgen tune: warning: {name} " in done.stderr) == at_edge, (name, u, done.stderr)
        assert (f"- {name} " in text and "sits at the" in text) == at_edge, name
    again = run_mmgen("tune", stalling_file, "-o", tuned, "--budget", 20, "--solver-dir", solver_dir, "-q")
    assert again.returncode == 2 and "exists" in again.stderr


def test_a_best_setting_at_an_end_of_its_range_is_named_with_a_wider_range():
    from mmgen.runtime.tuning.space import BOUND_MARGIN, Dimension, SearchSpace

    space = SearchSpace((Dimension("sigma", 0.01, 100.0), Dimension("beta", 0.01, 100.0),
                         Dimension("limit_floor", 1e-4, 1.0), Dimension("delta", 0.01, 100.0)))
    # sigma x0.0127 and beta x0.0146 (the run): 0.026 and 0.041 of the 4 decades from 0.01
    u = [np.log10(1.27) / 4, np.log10(1.46) / 4, 1.0 - BOUND_MARGIN / 2, 0.5]
    lines = space.at_bounds(u)
    assert lines == [
        "sigma factor 0.0127 sits at the lower bound 0.01 of its search range [0.01, 100]: the best setting may "
        "lie beyond it; widen the range in the scenario's [tuning] table (sigma = [0.001, 100]) and search again",
        "beta factor 0.0146 sits at the lower bound 0.01 of its search range [0.01, 100]: the best setting may "
        "lie beyond it; widen the range in the scenario's [tuning] table (beta = [0.001, 100]) and search again",
        "limit_floor value 0.794 sits at the upper bound 1 of its search range [0.0001, 1]: the best setting may "
        "lie beyond it; widen the range in the scenario's [tuning] table (limit_floor = [0.0001, 10]) and search "
        "again"]
    assert space.at_bounds([0.06, 0.94, 0.5, 0.5]) == [] and space.at_bounds(None) == []


def test_cli_budget_one_keeps_the_given_weights_exactly(stalling, stalling_file, solver_dir, tmp_path):
    """Only candidate 0: the tuned file is the given scenario (limit_floor 0 kept, not x0's clipped 1e-4)."""
    tuned = tmp_path / "tuned.toml"
    done = run_mmgen("tune", stalling_file, "-o", tuned, "--budget", 1, "--solver-dir", solver_dir, "-q")
    assert done.returncode == 1, done.stderr                        # the given weights stall
    assert f"set [run] detours = 2 in {tuned}" in done.stderr           # ... and what frees such a stall
    result = load_scenario(tuned)
    np.testing.assert_array_equal(np.asarray(result.parameters), np.asarray(stalling.parameters))
    assert "no candidate did better than its own weights" in result.description
    text = (tmp_path / "tuned.tuning" / "report.md").read_text()
    assert "Best trial 0 (generation 0)" in text and "the given setting itself (candidate 0)" in text


@pytest.mark.parametrize("edit, args, words", [
    (None, ["--budget", "0"], "--budget: expected a whole number >= 1, got 0"),
    (None, ["--budget", "1_0"], "--budget: expected a whole number >= 1, got '1_0'"),
    (None, ["--seed", "\u0661\u0662"], "--seed: expected a whole number >= 0, got '\u0661\u0662'"),
    (None, ["--workers", "2", "--scheduler", "tcp://x:1"], "not allowed with argument"),
    (None, ["--max-steps", "-1"], "--max-steps: expected a whole number >= 0, got -1"),
    ("[tuning]\nbeta = [10.0, 1.0]\n", [], "[tuning] beta: expected low <= high, got [10, 1]"),
    ("[tuning]\nwho = 1\n", [], "unknown key 'who'"),
    ("[workspace]\nsize = [1.0]\n", [], "not valid TOML"),
    ("deep = " + "[" * 5000 + "]" * 5000 + "\n", [], "nested too deeply"),      # tomllib's RecursionError
    ("missing", [], "does not exist"),
    ("vmax = 5.0", [], "[limits] vmax: expected a number > 0, got -5"),
    (None, ["--train", "3"], "--train goes with --campaign"),
])
def test_cli_bad_input_is_one_line_and_exit_2(stalling_file, tmp_path, solver_dir, edit, args, words):
    path = stalling_file
    if edit == "missing":
        path = tmp_path / "nothing.toml"
    elif edit is not None:
        path = tmp_path / "edited.toml"
        text = stalling_file.read_text()
        edited = text.replace(edit, "vmax = -5.0") if edit in text else text + "\n" + edit
        assert edited != text
        path.write_text(edited)
    done = run_mmgen("tune", path, "-o", tmp_path / "out.toml", "--solver-dir", solver_dir, *args)
    assert done.returncode == 2
    errors = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and words in errors[0] and "Traceback" not in done.stderr, done.stderr
    assert not (tmp_path / "out.toml").exists()


def test_cli_ctrl_c_keeps_the_best_so_far_and_resumes(stalling_file, solver_dir, tmp_path):
    tuned = tmp_path / "tuned.toml"
    journal = tmp_path / "tuned.tuning" / "journal.jsonl"
    script = Path(sys.executable).parent / "mmgen"
    process = start([str(script), "tune", str(stalling_file), "-o", str(tuned), "--budget", "400",
                     "--solver-dir", str(solver_dir), "-q"], stderr=subprocess.PIPE, text=True)
    try:        # the header and three trials written whole (a line being appended is not counted)
        wait_until(lambda: complete_lines(journal) >= 4, process, "three trials in the journal")
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=600)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr
    assert "the best so far is in" in stderr
    kept = len(Journal(journal).read()[1])
    assert 3 <= kept < 400
    assert load_scenario(tuned).shape == STALL_SHAPE
    resumed = run_mmgen("tune", stalling_file, "-o", tuned, "--budget", kept + 5, "--resume",
                        "--solver-dir", solver_dir, "-q")
    trials = Journal(journal).read()[1]
    assert sorted(trials) == list(range(kept + 5))
    best = min(trials.values(), key=lambda t: (t.cost, t.number))
    assert resumed.returncode == (0 if best.record["status"] == "arrived" else 1), resumed.stderr
    rows = [json.loads(line) for line in journal.read_text().splitlines()]
    assert sum(r["kind"] == "header" for r in rows) == 1


# ------------------------------------------------------------ a fleet

FLEET = """\
name = "tiny-fleet"
seed = 0
[base]
random = { robots = 1, links = 1, ellipses = 1, rods = 2 }
[vary]
seed = [2, 48, 0, 1, 3, 5]
[run]
end_time = 100.0
detours = 0             # seeds 2 and 48 stall without detours: what the search has to change
"""


def test_cli_fleet_tunes_one_setting_and_the_tuned_campaign_reproduces_it(solver_dir, tmp_path):
    from mmgen.runtime.campaign import Store, read_campaign, run_campaign

    source = tmp_path / "fleet.toml"
    source.write_text(FLEET)
    tuned = tmp_path / "fleet-tuned.toml"
    done = run_mmgen("tune", "--campaign", source, "-o", tuned, "--train", 3, "--budget", 16,
                     "--solver-dir", solver_dir, "-q")
    assert done.returncode == 0, done.stderr
    report = tmp_path / "fleet-tuned.tuning"
    text = (report / "report.md").read_text()
    assert "| tuned | held-out |" in text and "95% Wilson interval" in text
    trials = Journal(report / "journal.jsonl").read()[1]
    best = min(trials.values(), key=lambda t: (t.cost, t.number))
    # seeds 2 and 48 stall with the layouts' own weights (the first two training runs)
    given = Store(report).rows()
    status = {r["run_id"]: r["status"] for r in given}
    assert status["given-train-l0000"] == status["given-train-l0001"] == "stalled"
    # the tuned campaign file is a campaign whose runs carry the tuned setting: rerun, the same outcomes
    spec = read_campaign(tuned)
    runs = spec.runs()
    assert [r.seed for r in runs] == [2, 48, 0, 1, 3, 5]
    assert dict(runs[0].scales) == {k: v for k, v in best.record["settings"].items() if k != "limit_floor"}
    rerun = {r["run_index"]: r["status"] for r in run_campaign(runs, Store(tmp_path / "rerun", spec.columns),
                                                                solver_output=solver_dir).rows()}
    expected = [status[f"tuned-train-l{k:04d}"] for k in range(3)] + [status[f"tuned-held-l{k:04d}"] for k in range(3)]
    assert [rerun[k] for k in range(6)] == expected
    assert sum(s == "arrived" for s in expected[:3]) == best.record["arrived"]


def test_cli_fleet_bad_input(tmp_path, solver_dir):
    source = tmp_path / "fleet.toml"
    source.write_text(FLEET)
    too_many = run_mmgen("tune", "--campaign", source, "-o", tmp_path / "t.toml", "--train", 6)
    assert too_many.returncode == 2 and "leaves none held out" in too_many.stderr
    assert len(too_many.stderr.strip().splitlines()) == 1
    source.write_text(FLEET.replace("robots = 1", "robots = 0"))
    bad = run_mmgen("tune", "--campaign", source, "-o", tmp_path / "t.toml")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and "robots" in bad.stderr
    both = run_mmgen("tune", source, "--campaign", source, "-o", tmp_path / "t.toml")
    assert both.returncode == 2 and "one of them" in both.stderr


def test_cli_fleet_tuning_table_fixes_and_bounds_families(solver_dir, tmp_path):
    from mmgen.runtime.campaign import read_campaign

    source = tmp_path / "fleet.toml"
    source.write_text(FLEET + '\n[tuning]\nalpha = "fixed"\nxi = 0.5\nbeta = [0.5, 2.0]\n')
    assert read_campaign(source).tuning == {"alpha": "fixed", "xi": 0.5, "beta": [0.5, 2.0]}
    tuned = tmp_path / "fleet-tuned.toml"
    done = run_mmgen("tune", "--campaign", source, "-o", tuned, "--train", 3, "--budget", 5,
                     "--solver-dir", solver_dir, "-q")
    assert done.returncode == 0, done.stderr        # a finished fleet search is done, whatever its rate
    trials = Journal(tmp_path / "fleet-tuned.tuning" / "journal.jsonl").read()[1]
    assert trials[0].given and trials[0].record["settings"] == {"xi": 0.5}      # the fixed factor, nothing else
    for trial in list(trials.values())[1:]:
        settings = trial.record["settings"]
        assert "alpha" not in settings and settings["xi"] == 0.5 and 0.5 <= settings["beta"] <= 2.0
        assert {"gamma", "sigma", "delta", "limit_floor"} <= set(settings)
    data = tomllib.loads(tuned.read_text())
    assert "tuning" not in data                                     # its setting is in [vary.scale] now
    assert read_campaign(tuned).tuning is None


@pytest.mark.parametrize("extra, words", [
    ("[tuning]\nwho = 1\n", "fleet.toml: [tuning]: unknown key 'who'"),
    ("[tuning]\nbeta = [10.0, 1.0]\n", "fleet.toml: [tuning] beta: expected low <= high, got [10, 1]"),
    ("[vary.scale]\ndelta = [1.0, 2.0]\n[tuning]\ndelta = [0.1, 1.0]\n",
     "[tuning] delta: the campaign varies delta in [vary]; it cannot be tuned too"),
    ("[vary.scale]\ndelta = [1.0]\n[tuning]\n" + "".join(f'{f} = "fixed"\n' for f in
                                                         ("alpha", "gamma", "sigma", "beta", "xi", "limit_floor")),
     "[tuning]: every family is fixed or varied by the campaign; nothing to search"),
])
def test_cli_fleet_bad_tuning_table_is_one_line_and_exit_2(tmp_path, solver_dir, extra, words):
    source = tmp_path / "fleet.toml"
    source.write_text(FLEET + "\n" + extra)
    done = run_mmgen("tune", "--campaign", source, "-o", tmp_path / "t.toml", "--solver-dir", solver_dir)
    errors = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2 and len(errors) == 1 and words in errors[0], done.stderr
    assert not (tmp_path / "t.toml").exists()


def test_campaign_tuning_must_be_a_table(tmp_path):
    from mmgen.runtime.campaign import CampaignError, campaign_from_toml

    with pytest.raises(CampaignError) as caught:
        campaign_from_toml("tuning = 3\n" + FLEET)
    assert caught.value.problems == ["tuning: expected a table [tuning], got the number 3"]
