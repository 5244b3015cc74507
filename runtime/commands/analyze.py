"""``mmgen analyze [SCENARIO] [--state FILE.npz | --at T]``: the eigenvalues of each robot's
linearisation (mmgen.runtime.analysis.linear) at the end of a run, at time T of a run, or at the
final state of a saved run; with the limit floor at 0 and at eps > 0."""
from __future__ import annotations

import argparse
import sys

from mmgen.exits import DONE, ENVIRONMENT, USAGE

EPILOG = """By default the scenario is run (the generated C integrator) to its end and analysed there.
--on-target moves every end-effector onto its target and stops it first (angles kept): the
equilibrium of eps = 0 an arriving run approaches.
exit status: 0 printed; 2 bad input or usage (a scenario with problems, a saved run of another
shape, a state outside the domain of L); 3 environment (no C compiler, a file that cannot be read)."""


def add_arguments(parser) -> None:
    from mmgen.commands import rules

    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    rules.accept_negative_values(parser)
    parser.add_argument("scenario", nargs="?", default=None, metavar="SCENARIO",
                        help="scenario TOML file (default: the saved run's with --state, else the paper's)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--state", default=None, metavar="FILE.npz",
                       help="analyse the final state of this saved run (mmgen simulate --output)")
    where.add_argument("--at", type=rules.positive, default=None, metavar="T",
                       help="run the scenario to t = T and analyse there (default: to its end)")
    parser.add_argument("--on-target", action="store_true",
                        help="move each end-effector onto its target with zero speeds first")
    parser.add_argument("--floor", type=rules.positive, default=None, metavar="EPS",
                        help="the limit floor eps > 0 of every robot compared with eps = 0 (default: each robot's "
                             "limit_floor if > 0, else the default of new scenarios)")
    parser.add_argument("--solver-dir", default=None, metavar="DIR",
                        help="folder of the compiled solvers (default: $MMGEN_CACHE_DIR or ~/.cache/mmgen/solvers)")


def _error(line: str) -> None:
    print(f"mmgen analyze: error: {line}", file=sys.stderr)


def _scenario(args):
    """(scenario, saved run or None, None) or (None, None, exit status) after printing why not."""
    from mmgen.runtime.scenario import ScenarioError

    saved = None
    try:
        if args.state is not None:
            saved, status = _saved_run(args.state)
            if saved is None:
                return None, None, status
        if args.scenario is not None:
            from mmgen.runtime.scenario.toml_format import load_scenario

            scenario = load_scenario(args.scenario)
        elif saved is not None:
            scenario = saved.scenario
        else:
            from mmgen.runtime.scenario.paper import paper_scenario

            scenario = paper_scenario()
    except ScenarioError as exc:
        prefix = f"{exc.source}: " if exc.source else ""
        for line in exc.problems or [str(exc)]:
            _error(prefix + line)
        return None, None, exc.exit_status
    if saved is not None and saved.scenario.shape != scenario.shape:
        _error(f"{args.state} is a run of {saved.scenario.shape.name}, but {args.scenario} is "
               f"{scenario.shape.name}: analyse it with its own scenario")
        return None, None, USAGE
    return scenario, saved, None


def _saved_run(path):
    """(the saved run, None) or (None, exit status) after one line: missing or not a saved run is bad
    input (2), a file that exists but cannot be read is the environment (3)."""
    import zipfile
    from pathlib import Path

    from mmgen.runtime.result import load_result

    if not Path(path).exists():
        _error(f"{path}: the saved run does not exist")
        return None, USAGE
    if Path(path).is_dir():
        _error(f"{path}: is a folder, not a saved run (.npz of mmgen simulate --output)")
        return None, USAGE
    try:
        return load_result(path), None
    except PermissionError as exc:
        _error(f"cannot read {path}: {exc.strerror or exc}")
        return None, ENVIRONMENT
    except (ValueError, KeyError, EOFError, OSError, zipfile.BadZipFile) as exc:
        text = str(exc).splitlines()[0] if str(exc) else ""
        if text.startswith(str(path)):          # read_npz's own line: which keys or version
            _error(text)
        else:
            _error(f"{path}: not a saved run (.npz of mmgen simulate --output): numpy cannot read it as one")
        return None, USAGE


