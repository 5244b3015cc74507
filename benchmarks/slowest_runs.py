#!/usr/bin/env python3
"""The slowest runs of campaign folders, rerun and explained: steps, rejections by cause, evaluations.

    python benchmarks/slowest_runs.py science/v2 science/v2-floor --count 3
    python benchmarks/slowest_runs.py benchmarks/results/science/default16 --count 3 --no-rerun

A campaign row keeps a run's status, its message, its accepted steps, rejections and right-hand side
evaluations, and its run time; it does not keep why the steps were rejected.  This script picks the
--count rows with the largest run time over the folders, rebuilds each run's scenario exactly as
``mmgen campaign show DIR RUN`` does, runs it again, and reports the whole integration account:
accepted steps, rejections by cause (local error, a step that left the domain of L, L rising),
evaluations (plus those spent locating extrema), the status and its message, with the one command
that reproduces the run.  Written to --csv / --json (default benchmarks/results/slowest_runs.*).
"""
from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import pyarrow.parquet as pq

RESULTS = Path(__file__).resolve().parent / "results"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", help="campaign folders (each with campaign.toml and runs/)")
    parser.add_argument("--count", type=int, default=3, help="how many of the slowest runs (default 3)")
    parser.add_argument("--no-rerun", action="store_true", help="only list them from the rows")
    parser.add_argument("--csv", default=str(RESULTS / "slowest_runs.csv"))
    parser.add_argument("--json", default=str(RESULTS / "slowest_runs.json"))
    args = parser.parse_args(argv)

    from mmgen.runtime.campaign.report import reproduce
    from mmgen.runtime.campaign.store import load_campaign_folder
    from mmgen.runtime.run.simulate import simulate

    rows = []
    for folder in args.folders:
        for row in pq.read_table(Path(folder) / "runs").to_pylist():
            if row.get("run_time") is not None:
                rows.append((folder, row))
    rows.sort(key=lambda item: -item[1]["run_time"])
    records = []
    for folder, row in rows[:args.count]:
        record = {"folder": folder, "run_id": row["run_id"], "shape": f"({row['N']},{row['n']},{row['q']},{row['z']})",
                  "seed": row["seed"], "campaign_run_time": row["run_time"], "status": row["status"],
                  "steps": row["steps"], "rejections": row["rejections"], "rhs_calls": row["rhs_calls"],
                  "message": row["message"], "reproduce": reproduce(folder, row["run_id"])}
        if not args.no_rerun:
            spec, _ = load_campaign_folder(folder)
            scenario = spec.run(row["run_id"]).scenario()
            started = time.process_time()
            result = simulate(scenario)
            stats = result.statistics
            record.update({
                "rerun_cpu_seconds": time.process_time() - started,
                "rerun_status": result.status,
                "accepted": stats.get("accepted"),
                "rejected_error": stats.get("rejected_error"),
                "rejected_domain": stats.get("rejected_domain"),
                "rejected_lyapunov": stats.get("rejected_lyapunov"),
                "evaluations": stats.get("evaluations"),
                "located_evaluations": stats.get("located_evaluations"),
                "final_time": float(result.t[-1]),
                "rerun_message": result.message,
                "same_as_row": result.status == row["status"] and stats.get("accepted") == row["steps"],
            })
        records.append(record)
        print(json.dumps(record, indent=1), flush=True)
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    if records:
        with open(args.csv, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(records[0]))
            writer.writeheader()
            writer.writerows(records)
    Path(args.json).write_text(json.dumps(records, indent=2) + "\n")
    print(f"wrote {args.csv} and {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
