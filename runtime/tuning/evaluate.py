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
        return apply_settings(self.layout, dict(self.settings))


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
