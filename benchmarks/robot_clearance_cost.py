"""What the per-robot clearances cost a run: simulate with and without them, side by side.

The overview figure reads each robot's clearances from the result; computing them evaluates the
avoidance values at every sample and step row.  A campaign run that saves no result skips them
(``simulate(robot_clearance=False)``).  This script runs random layouts of one shape both ways,
interleaved so a loaded machine slows both alike, and prints the medians and the median ratio.

    python benchmarks/robot_clearance_cost.py --shape 4,3,7,7 --layouts 6 --rounds 3 --end-time 40
"""
from __future__ import annotations

import argparse
import statistics
import time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", default="4,3,7,7", help="N,n,q,z (default 4,3,7,7)")
    parser.add_argument("--layouts", type=int, default=6, help="random layouts, seeds 0.. (default 6)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds over the layouts (default 3)")
    parser.add_argument("--end-time", type=float, default=40.0, help="end time of each run (default 40)")
    args = parser.parse_args(argv)

    from mmgen.runtime.run.simulate import simulate
    from mmgen.runtime.scenario.random import random_scenario
    from mmgen.runtime.solvers import load_solver
    from mmgen.shape import Shape

    shape = Shape(*(int(v) for v in args.shape.split(",")))
    scenarios = [random_scenario(shape, seed).with_settings(end_time=args.end_time) for seed in range(args.layouts)]
    solver = load_solver(shape)
    times = {True: [], False: []}
    for _ in range(args.rounds):
        for scenario in scenarios:
            for flag in (True, False):
                started = time.perf_counter()
                simulate(scenario, solver=solver, keep_dense=False, robot_clearance=flag)
                times[flag].append(time.perf_counter() - started)
    ratios = [a / b for a, b in zip(times[True], times[False])]
    print(f"shape {shape.name}, {len(ratios)} runs each way: median with clearances "
          f"{statistics.median(times[True]) * 1e3:.1f} ms, without {statistics.median(times[False]) * 1e3:.1f} ms, "
          f"median ratio {statistics.median(ratios):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