def _solver(scenario, args):
    from mmgen.build import CompilerError, OutputError
    from mmgen.paths import OutputPathError
    from mmgen.runtime.solvers import load_solver, solver_dir_option, solver_dir_problem
    from mmgen.shape import ShapeError

    problem = solver_dir_problem([scenario.shape], args.solver_dir)
    if problem:
        _error(problem)
        return None, USAGE
    try:
        solver = load_solver(scenario.shape, args.solver_dir)
    except (ShapeError, OutputPathError) as exc:
        _error(exc.line(solver_dir_option(args.solver_dir)) if isinstance(exc, OutputPathError) else str(exc))
        return None, USAGE
    except (OutputError, CompilerError, OSError) as exc:
        _error(str(exc))
        return None, ENVIRONMENT
    if not hasattr(solver, "jacobian"):
        _error(f"the solver of {scenario.shape.name} in {solver.report.directory} has no Jacobian "
               f"(generated with the printed controller): the analysis needs the exact one")
        return None, USAGE
    return solver, None


def _state(scenario, saved, solver, args):
    """(state, words for where it is, None) or (None, None, exit status)."""
    from mmgen.runtime.run.simulate import SimulationError, simulate
    from mmgen.runtime.scenario import ScenarioError

    if saved is not None:
        x = saved.steps["x"][-1] if saved.steps and "x" in saved.steps else saved.states[-1]
        t = saved.steps["t"][-1] if saved.steps and "t" in saved.steps else saved.t[-1]
        return x, f"t = {t:.6g}, the final state of {args.state} ({saved.status})", None
    try:
        if args.at is not None:
            scenario = scenario.with_settings(end_time=args.at)
        result = simulate(scenario, solver=solver, keep_dense=False, robot_clearance=False)
    except (SimulationError, ScenarioError) as exc:
        for line in getattr(exc, "problems", None) or [str(exc)]:
            _error(f"--at {args.at:g}: {line}" if isinstance(exc, ScenarioError) else line)
        return None, None, USAGE
    t = float(result.t[-1])
    if args.at is not None and t < args.at:
        how = f"the run ended at t = {t:.6g} ({result.status}) before t = {args.at:g}: its final state"
    elif args.at is not None:
        how = f"t = {t:.6g} of a run"
    else:
        how = f"t = {t:.6g}, the final state of a run ({result.status})"
    return result.states[-1], how, None


def run(args) -> int:
    from mmgen.runtime.analysis.linear import AnalysisError, analysis_text, linear_analysis, on_target
    from mmgen.runtime.scenario import NEW_SCENARIO_DEFAULTS

    scenario, saved, status = _scenario(args)
    if scenario is None:
        return status
    solver, status = _solver(scenario, args)
    if solver is None:
        return status
    x, where, status = _state(scenario, saved, solver, args)
    if x is None:
        return status
    if args.on_target:
        x, where = on_target(scenario, x), where + ", every end-effector moved onto its target at rest"
    # each robot's own floor if > 0 (a fleet's robots may differ: the largest for all would report robot i
    # at a floor it does not have), else the default of new scenarios; --floor sets every robot's
    own = tuple(robot.limit_floor if robot.limit_floor > 0 else NEW_SCENARIO_DEFAULTS.limit_floor
                for robot in scenario.view().robots())
    floor = args.floor if args.floor is not None else (own[0] if len(set(own)) == 1 else own)
    try:
        analysis = linear_analysis(scenario, x, solver, (0.0, floor), where=where)
    except AnalysisError as exc:
        _error(f"{args.state or args.scenario or 'the paper scenario'}: {exc}")
        return USAGE
    print(analysis_text(analysis))
    return DONE
