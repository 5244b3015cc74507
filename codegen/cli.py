"""The ``mmgen`` command.

``mmgen [generate] --links n --robots N [...]`` generates and compiles a
solver; the other subcommands live with the layer they belong to and are
imported only when used, so ``mmgen --help`` stays fast.
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys
import threading
import time

from . import exits

# name -> (module, function adding the arguments, function running, one-line help)
SUBCOMMANDS = {
    "generate": ("mmgen.cli", "add_generate_arguments", "run_generate",
                 "generate and compile a solver (the default command)"),
    "verify": ("mmgen.verify", "add_arguments", "run",
               "check the paper's printed equations against the exact derivative of L"),
    "simulate": ("mmgen.runtime.simulate_cli", "add_arguments", "run",
                 "run a scenario (default: the paper's) and report, save, plot"),
    "scenario": ("mmgen.runtime.scenario_cli", "add_arguments", "run",
                 "write the paper's scenario or a random feasible one to a TOML file"),
    "export-params": ("mmgen.runtime.export", "add_arguments", "run",
                      "write a scenario's parameter vector and initial state for C programs"),
    "campaign": ("mmgen.runtime.campaign.cli", "add_arguments", "run",
                 "many runs from one campaign file, here or on a Dask cluster, into a Parquet table"),
    "tune": ("mmgen.runtime.tuning.cli", "add_arguments", "run", "find the weights that bring every robot home"),
}

EXIT_USAGE = exits.USAGE   # kept for the subcommands that import it from here


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit status mmgen.exits.USAGE (2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


_DECIMAL = re.compile(r"[+-]?[0-9]+")


def _integer(minimum: int):
    def parse(text: str) -> int:
        # ASCII digits only: int() would also take '٣', '4_000' and ' 4 '.
        if not _DECIMAL.fullmatch(text):
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
        value = int(text)
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
        return value

    return parse


positive_integer = _integer(1)
count = _integer(0)


def add_shape_arguments(parser, default_ellipses=7, default_rods=7):
    """--robots, --links, --ellipses, --rods: shared by every command that builds a solver."""
    parser.add_argument("--robots", "-N", type=positive_integer, default=4, metavar="N",
                        help="number of robots N (default 4)")
    parser.add_argument("--links", "-n", type=positive_integer, default=3, metavar="n",
                        help="links per robot n (default 3)")
    parser.add_argument("--ellipses", "-q", type=count, default=default_ellipses, metavar="q",
                        help=f"elliptical obstacles q (default {default_ellipses})")
    parser.add_argument("--rods", "-z", type=count, default=default_rods, metavar="z",
                        help=f"rod obstacles z (default {default_rods})")


def add_generate_arguments(parser):
    add_shape_arguments(parser)
    parser.add_argument("--backend", choices=["casadi", "sympy"], default="casadi",
                        help="symbolic backend deriving the kernels (default casadi)")
    from .emit import CONTROLLERS

    parser.add_argument("--controller", choices=sorted(CONTROLLERS), default="exact",
                        help="controls from the exact derivative of L (default) or another variant")
    parser.add_argument("--output", "-o", default=None, metavar="DIR",
                        help="output folder; the solver goes to DIR/<solver name>/ (default ./generated)")
    parser.add_argument("--no-compile", action="store_true", help="write the sources only")


class Progress:
    """Prints a step's name when it has run for more than a second, on a terminal.

    Off a terminal (a log, a pipe, a test) it stays quiet, so that stderr
    holds only the one-line error, if any.
    """

    def __init__(self, stream=sys.stderr):
        self.stream = stream
        self._timer = None
        self._step = None
        self._started = None
        try:
            self.enabled = stream.isatty()
        except (AttributeError, ValueError):
            self.enabled = False

    def __call__(self, step: str):
        self.done()
        if not self.enabled:
            return
        self._step, self._started = step, time.perf_counter()
        self._timer = threading.Timer(1.0, self._announce)
        self._timer.daemon = True
        self._timer.start()

    def _announce(self):
        print(f"  ... {self._step}", file=self.stream, flush=True)

    def done(self):
        if self._timer:
            self._timer.cancel()
        self._timer = None


def _size(nbytes: int) -> str:
    return f"{nbytes / 1024:.1f} KiB" if nbytes >= 1024 else f"{nbytes} B"


def run_generate(args) -> int:
    """Exit status (mmgen.exits): 0 generated, 2 a shape that cannot be built,
    3 no usable compiler or an output folder that cannot be written."""
    from .api import generate
    from .build import CompilerError, OutputError
    from .shape import Shape, ShapeError

    try:
        Shape(args.robots, args.links, args.ellipses, args.rods)    # before any work
    except ShapeError as exc:
        raise UsageError(str(exc)) from None
    progress = Progress()
    try:
        report = generate(args.robots, args.links, args.ellipses, args.rods,
                          backend=args.backend, controller=args.controller,
                          output=args.output, compile=not args.no_compile, progress=progress)
    except (OutputError, CompilerError) as exc:
        progress.done()
        print(f"mmgen: error: {exc}", file=sys.stderr)
        return exits.ENVIRONMENT
    progress.done()
    sh = report.config.shape
    t = report.timings
    print(f"solver {report.config.prefix}: N={sh.N} robots, n={sh.n} links, q={sh.q} ellipses, "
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


EXIT_STATUS_HELP = ("exit status: 0 done, 1 ran but did not converge, 2 bad input or usage, "
                    "3 environment (no C compiler, a file or folder that cannot be read or written)")


def _build_parser(command: str):
    module_name, add_name, run_name, help_text = SUBCOMMANDS[command]
    module = importlib.import_module(module_name)
    prog = "mmgen" if command == "generate" else f"mmgen {command}"
    parser = _Parser(prog=prog, description=help_text, epilog=EXIT_STATUS_HELP)
    getattr(module, add_name)(parser)
    return parser, getattr(module, run_name)


def _top_help() -> str:
    lines = ["usage: mmgen [generate] --links n --robots N [--ellipses q] [--rods z] [options]",
             "       mmgen COMMAND [options]", "", "commands:"]
    for name, (_, _, _, text) in SUBCOMMANDS.items():
        lines.append(f"  {name:<14} {text}")
    lines.append("")
    lines.append("'mmgen COMMAND --help' describes each command's options.")
    lines.append("")
    lines.append(EXIT_STATUS_HELP)
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("-h", "--help"):
        print(_top_help())
        return 0
    if argv and argv[0] in ("--version",):
        from . import __version__

        print(f"mmgen {__version__}")
        return 0
    command = "generate"
    if argv and argv[0] in SUBCOMMANDS:
        command = argv.pop(0)
    elif argv and not argv[0].startswith("-"):
        print(f"mmgen: error: unknown command {argv[0]!r} (expected one of "
              f"{', '.join(SUBCOMMANDS)})", file=sys.stderr)
        return exits.USAGE
    try:
        parser, run = _build_parser(command)
        args = parser.parse_args(argv)
        return int(run(args) or 0)
    except UsageError as exc:
        print(f"mmgen {command}: error: {exc}" if command != "generate" else f"mmgen: error: {exc}",
              file=sys.stderr)
        return exits.USAGE
    except KeyboardInterrupt:
        print("mmgen: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Output piped into e.g. `head`, which closed early: not an error of ours.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
