"""``mmgen simulate [SCENARIO]``: run a scenario, print the summary, save, plot.

Without SCENARIO it runs the built-in reconstruction of the paper's
Section V (mmgen.runtime.scenario.paper).  The result always goes to an .npz
file (--output, default ``<scenario name>.npz``), also when the run fails or
is interrupted with Ctrl-C or SIGTERM: whatever was computed up to there is
kept, and a second Ctrl-C while it is saved waits until the file is whole.
Every output path is checked before the run starts (mmgen.runtime.base.outputs).

Exit status (mmgen.exits): 0 every robot arrived; 1 the run ended otherwise
(stalled, step-size collapse, end time, left the domain); 2 bad input or
usage, nothing run; 3 the environment (no C compiler, a file that cannot be
read or written); 128 + N stopped by signal N (130 Ctrl-C, 143 SIGTERM),
the run so far saved.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from mmgen.exits import DONE, ENVIRONMENT, NOT_CONVERGED, USAGE

from mmgen.commands import rules

EPILOG = """exit status: 0 every robot arrived, 1 the run ended otherwise (not converged),
2 bad input or usage (nothing was run), 3 environment (no C compiler, cannot read or write a file),
130 / 143 stopped by Ctrl-C / SIGTERM (the run so far is saved)."""


def add_arguments(parser) -> None:
    from mmgen.runtime.run.simulate import SCIPY_METHODS

    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    rules.accept_negative_values(parser)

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
    parser.add_argument("--dpi", type=rules.positive, default=None, help="figure resolution (default 110)")
    parser.add_argument("--animate", action="store_true",
                        help="write an animation: DIR/animation.gif with --plots, else <scenario name>.gif")
    parser.add_argument("--gif", default=None, metavar="FILE.gif", help="the animation's file (implies --animate)")
    parser.add_argument("--output-interval", type=rules.positive, default=None, metavar="DT",
                        help="spacing of the saved samples (default: the scenario's); what the run reports "
                             "does not depend on it")
    parser.add_argument("--end-time", type=rules.positive, default=None, metavar="T",
                        help="stop at T at the latest (default: the scenario's end_time)")
    parser.add_argument("--rtol", type=rules.positive, default=None, help="relative tolerance (default: the scenario's)")
    parser.add_argument("--atol", type=rules.positive, default=None, help="absolute tolerance (default: the scenario's)")
    parser.add_argument("--detours", type=rules.integer(0), default=None, metavar="K",
                        help="detours per robot round a rod or an ellipse it rests against (default: the "
                             "scenario's [run] detours, 0 unless it sets one); see the README, Detours")
    parser.add_argument("--max-step", type=rules.positive, default=None, metavar="H",
                        help="largest step size (default: none)")
    sampled = parser.add_argument_group(
        "implementation (the controller as a robot runs it; default: the scenario's [implementation], "
        "none = the ideal continuous loop; docs/implementation.md)")
    sampled.add_argument("--control-period", type=rules.nonnegative, default=None, metavar="T",
                         help="evaluate the controller every T on the measured state and hold its output "
                              "(0: the continuous loop)")
    sampled.add_argument("--accel-limit", type=rules.positive, default=None, metavar="A",
                         help="clip every |dv/dt| and |dw_m/dt| of every robot to A")
    sampled.add_argument("--noise-position", type=rules.nonnegative, default=None, metavar="SD",
                         help="standard deviation of the measured x, y")
    sampled.add_argument("--noise-angle", type=rules.nonnegative, default=None, metavar="SD",
                         help="standard deviation of the measured th_0..th_n (rad)")
    sampled.add_argument("--noise-speed", type=rules.nonnegative, default=None, metavar="SD",
                         help="standard deviation of the measured v, w_0..w_n")
    sampled.add_argument("--noise-seed", type=rules.seed, default=None, metavar="S", help="seed of the noise")
    sampled.add_argument("--delay", type=rules.nonnegative, default=None, metavar="D",
                         help="time from measurement to actuation")
    sampled.add_argument("--arrival-dwell", type=rules.nonnegative, default=None, metavar="D",
                         help="arrived: inside the target with speeds below arrival_speed for D")
    parser.add_argument("--solver-dir", default=None, metavar="DIR",
                        help="folder of the compiled solvers (default: $MMGEN_CACHE_DIR or ~/.cache/mmgen/solvers)")
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress bar and no summary")


def _error(line: str) -> None:
    print(f"mmgen simulate: error: {line}", file=sys.stderr)


def _load(path):
    """(scenario, None, None) or (None, [problem lines], exit status)."""
    from mmgen.runtime.scenario import ScenarioError

    try:
        if path is None:
            from mmgen.runtime.scenario.paper import paper_scenario

            return paper_scenario(), None, None
        from mmgen.runtime.scenario.toml_format import load_scenario

        return load_scenario(path), None, None
    except ScenarioError as exc:
        prefix = f"{exc.source}: " if exc.source else ""
        return None, [prefix + line for line in exc.problems] or [str(exc)], exc.exit_status


def _file_stem(name: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name)).strip("._")
    return stem[:100] or "simulation"


def _override(scenario, args):
    changes = {k: v for k, v in (("end_time", args.end_time), ("rtol", args.rtol), ("atol", args.atol),
                                 ("output_interval", args.output_interval), ("detours", args.detours))
               if v is not None}
    if args.method == "scipy" and args.detours is None and scenario.settings.detours:
        # the file's detours (new scenarios have them by default) against the method asked for on the
        # command line: the command line wins, and says so; --detours K with scipy is still refused
        print(f"note: --method scipy takes no detours: running without the scenario's [run] detours = "
              f"{scenario.settings.detours} (they are the C integrator's)", file=sys.stderr)
        changes["detours"] = 0
    implementation = {name: getattr(args, name) for name in IMPLEMENTATION_FLAGS if getattr(args, name) is not None}
    if implementation.get("control_period", 0.0) > 0 and args.detours is None and scenario.settings.detours:
        # the same rule for a sampled loop asked for here: it takes no detours, and says so
        print(f"note: a sampled run (--control-period) takes no detours: running without the scenario's "
              f"[run] detours = {scenario.settings.detours} (they are planned for the continuous loop)",
              file=sys.stderr)
        changes["detours"] = 0
    scenario = scenario.with_settings(**changes) if changes else scenario
    return scenario.with_implementation(**implementation) if implementation else scenario


# the [implementation] fields the command line sets (--control-period for control_period, ...)
IMPLEMENTATION_FLAGS = ("control_period", "accel_limit", "noise_position", "noise_angle", "noise_speed",
                        "noise_seed", "delay", "arrival_dwell")


def _outputs(args, stem: str):
    """(npz path, gif path or None, the list of every output) as the options name them."""
    from mmgen.runtime.base.outputs import Output

    output = Path(args.output) if args.output else Path(f"{stem}.npz")
    outputs = [Output("--output" if args.output else "the default output", output)]
    if args.csv:
        outputs.append(Output("--csv", Path(args.csv), folder=True))
    if args.plots is not None:
        outputs.append(Output("--plots", Path(args.plots), folder=True))
    gif = None
    if args.animate or args.gif is not None:
        gif = Path(args.gif) if args.gif else (
            Path(args.plots) / "animation.gif" if args.plots is not None else Path(f"{stem}.gif"))
        outputs.append(Output("--gif" if args.gif else "the animation", gif))
    return output, gif, outputs


def _solver(scenario, args):
    """(solver, None) or (None, exit status) after printing why it cannot be had."""
    from mmgen.build import CompilerError, OutputError
    from mmgen.paths import OutputPathError
    from mmgen.runtime.solvers import load_solver, solver_dir_option
    from mmgen.shape import ShapeError

    try:
        return load_solver(scenario.shape, args.solver_dir), None
    except ShapeError as exc:
        _error(str(exc))
        return None, USAGE
    except OutputPathError as exc:          # made unusable since it was checked
        _error(exc.line(solver_dir_option(args.solver_dir)))
        return None, USAGE
    except (OutputError, CompilerError, OSError) as exc:
        _error(str(exc))
        return None, ENVIRONMENT


def run(args) -> int:
    from mmgen.runtime.base.signals import stop_on_signals

    with stop_on_signals(ignore_after=True) as received:
        stage = _Stage()
        try:
            return _run(args, received, stage)
        except KeyboardInterrupt:
            print(f"mmgen simulate: {stage.interrupted()}", file=sys.stderr)
            return received.exit_status()
        except MemoryError:         # saving or drawing; the run's own is caught in _run
            from mmgen.runtime.commands.common import out_of_memory

            return out_of_memory("simulate")


class _Stage:
    """How far the command got, for the line that says what an interrupt left behind."""

    def __init__(self):
        self.output = None          # the .npz being written
        self.saved = None           # the .npz once it is whole

    def interrupted(self) -> str:
        if self.saved is not None:
            return f"interrupted; the run is in {self.saved}"
        if self.output is not None:
            return f"interrupted while saving; {self.output} was not written (no partial file)"
        return "interrupted before the run; nothing was saved"


def _run(args, received, stage) -> int:
    from mmgen.runtime.scenario.checks import solver_start_problems
    from mmgen.runtime.base.outputs import exit_status, output_problems
    from mmgen.runtime.scenario import ScenarioError
    from mmgen.runtime.run.simulate import SimulationError, simulate
    from mmgen.runtime.solvers import solver_dir_problem

    scenario, problems, status = _load(args.scenario)
    if problems:
        for line in problems:
            _error(line)
        return status
    try:
        scenario = _override(scenario, args)
    except ScenarioError as exc:
        for line in exc.problems:
            _error(line)
        return USAGE
    stem = _file_stem(scenario.name)
    output, gif, outputs = _outputs(args, stem)
    problems = output_problems(outputs, inputs=[args.scenario])
    if problems:
        for problem in problems:
            _error(problem.line)
        return exit_status(problems)
    problem = solver_dir_problem([scenario.shape], args.solver_dir)
    if problem:
        _error(problem)
        return USAGE
    # generate and compile first (once per shape), so that the run below is only the run
    solver, status = _solver(scenario, args)
    if solver is None:
        return status
    problems = solver_start_problems(scenario, solver)
    if problems:
        for line in problems:
            _error(line)
        return USAGE
    if not args.quiet:
        print(f"simulating {scenario.name} (N={scenario.shape.N}, n={scenario.shape.links_label}, "
              f"q={scenario.shape.q}, z={scenario.shape.z}) up to t = {scenario.settings.end_time:g} "
              f"with method {args.method}", file=sys.stderr)
    try:
        if args.quiet:
            result = simulate(scenario, method=args.method, scipy_method=args.scipy_method,
                              progress=received.running(), solver=solver,
                              max_step=args.max_step or 0.0)
        else:
            from mmgen.runtime.base.progress import progress_bar

            with progress_bar(scenario.settings.end_time, f"t / {scenario.settings.end_time:g}") as bar:
                result = simulate(scenario, method=args.method, scipy_method=args.scipy_method,
                                  progress=received.running(bar), solver=solver,
                                  max_step=args.max_step or 0.0)
    except SimulationError as exc:
        _error(str(exc))
        return USAGE
    except MemoryError:         # none foreseen (the settings are bounded), but one line and exit 3 if so
        from mmgen.runtime.commands.common import out_of_memory

        return out_of_memory("simulate")
    finally:
        received.hold()
    saved, status = _save(result, output, args, received, stage)
    if status is not None:
        return status
    if not args.quiet:
        print(result.summary())
    if received.signal is not None:       # the command is stopping: the run is saved, no figures
        for path in saved:
            print(f"  wrote {path}", file=sys.stderr)
        what = result.message if result.status == "interrupted" else "interrupted as the run ended"
        skipped = "; no figures drawn" if args.plots is not None or gif is not None else ""
        print(f"mmgen simulate: {what}; the run so far is in {output}{skipped}", file=sys.stderr)
        return received.exit_status()
    try:
        saved += _figures(result, args, gif)
    except OSError as exc:
        _error(f"cannot write the figures: {exc}")
        return ENVIRONMENT
    except KeyboardInterrupt:
        print(f"mmgen simulate: interrupted while drawing; the run is in {output}", file=sys.stderr)
        return received.exit_status()
    if not args.quiet:
        for path in saved:
            print(f"  wrote {path}")
    return DONE if result.status == "arrived" else NOT_CONVERGED


def _save(result, output: Path, args, received, stage):
    """(files written, None) or (files, exit status 3): the .npz and CSV, never cut by a signal.

    ``received`` holds any signal from the end of the run until the files are
    whole; the caller then ends the command if one came.  (A KeyboardInterrupt
    raised in here all the same, not by a signal, leaves no partial file:
    each is written atomically; ``stage`` tells what is whole.)
    """
    from mmgen.runtime.base.outputs import prepare

    saved = []
    stage.output = output
    try:
        saved.append(result.save_npz(prepare(output)))
        stage.saved = output
        if args.csv:
            saved += result.save_csv(prepare(args.csv, folder=True))
    except OSError as exc:
        _error(f"cannot write the result: {exc}")
        return saved, ENVIRONMENT
    finally:
        received.release()
    return saved, None


def _figures(result, args, gif) -> list:
    if args.plots is None and gif is None:
        return []
    from mmgen.runtime.plots import animate_run, plot_run

    saved = []
    if args.plots is not None:
        def report(group, paths):
            if not args.quiet:
                print(f"  figures: {group} ({len(paths)} file{'s' if len(paths) != 1 else ''})",
                      file=sys.stderr, flush=True)

        saved += plot_run(result, Path(args.plots), fmt=args.format, dpi=args.dpi, progress=report)
    if gif is not None:
        from mmgen.runtime.base.outputs import prepare

        saved.append(animate_run(result, prepare(gif)))
    return saved
