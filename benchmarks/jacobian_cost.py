"""What the exact Jacobian costs beside the rhs it differentiates, shape by shape, in one run.

Per shape, at random states of a random problem (mmgen.sampling), timed interleaved so a loaded
machine slows every column alike:

- ``rhs``: one C rhs, per state of a batch (Solver.rhs on a (K, state) array: the loop is in C);
- ``jacobian``: one generated Jacobian (Solver.jacobian_nonzeros, one C call per state);
- ``central``: central differences of the rhs, the 2 x state_size rhs of one batch call per state
  (what the Jacobian replaces; its error is 1e-6 of the largest entry at best);
- ``casadi``: CasADi's own jacobian of the unrolled reference graph (mmgen.reference), evaluated
  by CasADi's SX virtual machine (how the tests check it), where it is not too big to build.

Medians over ``--rounds`` rounds of ``--states`` states each, and the ratios to the rhs, printed
and saved to benchmarks/results/jacobian_cost.csv and .json (pandas.read_csv / read_json read them):

    MMGEN_CACHE_DIR=/tmp/cache python benchmarks/jacobian_cost.py
    python benchmarks/jacobian_cost.py --shapes 1,1,0,0 4,3,7,7 --rounds 5 --states 50
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"
DEFAULT_SHAPES = ["1,1,0,0", "2,2,1,1", "4,3,7,7", "8,3,14,14"]
CASADI_LARGEST = 60          # state size beyond which the reference graph takes minutes to build


def per_state(function, states) -> float:
    """Seconds per state of ``function(states)``."""
    started = time.perf_counter()
    function(states)
    return (time.perf_counter() - started) / len(states)


def measure(shape, rounds: int, count: int) -> dict:
    import casadi as ca

    from mmgen import reference, sampling
    from mmgen.layout import parameter_layout
    from mmgen.runtime.solvers import load_solver

    solver = load_solver(shape)
    p, states = sampling.random_problem(shape, seed=3, states=count)
    states = np.ascontiguousarray(states, float)
    size = shape.state_size
    steps = np.concatenate([np.eye(size), -np.eye(size)]) * 1e-6

    def central(batch):
        for x in batch:
            values = solver.rhs(x + steps, p)
            (values[:size] - values[size:]) / 2e-6

    columns = {"rhs": lambda batch: solver.rhs(batch, p),
               "jacobian": lambda batch: solver.jacobian_nonzeros(batch, p),
               "central": central}
    if size <= CASADI_LARGEST:
        x = ca.SX.sym("x", size)
        ps = ca.SX.sym("p", parameter_layout(shape).size)
        J = ca.Function("J", [x, ps], [ca.jacobian(reference.full_functions(shape)["rhs"](x, ps), x)])
        columns["casadi"] = lambda batch: [J(s, p) for s in batch]
    times = {name: [] for name in columns}
    for _ in range(rounds):
        for name, function in columns.items():
            times[name].append(per_state(function, states))
    row = {"shape": shape.name, "state_size": size, "jacobian_nnz": solver.module.JACOBIAN_NNZ,
           "rounds": rounds, "states": count}
    for name in ("rhs", "jacobian", "central", "casadi"):
        median = statistics.median(times[name]) if name in times else float("nan")
        row[f"{name}_us"] = median * 1e6
    for name in ("jacobian", "central", "casadi"):
        row[f"{name}_over_rhs"] = row[f"{name}_us"] / row["rhs_us"]
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", nargs="+", default=DEFAULT_SHAPES, metavar="N,n,q,z",
                        help=f"shapes (default {' '.join(DEFAULT_SHAPES)})")
    parser.add_argument("--rounds", type=int, default=7, help="rounds per shape (default 7)")
    parser.add_argument("--states", type=int, default=40, help="random states per round (default 40)")
    parser.add_argument("--output", type=Path, default=RESULTS / "jacobian_cost",
                        help="results path without suffix (default benchmarks/results/jacobian_cost)")
    args = parser.parse_args(argv)

    from mmgen.fileio import atomic_write_text
    from mmgen.shape import Shape

    rows = []
    for text in args.shapes:
        shape = Shape(*(int(v) for v in text.split(",")))
        row = measure(shape, args.rounds, args.states)
        rows.append(row)
        print(f"{row['shape']:>16} state {row['state_size']:4d} nnz {row['jacobian_nnz']:6d}: rhs "
              f"{row['rhs_us']:8.1f} us, jacobian {row['jacobian_us']:9.1f} us "
              f"({row['jacobian_over_rhs']:6.1f} rhs), central differences {row['central_us']:9.1f} us "
              f"({row['central_over_rhs']:6.1f} rhs), casadi {row['casadi_us']:9.1f} us "
              f"({row['casadi_over_rhs']:6.1f} rhs)", flush=True)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.output.with_suffix(".json"), json.dumps(rows, indent=1) + "\n")
    lines = [",".join(rows[0])] + [",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in r.values())
                                   for r in rows]
    atomic_write_text(args.output.with_suffix(".csv"), "\n".join(lines) + "\n")
    print(f"wrote {args.output.with_suffix('.csv')} and .json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
