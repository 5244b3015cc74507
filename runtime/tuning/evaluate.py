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

from mmgen.runtime.tuning.objective import RunOutcome, initial_errors
from mmgen.runtime.tuning.space import apply_settings


@dataclass(frozen=True)
class Request:
    """One run of a search: layout ``layout`` (index ``index`` in its problem) under ``settings``."""

    key: str                # the run id: unique within a search (trial and layout)
    index: int
    layout: object          # a Scenario, or a campaign RunSpec
    settings: tuple         # ((family, factor or limit_floor value), ...)
    max_steps: int | None = None    # the search's step cap (None: the layout's own max_steps)

    def scenario(self):
        return apply_settings(layout_scenario(self.layout), dict(self.settings))

    def step_cap(self) -> int | None:
        """The cap this run runs under: the smaller of the search's and the layout's own max_steps."""
        if self.max_steps is None:
            return None
        own = _own_max_steps(self.layout)
        return min(int(self.max_steps), own) if own and own > 0 else int(self.max_steps)


def _own_max_steps(layout) -> int:
    """A layout's max_steps without building its scenario (a campaign run's [run] setting, else its base's)."""
    from mmgen.runtime.scenario import RunSettings, Scenario

    if isinstance(layout, Scenario):
        return layout.settings.max_steps
    settings = dict(layout.settings)
    if "max_steps" in settings:
        return int(settings["max_steps"])
    return layout.base.settings.max_steps if isinstance(layout.base, Scenario) else RunSettings().max_steps


def layout_scenario(layout):
    """The Scenario of a layout: a Scenario itself, or a campaign run's ``scenario()``."""
    from mmgen.runtime.scenario import Scenario

    return layout if isinstance(layout, Scenario) else layout.scenario()


def run_spec(request):
    """The campaign run of ``request``: its layout's run with the tuned factors as ``scales`` on top
    (and the step cap as its ``max_steps`` setting)."""
    from mmgen.runtime.campaign import RunSpec

    settings = dict(request.settings)
    scales = tuple((name, float(value)) for name, value in sorted(settings.items()) if name != "limit_floor")
    floor = (("limit_floor", float(settings["limit_floor"])),) if "limit_floor" in settings else ()
    cap = request.step_cap()
    if isinstance(request.layout, RunSpec):
        base = request.layout
        parameters = tuple((k, v) for k, v in base.parameters if not (floor and k == "limit_floor")) + floor
        run_settings = base.settings if cap is None else tuple(sorted(
            {**dict(base.settings), "max_steps": cap}.items()))
        return replace(base, run_id=request.key, scales=tuple(base.scales) + scales, parameters=parameters,
                       settings=run_settings, values=(), record="none")
    return RunSpec(run_id=request.key, base=request.layout, scales=scales, parameters=floor,
                   settings=() if cap is None else (("max_steps", cap),))


STEP_LIMIT = "step limit"


def outcome_from_row(row, step_cap: int | None = None) -> RunOutcome:
    """The objective's view of a campaign row (the end time and initial distances are filled by the caller).

    ``step_cap``: the run's max_steps; a run that gave up after that many step
    attempts (accepted + rejected, the integrator's own count) has status
    "step limit" (the row says "step collapse", which also means a step size
    below min_step).
    """
    from mmgen.layout import AVOIDANCE_FAMILIES

    if row["status"] == "error" or row.get("arrival_time") is None:
        return RunOutcome.failure(str(row.get("message") or ""), int(row.get("N") or 0))
    minima = {}
    for family in AVOIDANCE_FAMILIES:
        value = row.get(f"min_{family}")
        if value is not None and not math.isnan(value):
            minima[family] = float(value)
    status = "arrived" if row["success"] else str(row["status"])
    attempts = (row.get("steps") or 0) + (row.get("rejections") or 0)
    if step_cap is not None and status == "step collapse" and attempts >= step_cap:
        status = STEP_LIMIT
    return RunOutcome(status=status, end_time=math.nan,
                      arrival_time=tuple(float(v) for v in row["arrival_time"]),
                      final_error=tuple(float(v) for v in row["final_error"]),
                      initial_error=(), minima=minima, message=str(row.get("message") or ""),
                      peak_control=max((float(v) for v in row.get("peak_control") or [] if v is not None),
                                       default=math.nan))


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
        caps = [r.step_cap() for r in requests]
        stored = self.store.done() & set(where)
        if stored:
            for row in self.store.rows():
                if row["run_id"] in stored:
                    k = where[row["run_id"]]
                    report(k, outcome_from_row(row, caps[k]))

        def arrived(rows):
            for row in rows:
                if row["run_id"] in where:
                    k = where[row["run_id"]]
                    report(k, outcome_from_row(row, caps[k]))

        todo = [spec for spec in runs if spec.run_id not in stored]
        if todo:
            run_campaign(todo, self.store, self.client, on_rows=arrived, solver_output=self.solver_output)


class LocalEvaluator(CampaignEvaluator):
    """The campaign engine's in-process executor: one run after the other."""

    def __init__(self, solver_output=None, store=None):
        super().__init__(None, store, solver_output)


def evaluate_all(evaluator, layouts, settings: dict, prefix: str, max_steps: int | None = None
                 ) -> list[RunOutcome]:
    """The outcomes of ``layouts`` under ``settings`` (run ids ``prefix-l0000`` ...), in layout order."""
    scenarios = [layout_scenario(layout) for layout in layouts]
    requests = [Request(f"{prefix}-l{k:04d}", k, layout, tuple(sorted(settings.items())), max_steps)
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
