#!/usr/bin/env python3
"""Per-robot geometry and limits (issue 21): what they cost the C rhs, side by side in one run.

Three targets of the checked-in solver (generated/<solver>, default mm_N4_n3_q7_z7), timed in
the alternating harness of codegen_benchmark.py (benchmarks/c_harness/rhs_timing.c):

  before       : the solver's .c at --baseline (default d5a7e49, one geometry for all robots),
                 at a uniform fleet (sampling.random_problem's, robot 1's geometry in the old layout);
  uniform      : today's .c (geometry and limits per robot) at the same fleet, every robot's
                 slots holding the same values;
  fleet        : today's .c at the same states with every robot of its own size and limits
                 (random_problem(fleet=True) drawn at the same seed).

Each target's p is compiled into a small shim beside the solver (``bench_rhs(x, p, xdot, work)``
calls the solver's rhs with its own p; the shim is the same for all three), because the two
layouts need two different p.  before and uniform must give the same xdot bit for bit (checked
first; exit status 1 otherwise).  Rounds of short bursts alternate the targets in one process, so
a busy machine slows them alike; the medians of the per-round ratios are the answer, saved with
every round in --output (JSON) and --csv.

    python benchmarks/mixed_fleet_benchmark.py
    python benchmarks/mixed_fleet_benchmark.py --rounds 121 --clock cpu --output benchmarks/results/mixed_fleet.json \\
        --csv benchmarks/results/mixed_fleet.csv
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from codegen_benchmark import build_harness, harness_rounds, harness_target, harness_verify, write_states  # noqa: E402

PER_ROBOT = ("link_length", "platform_width", "clearance", "vmax", "phi_max", "wmax", "limit_floor")


def old_parameters(shape, p) -> np.ndarray:
    """p in the layout before issue 21 (one geometry for all robots) from a uniform fleet's p."""
    from mmgen.layout import parameter_layout

    layout = parameter_layout(shape)
    parts = [p[layout["eta"].slice()]]
    for name in PER_ROBOT:
        rows = layout[name].view(p).reshape(shape.N, -1)
        if not (rows == rows[0]).all():
            raise SystemExit(f"{name}: the robots differ; the old layout holds one value for all")
        parts.append(rows[0])
    rest = layout["target"].offset
    return np.concatenate(parts + [p[rest:]])


def shim_source(name: str, p: np.ndarray) -> str:
    values = ",\n".join(f"    {float(v)!r}" for v in np.asarray(p, float))
    return (f'#include "{name}.h"\n\nstatic const double P[{len(p)}] = {{\n{values}\n}};\n\n'
            "int bench_rhs(const double *x, const double *p, double *xdot, double *work)\n{\n"
            f"    (void)p;\n    return {name}_rhs(x, P, xdot, work);\n}}\n")


def build_target(directory: Path, name: str, source_dir: Path, p, compiler: str) -> tuple[Path, int]:
    from mmgen.build import FLAGS

    directory.mkdir(parents=True)
    for suffix in (".c", ".h"):
        shutil.copy(source_dir / f"{name}{suffix}", directory / f"{name}{suffix}")
    (directory / "shim.c").write_text(shim_source(name, p))
    header = (directory / f"{name}.h").read_text()
    size = int(re.search(rf"#define {name.upper()}_PARAM_SIZE (\d+)", header).group(1))
    if size != len(p):
        raise SystemExit(f"{directory.name}: the solver reads {size} parameters, the shim holds {len(p)}")
    work = int(re.search(rf"#define {name.upper()}_WORK_SIZE (\d+)", header).group(1))
    library = directory / f"lib{name}.so"
    subprocess.run([*compiler.split(), *FLAGS, f"-I{directory}", "-o", str(library),
                    str(directory / f"{name}.c"), str(directory / "shim.c"), "-lm"], check=True)
    return library, work


