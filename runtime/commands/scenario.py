"""``mmgen scenario``: write the paper's scenario or a random feasible one as TOML, or check a file.

    mmgen scenario -o paper.toml                      # the built-in paper scenario
    mmgen scenario --random -N 2 -n 2 -q 3 -z 1 --seed 5 -o mine.toml
    mmgen scenario --example -o two.toml              # a small commented file to start from
    mmgen scenario --check mine.toml                  # every problem of an edited file

The file is meant to be edited and run with ``mmgen simulate FILE.toml``.
Exit status (mmgen.exits): 0 written, or checked and sound; 2 bad usage or a
file with problems (each printed on its own line); 3 the environment (a file
that cannot be read or written).  Like every mmgen command, it replaces an
output file that exists (atomically).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mmgen.exits import DONE, USAGE

from mmgen.commands import rules

EXAMPLE = "two_robots.toml"
EPILOG = """exit status: 0 written, or checked and sound; 2 bad usage or a scenario with problems
(one line each); 3 environment (a file that cannot be read or written).
--force is accepted and changes nothing."""

# the exit statuses this command used to have (kept for code that imported them)
EXIT_OK, EXIT_INVALID = DONE, USAGE


def example_text() -> str:
    """The commented example scenario shipped with the package."""
    from importlib.resources import files

    return files("mmgen.runtime.scenario").joinpath(EXAMPLE).read_text(encoding="utf-8")


def add_arguments(parser) -> None:
    from mmgen.commands.rules import add_shape_arguments

    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    rules.accept_negative_values(parser)
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--paper", action="store_true",
                       help="the reconstruction of the paper's Section V (the default)")
    which.add_argument("--random", action="store_true",
                       help="a random feasible scenario of the shape given by --robots/--links/--ellipses/--rods")
    which.add_argument("--example", action="store_true",
                       help="a small commented scenario (two 2-link robots) to start a new file from")
    which.add_argument("--check", metavar="FILE.toml", default=None,
                       help="read FILE.toml and report every problem (exit 2 if there is one); the "
                            "controls at the start are checked with the compiled solver when one can be had")
    add_shape_arguments(parser)
    # None tells "not given" apart from the defaults, so that --paper can refuse them
    parser.set_defaults(robots=None, links=None, ellipses=None, rods=None)
    parser.add_argument("--seed", type=rules.seed, default=None, metavar="S",
                        help="random seed for --random (default 0)")
    parser.add_argument("--output", "-o", default=None, metavar="FILE.toml",
                        help="where to write the scenario (default: standard output); replaced if it exists")
    parser.add_argument("--force", "-f", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--solver-dir", default=None, metavar="DIR",
                        help="for --check: folder of the compiled solvers (default: $MMGEN_CACHE_DIR or "
                             "~/.cache/mmgen/solvers)")


def _shape_given(args) -> bool:
    return any(getattr(args, k) is not None for k in ("robots", "links", "ellipses", "rods"))


def _controls_problems(scenario, solver_dir) -> list[str]:
    """What the compiled solver finds non-finite at x(0); a note instead when no solver can be had."""
    from mmgen.runtime.scenario.checks import solver_start_problems
    from mmgen.runtime.solvers import load_solver

    try:
        solver = load_solver(scenario.shape, solver_dir)
    except Exception as exc:          # no compiler, unwritable cache: the model checks still hold
        print(f"note: the controls at the start were not checked (no compiled solver: "
              f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__})", file=sys.stderr)
        return []
    return solver_start_problems(scenario, solver)


def _check(path: str, solver_dir) -> int:
    from mmgen.runtime.scenario import ScenarioError
    from mmgen.runtime.scenario.toml_format import load_scenario
    from mmgen.runtime.solvers import solver_dir_problem

    try:
        scenario = load_scenario(path)
        # a --solver-dir given that cannot hold the solver is bad usage; the cache by default only a note
        problem = solver_dir_problem([scenario.shape], solver_dir) if solver_dir is not None else None
        if problem:
            print(f"mmgen scenario: error: {problem}", file=sys.stderr)
            return USAGE
        problems = _controls_problems(scenario, solver_dir)
        if problems:
            raise ScenarioError(problems, path)
    except ScenarioError as exc:
        where = exc.source or path
        for line in exc.problems:
            print(f"{where}: {line}", file=sys.stderr)
        if len(exc.problems) > 1:
            print(f"{where}: {len(exc.problems)} problems", file=sys.stderr)
        return exc.exit_status
    sh = scenario.shape
    print(f"{path}: ok, scenario {scenario.name!r} (N={sh.N}, n={sh.links_label}, q={sh.q}, z={sh.z}) starts inside "
          f"the domain of L, L, the controls and every avoidance value are finite there, and every target "
          f"is reachable")
    return DONE


def run(args) -> int:
    from mmgen.commands.rules import UsageError
    from mmgen.runtime.scenario import ScenarioError

    if args.check is not None:
        if _shape_given(args) or args.seed is not None or args.output is not None:
            raise UsageError("--check FILE takes no other options")
        return _check(args.check, args.solver_dir)
    if args.example:
        if _shape_given(args) or args.seed is not None:
            raise UsageError("--example takes no shape or seed (it is a fixed file to edit)")
        return _write(example_text(), args, "the example scenario 'two robots' (N=2, n=2, q=1, z=1)")
    if args.random:
        from mmgen.runtime.scenario.random import random_scenario
        from mmgen.shape import Shape, ShapeError

        try:
            # a list of link counts says how many robots when --robots is not given
            robots = (len(args.links) if isinstance(args.links, tuple) else 4) if args.robots is None else args.robots
            shape = Shape(robots, 3 if args.links is None else args.links,
                          7 if args.ellipses is None else args.ellipses, 7 if args.rods is None else args.rods)
        except ShapeError as exc:
            raise UsageError(str(exc)) from None
        try:
            scenario = random_scenario(shape, 0 if args.seed is None else args.seed)
        except ScenarioError as exc:
            raise UsageError(str(exc).splitlines()[0]) from None
    else:
        if _shape_given(args):
            raise UsageError("the paper's scenario has the fixed shape N=4, n=3, q=7, z=7; "
                             "--robots/--links/--ellipses/--rods go with --random")
        if args.seed is not None:
            raise UsageError("--seed goes with --random (the paper's scenario has its own fixed seed)")
        from mmgen.runtime.scenario.paper import paper_scenario

        scenario = paper_scenario()
    from mmgen.runtime.scenario.toml_format import scenario_to_toml

    sh = scenario.shape
    return _write(scenario_to_toml(scenario), args,
                  f"scenario {scenario.name!r} (N={sh.N}, n={sh.links_label}, q={sh.q}, z={sh.z})")


def _write(text: str, args, what: str) -> int:
    from mmgen.runtime.base.outputs import Output, exit_status, output_problems

    from mmgen.runtime.commands.common import write_output

    if args.output is None or args.output == "-":
        sys.stdout.write(text)
        return DONE
    path = Path(args.output)
    problems = output_problems([Output("--output", path)])
    if problems:
        for problem in problems:
            print(f"mmgen scenario: error: {problem.line}", file=sys.stderr)
        return exit_status(problems)
    failed = write_output("scenario", path, text, prepare=True)
    if failed is not None:
        return failed
    print(f"wrote {path}: {what}; edit it, check it with 'mmgen scenario --check {path}', "
          f"run it with 'mmgen simulate {path}'")
    return DONE
