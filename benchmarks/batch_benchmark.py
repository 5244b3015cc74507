"""The batched right-hand side against single calls, in C, side by side.

For each shape: generate the solver, compile it as mmgen.build does (its
FLAGS) and, with --extra-flags, once more with those added (for example
-mavx2 to let the compiler use this machine's AVX2), then run
benchmarks/c_harness/batch_timing.c on K random states in the domain of L:
first a check that every state's batched xdot equals the single call's (bit
for bit, or the largest difference), then ROUNDS rounds in which single calls
and one batch call over the same K states alternate.  Reported: medians over
the rounds of ns per state and of the per-round ratio batch / single.

The physical limit beside them: the operations per rhs by kind (from the
kernels' statements, times how often each kernel runs per rhs), and the
cycles the process got, from a chain of dependent double adds timed after
every round (ADD_LATENCY cycles each), so ops per cycle come out of the
same loaded clock as the timings.  Every number goes to --out (json, one
record per shape, K and build, with the per-round timings) and a csv beside
it (pandas.read_csv).

    python benchmarks/batch_benchmark.py --shapes 4,3,7,7 8,3,14,14 --states 16 256 --extra-flags=-mavx2
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from codegen_benchmark import write_states  # noqa: E402

HARNESS = HERE / "c_harness" / "batch_timing.c"
# cycles of a dependent double add on this machine's core (AMD Zen 3, also Intel
# Ice Lake and later: 3; Skylake: 4); the clock in batch_timing.c divides by it
ADD_LATENCY = 3
CALL = re.compile(r"\b(sin|cos|tan|sqrt|exp|log|pow|atan2)\(")


def operation_kind(statement: str):
    """The kind of a kernel statement's one operation (None: a copy, not an operation)."""
    right = statement.split(" = ", 1)[-1].rstrip(";")
    if CALL.search(right):
        return "call"
    if "?" in right or "<" in right or ">" in right or "!" in right:
        return "compare_select"
    for symbol, kind in ((" / ", "div"), (" * ", "mul"), (" + ", "add"), (" - ", "add")):
        if symbol in right:
            return kind
    return "add" if right.startswith("-") else None


def operations_per_rhs(solver, shape) -> dict:
    """Operations of one rhs by kind (negations counted as adds), and the generator's total."""
    from mmgen.emit import kernel_calls

    calls = kernel_calls(shape)
    kinds = {}
    for kernel in solver.kernels:
        for statement in kernel.statements:
            kind = operation_kind(statement)
            if kind:
                kinds[kind] = kinds.get(kind, 0) + calls[kernel.name]
    kinds["total"] = solver.operations
    return kinds


def build_solver(shape, directory: Path, flags: list) -> tuple:
    from mmgen.api import write_files
    from mmgen.emit import CodegenConfig, render
    from mmgen.shape import Shape

    config = CodegenConfig(Shape(*shape))
    solver = render(config)
    operations = operations_per_rhs(solver, config.shape)
    folder = directory / config.prefix
    write_files(folder, solver.files)
    library = folder / f"lib{config.prefix}{abs(hash(tuple(flags)))}.so"
    sources = sorted(str(folder / name) for name in solver.files if name.endswith(".c"))
    subprocess.run(["gcc", *flags, "-o", str(library), *sources, "-lm"], check=True)
    module = {}
    exec(compile((folder / f"{config.prefix}.py").read_text(), "wrapper", "exec"), module)
    return config.prefix, library, module["WORK_SIZE"], operations


