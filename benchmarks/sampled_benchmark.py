#!/usr/bin/env python3
"""Cost of the sampled loop against the continuous one, side by side (issue 19 item 7).

Runs the paper scenario (or SCENARIO) with mmgen.runtime.run.simulate three ways in each round,
one after the other:

  continuous : the ideal loop (the generated closed-loop Dormand-Prince integrator);
  sampled    : [implementation] control_period = T (default 0.01): the controller evaluated every
               T, its output held, the plant integrated by the generated held-interval integrator;
  limited    : the same with accel_limit = A (default 10) and seeded noise 0.001 / 0.001 / 0.001.

Each run is timed whole (wall time of simulate(), the result and its account included: the
number to compare) and by result.wall_time, which for the continuous run is the C integration
with its accounting and for a sampled run the loop and its record (the sampled path does its
step rows' accounting in Python after the loop, the continuous one in C during it).  Medians over
--repeat rounds and the ratios to the continuous run are printed and written to --csv / --json
(pandas.read_csv / json.load read them).  The target: a sampled run at T = 0.01 costs at most 2x
the continuous run.  The limited run with noise shows what noise does to today's arrival test
(speeds below 0.001 on the true state: a noisy loop may never get there; see arrival_dwell and
[run] arrival_speed in docs/implementation.md).

    python benchmarks/sampled_benchmark.py                       # the paper's scenario, 5 rounds
    python benchmarks/sampled_benchmark.py --period 0.005 --repeat 9
    python benchmarks/sampled_benchmark.py my.toml --csv out.csv --json out.json

A script, not a test: it prints numbers and exits 0.
"""
from __future__ import annotations

import argparse
import csv
import json
import platform
import statistics
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenario", nargs="?", default=None, help="scenario TOML (default: the paper's)")
    parser.add_argument("--period", type=float, default=0.01, help="control period T (default 0.01)")
    parser.add_argument("--limit", type=float, default=10.0, help="accel_limit of the limited run (default 10)")
    parser.add_argument("--repeat", type=int, default=5, help="rounds (default 5)")
    parser.add_argument("--csv", default=str(RESULTS / "sampled_benchmark.csv"))
    parser.add_argument("--json", default=str(RESULTS / "sampled_benchmark.json"))
    args = parser.parse_args(argv)

    from mmgen.runtime.run.simulate import simulate
    from mmgen.runtime.scenario.paper import paper_scenario
    from mmgen.runtime.scenario.toml_format import load_scenario

    base = load_scenario(args.scenario) if args.scenario else paper_scenario()
    paths = {
        "continuous": base,
        "sampled": base.with_implementation(control_period=args.period),
        "limited": base.with_implementation(control_period=args.period, accel_limit=args.limit,
                                            noise_position=1e-3, noise_angle=1e-3, noise_speed=1e-3, noise_seed=1),
    }
    simulate(paths["continuous"])                     # build or load the solver outside the timings
    times = {name: {"whole": [], "integration": []} for name in paths}
    facts = {}
    for _ in range(args.repeat):
        for name, scenario in paths.items():
            started = time.perf_counter()
            result = simulate(scenario)
            times[name]["whole"].append(time.perf_counter() - started)
            times[name]["integration"].append(result.wall_time)
            facts[name] = {"status": result.status, "final_time": float(result.steps["t"][-1]),
                           "steps": int(result.statistics.get("accepted", 0)),
                           "rhs_evaluations": int(result.statistics.get("evaluations", 0)),
                           "control_samples": int(result.statistics.get("control_samples", 0))}
    rows = []
    reference = {k: statistics.median(v) for k, v in times["continuous"].items()}
    for name in paths:
        whole, integration = (statistics.median(times[name][k]) for k in ("whole", "integration"))
        rows.append({"path": name, "scenario": base.name, "period": 0.0 if name == "continuous" else args.period,
                     "accel_limit": args.limit if name == "limited" else None,
                     "median_whole_s": whole, "median_integration_s": integration,
                     "ratio_whole": whole / reference["whole"],
                     "ratio_integration": integration / reference["integration"], **facts[name]})
    print(f"{base.name}: medians of {args.repeat} rounds, T = {args.period:g} ({platform.processor() or platform.machine()})")
    print(f"{'path':<11} {'status':<9} {'t end':>8} {'steps':>6} {'rhs':>7} {'whole s':>8} {'x cont':>6} "
          f"{'integr s':>9} {'x cont':>6}")
    for r in rows:
        print(f"{r['path']:<11} {r['status']:<9} {r['final_time']:>8.3f} {r['steps']:>6} {r['rhs_evaluations']:>7} "
              f"{r['median_whole_s']:>8.3f} {r['ratio_whole']:>6.2f} {r['median_integration_s']:>9.3f} "
              f"{r['ratio_integration']:>6.2f}")
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    with open(args.csv, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    Path(args.json).write_text(json.dumps({"rows": rows, "times": times, "repeat": args.repeat,
                                           "machine": platform.platform()}, indent=2) + "\n")
    print(f"wrote {args.csv} and {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