def revision_sources(revision: str, name: str, directory: Path) -> Path:
    directory.mkdir(parents=True)
    for suffix in (".c", ".h"):
        text = subprocess.run(["git", "-C", str(REPO), "show", f"{revision}:generated/{name}/{name}{suffix}"],
                              capture_output=True, text=True, check=True).stdout
        (directory / f"{name}{suffix}").write_text(text)
    return directory


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", default="d5a7e49", help="the revision before per-robot geometry")
    parser.add_argument("--solver", default="mm_N4_n3_q7_z7")
    parser.add_argument("--rounds", type=int, default=61)
    parser.add_argument("--burst", type=float, default=0.05, help="seconds per target and round")
    parser.add_argument("--states", type=int, default=16)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--clock", choices=("wall", "cpu"), default="cpu",
                        help="cpu (default): the harness's process CPU time, which a shared machine's "
                             "waits for a core do not inflate; wall: the monotonic clock")
    parser.add_argument("--output", type=Path, help="JSON: settings, medians, ratios and every round")
    parser.add_argument("--csv", type=Path, help="CSV: one row per round (ns per call of each target)")
    args = parser.parse_args(argv)

    import mmgen
    from mmgen.build import FLAGS, find_compiler
    from mmgen.fileio import atomic_write_text
    from mmgen.sampling import random_problem

    shape = mmgen.Shape(*map(int, re.fullmatch(r"mm_N(\d+)_n(\d+)_q(\d+)_z(\d+)", args.solver).groups()))
    compiler = find_compiler()
    root = Path(tempfile.mkdtemp(prefix="mixed-fleet-"))
    try:
        harness = build_harness(root, compiler)
        p, states = random_problem(shape, seed=args.seed, states=args.states)
        fleet_p, _ = random_problem(shape, seed=args.seed, states=args.states, fleet=True)
        input_path = root / "states.bin"
        write_states(input_path, p, states)           # every target reads its own p from its shim
        before_dir = revision_sources(args.baseline, args.solver, root / "before-src")
        today_dir = REPO / "generated" / args.solver
        targets = {}
        for label, source, params in (("before", before_dir, old_parameters(shape, p)),
                                      ("uniform", today_dir, p), ("fleet", today_dir, fleet_p)):
            library, work = build_target(root / label, args.solver, source, params, compiler)
            targets[label] = harness_target("mmgen", library, "bench_rhs", work)
        xdot = {label: harness_verify(harness, input_path, t, shape.state_size) for label, t in targets.items()}
        identical = bool(np.array_equal(xdot["before"], xdot["uniform"]))
        # the fleet target runs at the uniform fleet's states: check they are inside its domain too
        from mmgen.sampling import inside_domain
        fleet_inside = all(inside_domain(shape, x, fleet_p) for x in states)
        labels = list(targets)
        os.environ["RHS_TIMING_CLOCK"] = args.clock
        rounds = harness_rounds(harness, input_path, [targets[k] for k in labels], args.burst, args.rounds)
        per_label = {k: [r[i] for r in rounds] for i, k in enumerate(labels)}
        medians = {k: statistics.median(v) for k, v in per_label.items()}
        ratios = {f"{k}/before": statistics.median(r[i] / r[0] for r in rounds) for i, k in enumerate(labels)
                  if k != "before"}
        ratios["fleet/uniform"] = statistics.median(r[2] / r[1] for r in rounds)
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"{args.solver} rhs, {compiler} {' '.join(FLAGS)}, {args.rounds} alternating rounds of "
              f"{args.burst} s ({args.clock} time) over {args.states} states, load average {load:.2f}")
        print("  median ns per call: " + ", ".join(f"{k} {v:.0f}" for k, v in medians.items()))
        print("  medians of per-round ratios: " + ", ".join(f"{k} {v:.4f}" for k, v in ratios.items()))
        print(f"  before and uniform xdot bit for bit equal: {identical}; "
              f"states inside the fleet's domain: {fleet_inside}")
        record = {"solver": args.solver, "baseline": args.baseline, "compiler": compiler, "flags": FLAGS,
                  "rounds": args.rounds, "burst": args.burst, "clock": args.clock, "states": args.states, "seed": args.seed,
                  "load_average": load, "median_ns": medians, "median_ratios": ratios,
                  "xdot_identical": identical, "fleet_states_inside": fleet_inside,
                  "round_ns": [dict(zip(labels, r)) for r in rounds]}
        if args.output:
            atomic_write_text(args.output, json.dumps(record, indent=1) + "\n")
        if args.csv:
            table = io.StringIO()
            writer = csv.writer(table, lineterminator="\n")
            writer.writerow(["round", *labels])
            writer.writerows([k, *r] for k, r in enumerate(rounds))
            atomic_write_text(args.csv, table.getvalue())
        return 0 if identical else 1
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
