"""Evaluators: run a batch of scenarios and report each one's outcome as it finishes.

An evaluator is called as ``evaluator(requests, report)`` and calls
``report(k, outcome)`` (a :class:`~mmgen.runtime.tuning.objective.RunOutcome`)
once for every request k, in any order.  A :class:`Request` is a layout (a
Scenario) and the tuned families' settings.  Outcomes are values of the
request alone (the C integrator is deterministic), so which evaluator ran
them, and with how many workers, changes nothing but the wall time.
"""
from __future__ import annotations

from dataclasses import dataclass

from .objective import RunOutcome, outcome_from_result
from .space import apply_settings


@dataclass(frozen=True)
class Request:
    """One run of a search: layout ``layout`` (index ``index`` in its problem) under ``settings``."""

    key: str                # unique within a search: trial and layout
    index: int
    layout: object          # a Scenario
    settings: tuple         # ((family, factor or limit_floor value), ...)

    def scenario(self):
        return apply_settings(layout_scenario(self.layout), dict(self.settings))


class Interrupted(KeyboardInterrupt):
    """Ctrl-C reached a run (simulate returns "interrupted" instead of raising)."""


def run_outcome(scenario, solver_output=None) -> RunOutcome:
    """Simulate ``scenario`` and return what the objective reads; a run that raises is an outcome too."""
    from mmgen.runtime.simulate import simulate

    try:
        result = simulate(scenario, solver_output=solver_output)
    except KeyboardInterrupt:
        raise
    except Exception as exc:                      # a failed run is data, the search goes on
        return RunOutcome.failure(f"{type(exc).__name__}: {exc}".splitlines()[0], scenario.shape.N,
                                  float(scenario.settings.end_time))
    if result.status == "interrupted":
        raise Interrupted()
    return outcome_from_result(result)


class LocalEvaluator:
    """One scenario after another in this process."""

    workers = 1

    def __init__(self, solver_output=None):
        self.solver_output = solver_output

    def __call__(self, requests, report):
        for k, request in enumerate(requests):
            report(k, run_outcome(request.scenario(), self.solver_output))

    def close(self):
        pass


class ProcessEvaluator:
    """Scenarios spread over ``workers`` local processes (each loads the compiled solver once)."""

    def __init__(self, workers: int, solver_output=None):
        from concurrent.futures import ProcessPoolExecutor

        self.workers = workers
        self.solver_output = solver_output
        self._pool = ProcessPoolExecutor(max_workers=workers)

    def __call__(self, requests, report):
        from concurrent.futures import as_completed

        futures = {self._pool.submit(_run_request, r, self.solver_output): k for k, r in enumerate(requests)}
        try:
            for future in as_completed(futures):
                report(futures[future], future.result())
        except BaseException:
            for future in futures:
                future.cancel()
            raise

    def close(self):
        self._pool.shutdown(wait=True, cancel_futures=True)


def _run_request(request, solver_output=None) -> RunOutcome:
    return run_outcome(request.scenario(), solver_output)


def evaluate_all(evaluator, layouts, settings: dict, prefix: str) -> list[RunOutcome]:
    """The outcomes of ``layouts`` under ``settings`` (run keys ``prefix-l0000`` ...), in layout order."""
    from dataclasses import replace

    from .objective import initial_errors

    scenarios = [layout_scenario(layout) for layout in layouts]
    requests = [Request(f"{prefix}-l{k:04d}", k, layout, tuple(sorted(settings.items())))
                for k, layout in enumerate(layouts)]
    outcomes: list = [None] * len(requests)

    def report(k, outcome):
        outcomes[k] = replace(outcome, end_time=float(scenarios[k].settings.end_time),
                              initial_error=initial_errors(scenarios[k]))

    evaluator(requests, report)
    return outcomes


# ------------------------------------------------------------ on the campaign engine

def layout_scenario(layout):
    """The Scenario of a layout: a Scenario itself, or a campaign run (its ``scenario()``)."""
    return layout if hasattr(layout, "parameters") else layout.scenario()


def run_spec(request):
    """The campaign run of ``request``: its layout's run with the tuned factors (``scales``) on top."""
    from dataclasses import replace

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
    """The objective's view of a campaign row (end time and initial distances are the problem's to fill)."""
    import math

    from mmgen.layout import AVOIDANCE_FAMILIES

    if row["status"] == "error" or row.get("arrival_time") is None:
        n = int(row.get("N") or 0)
        return RunOutcome.failure(str(row.get("message", "")), n)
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
    """A store that keeps nothing (the API's default: the journal has what the search needs)."""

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
        self.workers = 1 if client is None else max(1, len(client.scheduler_info().get("workers", {})))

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
        if self.client is None:
            from mmgen.runtime.campaign import run_one

            for spec in todo:           # run_campaign's in-process path, with our solver folder
                row = run_one(spec, self.solver_output)
                self.store.write([row])
                arrived([row])
        elif todo:
            run_campaign(todo, self.store, self.client, on_rows=arrived, solver_output=self.solver_output)

    def close(self):
        pass
