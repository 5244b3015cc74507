#!/usr/bin/env python3
"""What the exact accounting costs with and without its screen, side by side in one process.

The screen (may_search in templates/integrator_accounting.c.j2) spares the rates of the steps
whose entries cannot reach the dip rule.  This loads the scenario's solver twice: as mmgen builds
it, and built with -DMMGEN_ACCOUNTING_NO_SCREEN (every step gets its rates, the accounting before
the screen) in a folder of its own, checks that both give the same account, step rows and states
bit for bit, then alternates rounds of four runs: each build accounted (as simulate runs it: step
rows, dense output, extrema) and without the accounting.  Each run is timed in CPU time (the
process's, so the other jobs on a loaded machine count less) and wall time; reported are the
medians of the per-round ratios.  Results: --out (json, every run) and a csv beside it.

    python benchmarks/accounting_screen.py --rounds 15
    python benchmarks/accounting_screen.py N40.toml --end-time 10 --rounds 5 --out benchmarks/results/accounting-screen-n40.json
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import io
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from simulation_benchmark import load_scenario  # noqa: E402

from mmgen.build import find_compiler  # noqa: E402
from mmgen.runtime.result.account import RunAccount  # noqa: E402
from mmgen.runtime.run.c_stretch import CIntegrator  # noqa: E402
from mmgen.runtime.run.restarts import run_in_stretches  # noqa: E402
from mmgen.runtime.solvers import default_solver_dir, load_solver  # noqa: E402


@contextlib.contextmanager
def compiler(cc: str | None):
    """$CC = cc inside (unchanged if None): what builds the solver and is checked when it is loaded."""
    before = os.environ.get("CC")
    if cc:
        os.environ["CC"] = cc
    try:
        yield
    finally:
        if cc:
            if before is None:
                del os.environ["CC"]
            else:
                os.environ["CC"] = before


def timed(integrator, scenario, account: bool):
    cpu, wall = time.process_time(), time.perf_counter()
    run = run_in_stretches(integrator, scenario, account=account, keep_dense=account)
    return time.process_time() - cpu, time.perf_counter() - wall, run


def same_numbers(a, b) -> bool:
    """The account, the step rows and the saved states of two runs, bit for bit."""
    return (all(np.array_equal(getattr(a.account, n), getattr(b.account, n), equal_nan=True)
                for n in RunAccount.ARRAYS)
            and np.array_equal(a.steps["x"], b.steps["x"]) and np.array_equal(a.states, b.states))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default=None, help="scenario TOML (default: the paper's)")
    parser.add_argument("--end-time", type=float, default=None)
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--out", default=str(HERE / "results" / "accounting-screen-paper.json"))
    args = parser.parse_args(argv)

    from mmgen.runtime.run.simulate import simulate

    scenario = load_scenario(args.scenario)
    if args.end_time is not None:
        scenario = dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings,
                                                                             end_time=args.end_time))
    shape = scenario.shape
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as unscreened_dir:
        builds = {"screened": (default_solver_dir(), None),
                  "unscreened": (Path(unscreened_dir), f"{find_compiler()} -DMMGEN_ACCOUNTING_NO_SCREEN")}
        integrators, checks = {}, {}
        for name, (folder, cc) in builds.items():
            with compiler(cc):
                integrators[name] = CIntegrator(load_solver(shape, folder), shape)
                checks[name] = simulate(scenario, "c", solver_output=folder)
        identical = same_numbers(checks["screened"], checks["unscreened"])
        counts = {name: {k: int(run.statistics[k]) for k in ("accepted", "evaluations", "located_evaluations",
                                                             "searches")} for name, run in checks.items()}
        print(f"{scenario.name}: {counts['screened']['accepted']} steps, {counts['screened']['evaluations']} "
              f"evaluations; located evaluations {counts['unscreened']['located_evaluations']} without the "
              f"screen, {counts['screened']['located_evaluations']} with it; same numbers: {identical}", flush=True)
        if not identical:
            print("MISMATCH: the screened build's account differs from the unscreened one's")
            return 1
        rounds = []
        for turn in range(args.rounds):
            order = ["screened", "unscreened"] if turn % 2 == 0 else ["unscreened", "screened"]
            row = {}
            for name in order:
                for account in (True, False):
                    cpu, wall, _ = timed(integrators[name], scenario, account)
                    row[f"{name} {'accounted' if account else 'bare'} cpu"] = cpu
                    row[f"{name} {'accounted' if account else 'bare'} wall"] = wall
            rounds.append(row)
            print(f"round {turn + 1}: " + ", ".join(
                f"{name} x{row[f'{name} accounted cpu'] / row[f'{name} bare cpu']:.3f}" for name in builds), flush=True)
    summary = {}
    for clock in ("cpu", "wall"):
        for name in builds:
            summary[f"{name} ratio {clock}"] = statistics.median(
                r[f"{name} accounted {clock}"] / r[f"{name} bare {clock}"] for r in rounds)
            summary[f"{name} accounted {clock} s"] = statistics.median(r[f"{name} accounted {clock}"] for r in rounds)
            summary[f"{name} bare {clock} s"] = statistics.median(r[f"{name} bare {clock}"] for r in rounds)
        summary[f"unscreened / screened accounted {clock}"] = statistics.median(
            r[f"unscreened accounted {clock}"] / r[f"screened accounted {clock}"] for r in rounds)
    for clock in ("cpu", "wall"):
        print(f"{clock}: accounted / bare x{summary[f'unscreened ratio {clock}']:.3f} without the screen, "
              f"x{summary[f'screened ratio {clock}']:.3f} with it; the accounted run "
              f"{summary[f'unscreened / screened accounted {clock}']:.3f}x faster")
    load_after = os.getloadavg()
    print(f"load average {load_before[0]:.1f} before, {load_after[0]:.1f} after")
    record = {"command": " ".join(sys.argv), "scenario": scenario.name, "counts": counts, "identical": identical,
              "summary": summary, "load_average": [load_before, load_after], "rounds": rounds}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["round", *rounds[0]])
    for k, r in enumerate(rounds):
        writer.writerow([k + 1, *r.values()])
    for target, text in ((out, json.dumps(record, indent=1)), (out.with_suffix(".csv"), buffer.getvalue())):
        temporary = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        temporary.write_text(text)
        os.replace(temporary, target)
    print(f"wrote {out} and {out.with_suffix('.csv')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
