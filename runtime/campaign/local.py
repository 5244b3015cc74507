"""One run, pure: ``run_one(spec) -> row``; and the in-process executor.

``run_one`` builds the run's scenario, integrates it and returns its row
(:mod:`.schema`).  It never raises for a run that goes wrong: an exception
becomes a row with status "error" and the message, so a campaign goes on.
Only an interrupt propagates (a run cut short by Ctrl-C is not a finished
run, so it must not become a row).

Each process builds or loads the compiled solver of a shape once
(:func:`mmgen.runtime.solvers.load_solver`: its thread lock and the solver
folder's file lock keep threads of one worker and workers sharing a cache
folder from building the same shape at the same time).
"""
from __future__ import annotations

import os
import socket
import time
from pathlib import Path

from mmgen.runtime.campaign.schema import error_row, row_from_result


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by an interrupt: not a finished run, no row."""


def run_one(spec, solver_output=None) -> dict:
    """The results row of ``spec`` (a RunSpec); see the module docstring."""
    started = time.perf_counter()
    worker = worker_name()
    try:
        from mmgen.runtime.scenario.checks import solver_feasible, validate
        from mmgen.runtime.run.simulate import simulate
        from mmgen.runtime.solvers import load_solver

        # the solver first: a random base's draw is checked with it (loaded once per process)
        solver = load_solver(spec.shape, solver_output)
        building = time.perf_counter()
        scenario = spec.scenario(solver)
        # a changed base is checked again: by the solver, and by the model in Python only for the
        # words of a refusal (validate's verdict either way)
        if spec.changes_base and not solver_feasible(scenario, solver):
            problems = validate(scenario)
            if problems:
                return error_row(spec, "invalid scenario: " + "; ".join(problems), time.perf_counter() - started,
                                 worker)
        built = time.perf_counter() - building
        # a row reads the run's account, never its dense output or the robots' clearances: keep them
        # only for a saved result (an N = 16 run that stalls to its end time keeps gigabytes of dense
        # output, and the clearances cost more than a small run)
        saved = spec.record != "none"
        result = simulate(scenario, solver=solver, keep_dense=saved, robot_clearance=saved,
                          **spec.simulate_options)
        if result.status == "interrupted":
            raise RunInterrupted(spec.run_id)
        row = row_from_result(spec, result, time.perf_counter() - started, worker, built)
        if spec.record == "all" or (spec.record == "failures" and not row["success"]):
            row["_result"] = _npz_bytes(result)
        return row
    except KeyboardInterrupt:
        raise
    except Exception as exc:                    # noqa: BLE001 - every failure of a run is a row
        text = str(exc).strip().splitlines()
        message = f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")
        if len(text) > 1:
            message += f" (+{len(text) - 1} more lines)"
        return error_row(spec, message, time.perf_counter() - started, worker)


def run_batch(specs, solver_output=None) -> list:
    """Rows of several runs in one task: per-task overhead is paid once per batch."""
    return [run_one(spec, solver_output) for spec in specs]


def _npz_bytes(result) -> bytes:
    """The whole result as .npz bytes (SimulationResult.save_npz), to travel back from a worker."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        path = result.save_npz(Path(folder) / "run.npz")
        return path.read_bytes()


def run_here(todo, on_rows, solver_output=None) -> None:
    """The in-process executor: runs one after the other, each row handed to ``on_rows`` at once."""
    for spec in todo:
        on_rows([run_one(spec, solver_output)])


__all__ = ["run_one", "run_batch", "run_here", "RunInterrupted", "worker_name"]
