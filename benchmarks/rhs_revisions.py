#!/usr/bin/env python3
"""The checked-in solver's C rhs at two git revisions, timed side by side.

A change to templates/solver.c.j2 changes generated/<solver>/<solver>.c; this
compiles that file as it is at each revision (with mmgen.build's compiler
and flags), checks that both give the same xdot at random feasible states
of the shape (bit for bit unless --tolerance), and times them in the
alternating harness of codegen_benchmark.py (benchmarks/c_harness): rounds
of short bursts, so a busy machine slows both alike; the median of the
per-round ratios is the answer.  With --callgrind it also counts the
instructions of one call of each (valgrind; independent of the load).

    python benchmarks/rhs_revisions.py 6283c58 HEAD
    python benchmarks/rhs_revisions.py main HEAD --rounds 121 --callgrind

Exit status 1 if the revisions disagree on xdot.
"""
from __future__ import annotations

import argparse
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

from codegen_benchmark import (build_harness, harness_rounds, harness_target,  # noqa: E402
                               harness_verify, write_states)


def solver_at(revision: str, name: str, directory: Path) -> tuple[Path, int]:
    """The solver's .c and .h at ``revision`` in ``directory``; its work size."""
    directory.mkdir(parents=True)
    for suffix in (".c", ".h"):
        text = subprocess.run(["git", "-C", str(REPO), "show", f"{revision}:generated/{name}/{name}{suffix}"],
                              capture_output=True, text=True, check=True).stdout
        (directory / f"{name}{suffix}").write_text(text)
    header = (directory / f"{name}.h").read_text()
    work = int(re.search(rf"#define {name.upper()}_WORK_SIZE (\d+)", header).group(1))
    return directory / f"{name}.c", work


def callgrind_instructions(harness: Path, input_path: Path, target: str, states: int) -> float:
    """Instructions of one rhs call (inclusive), from a valgrind callgrind run of 'verify'."""
    with tempfile.NamedTemporaryFile(suffix=".out") as out:
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out.name}",
                        str(harness), str(input_path), "verify", target],
                       capture_output=True, check=True)
        report = subprocess.run(["callgrind_annotate", "--inclusive=yes", out.name],
                                capture_output=True, text=True, check=True).stdout
    symbol = target.split(":")[2]
    line = next(line for line in report.splitlines() if line.rstrip().endswith("]") and f":{symbol} " in line)
    return int(line.split()[0].replace(",", "")) / states


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--solver", default="mm_N4_n3_q7_z7")
    parser.add_argument("--rounds", type=int, default=61)
    parser.add_argument("--burst", type=float, default=0.05)
    parser.add_argument("--states", type=int, default=16)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--tolerance", type=float, default=0.0,
                        help="allowed max |xdot_after - xdot_before| / |xdot_before| (default: bit for bit)")
    parser.add_argument("--callgrind", action="store_true", help="also count instructions per call")
    args = parser.parse_args(argv)

    import mmgen
    from mmgen.build import FLAGS, find_compiler
    from mmgen.sampling import random_problem

    match = re.fullmatch(r"mm_N(\d+)_n(\d+)_q(\d+)_z(\d+)", args.solver)
    shape = mmgen.Shape(*map(int, match.groups()))
    compiler = find_compiler()
    root = Path(tempfile.mkdtemp(prefix="rhs-revisions-"))
    try:
        harness = build_harness(root, compiler)
        p, states = random_problem(shape, seed=args.seed, states=args.states)
        input_path = root / "states.bin"
        write_states(input_path, p, states)
        targets = []
        for label, revision in (("before", args.before), ("after", args.after)):
            source, work = solver_at(revision, args.solver, root / label)
            library = root / label / f"lib{args.solver}.so"
            subprocess.run([*compiler.split(), *FLAGS, f"-I{source.parent}", "-o", str(library),
                            str(source), "-lm"], check=True)
            targets.append(harness_target("mmgen", library, f"{args.solver}_rhs", work))
        xdot = [harness_verify(harness, input_path, t, shape.state_size) for t in targets]
        scale = np.maximum(np.max(np.abs(xdot[0]), axis=1), 1e-300)
        difference = float(np.max(np.max(np.abs(xdot[1] - xdot[0]), axis=1) / scale))
        rounds = harness_rounds(harness, input_path, targets, args.burst, args.rounds)
        before = statistics.median(r[0] for r in rounds)
        after = statistics.median(r[1] for r in rounds)
        ratios = sorted(r[1] / r[0] for r in rounds)
        quartiles = statistics.quantiles(ratios, n=4)
        print(f"{args.solver} rhs, {compiler} {' '.join(FLAGS)}, {args.rounds} alternating rounds of "
              f"{args.burst} s over {args.states} states")
        print(f"  {args.before}: {before:.0f} ns   {args.after}: {after:.0f} ns   (medians)")
        print(f"  after/before: median of per-round ratios {statistics.median(ratios):.4f} "
              f"(quartiles {quartiles[0]:.4f} .. {quartiles[2]:.4f})")
        print(f"  max relative xdot difference {difference:.3g}")
        if args.callgrind:
            if shutil.which("valgrind") is None:
                print("  instructions: valgrind is not installed")
            else:
                counts = [callgrind_instructions(harness, input_path, t, args.states) for t in targets]
                print(f"  instructions per call: {counts[0]:.0f} -> {counts[1]:.0f} "
                      f"({counts[1] / counts[0] - 1:+.2%})")
        return 0 if difference <= args.tolerance else 1
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
