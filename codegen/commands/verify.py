"""``mmgen verify``: the paper's printed equations against the exact derivative of L, and Theorem 2."""
from __future__ import annotations

import json
import math
import sys

from mmgen import exits
from mmgen.shape import Shape, ShapeError
from mmgen.verify import (DEFAULT_DT, DEFAULT_SAMPLES, DEFAULT_STEPS, DEFAULT_TOLERANCE, MAX_STEPS, MEMORY_BUDGET,
                          SYMBOLIC_LIMITS, bytes_per_sample, format_report, max_samples, run_check)

from .progress import Progress
from .rules import UsageError, accept_negative_values, add_shape_arguments, integer, positive, positive_integer, seed

_DEFAULT_SHAPE = Shape(4, 3, 7, 7)


def _size(nbytes: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB"):
        if nbytes < 1000 or unit == "TB":
            return f"{nbytes:.0f} {unit}" if unit == "B" else f"{nbytes:.3g} {unit}"
        nbytes /= 1000


def add_arguments(parser):
    accept_negative_values(parser)   # --dt -1 reaches its check, which names it
    add_shape_arguments(parser)
    parser.add_argument("--samples", "-K", type=positive_integer, default=DEFAULT_SAMPLES, metavar="K",
                        help=f"random states inside the domain of L (default {DEFAULT_SAMPLES}); the check "
                             f"holds about {_size(bytes_per_sample(_DEFAULT_SHAPE))} per state at the default "
                             f"shape and takes at most as many as fit in {MEMORY_BUDGET // 2 ** 30} GiB "
                             f"({max_samples(_DEFAULT_SHAPE)} there, fewer at larger shapes)")
    parser.add_argument("--seed", type=seed, default=0, help="seed of the random problem and states (default 0)")
    parser.add_argument("--symbolic", action="store_true",
                        help="also compare the f and g terms symbolically with sympy (small shapes: "
                             + ", ".join(f"{k} <= {v}" for k, v in SYMBOLIC_LIMITS.items()) + ")")
    parser.add_argument("--steps", type=integer(0, MAX_STEPS), default=DEFAULT_STEPS, metavar="S",
                        help=f"RK4 steps along each closed loop for Theorem 2 (default {DEFAULT_STEPS}, at most "
                             f"{MAX_STEPS}); the visited states are summarised as they go, not kept, so S "
                             "costs time, not memory")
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
    if not shape.uniform:
        raise UsageError(f"--links {','.join(map(str, shape.links))}: robots with different numbers of links "
                         "are not checked by mmgen verify yet (mmgen generate builds their solver)")
    if args.steps < 0:
        raise UsageError(f"--steps must be an integer >= 0, got {args.steps}")
    if args.samples > max_samples(shape):
        raise UsageError(f"--samples {args.samples} needs about {_size(args.samples * bytes_per_sample(shape))} "
                         f"at N={shape.N} n={shape.n} q={shape.q} z={shape.z} "
                         f"({_size(bytes_per_sample(shape))} per state): at most {max_samples(shape)} fit in the "
                         f"{MEMORY_BUDGET // 2 ** 30} GiB the check allows itself")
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
    """Exit status (mmgen.exits): 0 checked (1 with --strict and a mismatch, or no state in the domain),
    2 bad input, 3 no usable C compiler, no writable folder for the solvers, or out of memory."""
    from mmgen.build import CompilerError, OutputError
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
    except (CompilerError, OutputError) as exc:
        progress.done()
        print(f"mmgen verify: error: {exc}", file=sys.stderr)
        return exits.ENVIRONMENT
    except MemoryError:
        progress.done()
        print(f"mmgen verify: error: out of memory checking {args.samples} states at N={shape.N} n={shape.n} "
              f"q={shape.q} z={shape.z}: try fewer --samples", file=sys.stderr)
        return exits.ENVIRONMENT
    progress.done()
    if args.json:
        print(json.dumps([r.as_dict() for r in report.rows], indent=1))
    else:
        print(format_report(report, args.symbolic))
    if args.strict and report.mismatches:
        return 1
    return 0
