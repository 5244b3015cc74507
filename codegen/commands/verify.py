"""``mmgen verify``: the paper's printed equations against the exact derivative of L, and Theorem 2."""
from __future__ import annotations

import json
import math
import sys

from mmgen.shape import Shape, ShapeError
from mmgen.verify import (DEFAULT_DT, DEFAULT_SAMPLES, DEFAULT_STEPS, DEFAULT_TOLERANCE, SYMBOLIC_LIMITS,
                          format_report, run_check)

from .progress import Progress
from .rules import UsageError, accept_negative_values, add_shape_arguments, count, positive, positive_integer, seed


def add_arguments(parser):
    accept_negative_values(parser)   # --dt -1 reaches its check, which names it
    add_shape_arguments(parser)
    parser.add_argument("--samples", "-K", type=positive_integer, default=DEFAULT_SAMPLES, metavar="K",
                        help=f"random states inside the domain of L (default {DEFAULT_SAMPLES})")
    parser.add_argument("--seed", type=seed, default=0, help="seed of the random problem and states (default 0)")
    parser.add_argument("--symbolic", action="store_true",
                        help="also compare the f and g terms symbolically with sympy (small shapes: "
                             + ", ".join(f"{k} <= {v}" for k, v in SYMBOLIC_LIMITS.items()) + ")")
    parser.add_argument("--steps", type=count, default=DEFAULT_STEPS, metavar="S",
                        help=f"RK4 steps along each closed loop for Theorem 2 (default {DEFAULT_STEPS})")
    parser.add_argument("--dt", type=positive, default=DEFAULT_DT, help=f"RK4 step (default {DEFAULT_DT})")
    parser.add_argument("--tolerance", type=positive, default=DEFAULT_TOLERANCE,
                        help=f"relative error below which a term matches (default {DEFAULT_TOLERANCE:g})")
    parser.add_argument("--json", action="store_true", help="print the rows as a JSON list of objects")
    parser.add_argument("--strict", action="store_true", help="exit 1 if any printed term mismatches")


def _validate(args):
    try:
        shape = Shape(args.robots, args.links, args.ellipses, args.rods)
    except ShapeError as exc:
        raise UsageError(str(exc)) from None
    if args.steps < 0:
        raise UsageError(f"--steps must be an integer >= 0, got {args.steps}")
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise UsageError(f"--dt must be a positive number, got {args.dt}")
    if not (math.isfinite(args.tolerance) and args.tolerance > 0):
        raise UsageError(f"--tolerance must be a positive number, got {args.tolerance}")
    if args.symbolic:
        too_big = [f"{k}={getattr(args, k)} > {v}" for k, v in SYMBOLIC_LIMITS.items() if getattr(args, k) > v]
        if too_big:
            raise UsageError("--symbolic is for small shapes (" + ", ".join(too_big)
                             + "); try: mmgen verify --robots 2 --links 2 --ellipses 1 --rods 1 --symbolic")
    return shape


def run(args) -> int:
    from mmgen.sampling import SamplingError

    shape = _validate(args)
    progress = Progress()
    try:
        report = run_check(shape, args.samples, args.seed, tolerance=args.tolerance,
                           symbolic=args.symbolic, steps=args.steps, dt=args.dt, progress=progress)
    except SamplingError as exc:
        progress.done()
        print(f"mmgen verify: error: {exc} for N={shape.N} n={shape.n} q={shape.q} z={shape.z}",
              file=sys.stderr)
        return 1
    progress.done()
    if args.json:
        print(json.dumps([r.as_dict() for r in report.rows], indent=1))
    else:
        print(format_report(report, args.symbolic))
    if args.strict and report.mismatches:
        return 1
    return 0
