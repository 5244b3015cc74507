"""One weight setting for a campaign's whole family of layouts (``mmgen tune --campaign``).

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

    fleet = read_fleet("fleet.toml", train=40)      # CampaignError / TuningError on bad input
    done = tune_fleet(fleet, LocalEvaluator(), budget=40)
    done.rates, done.settings, done.tuned_campaign_text(Path("fleet-tuned.toml"))

This module prints nothing and exits nowhere: the command
(:mod:`mmgen.runtime.commands.tune_fleet`) does that with what it returns.
"""
from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

from mmgen.runtime.scenario.toml_format import toml_string
from mmgen.runtime.tuning.space import FAMILIES, SearchSpace, TuningError, parse_space
from mmgen.runtime.tuning.tune import FleetProblem, TuningRun, tune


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


@dataclass
class Fleet:
    """A campaign read for tuning: its runs in file order, the first ``train`` of them the training layouts."""

    spec: object
    source: Path
    runs: list
    train: list
    held: list
    shape: object
    space: SearchSpace

    @property
    def identity(self) -> dict:
        """What a resumed search's journal must have been started for (besides the problem itself)."""
        return {"campaign": self.spec.digest, "train": len(self.train)}


def read_fleet(source, train: int | None = None) -> Fleet:
    """The campaign file ``source`` split into ``train`` training layouts (default: half) and the held-out rest.

    Raises CampaignError (the file; its ``exit_status`` says whether it is wrong or unreadable) or
    TuningError (the split, the shapes, the [tuning] table), one line per problem.
    """
    from mmgen.runtime.campaign import read_campaign

    source = Path(source)
    spec = read_campaign(source)
    runs = spec.runs()
    train_count = train if train is not None else len(runs) // 2
    if len(runs) < 2 or train_count >= len(runs):
        raise TuningError([f"the campaign has {len(runs)} runs; --train {train_count} leaves none held out "
                           f"(give a campaign of more runs or a smaller --train)"])
    shapes = {r.shape for r in runs}
    if len(shapes) != 1:
        raise TuningError([f"the campaign's runs have {len(shapes)} shapes; tune one shape at a time"])
    shape = next(iter(shapes))
    space = campaign_space(spec, shape)
    return Fleet(spec, source, runs, runs[:train_count], runs[train_count:], shape, space)


@dataclass
class FleetTuning:
    """What :func:`tune_fleet` found: the search, and the success rates of the campaign's weights and the
    tuned setting on the training and the held-out layouts, one dict each (``run.interrupted``: Ctrl-C
    came during the search, then there are none, or during the rates, then those measured before it)."""

    fleet: Fleet
    run: TuningRun
    rates: list

    @property
    def settings(self) -> dict:
        return self.run.best_settings

    def note(self) -> str:
        fleet = self.fleet
        return (f"Tuned by mmgen tune --campaign {fleet.source} on its first {len(fleet.train)} runs: "
                + (", ".join(f"{k} {'=' if k == 'limit_floor' else 'x'} {v:.6g}" for k, v in self.settings.items())
                   or "no candidate did better than the campaign's own weights (candidate 0), kept as they are"))

    def tuned_campaign_text(self, output: Path) -> str:
        """TUNED.toml's text, for the file ``output`` (the base scenario's path is made relative to it)."""
        return tuned_campaign_text(self.fleet.spec, self.settings, self.fleet.source, output, self.note())

    def rate_lines(self) -> list[str]:
        """The rates as a Markdown table (one line when they were not measured)."""
        if not self.rates:
            return ["(interrupted: the success rates were not measured)"]
        lines = ["| setting | layouts | arrived | success rate | 95% Wilson interval | outcomes |",
                 "|---|---|---|---|---|---|"]
        for r in self.rates:
            lines.append(f"| {r['setting']} | {r['layouts']} | {r['arrived']}/{r['runs']} | "
                         f"{100 * r['arrived'] / r['runs']:.1f}% | {100 * r['low']:.1f}-{100 * r['high']:.1f}% | "
                         f"{', '.join(f'{k} {v}' for k, v in r['statuses'].items())} |")
        return lines

    def baseline_lines(self) -> list[str]:
        fleet = self.fleet
        train, held = fleet.train, fleet.held
        return [f"Campaign {fleet.spec.name!r} ({fleet.source}): {len(fleet.runs)} runs of shape {fleet.shape.name}; "
                f"training runs {train[0].run_id}..{train[-1].run_id}, held out {held[0].run_id}..{held[-1].run_id}."]

    def write_report(self, directory, command: str) -> list[Path]:
        """trials.csv, objective.png, report.md (:func:`.report.write_report`); ``command`` reproduces the search."""
        from mmgen.runtime.tuning.report import write_report

        name = self.fleet.spec.name
        return write_report(directory, title=f"Tuning campaign {name}", run=self.run, space=self.fleet.space,
                            command=command, tuned_settings=self.settings, baseline=self.baseline_lines(),
                            final=self.rate_lines(),
                            figure_title=f"{name}: fleet cost (failures + mean run cost / 3) per candidate")


def fleet_problem(fleet: Fleet, max_steps: int | None = None, accel_limit: float | None = None) -> FleetProblem:
    problem = FleetProblem(list(fleet.train), fleet.space, max_steps=max_steps)
    if accel_limit is not None:         # a run that peaks above it ranks like one closer than the reference
        problem.reference["accel_limit"] = float(accel_limit)
    return problem


def tune_fleet(fleet: Fleet, evaluator, budget: int, seed: int = 0, journal=None, popsize: int | None = None,
               on_trial=None, max_steps: int | None = None, elitist: bool = False,
               on_search_end=None, accel_limit: float | None = None) -> FleetTuning:
    """Search one setting for ``fleet``'s training layouts (:func:`.tune.tune`), then measure the rates.

    Ctrl-C during the search or the rates returns what was found so far
    (``run.interrupted``).  ``on_trial(trial)``: each trial as it
    is evaluated; ``on_search_end(run)``: the search is over and the rates
    (two settings times every layout) come next.  Raises JournalError for a
    journal of another search.
    """
    run = tune(fleet_problem(fleet, max_steps, accel_limit), evaluator, budget, seed, journal, popsize, on_trial,
               identity=fleet.identity, elitist=elitist)
    if on_search_end is not None:
        on_search_end(run)
    rates = []
    if run.best is not None and not run.interrupted:
        from mmgen.runtime.tuning.evaluate import evaluate_all

        settings = run.best_settings
        try:
            for label, chosen in (("campaign's weights", {}), ("tuned", settings)):
                for part, layouts, tag in (("training", fleet.train, "train"), ("held-out", fleet.held, "held")):
                    outcomes = evaluate_all(evaluator, layouts, chosen, f"{'given' if not chosen else 'tuned'}-{tag}")
                    rates.append({"setting": label, "layouts": part, **_rates(label, outcomes)})
        except KeyboardInterrupt:       # the rates measured so far are kept
            run.interrupted = True
    return FleetTuning(fleet, run, rates)
