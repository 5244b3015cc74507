#!/usr/bin/env python3
"""Per-robot geometry, limits and link counts (issue 21): what they cost the C rhs, side by side in one run.

Three targets of the checked-in solver (generated/<solver>, default mm_N4_n3_q7_z7), timed in
the alternating harness of codegen_benchmark.py (benchmarks/c_harness/rhs_timing.c):

  before       : the solver's .c at --baseline (default d5a7e49, one geometry for all robots),
                 at a uniform fleet (sampling.random_problem's, robot 1's geometry in the old layout);
  uniform      : today's .c (geometry and limits per robot) at the same fleet, every robot's
                 slots holding the same values;
  fleet        : today's .c at the same states with every robot of its own size and limits
                 (random_problem(fleet=True) drawn at the same seed);
  main         : the solver's .c at --main (default 896ed37, before mixed link counts) at the
                 uniform fleet: today's must be the same code, so uniform/main is ~1.00;
  own_uniform  : today's .c at the uniform fleet, through a shim that cycles through its own
                 table of the states (ignoring the harness's x), as the mixed target must;
  mixed        : the solver of --mixed links (default 3,3,1,2: robots with different numbers of
                 links, generated now, not checked in) through the same kind of shim, at
                 random_problem's states of that mixed shape.  mixed/own_uniform is what a fleet
                 of 3, 3, 1 and 2 links costs against four 3-link robots (issue: at most 1).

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


def cycling_shim_source(name: str, p: np.ndarray, states) -> str:
    """A shim with its own states: each call takes the next (the harness's x has another
    size), so a mixed solver and a uniform one are timed through the same kind of shim."""
    states = np.asarray(states, float)
    values = ",\n".join(f"    {float(v)!r}" for v in np.asarray(p, float))
    rows = ",\n".join(f"    {float(v)!r}" for v in states.ravel())
    count, size = states.shape
    return (f'#include "{name}.h"\n\nstatic const double P[{len(p)}] = {{\n{values}\n}};\n'
            f"static const double X[{count * size}] = {{\n{rows}\n}};\nstatic int next;\n\n"
            "int bench_rhs(const double *x, const double *p, double *xdot, double *work)\n{\n"
            f"    const double *own = X + {size} * next;\n"
            f"    (void)x;\n    (void)p;\n    next = (next + 1) % {count};\n"
            f"    return {name}_rhs(own, P, xdot, work);\n}}\n")


def build_target(directory: Path, name: str, source_dir: Path, p, compiler: str, states=None) -> tuple[Path, int]:
    from mmgen.build import FLAGS

    directory.mkdir(parents=True)
    for suffix in (".c", ".h"):
        shutil.copy(source_dir / f"{name}{suffix}", directory / f"{name}{suffix}")
    (directory / "shim.c").write_text(shim_source(name, p) if states is None else cycling_shim_source(name, p, states))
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


def generate_sources(shape, directory: Path) -> Path:
    """The solver of ``shape`` as the generator writes it now (its .c and .h)."""
    from mmgen.emit import CodegenConfig, render

    directory.mkdir(parents=True)
    for name, text in render(CodegenConfig(shape)).files.items():
        (directory / name).write_text(text)
    return directory


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", default="d5a7e49", help="the revision before per-robot geometry")
    parser.add_argument("--main", default="896ed37", help="the revision before mixed link counts")
    parser.add_argument("--mixed", default="3,3,1,2", help="links per robot of the mixed target")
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
    from mmgen.emit import CodegenConfig
    from mmgen.sampling import inside_domain, random_problem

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
        main_dir = revision_sources(args.main, args.solver, root / "main-src")
        mixed_shape = mmgen.Shape(shape.N, tuple(int(k) for k in args.mixed.split(",")), shape.q, shape.z)
        mixed_p, mixed_states = random_problem(mixed_shape, seed=args.seed, states=args.states)
        mixed_dir = generate_sources(mixed_shape, root / "mixed-src")
        mixed_name = CodegenConfig(mixed_shape).prefix
        targets = {}
        for label, source, params in (("before", before_dir, old_parameters(shape, p)),
                                      ("uniform", today_dir, p), ("fleet", today_dir, fleet_p),
                                      ("main", main_dir, p)):
            library, work = build_target(root / label, args.solver, source, params, compiler)
            targets[label] = harness_target("mmgen", library, "bench_rhs", work)
        library, work = build_target(root / "own_uniform", args.solver, today_dir, p, compiler, states=states)
        targets["own_uniform"] = harness_target("mmgen", library, "bench_rhs", work)
        library, work = build_target(root / "mixed", mixed_name, mixed_dir, mixed_p, compiler, states=mixed_states)
        targets["mixed"] = harness_target("mmgen", library, "bench_rhs", work)
        xdot = {label: harness_verify(harness, input_path, t, shape.state_size) for label, t in targets.items()}
        identical = bool(np.array_equal(xdot["before"], xdot["uniform"]))
        identical_main = bool(np.array_equal(xdot["main"], xdot["uniform"])
                              and np.array_equal(xdot["own_uniform"], xdot["uniform"]))
        # the mixed solver at its own states against the unrolled CasADi reference of the model
        from mmgen.reference import full_functions
        reference = full_functions(mixed_shape)["rhs"]
        mixed_error = max(float(np.max(np.abs(xdot["mixed"][k, :mixed_shape.state_size]
                                              - np.array(reference(x, mixed_p)).ravel())
                                       / (1 + np.abs(np.array(reference(x, mixed_p)).ravel()))))
                          for k, x in enumerate(mixed_states))
        mixed_inside = all(inside_domain(mixed_shape, x, mixed_p) for x in mixed_states)
        # the fleet target runs at the uniform fleet's states: check they are inside its domain too
        fleet_inside = all(inside_domain(shape, x, fleet_p) for x in states)
        labels = list(targets)
        os.environ["RHS_TIMING_CLOCK"] = args.clock
        rounds = harness_rounds(harness, input_path, [targets[k] for k in labels], args.burst, args.rounds)
        per_label = {k: [r[i] for r in rounds] for i, k in enumerate(labels)}
        medians = {k: statistics.median(v) for k, v in per_label.items()}
        ratios = {f"{k}/before": statistics.median(r[i] / r[0] for r in rounds) for i, k in enumerate(labels)
                  if k != "before"}
        ratios["fleet/uniform"] = statistics.median(r[2] / r[1] for r in rounds)
        at = {k: i for i, k in enumerate(labels)}
        ratios["uniform/main"] = statistics.median(r[at["uniform"]] / r[at["main"]] for r in rounds)
        ratios["mixed/own_uniform"] = statistics.median(r[at["mixed"]] / r[at["own_uniform"]] for r in rounds)
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"{args.solver} rhs, {compiler} {' '.join(FLAGS)}, {args.rounds} alternating rounds of "
              f"{args.burst} s ({args.clock} time) over {args.states} states, load average {load:.2f}")
        print("  median ns per call: " + ", ".join(f"{k} {v:.0f}" for k, v in medians.items()))
        print("  medians of per-round ratios: " + ", ".join(f"{k} {v:.4f}" for k, v in ratios.items()))
        print(f"  before and uniform xdot bit for bit equal: {identical}; "
              f"states inside the fleet's domain: {fleet_inside}")
        print(f"  main ({args.main}), uniform and own_uniform xdot bit for bit equal: {identical_main}; mixed "
              f"({mixed_name}) xdot against the CasADi reference: {mixed_error:.2e} (relative), its states "
              f"inside its domain: {mixed_inside}")
        record = {"solver": args.solver, "baseline": args.baseline, "compiler": compiler, "flags": FLAGS,
                  "rounds": args.rounds, "burst": args.burst, "clock": args.clock, "states": args.states, "seed": args.seed,
                  "load_average": load, "median_ns": medians, "median_ratios": ratios,
                  "xdot_identical": identical, "fleet_states_inside": fleet_inside,
                  "main": args.main, "main_xdot_identical": identical_main, "mixed": mixed_name,
                  "mixed_reference_error": mixed_error, "mixed_states_inside": mixed_inside,
                  "round_ns": [dict(zip(labels, r)) for r in rounds]}
        if args.output:
            atomic_write_text(args.output, json.dumps(record, indent=1) + "\n")
        if args.csv:
            table = io.StringIO()
            writer = csv.writer(table, lineterminator="\n")
            writer.writerow(["round", *labels])
            writer.writerows([k, *r] for k, r in enumerate(rounds))
            atomic_write_text(args.csv, table.getvalue())
        return 0 if identical and identical_main and mixed_error < 1e-10 and mixed_inside else 1
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
