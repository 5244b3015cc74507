"""``mmgen tune``: find the weights that bring every robot home.

    mmgen tune SCENARIO.toml -o TUNED.toml [--budget K] [--workers K | --scheduler ADDRESS] [--seed S]
    mmgen tune --campaign CAMPAIGN.toml -o TUNED.toml [--train K] [--budget K] ...

The search (CMA-ES over the weight families in log space, see
:mod:`mmgen.runtime.tuning`) writes its journal, trials.csv, objective.png
and report.md into the report folder (--report, default TUNED.tuning/);
``--resume`` continues an interrupted search from its journal, exactly
where it stopped.  Ctrl-C writes the best setting found so far.

Exit status: 0 the tuned scenario brings every robot home (a fleet: every
training layout), 1 the best setting found does not, 2 bad input, 3 a file
that is there but cannot be read, or cannot be written, or a cluster that cannot be reached, 130 interrupted
(the best so far is written).
"""
from __future__ import annotations

import sys
from pathlib import Path

from mmgen import exits
from mmgen.commands.rules import integer, positive

from mmgen.runtime.commands.tune_shared import (DEFAULT_MAX_STEPS, EXIT_INTERRUPTED, Printer, build_solver,
                                                command_line, fail, open_evaluator, path_problems, prepare_report,
                                                report_store, step_cap)

DEFAULT_BUDGET = 200


# The runtime's one rule for numbers on the command line (ASCII decimals: int() alone also takes
# "1_0" and Arabic-Indic digits), worded as this command's help words them.
_count = integer(1, expected="a whole number >= 1")
_seed = integer(0, expected="a whole number >= 0")
_cap = integer(0, expected="a whole number >= 0")


