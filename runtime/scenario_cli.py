"""``mmgen scenario``: write the paper's scenario or a random feasible one as TOML.

    mmgen scenario -o paper.toml                      # the built-in paper scenario
    mmgen scenario --random -N 2 -n 2 -q 3 -z 1 --seed 5 -o mine.toml
    mmgen scenario --example -o two.toml              # a small commented file to start from
    mmgen scenario --check mine.toml                  # every problem of an edited file

The file is meant to be edited and run with ``mmgen simulate FILE.toml``.
"""
from __future__ import annotations

import sys
from pathlib import Path

EXIT_OK, EXIT_INVALID = 0, 1
EXAMPLE = "scenarios/two_robots.toml"


def example_text() -> str:
    """The commented example scenario shipped with the package."""
    from importlib.resources import files

    return files("mmgen.runtime").joinpath(EXAMPLE).read_text()


def add_arguments(parser) -> None:
    from mmgen.cli import add_shape_arguments, count

    which = parser.add_mutually_exclusive_group()
    which.add_argument("--paper", action="store_true",
                       help="the reconstruction of the paper's Section V (the default)")
    which.add_argument("--random", action="store_true",
                       help="a random feasible scenario of the shape given by --robots/--links/--ellipses/--rods")
    which.add_argument("--example", action="store_true",
                       help="a small commented scenario (two 2-link robots) to start a new file from")
    which.add_argument("--check", metavar="FILE.toml", default=None,
                       help="read FILE.toml and report every problem (exit 1 if there is one)")
    add_shape_arguments(parser)
    # None tells "not given" apart from the defaults, so that --paper can refuse them
    parser.set_defaults(robots=None, links=None, ellipses=None, rods=None)
    parser.add_argument("--seed", type=count, default=None, metavar="S",
                        help="random seed for --random (default 0)")
    parser.add_argument("--output", "-o", default=None, metavar="FILE.toml",
                        help="where to write the scenario (default: standard output)")
    parser.add_argument("--force", "-f", action="store_true", help="overwrite FILE.toml if it exists")


def _shape_given(args) -> bool:
    return any(getattr(args, k) is not None for k in ("robots", "links", "ellipses", "rods"))


def _check(path: str) -> int:
    from mmgen.cli import UsageError
    from mmgen.runtime.scenario import ScenarioError
    from mmgen.runtime.toml_io import load_scenario

    if not Path(path).is_file():
        raise UsageError(f"scenario file {path} does not exist")
    try:
        scenario = load_scenario(path)
    except ScenarioError as exc:
        for line in exc.problems:
            print(f"{path}: {line}", file=sys.stderr)
        print(f"{path}: {len(exc.problems)} problem{'s' if len(exc.problems) != 1 else ''}", file=sys.stderr)
        return EXIT_INVALID
    sh = scenario.shape
    print(f"{path}: ok, scenario {scenario.name!r} (N={sh.N}, n={sh.n}, q={sh.q}, z={sh.z}) starts inside "
          f"the domain of L and every target is reachable")
    return EXIT_OK


def run(args) -> int:
    from mmgen.cli import UsageError
    from mmgen.runtime.builders.random import random_scenario
    from mmgen.runtime.scenario import ScenarioError
    from mmgen.runtime.toml_io import scenario_to_toml

    if args.check is not None:
        if _shape_given(args) or args.seed is not None or args.output is not None:
            raise UsageError("--check FILE takes no other options")
        return _check(args.check)
    if args.example:
        if _shape_given(args) or args.seed is not None:
            raise UsageError("--example takes no shape or seed (it is a fixed file to edit)")
        return _write(example_text(), args, "the example scenario 'two robots' (N=2, n=2, q=1, z=1)")
    if args.random:
        from mmgen.shape import Shape

        shape = Shape(4 if args.robots is None else args.robots, 3 if args.links is None else args.links,
                      7 if args.ellipses is None else args.ellipses, 7 if args.rods is None else args.rods)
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
        from mmgen.runtime.builders.paper import paper_scenario

        scenario = paper_scenario()
    sh = scenario.shape
    return _write(scenario_to_toml(scenario), args,
                  f"scenario {scenario.name!r} (N={sh.N}, n={sh.n}, q={sh.q}, z={sh.z})")


def _write(text: str, args, what: str) -> int:
    from mmgen.cli import UsageError

    if args.output is None or args.output == "-":
        sys.stdout.write(text)
        return EXIT_OK
    path = Path(args.output)
    if path.exists() and not args.force:
        raise UsageError(f"{path} exists; use --force to overwrite it")
    try:
        path.write_text(text)
    except OSError as exc:
        raise UsageError(f"cannot write {path}: {exc.strerror}") from None
    print(f"wrote {path}: {what}; edit it, check it with 'mmgen scenario --check {path}', "
          f"run it with 'mmgen simulate {path}'")
    return EXIT_OK
