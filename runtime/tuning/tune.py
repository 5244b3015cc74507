"""Tuning problems: one scenario, or one weight setting for a fleet of layouts, searched by :mod:`.study`.

A problem turns a candidate (coordinates in the space's cube, or None: the
given setting) into the scenarios to run and their outcomes into one cost and a record.  Every
candidate's scenarios go into one batch per generation, so the evaluator
can spread a whole generation (times the fleet's layouts) over its workers.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace

import numpy as np

from mmgen.runtime.tuning.evaluate import Request, layout_scenario
from mmgen.runtime.tuning.objective import (DEFAULT_CLEARANCE, OBSTACLE_FAMILIES, RunOutcome, fleet_cost, initial_errors, run_cost,
                        run_tier)
from mmgen.runtime.tuning.space import SearchSpace
from mmgen.runtime.tuning.study import Journal, StudySettings, Trial, best_trial, search


def scenario_digest(scenarios) -> str:
    """A digest of the scenarios' exact TOML text (a resumed search must tune the same problem)."""
    from mmgen.runtime.scenario.toml_format import scenario_to_toml

    digest = hashlib.sha256()
    for scenario in scenarios:
        digest.update(scenario_to_toml(scenario).encode())
    return digest.hexdigest()[:16]


class _Problem:
    """What both problems share: the layouts, the space, the runs of one candidate.

    ``max_steps``: the step cap of every run of the search (step attempts,
    accepted and rejected; None: the layouts' own max_steps).  A run that uses
    it up ends with status "step limit", tier 2 like any run that does not
    arrive; the cap is deterministic (a count, not a wall time), so a search
    capped this way is still the same search whatever the workers.
    """

    def requests(self, number: int, x) -> list[Request]:
        settings = tuple(sorted(self.space.settings(x).items()))
        return [Request(f"t{number:06d}-l{k:04d}", k, layout, settings, self.max_steps)
                for k, layout in enumerate(self.layouts)]

    def scenarios(self, x) -> list:
        return [r.scenario() for r in self.requests(0, x)]

    def layout_scenarios(self) -> list:
        if not hasattr(self, "_scenarios"):
            self._scenarios = [layout_scenario(layout) for layout in self.layouts]
        return self._scenarios

    def complete(self, k: int, outcome: RunOutcome) -> RunOutcome:
        """``outcome`` of layout k with its end time and robots' initial distances (a campaign row lacks them)."""
        if not hasattr(self, "_initial"):
            self._initial = [initial_errors(s) for s in self.layout_scenarios()]
        scenario = self.layout_scenarios()[k]
        return replace(outcome, initial_error=self._initial[k], end_time=float(scenario.settings.end_time))


@dataclass
class ScenarioProblem(_Problem):
    """Tune one scenario: every robot arrives, clearances no smaller than the reference, soonest."""

    scenario: object
    space: SearchSpace
    reference: dict
    max_steps: int | None = None

    @property
    def layouts(self) -> list:
        return [self.scenario]

    def score(self, x, outcomes: list[RunOutcome]) -> tuple[float, dict]:
        outcome = outcomes[0]
        return run_cost(outcome, self.reference), {
            "settings": self.space.settings(x), "tier": run_tier(outcome, self.reference),
            "status": outcome.status, "arrival": _json(outcome.arrival),
            "minima": {f: _json(outcome.minima[f]) for f in OBSTACLE_FAMILIES if f in outcome.minima},
            "message": outcome.message[:300]}


@dataclass
class FleetProblem(_Problem):
    """Tune one setting for many layouts: most arrivals over the training layouts, then the mean cost."""

    layouts: list
    space: SearchSpace
    reference: dict = field(default_factory=lambda: {f: DEFAULT_CLEARANCE for f in OBSTACLE_FAMILIES})
    max_steps: int | None = None

    def score(self, x, outcomes: list[RunOutcome]) -> tuple[float, dict]:
        arrived = sum(o.arrived for o in outcomes)
        statuses: dict = {}
        for o in outcomes:
            statuses[o.status] = statuses.get(o.status, 0) + 1
        return fleet_cost(outcomes, self.reference), {
            "settings": self.space.settings(x), "arrived": arrived, "runs": len(outcomes),
            "statuses": dict(sorted(statuses.items())), "tier": 0 if arrived == len(outcomes) else 2}


def _json(value):
    value = float(value)
    return value if math.isfinite(value) else None


def batch_evaluate(problem, evaluator):
    """The study's ``evaluate(xs, report)`` on ``evaluator``: one batch of every candidate's runs."""

    def evaluate(xs, report, numbers):
        requests, owner = [], []
        for j, (x, number) in enumerate(zip(xs, numbers)):
            for request in problem.requests(number, x):
                requests.append(request)
                owner.append(j)
        counts = [owner.count(j) for j in range(len(xs))]
        slots: list[dict] = [dict() for _ in xs]

        def done(k, outcome):
            j = owner[k]
            slots[j][requests[k].index] = problem.complete(requests[k].index, outcome)
            if len(slots[j]) == counts[j]:
                cost, record = problem.score(xs[j], [slots[j][i] for i in sorted(slots[j])])
                report(j, cost, record)

        evaluator(requests, done)

    return evaluate


@dataclass
class TuningRun:
    """What a search returns: every trial, the best, and the problem it solved."""

    problem: object
    trials: list[Trial]
    settings: StudySettings
    budget: int
    interrupted: bool = False

    @property
    def best(self) -> Trial | None:
        return best_trial(self.trials)

    @property
    def best_settings(self) -> dict:
        """The best trial's setting (family -> factor, limit_floor value); {} when it is the given one."""
        best = self.best
        return self.problem.space.settings(best.point) if best else {}

    def best_scenarios(self) -> list:
        best = self.best
        return self.problem.scenarios(best.point) if best else list(self.problem.layouts)


def tune(problem, evaluator, budget: int, seed: int = 0, journal=None, popsize: int | None = None,
         on_trial=None, identity: dict | None = None, stop_below: float | None = None,
         elitist: bool = False) -> TuningRun:
    """Search ``problem`` with ``budget`` candidate evaluations; Ctrl-C returns what was found so far.

    Candidate 0 is the given setting (the layouts' own weights), so the best
    is never worse than them.  ``stop_below``: end after the first round with
    a cost below it (e.g. 2: a setting that arrives).  ``elitist``: cma's
    CMA_elitist (off by default: see the README's tuning section for what it
    measured).
    """
    space = problem.space
    scenarios = problem.layout_scenarios()
    start = [float(np.mean(v)) for v in zip(*[space.start(s) for s in scenarios])]
    settings = StudySettings(seed=int(seed), dimension=len(space), x0=tuple(start), popsize=popsize,
                             elitist=bool(elitist))
    identity = {"space": space.identity(), "problem": type(problem).__name__,
                "layouts": scenario_digest(scenarios), "max_steps": problem.max_steps,
                "reference": {k: _json(v) for k, v in sorted(problem.reference.items())}, **(identity or {})}
    trials: list[Trial] = []

    def collect(trial):
        trials.append(trial)
        if on_trial:
            on_trial(trial)

    journal = Journal(journal) if journal is not None and not isinstance(journal, Journal) else journal
    try:
        search(settings, batch_evaluate(problem, evaluator), budget, journal, identity, collect, stop_below)
        interrupted = False
    except KeyboardInterrupt:
        interrupted = True
    trials.sort(key=lambda t: t.number)
    return TuningRun(problem, trials, settings, budget, interrupted)
