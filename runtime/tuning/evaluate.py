"""Who runs the candidates: the campaign engine (:mod:`mmgen.runtime.campaign`), here or on a cluster.

An evaluator is called as ``evaluator(requests, report)`` and calls
``report(k, outcome)`` (a :class:`~mmgen.runtime.tuning.objective.RunOutcome`)
once for every request k, in any order.  A :class:`Request` is a layout (a
Scenario, or a campaign's run) and the tuned families' settings; it becomes
a campaign run whose ``scales`` are the tuned factors, and its outcome is
read from that run's row.  Rows are values of the run alone (the C
integrator is deterministic), so which executor ran them, and with how many
workers, changes nothing but the wall time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .objective import RunOutcome, initial_errors
from .space import apply_settings


@dataclass(frozen=True)
class Request:
    """One run of a search: layout ``layout`` (index ``index`` in its problem) under ``settings``."""

    key: str                # the run id: unique within a search (trial and layout)
    index: int
    layout: object          # a Scenario, or a campaign RunSpec
    settings: tuple         # ((family, factor or limit_floor value), ...)

    def scenario(self):
        return apply_settings(layout_scenario(self.layout), dict(self.settings))


def layout_scenario(layout):
    """The Scenario of a layout: a Scenario itself, or a campaign run's ``scenario()``."""
    from mmgen.runtime.scenario import Scenario

    return layout if isinstance(layout, Scenario) else layout.scenario()


def run_spec(request):
    """The campaign run of ``request``: its layout's run with the tuned factors as ``scales`` on top."""
    from mmgen.runtime.campaign import RunSpec

    settings = dict(request.settings)
    scales = tuple((name, float(value)) for name, value in sorted(settings.items()) if name != "limit_floor")
    floor = (("limit_floor", float(settings["limit_floor"])),) if "limit_floor" in settings else ()
    if isinstance(request.layout, RunSpec):
        base = request.layout
        parameters = tuple((k, v) for k, v in base.parameters if not (floor and k == "limit_floor")) + floor
        return replace(base, run_id=request.key, scales=tuple(base.scales) + scales, parameters=parameters,
                       values=(), record="none")
    return RunSpec(run_id=request.key, base=request.layout, scales=scales, parameters=floor)


def outcome_from_row(row) -> RunOutcome:
    """The objective's view of a campaign row (the end time and initial distances are filled by the caller)."""
    from mmgen.layout import AVOIDANCE_FAMILIES

    if row["status"] == "error" or row.get("arrival_time") is None:
        return RunOutcome.failure(str(row.get("message") or ""), int(row.get("N") or 0))
    minima = {}
    for family in AVOIDANCE_FAMILIES:
        value = row.get(f"min_{family}")
        if value is not None and not math.isnan(value):
            minima[family] = float(value)
    return RunOutcome(status="arrived" if row["success"] else str(row["status"]), end_time=math.nan,
                      arrival_time=tuple(float(v) for v in row["arrival_time"]),
                      final_error=tuple(float(v) for v in row["final_error"]),
                      initial_error=(), minima=minima, message=str(row.get("message") or ""))


class _Sink:
    """A store that keeps nothing (the API's default: the journal holds what a search needs)."""

    def done(self) -> set:
        return set()

    def write(self, rows) -> int:
        return len(rows)


class CampaignEvaluator:
    """Requests as campaign runs: in this process (``client=None``) or on a Dask client's cluster.

    ``store``: a :class:`mmgen.runtime.campaign.Store` keeping every row
    (Parquet), or None.  Rows the store already holds (a search interrupted
    between a run and its trial's journal line) are read back, not rerun.
    """

    def __init__(self, client=None, store=None, solver_output=None):
        self.client = client
        self.store = store if store is not None else _Sink()
        self.solver_output = solver_output

    def __call__(self, requests, report):
        from mmgen.runtime.campaign import run_campaign

        runs = [run_spec(r) for r in requests]
        where = {spec.run_id: k for k, spec in enumerate(runs)}
        stored = self.store.done() & set(where)
        if stored:
            for row in self.store.rows():
                if row["run_id"] in stored:
                    report(where[row["run_id"]], outcome_from_row(row))

        def arrived(rows):
            for row in rows:
                if row["run_id"] in where:
                    report(where[row["run_id"]], outcome_from_row(row))

        todo = [spec for spec in runs if spec.run_id not in stored]
        if todo:
            run_campaign(todo, self.store, self.client, on_rows=arrived, solver_output=self.solver_output)


class LocalEvaluator(CampaignEvaluator):
    """The campaign engine's in-process executor: one run after the other."""

    def __init__(self, solver_output=None, store=None):
        super().__init__(None, store, solver_output)


def evaluate_all(evaluator, layouts, settings: dict, prefix: str) -> list[RunOutcome]:
    """The outcomes of ``layouts`` under ``settings`` (run ids ``prefix-l0000`` ...), in layout order."""
    scenarios = [layout_scenario(layout) for layout in layouts]
    requests = [Request(f"{prefix}-l{k:04d}", k, layout, tuple(sorted(settings.items())))
                for k, layout in enumerate(layouts)]
    outcomes: list = [None] * len(requests)

    def report(k, outcome):
        outcomes[k] = replace(outcome, end_time=float(scenarios[k].settings.end_time),
                              initial_error=initial_errors(scenarios[k]))

    evaluator(requests, report)
    return outcomes


def run_outcome(scenario, solver_output=None) -> RunOutcome:
    """The outcome of ``scenario`` as it is (its own weights), run in this process."""
    return evaluate_all(LocalEvaluator(solver_output), [scenario], {}, "given")[0]