def run(shape, states: int, flags: list, args, directory: Path) -> dict:
    from mmgen.sampling import random_problem
    from mmgen.shape import Shape

    prefix, library, work_size, operations = build_solver(shape, directory, flags)
    p, xs = random_problem(Shape(*shape), seed=args.seed, states=states)
    data = directory / f"{prefix}_{states}.bin"
    write_states(data, p, xs)
    base = [str(directory / "batch_timing"), str(data), str(library), prefix, str(work_size)]
    check = subprocess.run(base + ["verify"], capture_output=True, text=True, check=True).stdout.split("\n")
    rows = [line.split() for line in check if line]
    identical = all(row[2] == "1" for row in rows)
    worst = max(float(row[1]) for row in rows)
    timed = subprocess.run(base + ["time", str(args.seconds), str(args.rounds)],
                           capture_output=True, text=True, check=True).stdout
    rounds = [tuple(map(float, line.split())) for line in timed.strip().splitlines()]
    ops = operations["total"]
    # per round: cycles per state = ns / (ns per add / ADD_LATENCY)
    return {"single_ns": statistics.median(a for a, _, _ in rounds),
            "batch_ns": statistics.median(b for _, b, _ in rounds),
            "ratio": statistics.median(b / a for a, b, _ in rounds),
            "ghz_effective": statistics.median(ADD_LATENCY / c for _, _, c in rounds),
            "single_ops_per_cycle": statistics.median(ops * c / (ADD_LATENCY * a) for a, _, c in rounds),
            "batch_ops_per_cycle": statistics.median(ops * c / (ADD_LATENCY * b) for _, b, c in rounds),
            "identical": identical, "max_difference": worst, "operations": operations,
            "rounds": [{"single_ns": a, "batch_ns": b, "ns_per_add": c} for a, b, c in rounds]}


def main(argv=None):
    from mmgen.build import FLAGS

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shapes", nargs="+", default=["1,1,0,0", "4,3,7,7", "8,3,14,14"])
    parser.add_argument("--states", nargs="+", type=int, default=[16, 256], help="K per batch")
    parser.add_argument("--extra-flags", default="", help="flags added for a second build, e.g. -mavx2")
    parser.add_argument("--seconds", type=float, default=0.2, help="per target per round")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=str(HERE / "results" / "batch.json"),
                        help="json of every number (and a .csv beside it); default %(default)s")
    args = parser.parse_args(argv)
    builds = [("mmgen.build", list(FLAGS))]
    if args.extra_flags:
        builds.append((args.extra_flags, list(FLAGS) + args.extra_flags.split()))
    print(f"{'shape':>10} {'K':>4} {'flags':>11} {'single ns':>9} {'batch ns':>9} {'ratio':>6} {'ops/rhs':>7} "
          f"{'GHz':>5} {'ops/cyc 1':>9} {'ops/cyc K':>9}  same bits")
    records = []
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        subprocess.run(["gcc", "-O2", "-std=c99", "-o", str(directory / "batch_timing"), str(HARNESS),
                        "-ldl", "-lm"], check=True)
        for text in args.shapes:
            shape = tuple(int(v) for v in text.split(","))
            for states in args.states:
                for label, flags in builds:
                    r = run(shape, states, flags, args, directory)
                    same = "yes" if r["identical"] else f"no (max diff {r['max_difference']:.3g})"
                    print(f"{text:>10} {states:>4} {label:>11} {r['single_ns']:>9.1f} {r['batch_ns']:>9.1f} "
                          f"{r['ratio']:>6.3f} {r['operations']['total']:>7} {r['ghz_effective']:>5.2f} "
                          f"{r['single_ops_per_cycle']:>9.2f} {r['batch_ops_per_cycle']:>9.2f}  {same}",
                          flush=True)
                    records.append({"shape": text, "states": states, "build": label, "flags": " ".join(flags),
                                    **r})
    write_results(Path(args.out), records, args)


def write_results(path: Path, records: list, args) -> None:
    """records as json (with the run's settings) and as a flat csv beside it, each written atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"command": " ".join(sys.argv), "machine": platform.machine(), "processor": _cpu_name(),
            "add_latency_cycles": ADD_LATENCY, "seconds": args.seconds, "rounds": args.rounds, "seed": args.seed}
    columns = ["shape", "states", "build", "single_ns", "batch_ns", "ratio", "ghz_effective",
               "single_ops_per_cycle", "batch_ops_per_cycle", "identical", "max_difference"]
    kinds = sorted({k for r in records for k in r["operations"]})
    for target, write in ((path, lambda f: json.dump({"meta": meta, "records": records}, f, indent=1)),
                          (path.with_suffix(".csv"), lambda f: _write_csv(f, records, columns, kinds))):
        temporary = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        with open(temporary, "w", newline="") as f:
            write(f)
        os.replace(temporary, target)
    print(f"wrote {path} and {path.with_suffix('.csv')}")


def _write_csv(f, records, columns, kinds):
    writer = csv.writer(f)
    writer.writerow(columns + [f"ops_{k}" for k in kinds])
    for r in records:
        writer.writerow([r[c] for c in columns] + [r["operations"].get(k, 0) for k in kinds])


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == "__main__":
    main()
