#!/usr/bin/env python3
"""What tuning reaches (issue 11, item 4), measured; a script, not a test.

Stages (each prints a table and writes its records as JSON lines to --out):

  cost    what one simulation costs, per shape, arriving and failing runs apart,
          and the search's own cost per trial (CMA-ES ask/tell + journal);
  single  (a): random layouts of a shape on which the layout's own weights do not
          bring every robot home, found by scanning seeds 0, 1, 2, ... (or --seed-list);
          each is tuned with --budget candidates (one simulation each), in this
          process, and the search stops at its first candidate under which every robot
          arrives (the candidates before it are those of the full search: it is
          deterministic); reported: how many arrive within the budget, and after how
          many candidates;
  fleet   (b): one setting for random layouts of a shape: tuned on --train layouts
          (seeds from --first-seed), success rate of the default and the tuned setting
          on --held-out other layouts with 95% Wilson intervals; every trial keeps its
          training layouts' statuses (the candidates x layouts matrix: the layouts no
          candidate brings home, a greedy --portfolio of settings tried in turn);
  rules   per-robot weight rules (apply_rule) on the fleet's layouts, no search;
  detours the fleet's layouts with their own weights and ``[run] detours`` = each of
          --detours (mmgen.runtime.run.detours): arrivals with Wilson intervals, the
          detours taken, what the failures were, and what a run costs;
  elitism whole searches (--budget, no stop at the first arrival) of the --seed-list
          layouts with cma's CMA_elitist off and on: the best cost, the arriving candidates;
  paper   (c): the paper scenario (hand-tuned weights, runtime/scenario/paper.py)
          against the tuned one: arrival time and closest approach per family.

    nice -n 5 python benchmarks/tuning_benchmark.py cost
    nice -n 5 python benchmarks/tuning_benchmark.py single --shape 8,3,20,20 --scenarios 30 --budget 200 --workers 2
    nice -n 5 python benchmarks/tuning_benchmark.py elitism --shape 4,3,7,7 --seed-list 13,31,121,402 --budget 60 --workers 2
    nice -n 5 python benchmarks/tuning_benchmark.py fleet --shape 8,3,20,20 --train 20 --held-out 100 --budget 5 --workers 2
    nice -n 5 python benchmarks/tuning_benchmark.py fleet --shape 8,3,20,20 --first-seed 9980 --train 40 --held-out 100 \
        --budget 40 --factor-bounds 0.1,10 --bound delta=0.1,1.5 --bound limit_floor=1e-4,1e-2 --max-steps 40000 \
        --portfolio 3 --workers 2 --journal fleet.jsonl
    nice -n 5 python benchmarks/tuning_benchmark.py rules --shape 8,3,20,20 --first-seed 9980 --train 40 \
        --rules default,obstacles/d:25,obstacles/d:10,level~d:10 --workers 2
    nice -n 5 python benchmarks/tuning_benchmark.py detours --shape 8,3,20,20 --first-seed 9980 --train 40 \
        --held-out 100 --parts both --detours 0,1,2 --max-steps 40000 --workers 2
    nice -n 5 python benchmarks/tuning_benchmark.py paper --budget 200

Every run goes through the campaign engine (mmgen.runtime.campaign), in this
process or, with --workers K: single, one layout per process of a pool; fleet
and paper, the runs of each round spread over a local Dask cluster of K workers.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from mmgen.runtime.campaign.report import wilson
from mmgen.shape import Shape
from mmgen.runtime.scenario.paper import paper_scenario
from mmgen.runtime.scenario.random import random_scenario
from mmgen.runtime.result import taken_detours
from mmgen.runtime.run.simulate import simulate
from mmgen.runtime.solvers import load_solver
from mmgen.runtime.tuning import FleetProblem, ScenarioProblem, parse_space, reference_clearances, tune
from mmgen.runtime.tuning.evaluate import CampaignEvaluator, LocalEvaluator, evaluate_all, run_outcome
from mmgen.runtime.tuning.objective import OBSTACLE_FAMILIES, run_cost
from mmgen.runtime.commands.tune_shared import DEFAULT_MAX_STEPS
from mmgen.runtime.tuning.study import StudySettings, search

def _shape(text: str) -> Shape:
    return Shape(*[int(v) for v in text.split(",")])


def _emit(out, record: dict):
    print(json.dumps(record), file=out, flush=True)


@contextmanager
def _evaluator(workers: int):
    if workers <= 1:
        yield LocalEvaluator()
        return
    from mmgen.runtime.campaign.dask import local_cluster

    with local_cluster(workers) as client:
        yield CampaignEvaluator(client)


# ------------------------------------------------------------ cost

def _timed_simulation(scenario):
    """(wall s, this process's CPU s, status, step attempts) of one simulation: the CPU time is what the run
    costs whatever else the machine does; the wall time is what it took here."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = simulate(scenario)
    account = result.account
    attempts = account.steps_accepted + (account.steps_rejected or 0)
    return time.perf_counter() - wall, time.process_time() - cpu, result.status, attempts


def _cost_row(shape, kind, samples) -> dict:
    wall, cpu, attempts = zip(*samples)
    return {"stage": "cost", "shape": shape, "runs": kind, "count": len(samples),
            "median_s": statistics.median(wall), "max_s": max(wall), "median_cpu_s": statistics.median(cpu),
            "max_cpu_s": max(cpu), "median_step_attempts": statistics.median(attempts),
            "max_step_attempts": max(attempts), "load_average": list(os.getloadavg())}


def stage_cost(args, out):
    rows = []
    for shape in [Shape(4, 3, 7, 7), Shape(8, 3, 20, 20)]:
        load_solver(shape)
        samples: dict = {"arrived": [], "failed": []}
        for seed in range(args.seeds):
            wall, cpu, status, attempts = _timed_simulation(random_scenario(shape, seed))
            samples["arrived" if status == "arrived" else "failed"].append((wall, cpu, attempts))
        rows += [_cost_row(shape.name, kind, values) for kind, values in samples.items() if values]
    paper = paper_scenario()
    rows.append(_cost_row("paper", "arrived", [(wall, cpu, attempts) for wall, cpu, _, attempts in
                                               (_timed_simulation(paper) for _ in range(5))]))
    # the search itself: ask/tell and the journal with a free objective
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        from mmgen.runtime.tuning.study import Journal

        settings = StudySettings(seed=0, dimension=8, x0=(0.5,) * 8, given_first=False)

        def evaluate(xs, report, numbers):
            for j, x in enumerate(xs):
                report(j, float(np.sum((np.asarray(x) - 0.3) ** 2)), {})

        started = time.perf_counter()
        search(settings, evaluate, 500, Journal(Path(folder) / "j.jsonl"))
        per_trial = (time.perf_counter() - started) / 500
    rows.append({"stage": "cost", "shape": "-", "runs": "search overhead per trial (ask/tell, journal fsync)",
                 "count": 500, "median_s": per_trial, "max_s": per_trial, "load_average": list(os.getloadavg())})
    print(f"{'shape':<18} {'runs':<52} {'count':>5} {'median s':>9} {'max s':>8} {'med cpu s':>9} {'attempts':>9}")
    for row in rows:
        print(f"{row['shape']:<18} {row['runs']:<52} {row['count']:>5} {row['median_s']:>9.4f} {row['max_s']:>8.3f} "
              f"{row.get('median_cpu_s', float('nan')):>9.4f} {row.get('median_step_attempts', float('nan')):>9}")
        _emit(out, row)


# ------------------------------------------------------------ (a) one scenario at a time

class _FirstArrival(KeyboardInterrupt):
    """Ends a sequential search at its first arriving candidate (the candidates before it are the same)."""


def _tune_one(job):
    shape, seed, budget, popsize, max_steps, elitist = job
    scenario = random_scenario(shape, seed)
    baseline = run_outcome(scenario)
    problem = ScenarioProblem(scenario, parse_space(None, shape), reference_clearances(baseline), max_steps or None)
    started = time.perf_counter()

    def stop_at_arrival(trial):
        if trial.cost < 2.0:
            raise _FirstArrival

    # in this process the candidates run in order, so stopping at the first arrival changes nothing before it
    run = tune(problem, LocalEvaluator(), budget, seed=0, popsize=popsize, on_trial=stop_at_arrival,
               elitist=elitist)
    best = run.best
    first = min((t.number for t in run.trials if t.cost < 2.0), default=None)
    return {"stage": "single", "shape": shape.name, "seed": seed, "default_status": baseline.status,
            "default_message": baseline.message[:200], "budget": budget, "evaluated": len(run.trials),
            "arrived": best.cost < 2.0, "first_arrival_trial": first, "best_cost": best.cost,
            "best_status": best.record.get("status"), "best_arrival": best.record.get("arrival"),
            "best_settings": best.record.get("settings"), "best_message": best.record.get("message"),
            "step_limited": sum(t.record.get("status") == "step limit" for t in run.trials),
            "max_steps": max_steps, "elitist": elitist, "wall_s": time.perf_counter() - started}


def _failing_seeds(shape: Shape, count: int, limit: int, pool):
    """The first ``count`` seeds whose layout does not arrive with its own weights."""
    found, seed, chunk = [], 0, 16
    while len(found) < count and seed < limit:
        seeds = list(range(seed, min(seed + chunk, limit)))
        statuses = list(pool.map(_default_status, [(shape, s) for s in seeds])) if pool else \
            [_default_status((shape, s)) for s in seeds]
        found += [s for s, status in zip(seeds, statuses) if status != "arrived"]
        seed += chunk
    return found[:count], seed


def _default_status(job):
    shape, seed = job
    return run_outcome(random_scenario(shape, seed)).status


def stage_single(args, out):
    shape = _shape(args.shape)
    load_solver(shape)
    pool = ProcessPoolExecutor(args.workers) if args.workers > 1 else None
    started = time.perf_counter()
    if args.seed_list:
        seeds, scanned = [int(v) for v in args.seed_list.split(",")], None
        print(f"{shape.name}: the given layouts {seeds}", flush=True)
    else:
        seeds, scanned = _failing_seeds(shape, args.scenarios, args.seed_limit, pool)
        print(f"{shape.name}: {len(seeds)} layouts that do not arrive with their own weights among seeds "
              f"0..{scanned - 1} ({time.perf_counter() - started:.0f} s)", flush=True)
    jobs = [(shape, s, args.budget, args.popsize, args.max_steps, args.elitist) for s in seeds]
    results = (pool.map(_tune_one, jobs) if pool else map(_tune_one, jobs))
    records = []
    for record in results:
        record["scanned_seeds"] = scanned
        records.append(record)
        _emit(out, record)
        print(f"  seed {record['seed']:>4} default {record['default_status']:<13} -> "
              f"{'ARRIVED' if record['arrived'] else 'not arrived'} after {record['evaluated']:>3} candidates"
              + (f", t = {record['best_arrival']:.1f}" if record["best_arrival"] else "")
              + f" ({record['wall_s']:.0f} s)", flush=True)
    if pool:
        pool.shutdown()
    fixed = sum(r["arrived"] for r in records)
    firsts = [r["first_arrival_trial"] + 1 for r in records if r["arrived"]]
    low, high = wilson(fixed, len(records))
    summary = {"stage": "single-summary", "shape": shape.name, "scenarios": len(records), "scanned_seeds": scanned,
               "budget": args.budget, "arrived": fixed, "rate": fixed / max(1, len(records)),
               "wilson95": [low, high], "median_candidates_to_arrival": statistics.median(firsts) if firsts else None,
               "max_candidates_to_arrival": max(firsts) if firsts else None,
               "max_steps": args.max_steps, "elitist": args.elitist, "workers": args.workers,
               "wall_s": time.perf_counter() - started}
    _emit(out, summary)
    print(f"{shape.name}: tuning brought every robot home in {fixed}/{len(records)} "
          f"({100 * summary['rate']:.0f}%, 95% CI {100 * low:.0f}-{100 * high:.0f}%) with budget {args.budget}; "
          f"candidates to the first arrival: median {summary['median_candidates_to_arrival']}, "
          f"max {summary['max_candidates_to_arrival']}; {summary['wall_s']:.0f} s")


# ------------------------------------------------------------ elitism or not

def _full_search(job):
    shape, seed, budget, max_steps, elitist = job
    scenario = random_scenario(shape, seed)
    problem = ScenarioProblem(scenario, parse_space(None, shape), reference_clearances(run_outcome(scenario)),
                              max_steps or None)
    started = time.perf_counter()
    run = tune(problem, LocalEvaluator(), budget, seed=0, elitist=elitist)
    arrived = [t.number for t in run.trials if t.cost < 2.0]
    first = arrived[0] if arrived else None
    later = [t for t in run.trials if first is not None and t.number > first]
    return {"stage": "elitism", "shape": shape.name, "seed": seed, "budget": budget, "elitist": elitist,
            "max_steps": max_steps, "best_cost": run.best.cost, "best_trial": run.best.number,
            "first_arrival_trial": first, "arrived_candidates": len(arrived),
            "arrived_after_first": sum(t.cost < 2.0 for t in later), "after_first": len(later),
            "tier0_candidates": sum(t.cost < 1.0 for t in run.trials), "wall_s": time.perf_counter() - started}


def stage_elitism(args, out):
    """Whole searches (no stop at the first arrival) on the given layouts, CMA_elitist off and on."""
    shape = _shape(args.shape)
    load_solver(shape)
    seeds = [int(v) for v in (args.seed_list or "13,31,121,402").split(",")]
    jobs = [(shape, s, args.budget, args.max_steps, e) for s in seeds for e in (False, True)]
    pool = ProcessPoolExecutor(args.workers) if args.workers > 1 else None
    for record in (pool.map(_full_search, jobs) if pool else map(_full_search, jobs)):
        _emit(out, record)
        print(f"  seed {record['seed']:>4} elitist {record['elitist']!s:<5} best cost {record['best_cost']:.4f} "
              f"(trial {record['best_trial']}); arriving candidates {record['arrived_candidates']}, "
              f"{record['arrived_after_first']}/{record['after_first']} after the first ({record['wall_s']:.0f} s)",
              flush=True)
    if pool:
        pool.shutdown()


# ------------------------------------------------------------ (b) a fleet

class _LayoutFleet(FleetProblem):
    """The fleet problem with each training layout's status in the trial's record, so the journal holds the
    candidates x layouts matrix (which layouts a setting brings home, and which none does)."""

    def score(self, x, outcomes):
        cost, record = super().score(x, outcomes)
        record["layout_status"] = [o.status for o in outcomes]
        record["layout_held"] = [None if o.arrived else _held_by(o.message) for o in outcomes]
        return cost, record


def _held_by(message: str) -> str:
    """The stall message's cause ('held by robot 3 link 2 against rod 7 ...'), or its head."""
    at = message.find("held by")
    return (message[at:] if at >= 0 else message)[:120]


def _factor_space(shape, bounds, extra=()):
    """The default space, or every weight family's factor bounded to ``bounds`` and the families of
    ``extra`` ("name=low,high") to theirs: a [tuning] table, as a user would write it."""
    from mmgen.runtime.tuning.space import WEIGHT_FAMILIES

    table = {}
    if bounds:
        low, high = (float(v) for v in bounds.split(","))
        table = {name: [low, high] for name in WEIGHT_FAMILIES}
    for item in extra or ():
        name, _, values = item.partition("=")
        table[name] = [float(v) for v in values.split(",")]
    return parse_space(table or None, shape)


def _matrix_summary(trials, train_seeds, portfolio: int) -> dict:
    """From the candidates x training layouts matrix: the best single candidate, the layouts no candidate
    brings home, and a greedy portfolio (settings tried in turn) of up to ``portfolio`` candidates."""
    rows = [(t, [s == "arrived" for s in t.record["layout_status"]]) for t in trials
            if "layout_status" in t.record]
    if not rows:
        return {}
    covered_by = [[t.number for t, hits in rows if hits[k]] for k in range(len(train_seeds))]
    chosen, covered = [], [False] * len(train_seeds)
    for _ in range(portfolio):
        best = max(rows, key=lambda r: (sum(h and not c for h, c in zip(r[1], covered)), -r[0].number))
        gain = sum(h and not c for h, c in zip(best[1], covered))
        if gain == 0:
            break
        covered = [h or c for h, c in zip(best[1], covered)]
        chosen.append({"trial": best[0].number, "gain": gain, "covered": sum(covered),
                       "settings": best[0].record.get("settings")})
    return {"candidates": len(rows), "best_single": max(sum(h) for _, h in rows),
            "arrivals_per_layout": [len(c) for c in covered_by],
            "never_arrived_seeds": [train_seeds[k] for k, c in enumerate(covered_by) if not c],
            "union_arrived": sum(bool(c) for c in covered_by), "portfolio": chosen}


def _with_detours(scenario, detours: int):
    return scenario.with_settings(detours=detours) if detours else scenario


def stage_fleet(args, out):
    shape = _shape(args.shape)
    load_solver(shape)
    started = time.perf_counter()
    train = [_with_detours(random_scenario(shape, args.first_seed + k), args.run_detours)
             for k in range(args.train)]
    held = [_with_detours(random_scenario(shape, args.first_seed + args.train + k), args.run_detours)
            for k in range(args.held_out)]
    space = _factor_space(shape, args.factor_bounds, args.bound)
    problem = _LayoutFleet(train, space, max_steps=args.max_steps or None)
    with _evaluator(args.workers) as evaluator:
        def progress(trial):
            print(f"  trial {trial.number}{' (given)' if trial.given else ''}: {trial.record['arrived']}/"
                  f"{trial.record['runs']} arrived {trial.record['statuses']} (cost {trial.cost:.4g}; "
                  f"{time.perf_counter() - started:.0f} s)", flush=True)

        run = tune(problem, evaluator, args.budget, seed=args.seed, popsize=args.popsize, on_trial=progress,
                   elitist=args.elitist, journal=args.journal)
        searched = time.perf_counter() - started
        best = run.best
        tuned = run.best_settings
        rows = []
        for label, settings in (("default", {}), ("tuned", tuned)):
            for part, layouts in (("train", train), ("held-out", held)):
                outcomes = evaluate_all(evaluator, layouts, settings, f"{label}-{part}")
                statuses = [o.status for o in outcomes]
                arrived = sum(s == "arrived" for s in statuses)
                low, high = wilson(arrived, len(statuses))
                counts = {s: statuses.count(s) for s in sorted(set(statuses))}
                first_seed = args.first_seed + (0 if part == "train" else args.train)
                failures = [{"seed": first_seed + k, "status": o.status, "message": o.message[:300]}
                            for k, o in enumerate(outcomes) if not o.arrived]
                rows.append({"stage": "fleet", "shape": shape.name, "setting": label, "layouts": part,
                             "runs": len(statuses), "arrived": arrived, "rate": arrived / len(statuses),
                             "wilson95": [low, high], "statuses": counts, "settings": settings,
                             "best_trial": best.number, "best_is_given": best.given,
                             "budget": args.budget, "evaluated": len(run.trials), "train": args.train,
                             "held_out": args.held_out, "first_seed": args.first_seed,
                             "max_steps": args.max_steps, "elitist": args.elitist, "workers": args.workers,
                             "run_detours": args.run_detours,
                             "factor_bounds": args.factor_bounds, "bounds": args.bound,
                             "space": space.identity(), "search_wall_s": searched,
                             "load_average": list(os.getloadavg()), "failures": failures,
                             "layout_status": statuses})
        matrix = _matrix_summary(run.trials, [args.first_seed + k for k in range(args.train)], args.portfolio)
        if matrix and args.portfolio > 1:
            # the portfolio on the held-out layouts: a layout counts when any of its settings, tried in
            # turn, brings every robot home (what a user gets by rerunning a stalled layout)
            hits = [False] * len(held)
            for k, pick in enumerate(matrix["portfolio"]):
                outcomes = evaluate_all(evaluator, held, pick["settings"] or {}, f"portfolio-{pick['trial']}-held")
                hits = [h or o.arrived for h, o in zip(hits, outcomes)]
                pick["held_out_alone"] = sum(o.arrived for o in outcomes)
                pick["held_out_covered"] = sum(hits)
                low, high = wilson(sum(hits), len(held))
                pick["held_out_wilson95"] = [low, high]
    for row in rows:
        row["wall_s"] = time.perf_counter() - started
        _emit(out, row)
        low, high = row["wilson95"]
        print(f"{row['setting']:<8} {row['layouts']:<9} {row['arrived']:>4}/{row['runs']:<4} "
              f"{100 * row['rate']:5.1f}%  (95% CI {100 * low:.1f}-{100 * high:.1f}%)  {row['statuses']}")
    print("tuned setting: " + ", ".join(f"{k} {v:.4g}" for k, v in tuned.items()))
    if matrix:
        _emit(out, {"stage": "fleet-matrix", "shape": shape.name, "train": args.train, "held_out": args.held_out,
                    "first_seed": args.first_seed, "budget": args.budget, "factor_bounds": args.factor_bounds,
                    "bounds": args.bound,
                    "max_steps": args.max_steps, "wall_s": time.perf_counter() - started, **matrix})
        print(f"{matrix['candidates']} candidates x {args.train} training layouts: the best candidate brings "
              f"{matrix['best_single']} home, some candidate brings {matrix['union_arrived']} home; none brings "
              f"seeds {matrix['never_arrived_seeds']} home")
        for pick in matrix["portfolio"]:
            held_text = (f"; held out alone {pick['held_out_alone']}, portfolio so far {pick['held_out_covered']}/"
                         f"{len(held)}" if "held_out_covered" in pick else "")
            print(f"  portfolio + trial {pick['trial']}: +{pick['gain']} -> {pick['covered']}/{args.train}{held_text}")


# ------------------------------------------------------------ layout-adaptive weight rules

# The paper scenario's robots start d = 25.5 from their targets, the distance its weight rules were set for:
# every repulsion of robot i is multiplied by F_i = d_i^2 / 2, so relative to the attraction an obstacle
# pushes like (d_i / 2) w / D^k / (1 + C) (runtime/scenario/paper.py), twice as hard at d = 50.
D_REF = 25.0


def _robot_distances(scenario) -> list[float]:
    from mmgen.runtime.tuning.objective import initial_errors

    return list(initial_errors(scenario))


def apply_rule(scenario, rule: str):
    """``scenario`` with a per-robot weight rule applied (a rule the one-factor-per-family tuner cannot express).

    obstacles/d[:D]  robot i's obstacle weights (alpha, gamma, sigma, phi rows) times min(1, D / d_i(0)):
                     each robot starts with the paper's relative obstacle strength whatever its distance;
    level~d[:D]      robot i's speed-barrier level (beta row) times max(1, d_i(0) / D), its damping delta
                     following rule 2 (delta = (1 + C_i) d_i / vmax): the same dilution of its obstacle terms;
    factors:F=V/...  not a rule: one tuned setting (family factors, limit_floor value) for every layout, e.g.
                     a single-layout search's, to see what it does to the others.
    """
    from mmgen.layout import parameter_layout

    name, _, ref = rule.partition(":")
    if name == "default":
        return scenario
    if name == "factors":       # one setting for every robot, as the tuner writes it: factors:beta=0.5/delta=2
        from mmgen.runtime.tuning.space import apply_settings

        return apply_settings(scenario, {k: float(v) for k, v in (item.split("=") for item in ref.split("/"))})
    ref = float(ref) if ref else D_REF
    layout = parameter_layout(scenario.shape)
    p = np.asarray(scenario.parameters, float)
    distances = _robot_distances(scenario)
    values = {}
    if name == "obstacles/d":
        for family in ("alpha", "gamma", "sigma", "phi"):
            f = layout[family]
            if not f.size:
                continue
            w = p[f.offset:f.offset + f.size].reshape(f.extents).copy()
            for i, d in enumerate(distances):
                w[i] *= min(1.0, ref / d) if d > 0 else 1.0
            values[family] = w
    elif name == "level~d":
        n = scenario.shape.n
        beta, delta = (p[layout[k].offset:layout[k].offset + layout[k].size].reshape(layout[k].extents).copy()
                       for k in ("beta", "delta"))
        # the layout's level: beta_ir / limit_r^2 is the same for every r; C = 2 level (n + 2) (rule 1)
        from mmgen.runtime.scenario.paper import BARRIER_LEVEL

        for i, d in enumerate(distances):
            k = max(1.0, d / ref)
            beta[i] *= k
            delta[i] *= (1.0 + 2.0 * BARRIER_LEVEL * k * (n + 2)) / (1.0 + 2.0 * BARRIER_LEVEL * (n + 2))
        values = {"beta": beta, "delta": delta}
    else:
        raise SystemExit(f"unknown rule {rule!r} (default, obstacles/d[:D], level~d[:D])")
    return scenario.with_parameters(**values)


def _fleet_parts(args) -> dict:
    """part -> layout seeds of the --parts asked for: the fleet's training seeds from --first-seed,
    then its held-out ones."""
    parts = {"train": list(range(args.first_seed, args.first_seed + args.train)),
             "held-out": list(range(args.first_seed + args.train, args.first_seed + args.train + args.held_out))}
    return parts if args.parts == "both" else {args.parts: parts[args.parts]}


def _arrivals(seeds, outcomes, message_length: int) -> dict:
    """The record fields of the layouts ``seeds`` run once each, ``outcomes`` [(status, message)] in
    seed order: arrivals, rate with its 95% Wilson interval, statuses, and the failures' messages."""
    statuses = [status for status, _ in outcomes]
    arrived = statuses.count("arrived")
    return {"first_seed": seeds[0], "runs": len(seeds), "arrived": arrived, "rate": arrived / len(seeds),
            "wilson95": list(wilson(arrived, len(seeds))),
            "statuses": {k: statuses.count(k) for k in sorted(set(statuses))}, "layout_status": statuses,
            "failures": [{"seed": seed, "status": status, "message": message[:message_length]}
                         for seed, (status, message) in zip(seeds, outcomes) if status != "arrived"]}


def _rate_text(record) -> str:
    low, high = record["wilson95"]
    return (f"{record['arrived']:>4}/{record['runs']:<4} {100 * record['rate']:5.1f}% "
            f"(95% CI {100 * low:.1f}-{100 * high:.1f}%)")


def stage_rules(args, out):
    """Each rule of --rules on the fleet's training and/or held-out layouts: arrivals with Wilson intervals."""
    shape = _shape(args.shape)
    load_solver(shape)
    with _evaluator(args.workers) as evaluator:
        for rule in args.rules.split(","):
            for part, seeds in _fleet_parts(args).items():
                started = time.perf_counter()
                layouts = [apply_rule(random_scenario(shape, seed), rule) for seed in seeds]
                outcomes = evaluate_all(evaluator, layouts, {}, f"rule-{part}")
                record = {"stage": "rules", "shape": shape.name, "rule": rule, "layouts": part,
                          **_arrivals(seeds, [(o.status, o.message) for o in outcomes], 300),
                          "workers": args.workers, "wall_s": time.perf_counter() - started,
                          "load_average": list(os.getloadavg())}
                _emit(out, record)
                print(f"{rule:<16} {part:<9} {_rate_text(record)} {record['statuses']} ({record['wall_s']:.0f} s)",
                      flush=True)


def _detour_run(args):
    """(status, message, detours taken, wall s) of one layout with ``[run] detours``."""
    shape, seed, detours, max_steps = args
    scenario = random_scenario(shape, seed).with_settings(detours=detours)
    if max_steps:
        scenario = scenario.with_settings(max_steps=max_steps)
    started = time.perf_counter()
    result = simulate(scenario)
    return result.status, result.message, len(taken_detours(result.statistics)), time.perf_counter() - started


def stage_detours(args, out):
    """The fleet's layouts, own weights, with each ``[run] detours`` of --detours."""
    shape = _shape(args.shape)
    load_solver(shape)
    with ProcessPoolExecutor(max(1, args.workers)) as pool:
        for detours in [int(v) for v in args.detours.split(",")]:
            for part, seeds in _fleet_parts(args).items():
                started = time.perf_counter()
                runs = list(pool.map(_detour_run, [(shape, seed, detours, args.max_steps) for seed in seeds]))
                record = {"stage": "detours", "shape": shape.name, "detours": detours, "layouts": part,
                          **_arrivals(seeds, [(status, message) for status, message, _, _ in runs], 400),
                          "detours_taken": sum(taken for _, _, taken, _ in runs),
                          "layouts_with_detours": sum(taken > 0 for _, _, taken, _ in runs),
                          "layout_detours": [taken for _, _, taken, _ in runs],
                          "median_run_s": statistics.median(wall for _, _, _, wall in runs),
                          "max_steps": args.max_steps, "workers": args.workers,
                          "wall_s": time.perf_counter() - started, "load_average": list(os.getloadavg())}
                _emit(out, record)
                print(f"detours {detours} {part:<9} {_rate_text(record)} {record['statuses']}; "
                      f"{record['detours_taken']} detours in {record['layouts_with_detours']} layouts; "
                      f"median run {record['median_run_s']:.2f} s ({record['wall_s']:.0f} s)", flush=True)


# ------------------------------------------------------------ (c) the paper scenario

def stage_paper(args, out):
    scenario = paper_scenario()
    baseline = run_outcome(scenario)
    reference = reference_clearances(baseline)
    problem = ScenarioProblem(scenario, parse_space(None, scenario.shape), reference, args.max_steps or None)
    started = time.perf_counter()
    with _evaluator(args.workers) as evaluator:
        run = tune(problem, evaluator, args.budget, seed=args.seed, popsize=args.popsize, elitist=args.elitist)
    best = run.best
    tuned = run_outcome(problem.scenarios(best.point)[0])
    assert run_cost(tuned, reference) == best.cost
    for label, outcome in (("hand-tuned", baseline), ("tuned", tuned)):
        record = {"stage": "paper", "setting": label, "status": outcome.status, "arrival": outcome.arrival,
                  "minima": {f: outcome.minima.get(f) for f in OBSTACLE_FAMILIES},
                  "settings": space_settings(problem, best) if label == "tuned" else None,
                  "budget": args.budget, "best_trial": best.number, "max_steps": args.max_steps,
                  "step_limited": sum(t.record.get("status") == "step limit" for t in run.trials),
                  "elitist": args.elitist, "workers": args.workers, "wall_s": time.perf_counter() - started}
        _emit(out, record)
        minima = ", ".join(f"{f} {outcome.minima[f]:.4g}" for f in OBSTACLE_FAMILIES if f in outcome.minima)
        print(f"{label:<11} {outcome.status:<8} all arrived by t = {outcome.arrival:.2f}; closest: {minima}")
    print("tuned setting: " + ", ".join(f"{k} {v:.4g}" for k, v in space_settings(problem, best).items()))


def space_settings(problem, best) -> dict:
    return problem.space.settings(best.point)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stage", choices=["cost", "single", "elitism", "fleet", "rules", "detours", "paper"])
    parser.add_argument("--shape", default="4,3,7,7", help="N,n,q,z (single, fleet)")
    parser.add_argument("--scenarios", type=int, default=30, help="single: failing layouts to tune")
    parser.add_argument("--seed-limit", type=int, default=5000, help="single: scan at most this many seeds")
    parser.add_argument("--seed-list", default=None, help="single: these layout seeds (comma-separated) instead of a scan")
    parser.add_argument("--seeds", type=int, default=20, help="cost: layouts per shape")
    parser.add_argument("--budget", type=int, default=200, help="candidates per search")
    parser.add_argument("--popsize", type=int, default=None)
    parser.add_argument("--train", type=int, default=20, help="fleet: training layouts")
    parser.add_argument("--held-out", type=int, default=100, help="fleet: held-out layouts")
    parser.add_argument("--first-seed", type=int, default=10_000, help="fleet: first layout seed")
    parser.add_argument("--seed", type=int, default=0, help="the search's seed")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS,
                        help="step cap of every run of a search (0: none; default that of mmgen tune)")
    parser.add_argument("--elitist", action="store_true", help="cma's CMA_elitist")
    parser.add_argument("--factor-bounds", default=None, metavar="LOW,HIGH",
                        help="fleet: bound every weight family's factor to [LOW, HIGH] (a [tuning] table; "
                             "default the tuner's [0.01, 100])")
    parser.add_argument("--bound", action="append", default=None, metavar="NAME=LOW,HIGH",
                        help="fleet: bound this family (after --factor-bounds; repeatable)")
    parser.add_argument("--portfolio", type=int, default=1,
                        help="fleet: greedy portfolio of up to K candidates from the candidates x layouts matrix; "
                             "K > 1 also runs each on the held-out layouts")
    parser.add_argument("--rules", default="default,obstacles/d,level~d",
                        help="rules: comma-separated weight rules (default, obstacles/d[:D], level~d[:D])")
    parser.add_argument("--parts", default="train", choices=["train", "held-out", "both"],
                        help="rules, detours: which of the fleet's layouts to run")
    parser.add_argument("--detours", default="0,2", help="detours: comma-separated [run] detours values")
    parser.add_argument("--run-detours", type=int, default=0,
                        help="fleet: every layout's [run] detours (0: none, the paper's closed loop)")
    parser.add_argument("--journal", default=None,
                        help="fleet: the search's journal (a larger --budget later continues the same search)")
    parser.add_argument("--out", default=None, help="JSON lines file to append the records to")
    args = parser.parse_args(argv)
    out = open(args.out, "a") if args.out else open("/dev/null", "w")
    try:
        {"cost": stage_cost, "single": stage_single, "elitism": stage_elitism, "fleet": stage_fleet,
         "rules": stage_rules, "detours": stage_detours, "paper": stage_paper}[args.stage](args, out)
    finally:
        out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
