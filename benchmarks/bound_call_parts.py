#!/usr/bin/env python3
"""Where `bound.rhs(x, out)` spends its time beyond the ctypes call, piece by piece.

Each piece of the bound call's Python (the checks of out and of x, the copy of x, the
thread's work array) runs alone in a loop, timed in CPU time (time.process_time: the
process's own, so the other jobs of a shared machine count less); an empty lambda's
time is taken off each.  Medians of --repeat loops of --calls calls.  The whole call
and the C rhs are in wrapper_benchmark.py; this says what the difference is made of.

    python benchmarks/bound_call_parts.py --json benchmarks/results/bound_call_parts.json
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from mmgen.runtime.solvers import load_solver
from mmgen.shape import Shape


def per_call_ns(f, calls: int, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        started = time.process_time()
        for _ in range(calls):
            f()
        times.append((time.process_time() - started) / calls * 1e9)
    return statistics.median(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shape", default="4,3,7,7")
    parser.add_argument("--calls", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    shape = Shape(*(int(v) for v in args.shape.split(",")))
    solver = load_solver(shape)
    wrapper = sys.modules[type(solver).__module__]      # the generated wrapper: its state buffer type
    p, x, out = np.zeros(solver.param_size), np.zeros(solver.state_size), np.zeros(solver.state_size)
    float64, state_shape, contiguous = np.dtype(np.float64), x.shape, x.strides
    last = (out, None)
    bound = solver.bind(p)
    pieces = {
        # what BoundSolver.rhs checks before the call (templates/wrapper.py.j2), in the same expressions
        "out checks": lambda: (out is last[0] and out.dtype is float64 and out.shape == state_shape
                               and out.strides == contiguous and out.flags.writeable),
        "x checks": lambda: (type(x) is np.ndarray and x.dtype is float64 and x.shape == state_shape
                             and x.strides == contiguous),
        "copy of x": lambda: wrapper._STATE_BUFFER.from_buffer_copy(x),
        "work array": lambda: solver._work_pointer(),
        "whole bound.rhs": lambda: bound.rhs(x, out),
    }
    empty = per_call_ns(lambda: None, args.calls, args.repeat)
    results = {"empty lambda ns": empty}
    for name, f in pieces.items():
        results[f"{name} ns"] = per_call_ns(f, args.calls, args.repeat) - empty
        print(f"{name:<16} {results[f'{name} ns']:8.0f} ns", flush=True)
    record = {"command": " ".join(sys.argv), "shape": args.shape, "clock": "process_time",
              "load_average": os.getloadavg(), "results": results}
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        temporary = args.json.with_name(f".{args.json.name}.{os.getpid()}.tmp")
        temporary.write_text(json.dumps(record, indent=1))
        os.replace(temporary, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
