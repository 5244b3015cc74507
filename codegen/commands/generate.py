"""``mmgen [generate] --links n --robots N [...]``: generate and compile a solver."""
from __future__ import annotations

import sys

from mmgen import exits

from .progress import Progress
from .rules import UsageError, add_shape_arguments

# Generation has no negative answer: it is done, or the input or the machine is at fault.
EXIT_STATUS_HELP = ("exit status: 0 done, 2 bad input or usage, "
                    "3 environment (no C compiler, a folder that cannot be written)")


def add_arguments(parser):
    add_shape_arguments(parser)
    parser.add_argument("--backend", choices=["casadi", "sympy"], default="casadi",
                        help="symbolic backend deriving the kernels (default casadi)")
    from mmgen.emit import CONTROLLERS

    parser.add_argument("--controller", choices=sorted(CONTROLLERS), default="exact",
                        help="exact: the controls of Theorem 1 from the exact derivative of L (default); "
                             "printed: the f, g, G terms and controls as the paper prints them (L, its "
                             "gradient and system (1) stay exact), to simulate what the printed ones do")
    parser.add_argument("--output", "-o", default=None, metavar="DIR",
                        help="output folder; the solver goes to DIR/<solver name>/ (default ./generated)")
    parser.add_argument("--no-compile", action="store_true", help="write the sources only")


def _size(nbytes: int) -> str:
    return f"{nbytes / 1024:.1f} KiB" if nbytes >= 1024 else f"{nbytes} B"


def run(args) -> int:
    """Exit status (mmgen.exits): 0 generated, 2 a shape that cannot be built or an output
    path unusable as given (a file, a path through a file, a name too long), 3 no usable
    compiler or an output folder that cannot be written (permission, full or read-only)."""
    from mmgen.api import check_output_folder, default_output, generate
    from mmgen.build import CompilerError, OutputError
    from mmgen.emit import CodegenConfig
    from mmgen.paths import OutputPathError
    from mmgen.shape import Shape, ShapeError

    try:
        shape = Shape(args.robots, args.links, args.ellipses, args.rods)    # before any work
        config = CodegenConfig(shape, args.backend, args.controller)
    except ShapeError as exc:
        raise UsageError(str(exc)) from None
    try:
        check_output_folder(args.output if args.output is not None else default_output(), config.prefix)
    except OutputPathError as exc:
        raise UsageError(exc.line("--output" if args.output is not None else "the default output")) from None
    progress = Progress()
    try:
        report = generate(args.robots, args.links, args.ellipses, args.rods,
                          backend=args.backend, controller=args.controller,
                          output=args.output, compile=not args.no_compile, progress=progress)
    except OutputPathError as exc:      # made unusable while it was generated
        progress.done()
        print(f"mmgen: error: {exc.line('--output')}", file=sys.stderr)
        return exits.USAGE
    except (OutputError, CompilerError) as exc:
        progress.done()
        print(f"mmgen: error: {exc}", file=sys.stderr)
        return exits.ENVIRONMENT
    progress.done()
    sh = report.config.shape
    t = report.timings
    links = f"n={sh.n} links" if sh.uniform else f"n={','.join(map(str, sh.links))} links (robot by robot)"
    print(f"solver {report.config.prefix}: N={sh.N} robots, {links}, q={sh.q} ellipses, "
          f"z={sh.z} rods; backend {report.config.backend}, controller {report.config.controller}")
    print(f"  state size {sh.state_size}, {report.operations} operations per right-hand side")
    for path, size, changed in report.files:
        print(f"  {'wrote' if changed else 'kept '} {path}  ({_size(size)})")
    line = f"  derive {t['derive']:.2f} s, emit {t['emit']:.2f} s"
    if report.library is not None:
        verb = "compiled" if report.rebuilt else "up to date"
        line += f", {verb} {report.library.name} in {t['compile']:.2f} s with {t['compiler']}"
    print(line + f", total {t['total']:.2f} s")
    return exits.DONE
