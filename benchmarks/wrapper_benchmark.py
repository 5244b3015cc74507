#!/usr/bin/env python3
"""Where the Python wrapper's time goes, before and after issue 22, side by side in one run.

For each shape the solver is generated and compiled once (the current generator), and
two wrappers load the same library: today's (templates/wrapper.py.j2) and the one at
--baseline (default 5c5a7ce, before issue 22), rendered with the same generator context
(only the wrapper template differs).  Then --rounds rounds alternate, each timing for
--seconds:

  C rhs         : <prefix>_rhs in a C loop (c_harness/rhs_timing.c, dlopen, one state at a
                  time cycling through the same states): the C call itself;
  ctypes floor  : the C rhs through one ctypes function object with every argument an int
                  computed beforehand (no conversion, no checks): what any ctypes wrapper pays;
  old Solver.rhs(x, p), and its parts: the argument checks of x and of p (_vector), the
                  output np.empty_like, one ndarray.ctypes.data (it is read 3 times a call),
                  the thread's work array;
  new Solver.rhs(x, p), new bound.rhs(x, out), new bound.controls(x, out) (C controls alone
                  are not timed in C: its overhead is read against the C rhs, a bound);
  empty loop    : the Python loop calling a function that does nothing (part of every Python
                  number).

Every Python path cycles through the same --states feasible states (float64 arrays, one
p); the values of old and new rhs and bound.rhs are checked equal bit for bit first.
Per-round overhead = path - C rhs of the same round; medians over rounds are reported.
With --clock cpu every path is timed in CPU time (time.process_time, and the harness's
CLOCK_PROCESS_CPUTIME_ID): on a machine shared by more jobs than cores, wall time
counts the waits for a core, CPU time does not.
The machine is shared (2 cores, other engineers' jobs): the load average is printed;
read the ratios and the overheads measured side by side, not the absolute ns.

    python benchmarks/wrapper_benchmark.py
    python benchmarks/wrapper_benchmark.py --shapes 1,1,0,0 4,3,7,7 --rounds 15 --json out.json
    python benchmarks/wrapper_benchmark.py --clock cpu --rounds 15
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from codegen_benchmark import build_harness, write_states   # noqa: E402  (benchmarks/ is not a package)


def old_wrapper_text(config, revision: str) -> str:
    """The wrapper the generator at ``revision`` wrote for ``config`` (its template, today's context)."""
    import jinja2

    from mmgen import emit

    old = subprocess.run(["git", "-C", str(REPO), "show", f"{revision}:templates/wrapper.py.j2"],
                         capture_output=True, text=True, check=True).stdout
    current = emit._environment

    def environment():
        env = current()
        loader = env.loader
        env.loader = jinja2.FunctionLoader(lambda name: old if name == "wrapper.py.j2" else loader.get_source(env, name)[0])
        return env

    emit._environment = environment
    try:
        return emit.render(config).files[f"{config.prefix}.py"]
    finally:
        emit._environment = current


def load_module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


def per_call(function, states, seconds: float, clock=time.perf_counter) -> float:
    """ns per call of function(x), cycling through ``states``, for at least ``seconds`` of ``clock``."""
    calls = 0
    started = clock()
    while True:
        for x in states:
            function(x)
        calls += len(states)
        elapsed = clock() - started
        if elapsed >= seconds:
            return elapsed / calls * 1e9


def c_round(harness: Path, states_file: Path, library: str, prefix: str, work: int, seconds: float,
            clock: str = "wall") -> float:
    out = subprocess.run([str(harness), str(states_file), "time", str(seconds), "1",
                          f"mmgen:{library}:{prefix}_rhs:{work}"], capture_output=True, text=True, check=True,
                         env=dict(os.environ, RHS_TIMING_CLOCK=clock))
    return float(out.stdout.split()[0])


def bench_shape(shape_tuple, args, workdir: Path, harness: Path) -> dict:
    import ctypes

    import mmgen
    from mmgen import sampling
    from mmgen.emit import CodegenConfig

    shape = mmgen.Shape(*shape_tuple)
    folder = workdir / shape.name
    new = mmgen.solver(*shape_tuple, output=folder)
    config = CodegenConfig(shape)
    old_path = folder / new.name / f"old_{new.name}.py"
    old_path.write_text(old_wrapper_text(config, args.baseline))
    old_module = load_module(old_path, f"old_wrapper_{new.name}")
    old = old_module.Solver(new.library_path)

    p, states = sampling.random_problem(shape, seed=0, states=args.states)
    p = np.ascontiguousarray(p, dtype=np.float64)
    states = [np.ascontiguousarray(x, dtype=np.float64) for x in states]
    states_file = folder / "states.bin"
    write_states(states_file, p, np.array(states))

    bound = new.bind(p)
    out = np.empty(new.state_size)
    controls_out = np.empty(new.module.CONTROL_SIZE)
    for x in states:
        expected = old.rhs(x, p)
        for got in (new.rhs(x, p), bound.rhs(x, out)):
            if not np.array_equal(got, expected, equal_nan=True):
                raise SystemExit(f"MISMATCH at {shape.name}: the new wrapper's rhs differs from the old one's")
        if not np.array_equal(bound.controls(x, controls_out), old.controls(x, p), equal_nan=True):
            raise SystemExit(f"MISMATCH at {shape.name}: bound.controls differs from Solver.controls")

    floor = ctypes.CDLL(new.library_path)[f"{new.name}_rhs"]
    floor.restype = ctypes.c_int
    floor.argtypes = [ctypes.c_void_p] * 4
    xdot = np.empty(new.state_size)
    work = np.zeros(new.module.WORK_SIZE)
    ap, ao, aw = p.ctypes.data, xdot.ctypes.data, work.ctypes.data
    addresses = {id(x): x.ctypes.data for x in states}
    size = new.state_size

    paths = {
        "empty loop": lambda x: None,
        "ctypes floor": lambda x: floor(addresses[id(x)], ap, ao, aw),
        "old Solver.rhs": lambda x: old.rhs(x, p),
        "old: check x": lambda x: old._vector(x, size, "state x"),
        "old: check p": lambda x: old._params(p),
        "old: np.empty_like": lambda x: np.empty_like(x),
        "old: one ctypes.data": lambda x: x.ctypes.data,
        "old: work array": lambda x: old._work(),
        "new Solver.rhs": lambda x: new.rhs(x, p),
        "new bound.rhs": lambda x: bound.rhs(x, out),
        "new bound.controls": lambda x: bound.controls(x, controls_out),
    }
    rounds = {name: [] for name in ["C rhs", *paths]}
    clock = CLOCKS[args.clock]
    for _ in range(args.rounds):
        rounds["C rhs"].append(c_round(harness, states_file, new.library_path, new.name,
                                       new.module.WORK_SIZE, args.seconds, args.clock))
        for name, function in paths.items():
            rounds[name].append(per_call(function, states, args.seconds, clock))
    c = rounds["C rhs"]
    result = {"shape": shape_tuple, "clock": args.clock, "rounds": rounds,
              "median_ns": {k: statistics.median(v) for k, v in rounds.items()},
              "median_over_c_ns": {k: statistics.median(t - ci for t, ci in zip(v, c))
                                   for k, v in rounds.items() if k != "C rhs" and not k.startswith("old: ")},
              "median_ratio_old_new": statistics.median(o / n for o, n in zip(rounds["old Solver.rhs"],
                                                                             rounds["new Solver.rhs"]))}
    return result


def report(result: dict) -> None:
    m, over = result["median_ns"], result["median_over_c_ns"]
    print(f"\nshape {tuple(result['shape'])}: medians over {len(result['rounds']['C rhs'])} rounds, "
          f"ns per call ({result['clock']} time)")
    print(f"  {'path':24s} {'ns':>9s} {'over C rhs':>11s}")
    for name, value in m.items():
        extra = f"{over[name]:11.0f}" if name in over else ""
        print(f"  {name:24s} {value:9.0f} {extra}")
    print(f"  old / new Solver.rhs, median of per-round ratios: {result['median_ratio_old_new']:.2f}x")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--shapes", nargs="+", default=["1,1,0,0", "4,3,7,7"])
    parser.add_argument("--rounds", type=int, default=11)
    parser.add_argument("--seconds", type=float, default=0.1, help="length of one timing of one path")
    parser.add_argument("--states", type=int, default=16)
    parser.add_argument("--baseline", default="5c5a7ce", help="git revision of the old wrapper template")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="wall",
                        help="cpu: every path, the C harness too, in CPU time (for a loaded machine, "
                             "where wall time counts waiting for a core)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    shapes = [tuple(int(v) for v in text.split(",")) for text in args.shapes]
    print(f"load average before: {os.getloadavg()}  (2 cores, shared with other jobs)")
    results = []
    with tempfile.TemporaryDirectory() as folder:
        workdir = Path(folder)
        harness = build_harness(workdir, os.environ.get("CC", "cc"))
        for shape in shapes:
            results.append(bench_shape(shape, args, workdir, harness))
            report(results[-1])
    print(f"\nload average after: {os.getloadavg()}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
