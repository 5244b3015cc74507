#!/usr/bin/env python3
"""Milliseconds to make one random feasible scenario, this checkout against an older revision.

What a campaign worker does per run of a random base: ``random_scenario(shape, seed)``,
the draw and its feasibility check.  Three paths, each in a child process of its own
interpreter, --rounds rounds alternating, each making the scenarios of seeds
0..--seeds-1 once (the first call of a child, which imports and loads, is not timed):

  old          : --baseline (default 5c5a7ce) in its own checkout and venv (as
                 benchmarks/campaign_throughput.py makes them): the model in Python;
  new python   : this checkout without a solver (``mmgen scenario --random``);
  new solver   : this checkout with the shape's compiled solver, as a campaign worker
                 calls it (checks.solver_feasible: the C avoidance and lyapunov functions,
                 the targets and value ranges vectorised).

Each child prints a SHA-256 of every scenario's p, x(0) and target radii: all three
must agree (the same scenarios for the same seeds), else MISMATCH and exit 1; a
revision that has issue 20's defaults builds with ``defaults=PAPER_L`` (what every
random scenario got before), which changes two settings and not the draw.  The
new-solver child also times the parts of one scenario (draw and assemble, value
ranges, the solver's two calls, the targets).  Each time is reported as wall time
and as the child's CPU time (time.process_time): on a shared machine a process
waits for a core, and the CPU time is what one scenario costs.  Medians over
rounds; the load average is printed.

    python benchmarks/scenario_construction.py
    python benchmarks/scenario_construction.py --shape 4,3,7,7 --rounds 7 --json benchmarks/results/scenario_construction.json
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from campaign_throughput import baseline_python, revision_of   # noqa: E402  (benchmarks/ is not a package)

CHILD = r"""
import hashlib, inspect, json, sys, time
import numpy as np
import mmgen
from mmgen.runtime.scenario.random import random_scenario
from mmgen.runtime.solvers import load_solver

N, n, q, z, seeds, with_solver = (int(v) for v in sys.argv[1:7])
shape = mmgen.Shape(N, n, q, z)
options = {"solver": load_solver(shape)} if with_solver else {}
try:        # issue 20's defaults give a new scenario other settings (not another layout): the old ones
    from mmgen.runtime.scenario.defaults import PAPER_L
    options["defaults"] = PAPER_L
except ImportError:
    pass
random_scenario(shape, 0, **options)
started, cpu = time.perf_counter(), time.process_time()
made = [random_scenario(shape, seed, **options) for seed in range(seeds)]
per_scenario = (time.perf_counter() - started) / seeds
cpu_per_scenario = (time.process_time() - cpu) / seeds
digest = hashlib.sha256()
for s in made:
    for a in (s.parameters, s.initial_state, s.target_radius):
        digest.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
parts = {}
if with_solver:
    from mmgen.runtime.scenario import checks, random as builder
    solver = options["solver"]
    x, p = np.asarray(made[0].initial_state), np.asarray(made[0].parameters)
    real = builder.solver_feasible
    builder.solver_feasible = lambda scenario, solver: True
    timed = {"draw + assemble": lambda s: random_scenario(shape, 1, solver=solver),
             "value ranges": checks.value_problems,
             "solver avoidance + lyapunov": lambda s: (solver.avoidance(x, p), solver.lyapunov(x, p)),
             "targets": checks.targets_clear}
    for name, function in timed.items():
        started = time.process_time()
        for s in made:
            function(s)
        parts[name] = (time.process_time() - started) / seeds
    builder.solver_feasible = real
print(json.dumps({"per_scenario": per_scenario, "cpu_per_scenario": cpu_per_scenario, "digest": digest.hexdigest(), "parts": parts}))
"""


def child(python: Path, cache: Path, shape, seeds: int, with_solver: bool) -> dict:
    env = dict(os.environ, MMGEN_CACHE_DIR=str(cache))
    out = subprocess.run([str(python), "-c", CHILD, *map(str, shape), str(seeds), str(int(with_solver))],
                         capture_output=True, text=True, env=env)
    if out.returncode != 0:
        raise SystemExit(f"a child of {python} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", default="4,3,7,7")
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--baseline", default="5c5a7ce")
    parser.add_argument("--baseline-dir", type=Path, default=Path(tempfile.gettempdir()) / "mmgen-baseline-5c5a7ce")
    parser.add_argument("--baseline-python", type=Path, default=None)
    parser.add_argument("--cache", type=Path, default=None, help="solver cache folder (default: a temporary one)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    shape = tuple(int(v) for v in args.shape.split(","))
    old = args.baseline_python or baseline_python(args.baseline, args.baseline_dir)
    paths = {"old": (old, False), "new python": (Path(sys.executable), False),
             "new solver": (Path(sys.executable), True)}
    revisions = {name: revision_of(python) for name, (python, _) in paths.items()}
    load_before = os.getloadavg()
    results = {name: [] for name in paths}
    with tempfile.TemporaryDirectory() as scratch:
        cache = args.cache or Path(scratch)
        for _ in range(args.rounds):
            for name, (python, with_solver) in paths.items():
                results[name].append(child(python, cache / name.split()[0], shape, args.seeds, with_solver))
    load_after = os.getloadavg()
    digests = {r["digest"] for rs in results.values() for r in rs}
    if len(digests) != 1:
        print(f"MISMATCH: the paths made different scenarios ({len(digests)} digests)")
        return 1
    median = {name: 1e3 * statistics.median(r["per_scenario"] for r in rs) for name, rs in results.items()}
    cpu = {name: 1e3 * statistics.median(r["cpu_per_scenario"] for r in rs) for name, rs in results.items()}
    ratio = statistics.median(o["per_scenario"] / s["per_scenario"]
                              for o, s in zip(results["old"], results["new solver"]))
    cpu_ratio = statistics.median(o["cpu_per_scenario"] / s["cpu_per_scenario"]
                                  for o, s in zip(results["old"], results["new solver"]))
    parts = {k: 1e3 * statistics.median(r["parts"][k] for r in results["new solver"])
             for k in results["new solver"][0]["parts"]}
    print(f"random_scenario{shape}, seeds 0..{args.seeds - 1}, {args.rounds} rounds; the same scenarios on every path")
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f} ({os.cpu_count()} cores)")
    print(f"  {'path':<11} {'revision':<9} {'wall ms':>8} {'cpu ms':>8}  per scenario (cpu ms of each round)")
    for name in paths:
        rounds = ", ".join(f"{1e3 * r['cpu_per_scenario']:.3f}" for r in results[name])
        print(f"  {name:<11} {revisions[name]:<9} {median[name]:8.3f} {cpu[name]:8.3f}  ({rounds})")
    print(f"  old / new solver, median of per-round ratios: {ratio:.1f}x wall, {cpu_ratio:.1f}x cpu")
    print("  new solver's parts, cpu ms: " + ", ".join(f"{k} {v:.3f}" for k, v in parts.items()))
    if args.json:
        args.json.write_text(json.dumps({"shape": shape, "seeds": args.seeds, "revisions": revisions,
                                         "median_ms": median, "median_cpu_ms": cpu,
                                         "ratio_old_over_new_solver": ratio, "cpu_ratio_old_over_new_solver": cpu_ratio,
                                         "parts_ms": parts, "rounds": results, "load_before": load_before,
                                         "load_after": load_after}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
