"""``mmgen export-params``: a scenario's parameter vector and initial state for C programs
(the format: :mod:`mmgen.runtime.scenario.params_file`)."""
from __future__ import annotations

import sys
from pathlib import Path

from mmgen.layout import parameter_layout
from mmgen.runtime.scenario.params_file import DEFAULT_STEP, MAX_STEPS, format_export

EPILOG = """exit status: 0 written; 2 bad usage or a scenario with problems (nothing written);
3 environment (a file that cannot be read or written)."""


def add_arguments(parser):
    import argparse

    from mmgen.commands import rules

    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    rules.accept_negative_values(parser)
    parser.add_argument("scenario", nargs="?", default=None, metavar="SCENARIO",
                        help="scenario TOML file (default: the built-in paper scenario)")
    parser.add_argument("--output", "-o", required=True, metavar="FILE",
                        help="parameter file to write ('-' for standard output); replaced if it exists")
    parser.add_argument("--step", type=rules.positive, default=DEFAULT_STEP, metavar="H",
                        help=f"fixed step of the C program's RK4 integrator (default {DEFAULT_STEP})")
    parser.add_argument("--end-time", type=rules.positive, default=None, metavar="T",
                        help="stop at t = T at the latest (default: the scenario's end_time)")
    parser.add_argument("--arrival-speed", type=rules.nonnegative, default=None, metavar="S",
                        help="speed below which a robot in its target counts as arrived "
                             "(default: the scenario's arrival_speed)")


def _load(path):
    """The scenario, or (None, exit status) after printing its problems."""
    from mmgen.runtime.scenario import ScenarioError

    try:
        if path is None:
            from mmgen.runtime.scenario.paper import paper_scenario

            return paper_scenario(), None
        from mmgen.runtime.scenario.toml_format import load_scenario

        return load_scenario(path), None
    except ScenarioError as exc:
        for line in exc.problems:
            print(f"mmgen export-params: error: {exc.source or path}: {line}", file=sys.stderr)
        return None, exc.exit_status


def run(args) -> int:
    from mmgen.commands.rules import UsageError
    from mmgen.exits import DONE
    from mmgen.runtime.base.outputs import Output, exit_status, output_problems

    from mmgen.runtime.commands.common import write_output

    path = None if args.output == "-" else Path(args.output)
    if path is not None:
        problems = output_problems([Output("--output", path)], inputs=[args.scenario])
        if problems:
            for problem in problems:
                print(f"mmgen export-params: error: {problem.line}", file=sys.stderr)
            return exit_status(problems)
    scenario, status = _load(args.scenario)
    if scenario is None:
        return status
    if not scenario.shape.uniform:
        # the file's shape line and the C example's check of it (examples/closed_loop.c) know one n
        raise UsageError(f"{args.scenario}: robots with different numbers of links "
                         f"({scenario.shape.links_label}): export-params writes fleets of one link count "
                         "only so far (a C program can still use the mixed solver: docs/mixed_fleets.md)")
    end_time = scenario.settings.end_time if args.end_time is None else args.end_time
    if args.step > end_time:
        raise UsageError(f"--step {args.step:g} is longer than the end time {end_time:g}")
    if end_time / args.step > MAX_STEPS:
        raise UsageError(f"--step {args.step:g} makes {end_time / args.step:.3g} steps to the end "
                         f"time {end_time:g}; the C example counts at most {MAX_STEPS:.0e}")
    text = format_export(scenario, step=args.step, end_time=args.end_time,
                         arrival_speed=args.arrival_speed)
    if path is None:
        sys.stdout.write(text)
        return DONE
    failed = write_output("export-params", path, text, prepare=True)
    if failed is not None:
        return failed
    shape = scenario.shape
    print(f"wrote {path}: scenario {scenario.name} for solver {shape.name} "
          f"({parameter_layout(shape).size} parameters, {shape.state_size} states, "
          f"end time {end_time:g}, step {args.step:g})")
    return DONE
