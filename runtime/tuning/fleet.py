"""``mmgen tune --campaign``: one weight setting for a campaign's whole family of layouts.

The campaign's runs (:mod:`mmgen.runtime.campaign`) are split in file order:
the first ``--train`` are the training layouts (default: half), the rest
are held out.  The search maximizes the arrivals over the training layouts
(:func:`mmgen.runtime.tuning.objective.fleet_cost`); afterwards the
campaign's own weights and the tuned setting both run on every layout, and
the report gives each success rate with its 95% Wilson interval, training
and held-out apart: the held-out rate is the one to quote ("with these
weights the scheme brings every robot home in X% of random scenarios of
this kind").  Families the campaign itself varies are not searched; a
``[tuning]`` table in the campaign file fixes or bounds the others, as in a
scenario file.

TUNED.toml is the campaign file with the tuned setting as one-value
``[vary.scale]`` factors (``[vary] limit_floor``), so that
``mmgen campaign TUNED.toml`` reruns the family with it.
"""
from __future__ import annotations

import os
import sys
import tomllib
from pathlib import Path

from mmgen import exits

from mmgen.runtime.scenario.toml_format import toml_string
from mmgen.runtime.tuning.space import FAMILIES, SearchSpace, TuningError, parse_space


def toml_text(data: dict) -> str:
    """TOML for a campaign's table of tables (nested tables inline, which TOML reads the same)."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v) if isinstance(v, int) or v != int(v) or abs(v) > 1e15 else repr(float(v))
        if isinstance(v, str):
            return toml_string(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{key(k)} = {value(x)}" for k, x in v.items()) + " }"
        raise TypeError(f"cannot write {type(v).__name__} as TOML")

    def key(k):
        return k if k.replace("_", "").replace("-", "").isalnum() else toml_string(k)

    lines = [f"{key(k)} = {value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for name, table in data.items():
        if isinstance(table, dict):
            lines += ["", f"[{key(name)}]"] + [f"{key(k)} = {value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def tuned_campaign_text(spec, settings: dict, source: Path, output: Path, note: str) -> str:
    data = tomllib.loads(spec.text)
    data.pop("tuning", None)        # its families are now one-value factors of [vary.scale]
    base = data.get("base", {})
    if isinstance(base.get("scenario"), str):       # keep the base scenario file found from the new place
        where = (source.parent / base["scenario"]).resolve()
        base["scenario"] = os.path.relpath(where, output.resolve().parent)
    vary = data.setdefault("vary", {})
    scale = vary.setdefault("scale", {})
    for name, factor in settings.items():
        if name == "limit_floor":
            vary["limit_floor"] = [float(factor)]
        else:
            scale[name] = [float(factor)]
    header = "".join(f"# {line}\n" for line in note.splitlines())
    return header + toml_text(data)


def campaign_space(spec, shape) -> SearchSpace:
    """The campaign's ``[tuning]`` table read as a scenario's (:func:`.space.parse_space`), without the
    families the campaign varies itself (kept as each run has them; naming one in [tuning] is an error).

    Raises TuningError, one line per problem.
    """
    varied = {a.key for a in spec.axes if a.kind in ("parameter", "scale")}
    table = spec.tuning if spec.tuning is not None else {}
    problems = [f"[tuning] {name}: the campaign varies {name} in [vary]; it cannot be tuned too (remove it "
                f"from [tuning] or from [vary])" for name in table if name in varied]
    kept = {name: value for name, value in table.items() if name not in varied}
    kept.update({name: "fixed" for name in FAMILIES if name in varied})
    space = None
    try:
        space = parse_space(kept, shape)
    except TuningError as exc:
        problems += [p.replace("every family is fixed", "every family is fixed or varied by the campaign")
                     for p in exc.problems]
    if problems:
        raise TuningError(problems)
    return space


def _rates(label, outcomes) -> dict:
    from mmgen.runtime.campaign.report import wilson

    arrived = sum(o.arrived for o in outcomes)
    statuses: dict = {}
    for o in outcomes:
        statuses[o.status] = statuses.get(o.status, 0) + 1
    low, high = wilson(arrived, len(outcomes))
    return {"label": label, "arrived": arrived, "runs": len(outcomes), "low": low, "high": high,
            "statuses": dict(sorted(statuses.items()))}


def run_fleet(args, source: Path, output: Path, report: Path, journal: Path) -> int:
    from mmgen.runtime.campaign import CampaignError, Store, read_campaign
    from mmgen.fileio import atomic_write_text

    from mmgen.runtime.solvers import load_solver

    from mmgen.runtime.tuning.evaluate import evaluate_all
    from mmgen.runtime.commands.tune import EXIT_INTERRUPTED, _Printer, _command, _fail, open_evaluator, prepare_report, step_cap
    from mmgen.runtime.tuning.report import write_report
    from mmgen.runtime.tuning.study import JournalError
    from mmgen.runtime.tuning.tune import FleetProblem, tune

    try:
        spec = read_campaign(source)
    except CampaignError as exc:
        return _fail(exc.problems, str(source), exc.exit_status)
    runs = spec.runs()
    train_count = args.train if args.train is not None else len(runs) // 2
    if len(runs) < 2 or train_count >= len(runs):
        return _fail([f"the campaign has {len(runs)} runs; --train {train_count} leaves none held out "
                      f"(give a campaign of more runs or a smaller --train)"], str(source))
    train, held = runs[:train_count], runs[train_count:]
    shapes = {r.shape for r in runs}
    if len(shapes) != 1:
        return _fail([f"the campaign's runs have {len(shapes)} shapes; tune one shape at a time"], str(source))
    try:
        space = campaign_space(spec, next(iter(shapes)))
    except TuningError as exc:
        return _fail(exc.problems, str(source))
    failed = prepare_report(report, args)
    if failed is not None:
        return failed
    load_solver(next(iter(shapes)), args.solver_dir)        # built here once, workers only load it
    problem = FleetProblem(list(train), space, max_steps=step_cap(args))
    if not args.quiet:
        print(f"tuning campaign {spec.name}: {len(train)} training and {len(held)} held-out layouts, "
              f"{len(space)} families, budget {args.budget} candidates ({args.budget * len(train)} runs), "
              f"seed {args.seed}", file=sys.stderr)
    printer = _Printer(args.quiet, args.budget)
    with open_evaluator(args, Store(report)) as evaluator:
        if evaluator is None:
            return exits.ENVIRONMENT
        try:
            run = tune(problem, evaluator, args.budget, args.seed, journal, args.popsize, printer,
                       identity={"campaign": spec.digest, "train": len(train)}, elitist=args.elitist)
        except JournalError as exc:
            return _fail([str(exc)])
        printer.flush()
        best = run.best
        if best is None:
            print("mmgen tune: interrupted before any candidate was evaluated; nothing written", file=sys.stderr)
            return EXIT_INTERRUPTED
        settings = run.best_settings
        rates = []
        if not run.interrupted:
            try:
                for label, chosen in (("campaign's weights", {}), ("tuned", settings)):
                    for part, layouts, tag in (("training", train, "train"), ("held-out", held, "held")):
                        outcomes = evaluate_all(evaluator, layouts, chosen,
                                                f"{'given' if not chosen else 'tuned'}-{tag}")
                        rates.append({"setting": label, "layouts": part, **_rates(label, outcomes)})
            except KeyboardInterrupt:
                run.interrupted = True
    note = (f"Tuned by mmgen tune --campaign {source} on its first {len(train)} runs: "
            + (", ".join(f"{k} {'=' if k == 'limit_floor' else 'x'} {v:.6g}" for k, v in settings.items())
               or "no candidate did better than the campaign's own weights (candidate 0), kept as they are"))
    try:
        atomic_write_text(output, tuned_campaign_text(spec, settings, source, output, note))
    except OSError as exc:
        print(f"mmgen tune: error: cannot write {output}: {exc.strerror}", file=sys.stderr)
        return exits.ENVIRONMENT
    final = ["| setting | layouts | arrived | success rate | 95% Wilson interval | outcomes |", "|---|---|---|---|---|---|"]
    for r in rates:
        final.append(f"| {r['setting']} | {r['layouts']} | {r['arrived']}/{r['runs']} | "
                     f"{100 * r['arrived'] / r['runs']:.1f}% | {100 * r['low']:.1f}-{100 * r['high']:.1f}% | "
                     f"{', '.join(f'{k} {v}' for k, v in r['statuses'].items())} |")
    if not rates:
        final = ["(interrupted: the success rates were not measured)"]
    baseline = [f"Campaign {spec.name!r} ({source}): {len(runs)} runs of shape {next(iter(shapes)).name}; "
                f"training runs {train[0].run_id}..{train[-1].run_id}, held out {held[0].run_id}..{held[-1].run_id}."]
    paths = write_report(report, title=f"Tuning campaign {spec.name}", run=run, space=space, command=_command(args),
                         tuned_settings=settings, baseline=baseline, final=final,
                         figure_title=f"{spec.name}: fleet cost (failures + mean run cost / 3) per candidate")
    if not args.quiet:
        print("\n".join(final))
        print(f"wrote {output} (mmgen campaign {output} --output DIR reruns the family with it) and "
              f"{', '.join(str(p) for p in paths)}")
    if run.interrupted:
        print(f"mmgen tune: interrupted after {len(run.trials)} of {args.budget} candidates; the best so far is in "
              f"{output}; continue with --resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    return exits.DONE