def add_arguments(parser) -> None:
    parser.add_argument("scenario", nargs="?", default=None, metavar="SCENARIO.toml",
                        help="the scenario to tune (its [tuning] table fixes or bounds families)")
    parser.add_argument("--campaign", default=None, metavar="CAMPAIGN.toml",
                        help="tune one setting for a campaign's layouts instead of one scenario")
    parser.add_argument("--output", "-o", default=None, metavar="TUNED.toml",
                        help="the tuned scenario (default: <scenario>-tuned.toml); with --campaign, the "
                             "campaign file with the tuned setting as [vary.scale] factors")
    parser.add_argument("--report", default=None, metavar="DIR",
                        help="journal, trials.csv, objective.png, report.md (default: TUNED.tuning/)")
    parser.add_argument("--budget", type=_count, default=DEFAULT_BUDGET, metavar="K",
                        help=f"candidate settings to evaluate (default {DEFAULT_BUDGET}); one simulation each, "
                             "one per training layout with --campaign")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_count, default=1, metavar="K",
                       help="worker processes of a local Dask cluster (default 1: runs in this process)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="a running Dask scheduler (e.g. tcp://host:8786) to evaluate on")
    parser.add_argument("--seed", type=_seed, default=0, metavar="S", help="the search's seed (default 0)")
    parser.add_argument("--popsize", type=_count, default=None, metavar="K",
                        help="CMA-ES population per round (default 4 + 3 ln(families))")
    parser.add_argument("--max-steps", type=_cap, default=DEFAULT_MAX_STEPS, metavar="K",
                        help=f"step cap of every run of the search (default {DEFAULT_MAX_STEPS:_} step attempts; a "
                             "run that uses it up ends with status 'step limit' and ranks as not arrived; "
                             "0: the layouts' own max_steps)")
    parser.add_argument("--elitist", action="store_true",
                        help="cma's CMA_elitist: the best candidate so far joins every update of the mean")
    parser.add_argument("--train", type=_count, default=None, metavar="K",
                        help="--campaign: the first K runs are the training layouts, the rest are held out "
                             "(default: half)")
    parser.add_argument("--accel-limit", type=positive, default=None, metavar="A",
                        help="rank first the weights under which every robot arrives with every |dv/dt|, "
                             "|dw_m/dt| <= A over the run (a run peaking above ranks like one closer than "
                             "the reference clearances); docs/implementation.md")
    parser.add_argument("--resume", action="store_true", help="continue the search in the report folder's journal")
    parser.add_argument("--force", "-f", action="store_true",
                        help="start the search over: clear the report folder's journal and runs "
                             "(TUNED.toml is replaced either way)")
    parser.add_argument("--solver-dir", default=None, metavar="DIR",
                        help="folder of the compiled solvers (default: $MMGEN_CACHE_DIR or ~/.cache/mmgen/solvers)")
    parser.add_argument("--quiet", "-q", action="store_true", help="print only errors")


def read_scenario_file(path: Path):
    """(scenario, space, the [tuning] table or None) from a scenario file; raises ScenarioError/TuningError."""
    from mmgen.runtime.scenario import ScenarioError
    from mmgen.runtime.scenario.toml_format import decode_scenario, parse_scenario, read_scenario_bytes, scenario_toml_data

    from mmgen.runtime.tuning.space import TuningError, parse_space

    # read as `mmgen simulate` reads it, so the same file gets the same line and exit status (3 when
    # it is there but cannot be read); the problems go without the path, which fail puts in front
    try:
        data = scenario_toml_data(decode_scenario(read_scenario_bytes(path)), source=None)
    except ScenarioError as exc:
        raise ScenarioError(exc.problems, exit_status=exc.exit_status) from None
    table = data.pop("tuning", None)
    problems = []
    scenario = space = None
    try:
        scenario = parse_scenario(data, str(path))
    except ScenarioError as exc:
        problems += exc.problems
    if scenario is not None or table is not None:
        try:
            from mmgen.shape import Shape

            shape = scenario.shape if scenario is not None else Shape(1, 1, 1, 1)
            space = parse_space(table, shape)
        except TuningError as exc:
            problems += exc.problems
    if problems:
        raise TuningError(problems)
    return scenario, space, table


def tuning_table_text(table) -> str:
    """The [tuning] table for the tuned file: bounds kept (factors on the tuned values), fixed factors baked in."""
    if not table:
        return ""
    lines = ["", "[tuning]  # what mmgen tune searches (factors on this file's values)"]
    for name, value in table.items():
        if isinstance(value, list):
            lines.append(f"{name} = [{float(value[0])!r}, {float(value[1])!r}]")
        elif name == "limit_floor" and not isinstance(value, str):
            lines.append(f"{name} = {float(value)!r}")
        else:
            lines.append(f'{name} = "fixed"')
    return "\n".join(lines) + "\n"


def _tuned_text(scenario, settings: dict, source: str, cost: float) -> str:
    from dataclasses import replace

    from mmgen.runtime.scenario.toml_format import scenario_to_toml

    factors = ", ".join(f"{name} {'=' if name == 'limit_floor' else 'x'} {value:.6g}" for name, value in settings.items())
    note = (f"Tuned by mmgen tune from {source} ({factors}; cost {cost:.6g})." if factors else
            f"Tuned by mmgen tune from {source}: no candidate did better than its own weights (cost {cost:.6g}).")
    tuned = replace(scenario, name=scenario.name if scenario.name.endswith("-tuned") else f"{scenario.name}-tuned",
                    description=(scenario.description.rstrip() + "\n" + note).strip())
    return scenario_to_toml(tuned)


def _outcome_lines(outcome) -> list[str]:
    lines = [f"status: {outcome.status}: {outcome.message}"]
    if outcome.arrived:
        lines.append(f"every robot arrived by t = {outcome.arrival:.6g}")
    minima = ", ".join(f"{f} {outcome.minima[f]:.4g}" for f in ("wall", "ellipse", "rod", "robot_pair")
                       if f in outcome.minima)
    lines.append(f"closest approach per family (avoidance value): {minima}")
    return lines


def run(args) -> int:
    """The command; a MemoryError left (none foreseen: the settings are bounded) is one line, exit 3."""
    from mmgen.runtime.commands.common import out_of_memory

    try:
        return _run_command(args)
    except MemoryError:
        return out_of_memory("tune")


def _run_command(args) -> int:
    from mmgen.commands.rules import UsageError

    if (args.scenario is None) == (args.campaign is None):
        raise UsageError("give a SCENARIO.toml or --campaign CAMPAIGN.toml (one of them)")
    if args.campaign is None and args.train is not None:
        raise UsageError("--train goes with --campaign")
    source = Path(args.campaign or args.scenario)
    if not source.is_file():
        raise UsageError(f"{'campaign' if args.campaign else 'scenario'} file {source} does not exist")
    output = Path(args.output) if args.output else source.with_name(f"{source.stem}-tuned.toml")
    if output.suffix != ".toml":
        raise UsageError(f"--output {output}: expected a .toml file name")
    if not output.parent.is_dir():
        raise UsageError(f"--output {output}: folder {output.parent} does not exist")
    if output.resolve() == source.resolve():
        raise UsageError(f"--output {output} would overwrite the input file")
    report = Path(args.report) if args.report else output.with_suffix(".tuning")
    journal = report / "journal.jsonl"
    if journal.exists() and not (args.resume or args.force):
        raise UsageError(f"{journal} exists: use --resume to continue that search or --force to start over")
    args.output_path = output
    if args.campaign:
        from mmgen.runtime.commands.tune_fleet import run_fleet

        return run_fleet(args, source, output, report, journal)
    return _run_scenario(args, source, output, report, journal)


def _run_scenario(args, source, output, report, journal) -> int:
    from mmgen.runtime.commands.common import write_output
    from mmgen.runtime.scenario import ScenarioError
    from mmgen.runtime.run.simulate import simulate
    from mmgen.runtime.tuning.evaluate import evaluate_all
    from mmgen.runtime.tuning.objective import reference_clearances, run_cost
    from mmgen.runtime.tuning.report import write_report
    from mmgen.runtime.tuning.space import TuningError
    from mmgen.runtime.tuning.study import JournalError
    from mmgen.runtime.tuning.tune import ScenarioProblem, tune

    try:
        scenario, space, table = read_scenario_file(source)
    except (ScenarioError, TuningError) as exc:
        return fail(exc.problems, str(source), getattr(exc, "exit_status", exits.USAGE))
    failed = path_problems(args, scenario.shape, output, report) or prepare_report(report, args)
    if failed is not None:
        return failed
    quiet = args.quiet
    printer = Printer(quiet, args.budget)
    with open_evaluator(args, report_store(report)) as evaluator:
        if evaluator is None:
            return exits.ENVIRONMENT
        try:
            failed = build_solver(scenario.shape, args)      # built here once, workers only load it
            if failed is not None:
                return failed
            baseline = evaluate_all(evaluator, [scenario], {}, "given")[0]
        except KeyboardInterrupt:
            print("mmgen tune: interrupted before the search started", file=sys.stderr)
            return EXIT_INTERRUPTED
        reference = reference_clearances(baseline, args.accel_limit)
        problem = ScenarioProblem(scenario, space, reference, step_cap(args))
        if not quiet:
            sh = scenario.shape
            print(f"tuning {scenario.name} (N={sh.N}, n={sh.links_label}, q={sh.q}, z={sh.z}): {len(space)} families, "
                  f"budget {args.budget}, seed {args.seed}; given weights: {baseline.status}"
                  + (f", all arrived by t = {baseline.arrival:.4g}" if baseline.arrived else ""), file=sys.stderr)
        try:
            run_ = tune(problem, evaluator, args.budget, args.seed, journal, args.popsize, printer,
                        elitist=args.elitist)
        except JournalError as exc:
            return fail([str(exc)])
        final = None
        if not run_.interrupted and run_.best is not None:
            try:        # the tuned setting once more, the same way: its cost must be the one the search saw
                final = evaluate_all(evaluator, [scenario], run_.best_settings,
                                     f"check-t{run_.best.number:06d}", problem.max_steps)[0]
            except KeyboardInterrupt:
                run_.interrupted = True
    printer.flush()
    best = run_.best
    if best is None:
        print("mmgen tune: interrupted before any candidate was evaluated; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    settings = run_.best_settings
    tuned = problem.scenarios(best.point)[0]
    failed = write_output("tune", output, _tuned_text(tuned, settings, str(source), best.cost) + tuning_table_text(table))
    if failed is not None:
        return failed
    final_lines, result = [], None
    if final is not None:
        final_lines = _outcome_lines(final)
        if run_cost(final, reference) != best.cost:
            final_lines.insert(0, f"WARNING: the tuned run costs {run_cost(final, reference)!r}, the search saw "
                                  f"{best.cost!r}")
        result = simulate(tuned, solver_output=args.solver_dir)       # for its summary and the figure
        if result.status == "interrupted":
            result = None
        else:
            from mmgen.runtime.plots import plot_workspace

            final_lines += ["", "```", result.summary(), "```", "", "![the tuned run](tuned_workspace.png)"]
            try:
                report_figure = plot_workspace(result, report / "tuned_workspace.png")
            except OSError as exc:
                print(f"mmgen tune: error: cannot write {report / 'tuned_workspace.png'}: {exc}", file=sys.stderr)
                return exits.ENVIRONMENT
    if not final_lines:
        final_lines = ["(interrupted: not run again; the best trial's record:)", "", f"`{best.record}`"]
    paths = write_report(report, title=f"Tuning {scenario.name}", run=run_, space=space, command=command_line(args),
                         tuned_settings=settings, baseline=_outcome_lines(baseline), final=final_lines,
                         figure_title=f"{scenario.name}: cost of each candidate over the budget")
    if not quiet:
        if result is not None:
            print(result.summary())
        if result is not None:
            paths.append(report_figure)
        print(f"wrote {output} and {', '.join(str(p) for p in paths)}")
    if run_.interrupted:
        print(f"mmgen tune: interrupted after {len(run_.trials)} of {args.budget} candidates; the best so far is in "
              f"{output}; continue with --resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    for line in space.at_bounds(best.point):
        print(f"mmgen tune: warning: {line}", file=sys.stderr)
    arrived = final.arrived if final is not None else best.record.get("status") == "arrived"
    if final is not None and final.status == "stalled" and not tuned.settings.detours:
        # a rest against a rod or an ellipse that no weight removes is what detours are for
        print(f"mmgen tune: the tuned setting still stalls; a robot at rest against a rod or an ellipse "
              f"goes round it with detours: set [run] detours = 2 in {output} (README, Detours)", file=sys.stderr)
    if arrived and final is not None and args.accel_limit is not None and not final.peak_control <= args.accel_limit:
        # the limit is part of what was asked: arriving above it is not done
        print(f"mmgen tune: the best setting found arrives but peaks at |u| = {final.peak_control:.4g} > "
              f"--accel-limit {args.accel_limit:g}; a larger --budget, or a scenario sampled and clipped at "
              f"the limit ([implementation], docs/implementation.md)", file=sys.stderr)
        arrived = False
    return exits.DONE if arrived else exits.NOT_CONVERGED


__all__ = ["add_arguments", "run", "read_scenario_file"]
