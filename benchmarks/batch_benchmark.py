"""The batched right-hand side against single calls, in C, side by side.

For each shape: generate the solver, compile it as mmgen.build does (its
FLAGS) and, with --extra-flags, once more with those added (for example
-mavx2 to let the compiler use this machine's AVX2), then run
benchmarks/c_harness/batch_timing.c on K random states in the domain of L:
first a check that every state's batched xdot equals the single call's (bit
for bit, or the largest difference), then ROUNDS rounds in which single calls
and one batch call over the same K states alternate.  Reported: medians over
the rounds of ns per state and of the per-round ratio batch / single.

    python benchmarks/batch_benchmark.py --shapes 1,1,0,0 4,3,7,7 8,3,14,14 --states 16 256
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from codegen_benchmark import write_states  # noqa: E402

HARNESS = HERE / "c_harness" / "batch_timing.c"


def build_solver(shape, directory: Path, flags: list) -> tuple:
    from mmgen.api import write_files
    from mmgen.emit import CodegenConfig, render
    from mmgen.shape import Shape

    config = CodegenConfig(Shape(*shape))
    solver = render(config)
    folder = directory / config.prefix
    write_files(folder, solver.files)
    library = folder / f"lib{config.prefix}{abs(hash(tuple(flags)))}.so"
    sources = sorted(str(folder / name) for name in solver.files if name.endswith(".c"))
    subprocess.run(["gcc", *flags, "-o", str(library), *sources, "-lm"], check=True)
    module = {}
    exec(compile((folder / f"{config.prefix}.py").read_text(), "wrapper", "exec"), module)
    return config.prefix, library, module["WORK_SIZE"]


def run(shape, states: int, flags: list, args, directory: Path) -> dict:
    from mmgen.sampling import random_problem
    from mmgen.shape import Shape

    prefix, library, work_size = build_solver(shape, directory, flags)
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
    pairs = [tuple(map(float, line.split())) for line in timed.strip().splitlines()]
    return {"single": statistics.median(a for a, _ in pairs),
            "batch": statistics.median(b for _, b in pairs),
            "ratio": statistics.median(b / a for a, b in pairs),
            "identical": identical, "worst": worst}


def main(argv=None):
    from mmgen.build import FLAGS

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shapes", nargs="+", default=["1,1,0,0", "4,3,7,7", "8,3,14,14"])
    parser.add_argument("--states", nargs="+", type=int, default=[16, 256], help="K per batch")
    parser.add_argument("--extra-flags", default="", help="flags added for a second build, e.g. -mavx2")
    parser.add_argument("--seconds", type=float, default=0.2, help="per target per round")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    builds = [("mmgen.build", list(FLAGS))]
    if args.extra_flags:
        builds.append((args.extra_flags, list(FLAGS) + args.extra_flags.split()))
    print(f"{'shape':>12} {'K':>5} {'flags':>18} {'single ns':>10} {'batch ns':>10} {'ratio':>6}  same bits")
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        subprocess.run(["gcc", "-O2", "-std=c99", "-o", str(directory / "batch_timing"), str(HARNESS),
                        "-ldl", "-lm"], check=True)
        for text in args.shapes:
            shape = tuple(int(v) for v in text.split(","))
            for states in args.states:
                for label, flags in builds:
                    r = run(shape, states, flags, args, directory)
                    same = "yes" if r["identical"] else f"no (max diff {r['worst']:.3g})"
                    print(f"{text:>12} {states:>5} {label:>18} {r['single']:>10.1f} {r['batch']:>10.1f} "
                          f"{r['ratio']:>6.3f}  {same}", flush=True)


if __name__ == "__main__":
    main()
