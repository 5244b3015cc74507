"""``mmgen tune --campaign``: the command around :func:`mmgen.runtime.tuning.fleet.tune_fleet`.

It reads the campaign (:func:`~mmgen.runtime.tuning.fleet.read_fleet`),
prints the header and one line per round, writes TUNED.toml and the report,
prints the success rates, and turns what went wrong into the one-line
messages and exit statuses of :mod:`.tune`.
"""
from __future__ import annotations

import sys
from pathlib import Path

from mmgen import exits

from mmgen.runtime.commands.tune_shared import (EXIT_INTERRUPTED, Printer, build_solver, command_line, fail,
                                                open_evaluator, path_problems, prepare_report, step_cap)


def run_fleet(args, source: Path, output: Path, report: Path, journal: Path) -> int:
    from mmgen.runtime.campaign import CampaignError, Store
    from mmgen.runtime.commands.common import write_output
    from mmgen.runtime.tuning.fleet import read_fleet, tune_fleet
    from mmgen.runtime.tuning.space import TuningError
    from mmgen.runtime.tuning.study import JournalError

    try:
        fleet = read_fleet(source, args.train)
    except (CampaignError, TuningError) as exc:
        return fail(exc.problems, str(source), getattr(exc, "exit_status", exits.USAGE))
    failed = path_problems(args, fleet.shape, output, report) or prepare_report(report, args) \
        or build_solver(fleet.shape, args)              # built here once, workers only load it
    if failed is not None:
        return failed
    train, held = fleet.train, fleet.held
    if not args.quiet:
        print(f"tuning campaign {fleet.spec.name}: {len(train)} training and {len(held)} held-out layouts, "
              f"{len(fleet.space)} families, budget {args.budget} candidates ({args.budget * len(train)} runs), "
              f"seed {args.seed}", file=sys.stderr)
    printer = Printer(args.quiet, args.budget)
    with open_evaluator(args, Store(report)) as evaluator:
        if evaluator is None:
            return exits.ENVIRONMENT
        try:
            done = tune_fleet(fleet, evaluator, args.budget, args.seed, journal, args.popsize, printer,
                              max_steps=step_cap(args), elitist=args.elitist, accel_limit=args.accel_limit,
                              on_search_end=lambda run: printer.flush())
        except JournalError as exc:
            return fail([str(exc)])
        if done.run.best is None:
            print("mmgen tune: interrupted before any candidate was evaluated; nothing written", file=sys.stderr)
            return EXIT_INTERRUPTED
    failed = write_output("tune", output, done.tuned_campaign_text(output))
    if failed is not None:
        return failed
    final = done.rate_lines()
    paths = done.write_report(report, command_line(args))
    if not args.quiet:
        print("\n".join(final))
        print(f"wrote {output} (mmgen campaign {output} --output DIR reruns the family with it) and "
              f"{', '.join(str(p) for p in paths)}")
    for line in fleet.space.at_bounds(done.run.best.point):
        print(f"mmgen tune: warning: {line}", file=sys.stderr)
    if done.run.interrupted:
        print(f"mmgen tune: interrupted after {len(done.run.trials)} of {args.budget} candidates; the best so far "
              f"is in {output}; continue with --resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    return exits.DONE
