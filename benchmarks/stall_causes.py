#!/usr/bin/env python3
"""What still fails in campaign folders whose runs take detours: each stalled run classified from its row.

    python benchmarks/stall_causes.py benchmarks/results/science/v2 benchmarks/results/science/v2-n16

For every run that did not succeed, from its status and message (the run's own words, as `mmgen
simulate` prints them): the robot that stalled, what holds it (a rod, an ellipse, another robot, a
wall), and what its detours did: none planned because no admissible waypoint exists round what holds
it, all used round the same obstacle by the same waypoint (it came back to rest where it was), round
the same obstacle by other waypoints, round different obstacles, or fewer than allowed.  Prints the counts per cause and per (N, n),
and writes them to --json (default benchmarks/results/stall_causes.json).
"""
from __future__ import annotations

import argparse
import json
import re
from collections import Counter
from pathlib import Path

import pyarrow.parquet as pq

RESULTS = Path(__file__).resolve().parent / "results"
STALLED = re.compile(r"robot (\d+) stalled at .*?held by robot \d+ (.*?) against (rod|ellipse|robot|the \w+ wall)")
DETOUR = re.compile(r"robot (\d+) round (rod|ellipse) (\d+) by \(([-\d.]+), ([-\d.]+)\)")
NONE = re.compile(r"robot (\d+) at t = [\d.]+: no detour: no admissible waypoint")


def cause(row, allowed: int) -> tuple[str, str]:
    """(cause, what holds the robot) of one failed row."""
    if row["status"] != "stalled":
        return row["status"], "-"
    message = row["message"]
    stalled = STALLED.search(message)
    if not stalled:
        return "stalled (unparsed)", "-"
    robot, holder = stalled.group(1), stalled.group(3)
    holder = "wall" if holder.startswith("the") else holder
    own = [m.groups()[1:] for m in DETOUR.finditer(message) if m.group(1) == robot]
    if allowed == 0:
        return "stalled, no detours allowed", holder
    if any(m.group(1) == robot for m in NONE.finditer(message)):
        return "no admissible waypoint", holder
    if len(own) >= allowed:
        if len(set(own)) == 1:
            return "detours used up, round the same obstacle by the same waypoint each time", holder
        if len({detour[:2] for detour in own}) == 1:
            return "detours used up, round the same obstacle by other waypoints", holder
        return "detours used up round different obstacles", holder
    return f"{len(own)} of {allowed} detours used", holder


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+")
    parser.add_argument("--detours", type=int, default=2, help="detours per robot the runs allowed (default 2)")
    parser.add_argument("--json", default=str(RESULTS / "stall_causes.json"))
    args = parser.parse_args(argv)
    causes, holders, cells, total, failed = Counter(), Counter(), Counter(), 0, 0
    for folder in args.folders:
        for row in pq.read_table(Path(folder) / "runs").to_pylist():
            total += 1
            if row["success"]:
                continue
            failed += 1
            what, holder = cause(row, args.detours)
            causes[what] += 1
            holders[holder] += 1
            cells[(row["N"], row["n"], what)] += 1
    print(f"{failed} of {total} runs failed")
    for what, count in causes.most_common():
        print(f"  {count:4d}  {what}")
    print("held by: " + ", ".join(f"{h} {c}" for h, c in holders.most_common()))
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({
        "folders": args.folders, "runs": total, "failed": failed, "causes": dict(causes.most_common()),
        "held_by": dict(holders.most_common()),
        "cells": [{"N": N, "n": n, "cause": what, "runs": c} for (N, n, what), c in sorted(cells.items())]},
        indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
