"""``mmgen simulate [SCENARIO]``: run a scenario, print the summary, save, plot.

Without SCENARIO it runs the built-in reconstruction of the paper's
Section V (mmgen.runtime.paper).  The result always goes to an .npz file
(--output, default ``<scenario name>.npz``), also when the run fails or is
interrupted with Ctrl-C: whatever was computed up to there is kept.

Exit status: 0 when every robot arrived, 1 when the run ended otherwise
(stalled, step-size collapse, end time, initial state outside the domain),
2 for bad input, 130 when interrupted.
"""
from __future__ import annotations

import math
import re
import sys
from pathlib import Path

EXIT_ARRIVED, EXIT_NOT_CONVERGED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def _positive(text: str) -> float:
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def add_arguments(parser) -> None:
    from mmgen.runtime.simulate import SCIPY_METHODS

    parser.add_argument("scenario", nargs="?", default=None, metavar="SCENARIO",
                        help="scenario TOML file (default: the built-in paper scenario)")
    parser.add_argument("--method", choices=["c", "scipy"], default="c",
                        help="c: the generated Dormand-Prince 5(4) integrator (default); "
                             "scipy: scipy.integrate's method on the compiled rhs")
    parser.add_argument("--scipy-method", choices=SCIPY_METHODS, default="RK45",
                        help="the scipy method for --method scipy (default RK45)")
    parser.add_argument("--output", "-o", default=None, metavar="RESULT.npz",
                        help="where to save the run (default: <scenario name>.npz here)")
    parser.add_argument("--csv", default=None, metavar="DIR",
                        help="also write trajectory.csv and robots.csv into DIR")
    parser.add_argument("--plots", default=None, metavar="DIR", help="write the figures into DIR")
    parser.add_argument("--format", default="png", choices=["png", "pdf", "svg"],
                        help="file format of the figures (default png)")
    parser.add_argument("--dpi", type=_positive, default=None, help="figure resolution (default 110)")
    parser.add_argument("--animate", action="store_true",
                        help="write an animation: DIR/animation.gif with --plots, else <scenario name>.gif")
    parser.add_argument("--gif", default=None, metavar="FILE.gif", help="the animation's file (implies --animate)")
    parser.add_argument("--output-interval", type=_positive, default=None, metavar="DT",
                        help="spacing of the saved samples (default: the scenario's); what the run reports "
                             "does not depend on it")
    parser.add_argument("--end-time", type=_positive, default=None, metavar="T",
                        help="stop at T at the latest (default: the scenario's end_time)")
    parser.add_argument("--rtol", type=_positive, default=None, help="relative tolerance (default: the scenario's)")
    parser.add_argument("--atol", type=_positive, default=None, help="absolute tolerance (default: the scenario's)")
    parser.add_argument("--max-step", type=_positive, default=None, metavar="H",
                        help="largest step size (default: none)")
    parser.add_argument("--solver-dir", default=None, metavar="DIR",
                        help="folder of the compiled solvers (default: $MMGEN_CACHE_DIR or ~/.cache/mmgen/solvers)")
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress bar and no summary")


def _load(path):
    """(scenario, None) or (None, [problem lines])."""
    from mmgen.cli import UsageError

    if path is None:
        from mmgen.runtime.builders.paper import paper_scenario

        return paper_scenario(), None
    from mmgen.runtime.scenario import ScenarioError
    from mmgen.runtime.toml_io import load_scenario

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"scenario file {path} does not exist")
    try:
        return load_scenario(path), None
    except ScenarioError as exc:
        return None, list(exc.problems) or [str(exc)]


def _file_stem(name: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name)).strip("._")
    return stem or "simulation"


def _override(scenario, args):
    import dataclasses

    changes = {k: v for k, v in (("end_time", args.end_time), ("rtol", args.rtol), ("atol", args.atol),
                                 ("output_interval", args.output_interval)) if v is not None}
    if changes:
        scenario = dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings, **changes))
    return scenario


def run(args) -> int:
    from mmgen.runtime.simulate import SimulationError, load_solver, simulate

    scenario, problems = _load(args.scenario)
    if problems:
        for line in problems:
            print(f"mmgen simulate: error: {line}", file=sys.stderr)
        return EXIT_USAGE
    scenario = _override(scenario, args)
    stem = _file_stem(scenario.name)
    output = Path(args.output) if args.output else Path(f"{stem}.npz")
    # generate and compile first (once per shape), so that the run below is only the run
    from mmgen.api import OutputError
    from mmgen.build import CompilerError

    try:
        load_solver(scenario.shape, args.solver_dir)
    except (OutputError, CompilerError) as exc:
        print(f"mmgen simulate: error: {exc}", file=sys.stderr)
        return EXIT_USAGE if isinstance(exc, OutputError) else EXIT_NOT_CONVERGED
    if not args.quiet:
        print(f"simulating {scenario.name} (N={scenario.shape.N}, n={scenario.shape.n}, "
              f"q={scenario.shape.q}, z={scenario.shape.z}) up to t = {scenario.settings.end_time:g} "
              f"with method {args.method}", file=sys.stderr)
    try:
        if args.quiet:
            result = simulate(scenario, method=args.method, scipy_method=args.scipy_method,
                              solver_output=args.solver_dir, max_step=args.max_step or 0.0)
        else:
            from mmgen.runtime.progress import progress_bar

            with progress_bar(scenario.settings.end_time, f"t / {scenario.settings.end_time:g}") as bar:
                result = simulate(scenario, method=args.method, scipy_method=args.scipy_method,
                                  progress=bar, solver_output=args.solver_dir,
                                  max_step=args.max_step or 0.0)
    except SimulationError as exc:
        from mmgen.cli import UsageError

        raise UsageError(str(exc)) from None
    try:
        saved = [result.save_npz(output)]
        if args.csv:
            saved += result.save_csv(args.csv)
    except OSError as exc:
        print(f"mmgen simulate: error: cannot write the result: {exc}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    if not args.quiet:
        print(result.summary())
    animate = args.animate or args.gif is not None
    if args.plots is not None or animate:
        from mmgen.runtime.plots import animate_run, plot_run

        if args.plots is not None:
            def report(group, paths):
                if not args.quiet:
                    print(f"  figures: {group} ({len(paths)} file{'s' if len(paths) != 1 else ''})",
                          file=sys.stderr, flush=True)

            saved += plot_run(result, Path(args.plots), fmt=args.format, dpi=args.dpi, progress=report,
                              solver_dir=args.solver_dir)
        if animate:
            gif = Path(args.gif) if args.gif else (
                Path(args.plots) / "animation.gif" if args.plots is not None else Path(f"{stem}.gif"))
            saved.append(animate_run(result, gif))
    if not args.quiet:
        for path in saved:
            print(f"  wrote {path}")
    if result.status == "interrupted":
        print(f"mmgen simulate: {result.message}; the run so far is in {output}", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_ARRIVED if result.status == "arrived" else EXIT_NOT_CONVERGED
