#!/usr/bin/env python3
"""Runs per second of a campaign, side by side in one run: Dask with 2 workers, 1 worker,
in process, and a shell loop of ``mmgen simulate`` processes.

The campaign: --runs (default 200) random feasible scenarios of (4,3,7,7),
seeds 0..runs-1, the random builder's default settings.  Each path runs the
same runs into a fresh store:

  dask-2      : mmgen.runtime.campaign.run_campaign on a LocalCluster of 2 worker
                processes (one thread each), default batching;
  dask-1      : the same with 1 worker;
  in-process  : run_campaign(client=None), one run after the other here;
  shell loop  : ``mmgen simulate runK.toml -q`` per run, one process each, as a
                user would script it (the scenario files are written first by
                ``mmgen campaign show``).  It is sampled on --loop-runs runs
                (default 20) and scaled to runs/s: every process pays the same
                start-up, so runs/s does not depend on how many are sampled.

Cluster start-up (spawning the worker processes) is timed apart and reported;
runs/s is over the campaign itself, which is what a campaign of thousands of
runs sees.  Each campaign path runs --repeat times (default 3), alternating,
and the medians are reported.  Overhead per run: what a run costs beyond its
integration (the ``wall_time`` column, timed around the integrator inside
simulate): in process, (elapsed - sum of wall_time) / runs; on a cluster,
(elapsed x workers - sum of wall_time) / runs, which also counts idle workers
at the end.  The load average is printed before and after: the machine is
shared, so read the numbers with it.

    nice -n 10 python benchmarks/campaign_benchmark.py
    nice -n 10 python benchmarks/campaign_benchmark.py --runs 400 --repeat 5 --json out.json
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CAMPAIGN = """\
name = "benchmark"
[base]
random = {{ robots = 4, links = 3, ellipses = 7, rods = 7 }}
[vary]
seed = {{ range = [0, {runs}] }}
"""


def load_only(shape) -> None:
    from mmgen.runtime.solvers import load_solver

    load_solver(shape)


def campaign_once(spec, folder: Path, client):
    from mmgen.runtime.campaign import Store, run_campaign

    if folder.exists():
        shutil.rmtree(folder)
    store = Store(folder, spec.columns)
    started = time.perf_counter()
    run_campaign(spec.runs(), store, client)
    elapsed = time.perf_counter() - started
    rows = store.rows()
    assert len(rows) == len(spec.runs()), "a run has no row"
    return elapsed, rows


def shell_loop(spec, folder: Path, count: int, mmgen: str):
    """Seconds per run of `mmgen simulate` processes, over ``count`` runs."""
    from mmgen.runtime.scenario.toml_format import scenario_to_toml

    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for run in spec.runs()[:count]:
        path = folder / f"run{run.run_id}.toml"
        path.write_text(scenario_to_toml(run.scenario()))
        files.append(path)
    started = time.perf_counter()
    for path in files:
        result = subprocess.run([mmgen, "simulate", str(path), "-q", "-o", str(path.with_suffix(".npz"))],
                                capture_output=True, text=True)
        if result.returncode not in (0, 1):
            raise RuntimeError(f"mmgen simulate failed: {result.stderr}")
    return (time.perf_counter() - started) / count


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--loop-runs", type=int, default=20)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)

    from distributed import Client, LocalCluster

    from mmgen.runtime.campaign import campaign_from_toml
    from mmgen.runtime.solvers import load_solver

    spec = campaign_from_toml(CAMPAIGN.format(runs=args.runs))
    load_solver(spec.runs()[0].shape)            # compiled once, before any timing
    mmgen = str(Path(sys.executable).parent / "mmgen")
    load_before = os.getloadavg()
    work = Path(tempfile.mkdtemp(prefix="campaign-benchmark-"))
    timings = {"dask-2": [], "dask-1": [], "in-process": []}
    startup, rows_of = {}, {}
    try:
        clusters = {}
        for workers in (2, 1):
            started = time.perf_counter()
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=50)
            client = Client(cluster)
            client.run(load_only, spec.runs()[0].shape)           # each worker loads the solver once
            startup[f"dask-{workers}"] = time.perf_counter() - started
            clusters[workers] = (cluster, client)
        for _ in range(args.repeat):
            for name, client in (("dask-2", clusters[2][1]), ("dask-1", clusters[1][1]), ("in-process", None)):
                elapsed, rows = campaign_once(spec, work / name, client)
                timings[name].append(elapsed)
                rows_of.setdefault(name, []).append(rows)
        for cluster, client in clusters.values():
            client.close()
            cluster.close()
        loop_per_run = shell_loop(spec, work / "loop", args.loop_runs, mmgen)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    load_after = os.getloadavg()

    runs = len(spec.runs())
    workers = {"dask-2": 2, "dask-1": 1, "in-process": 1}
    median = {name: statistics.median(values) for name, values in timings.items()}
    rate = {name: runs / value for name, value in median.items()}
    rate["shell loop"] = 1.0 / loop_per_run
    # per run, beyond the integration (wall_time, timed around the integrator inside simulate):
    #   scenario: making the random scenario (the builder checks its feasibility with the model)
    #   result:   the rest of run_one (simulate's result and its words, the row)
    #   campaign: everything outside run_one (Dask, pickling, the store, idle workers at the end)
    # each share from one repeat's elapsed time and that repeat's own rows; the median over repeats
    part = {}
    for name, repeats in rows_of.items():
        shares = {"scenario": [], "result": [], "campaign": []}
        for elapsed, rows in zip(timings[name], repeats):
            shares["scenario"].append(sum(r["build_time"] for r in rows) / runs)
            shares["result"].append(sum(r["run_time"] - r["build_time"] - r["wall_time"] for r in rows) / runs)
            shares["campaign"].append((elapsed * workers[name] - sum(r["run_time"] for r in rows)) / runs)
        part[name] = {k: statistics.median(v) for k, v in shares.items()}
    mean_integration = statistics.median(statistics.mean(r["wall_time"] for r in rows)
                                         for rows in rows_of["in-process"])
    statuses = {}
    for r in rows_of["in-process"][-1]:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1

    print(f"campaign: {runs} random (4,3,7,7) runs ({', '.join(f'{k} {v}' for k, v in statuses.items())}); "
          f"mean integration time {1e3 * mean_integration:.1f} ms per run")
    print(f"load average before {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}, "
          f"after {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f} ({os.cpu_count()} cores)")
    print(f"{'path':<12} {'median s':>9} {'runs/s':>8} {'vs dask-1':>9} {'vs loop':>8}   per run beyond the "
          f"integration, ms (% of it): scenario / result / campaign   all repeats (s)")
    for name in ("dask-2", "dask-1", "in-process", "shell loop"):
        if name == "shell loop":
            print(f"{name:<12} {loop_per_run * runs:>9.2f} {rate[name]:>8.2f} {rate[name] / rate['dask-1']:>9.3f} "
                  f"{1.0:>8.2f}   -   (sampled on {args.loop_runs} runs, scaled to {runs})")
            continue
        shares = " / ".join(f"{1e3 * v:.2f} ({100 * v / mean_integration:.1f}%)" for v in part[name].values())
        print(f"{name:<12} {median[name]:>9.2f} {rate[name]:>8.2f} {rate[name] / rate['dask-1']:>9.3f} "
              f"{rate[name] / rate['shell loop']:>8.1f}   {shares}   ({', '.join(f'{v:.2f}' for v in timings[name])})")
    print("cluster start-up (not in runs/s): " + ", ".join(f"{k} {v:.2f} s" for k, v in startup.items()))
    if args.json:
        Path(args.json).write_text(json.dumps({
            "runs": runs, "timings": timings, "median": median, "runs_per_second": rate,
            "beyond_integration_per_run": part, "mean_integration": mean_integration, "startup": startup,
            "loop_seconds_per_run": loop_per_run, "loop_runs": args.loop_runs,
            "load_before": load_before, "load_after": load_after}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
