#!/usr/bin/env python3
"""Rerun a random sample of a campaign folder's stored rows with the code installed now, and compare.

The science table's rows were computed over a day of changes to the code
(the exact run accounting, the stall rule, ...).  This says whether a row
still holds: per sampled run, the stored and the new status, accepted steps,
success and last arrival.  A script, not a test: it runs real simulations.

    python benchmarks/science_recheck.py benchmarks/results/science/default --sample 24 --seed 0
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+")
    parser.add_argument("--sample", type=int, default=24, help="rows per folder")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    from mmgen.runtime.campaign import run_one
    from mmgen.runtime.campaign.store import load_campaign_folder

    same_status = same_steps = total = 0
    for folder in args.folders:
        spec, store = load_campaign_folder(folder)
        rows = sorted(store.rows(), key=lambda r: r["run_id"])
        rng = np.random.default_rng(args.seed)
        picked = [rows[k] for k in sorted(rng.choice(len(rows), min(args.sample, len(rows)), replace=False))]
        print(f"{folder}: {len(picked)} of {len(rows)} rows")
        print(f"  {'run':>6} {'N':>3} {'n':>2}  {'stored status':<14} {'now':<14} {'steps stored':>12} {'now':>8}"
              f"  {'last arrival stored':>19} {'now':>10}")
        for old in picked:
            new = run_one(spec.run(old["run_id"]))
            total += 1
            same_status += old["status"] == new["status"]
            same_steps += old["steps"] == new["steps"]
            arrival = [old["last_arrival"], new["last_arrival"]]
            shown = ["-" if a is None or (isinstance(a, float) and math.isnan(a)) else f"{a:.4f}" for a in arrival]
            flag = "" if old["status"] == new["status"] and old["steps"] == new["steps"] else "   <- differs"
            print(f"  {old['run_id']:>6} {old['N']:>3} {old['n']:>2}  {old['status']:<14} {new['status']:<14} "
                  f"{old['steps']:>12} {new['steps']:>8}  {shown[0]:>19} {shown[1]:>10}{flag}")
    print(f"same status {same_status}/{total}, same accepted steps {same_steps}/{total}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
