"""The ``mmgen`` entry point.

``mmgen [generate] --links n --robots N [...]`` generates and compiles a
solver; every other subcommand lives in its own module and is imported only
when used, so ``mmgen --help`` stays fast.

Ctrl-C from the first moment: the console script imports this module before
:func:`main` runs, and a KeyboardInterrupt raised outside main's handler
prints a traceback.  So this module (and ``import mmgen`` before it)
imports nothing at module level, and :func:`main` enters its handler
before it imports anything: a Ctrl-C at any point of the start prints
"mmgen: interrupted" and ends with 130.  (SIGTERM keeps its default until
a command takes it over: the process ends at once, status 143 for the shell,
printing nothing.)

:func:`main` called from Python (a notebook, a test) leaves the process's
signal handling as it found it: a command that received a signal leaves
SIGINT and SIGTERM ignored on its way out (so that the next Ctrl-C cannot
kill it while it returns its status), which only the process that then
exits wants; :func:`entry` is that process's main (the console script,
``python -m mmgen.runtime.commands``).
"""
from __future__ import annotations

import sys

# name -> (module with add_arguments(parser) and run(args), one-line help)
SUBCOMMANDS = {
    "generate": ("mmgen.commands.generate", "generate and compile a solver (the default command)"),
    "verify": ("mmgen.commands.verify", "check the paper's printed equations against the exact derivative of L"),
    "simulate": ("mmgen.runtime.commands.simulate", "run a scenario (default: the paper's) and report, save, plot"),
    "scenario": ("mmgen.runtime.commands.scenario",
                 "write the paper's scenario or a random feasible one to a TOML file"),
    "analyze": ("mmgen.runtime.commands.analyze",
                "eigenvalues of each robot's linearisation at the end of a run or a given state"),
    "export-params": ("mmgen.runtime.commands.export_params",
                      "write a scenario's parameter vector and initial state for C programs"),
    "campaign": ("mmgen.runtime.commands.campaign",
                 "many runs from one campaign file, here or on a Dask cluster, into a Parquet table"),
    "tune": ("mmgen.runtime.commands.tune", "find the weights that bring every robot home"),
}


def _build_parser(command: str):
    import importlib

    from mmgen.commands.rules import EXIT_STATUS_HELP, OUTPUT_POLICY_HELP, Parser

    module_name, help_text = SUBCOMMANDS[command]
    module = importlib.import_module(module_name)
    epilog = getattr(module, "EXIT_STATUS_HELP", EXIT_STATUS_HELP)     # a command that cannot end in 1 says so
    parser = Parser(prog=f"mmgen {command}", description=help_text, epilog=epilog)
    module.add_arguments(parser)
    parser.epilog = f"{parser.epilog}\n{OUTPUT_POLICY_HELP}"
    return parser, module.run


def _top_help() -> str:
    from mmgen.commands.rules import EXIT_STATUS_HELP, OUTPUT_POLICY_HELP

    lines = ["usage: mmgen [generate] [--robots N] [--links n] [--ellipses q] [--rods z] [options]",
             "         (defaults: the paper's shape, N = 4, n = 3, q = 7, z = 7)",
             "       mmgen COMMAND [options]", "", "commands:"]
    for name, (_, text) in SUBCOMMANDS.items():
        lines.append(f"  {name:<14} {text}")
    lines.append("")
    lines.append("'mmgen COMMAND --help' describes each command's options.")
    lines.append("")
    lines.append(EXIT_STATUS_HELP)
    lines.append(OUTPUT_POLICY_HELP)
    return "\n".join(lines)


def entry() -> int:
    """main() of a process that exits with its status (the console script, ``python -m``)."""
    return main(exiting=True)


def main(argv=None, *, exiting: bool = False) -> int:
    """Run one ``mmgen`` command line (``argv``, default sys.argv[1:]); returns its exit status.

    ``exiting``: the process ends with this status (:func:`entry`); otherwise the signal
    handlers (SIGINT, SIGTERM, and sys.unraisablehook) are restored as main found them.
    """
    import signal                        # builtin and already loaded: the handler below is entered first

    before = ({s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}, sys.unraisablehook)
    try:
        _stage("start")
        return _main(argv)
    except KeyboardInterrupt as exc:
        if exiting:
            # the process is ending: a Ctrl-C storm cannot turn the way out into a traceback
            for s in before[0]:
                signal.signal(s, signal.SIG_IGN)
        terminated = type(exc).__name__ == "Terminated"
        print("mmgen: terminated" if terminated else "mmgen: interrupted", file=sys.stderr)
        return 128 + (signal.SIGTERM if terminated else signal.SIGINT)
    finally:
        if not exiting:
            for s, handler in before[0].items():
                if handler is not None:          # None: set from C, cannot be put back from Python
                    signal.signal(s, handler)
            sys.unraisablehook = before[1]


def _stage(name: str) -> None:
    """For the tests of Ctrl-C at startup: ``MMGEN_SIGNAL_AT=<stage>[:TERM]`` makes the process signal
    itself at ``name`` (start, imported, parsed), so a test interrupts each point for sure."""
    import os

    wanted = os.environ.get("MMGEN_SIGNAL_AT")
    if wanted and wanted.split(":")[0] == name:
        import signal

        signal.raise_signal(signal.SIGTERM if wanted.endswith(":TERM") else signal.SIGINT)


def _main(argv) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        # A bare `mmgen` is someone asking what there is, not a request to write ./generated:
        # the help, on stderr with the usage status (generating takes `mmgen generate`, or options).
        print(_top_help(), file=sys.stderr)
        return 2
    if argv[0] in ("-h", "--help"):
        print(_top_help())
        return 0
    if argv and argv[0] in ("--version",):
        from mmgen import __version__

        print(f"mmgen {__version__}")
        return 0
    from mmgen import exits
    from mmgen.commands.rules import UsageError

    command = "generate"
    if argv and argv[0] in SUBCOMMANDS:
        command = argv.pop(0)
    elif argv and not argv[0].startswith("-"):
        print(f"mmgen: error: unknown command {argv[0]!r} (expected one of "
              f"{', '.join(SUBCOMMANDS)})", file=sys.stderr)
        return exits.USAGE
    try:
        parser, run = _build_parser(command)
        _stage("imported")
        args = parser.parse_args(argv)
        _stage("parsed")
        return int(run(args) or 0)
    except UsageError as exc:
        print(f"mmgen {command}: error: {exc}" if command != "generate" else f"mmgen: error: {exc}",
              file=sys.stderr)
        return exits.USAGE
    except BrokenPipeError:
        # Output piped into e.g. `head`, which closed early: not an error of ours.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(entry())
