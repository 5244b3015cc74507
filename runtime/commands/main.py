"""The ``mmgen`` entry point.

``mmgen [generate] --links n --robots N [...]`` generates and compiles a
solver; every other subcommand lives in its own module and is imported only
when used, so ``mmgen --help`` stays fast.
"""
from __future__ import annotations

import importlib
import sys

from mmgen import exits
from mmgen.commands.rules import EXIT_STATUS_HELP, Parser, UsageError

# name -> (module with add_arguments(parser) and run(args), one-line help)
SUBCOMMANDS = {
    "generate": ("mmgen.commands.generate", "generate and compile a solver (the default command)"),
    "verify": ("mmgen.commands.verify", "check the paper's printed equations against the exact derivative of L"),
    "simulate": ("mmgen.runtime.commands.simulate", "run a scenario (default: the paper's) and report, save, plot"),
    "scenario": ("mmgen.runtime.commands.scenario",
                 "write the paper's scenario or a random feasible one to a TOML file"),
    "export-params": ("mmgen.runtime.commands.export_params",
                      "write a scenario's parameter vector and initial state for C programs"),
    "campaign": ("mmgen.runtime.commands.campaign",
                 "many runs from one campaign file, here or on a Dask cluster, into a Parquet table"),
    "tune": ("mmgen.runtime.commands.tune", "find the weights that bring every robot home"),
}


def _build_parser(command: str):
    module_name, help_text = SUBCOMMANDS[command]
    module = importlib.import_module(module_name)
    prog = "mmgen" if command == "generate" else f"mmgen {command}"
    parser = Parser(prog=prog, description=help_text, epilog=EXIT_STATUS_HELP)
    module.add_arguments(parser)
    return parser, module.run


def _top_help() -> str:
    lines = ["usage: mmgen [generate] --links n --robots N [--ellipses q] [--rods z] [options]",
             "       mmgen COMMAND [options]", "", "commands:"]
    for name, (_, text) in SUBCOMMANDS.items():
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
        from mmgen import __version__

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
