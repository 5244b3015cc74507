#!/usr/bin/env python3
"""Issue 19 item 6, the paper scenario: the longest control period at which every robot still arrives
without contact, located by bisection to 1% (relative), for each implementation setting.

Settings (each a row): the sampled loop alone; with accel_limit 5, 10, 20; with position and angle
noise 0.001 / 0.001 rad and 0.01 / 0.01 rad (noise_seed 0, arrival under noise as in
benchmarks/campaigns/implementation_noise.toml: arrival_speed 0.05, arrival_dwell 1).  A period
"succeeds" when the run's status is arrived.  Success is not monotone in T (with accel_limit 10 the
paper scenario arrives at T = 0.0149 and not at 0.0150, then again at 0.0141), so every setting is
first run on a grid of periods (--grid, 0.0005 to 0.05); the bisection then runs between the longest
grid period that arrives and the next grid period, which fails.  A setting for which no grid period
arrives has no answer, and the grid rows say how each period fails.  Each probe is one simulate()
of the paper scenario (0.1 s at T = 0.05 to about 40 s at T = 0.0005).

    python benchmarks/implementation_period_search.py                  # every setting, to 1%
    python benchmarks/implementation_period_search.py --only alone --low 0.001 --high 0.1
    python benchmarks/implementation_period_search.py --csv out.csv --json out.json

Writes every probe (setting, T, status, message) and the answer per setting to --csv / --json
(default benchmarks/results/implementation_period_search.*).
"""
from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
NOISY = {"arrival_dwell": 1.0}
GRID = (0.0005, 0.001, 0.002, 0.003, 0.005, 0.007, 0.01, 0.014, 0.02, 0.03, 0.05)
SETTINGS = {
    "alone": {},
    "accel_limit 5": {"accel_limit": 5.0},
    "accel_limit 10": {"accel_limit": 10.0},
    "accel_limit 20": {"accel_limit": 20.0},
    "noise 0.001 / 0.001 rad": {"noise_position": 0.001, "noise_angle": 0.001, **NOISY},
    "noise 0.01 / 0.01 rad": {"noise_position": 0.01, "noise_angle": 0.01, **NOISY},
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", choices=list(SETTINGS), action="append", help="settings to search (default all)")
    parser.add_argument("--grid", type=float, nargs="+", default=list(GRID),
                        help="the periods every setting is run at first (default %(default)s)")
    parser.add_argument("--relative", type=float, default=0.01, help="stop when high / low - 1 < this (1%%)")
    parser.add_argument("--csv", default=str(RESULTS / "implementation_period_search.csv"))
    parser.add_argument("--json", default=str(RESULTS / "implementation_period_search.json"))
    args = parser.parse_args(argv)

    from mmgen.runtime.run.simulate import simulate
    from mmgen.runtime.scenario.paper import paper_scenario

    base = paper_scenario()
    probes, answers = [], []
    for name in args.only or list(SETTINGS):
        fields = SETTINGS[name]
        scenario = base.with_settings(arrival_speed=0.05) if "arrival_dwell" in fields else base

        def succeeds(period):
            started = time.perf_counter()
            result = simulate(scenario.with_implementation(control_period=period, **fields))
            probes.append({"setting": name, "period": period, "status": result.status,
                           "message": result.message, "seconds": time.perf_counter() - started})
            print(f"  {name}: T = {period:.6g}: {result.status}", flush=True)
            return result.status == "arrived"

        grid = sorted(args.grid)
        arrives = [period for period in grid if succeeds(period)]
        if not arrives:
            answers.append({"setting": name, "longest_period": None, "bracket_low": None, "bracket_high": grid[0],
                            "note": f"no grid period arrives (the shortest tried: {grid[0]:g})"})
            continue
        low = arrives[-1]
        if low == grid[-1]:
            answers.append({"setting": name, "longest_period": low, "bracket_low": low, "bracket_high": None,
                            "note": "the longest grid period arrives: widen --grid"})
            continue
        high = grid[grid.index(low) + 1]
        while high / low - 1.0 >= args.relative:
            middle = (low * high) ** 0.5                   # bisection in log T
            if succeeds(middle):
                low = middle
            else:
                high = middle
        failing_below = [period for period in grid if period < low and period not in arrives]
        note = ("also fails at the shorter grid period(s) " + ", ".join(f"{p:g}" for p in failing_below)
                if failing_below else "")
        answers.append({"setting": name, "longest_period": low, "bracket_low": low, "bracket_high": high,
                        "note": note})
        print(f"{name}: longest period that arrives {low:.5g} (fails at {high:.5g})", flush=True)
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    with open(args.csv, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(probes[0]))
        writer.writeheader()
        writer.writerows(probes)
    Path(args.json).write_text(json.dumps({"answers": answers, "probes": probes}, indent=2) + "\n")
    print("\n| setting | longest T that arrives | first T that fails |\n|---|---|---|")
    for a in answers:
        print(f"| {a['setting']} | {a['longest_period'] if a['longest_period'] is not None else '-'} | "
              f"{a['bracket_high'] if a['bracket_high'] is not None else '-'} |" + (f" {a['note']}" if a["note"] else ""))
    print(f"wrote {args.csv} and {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
