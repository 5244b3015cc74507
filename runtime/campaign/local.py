"""One run, pure: ``run_one(spec) -> row``; and the in-process executor.

``run_one`` builds the run's scenario, integrates it and returns its row
(:mod:`.schema`).  It never raises for a run that goes wrong: an exception
becomes a row with status "error" and the message, so a campaign goes on.
Only an interrupt propagates (a run cut short by Ctrl-C is not a finished
run, so it must not become a row).

Each process builds or loads the compiled solver of a shape once
(``mmgen.runtime.run.simulate.load_solver`` keeps it), behind a lock so that
threads of one worker and workers sharing a cache folder do not build the
same shape at the same time.
"""
from __future__ import annotations

import os
import socket
import threading
import time
from pathlib import Path

from mmgen.runtime.campaign.schema import error_row, row_from_result

_BUILD_LOCK = threading.Lock()
_READY: set = set()


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def ensure_solver(shape, solver_output=None):
    """Build or load the solver of ``shape`` once in this process (and once per cache folder at a time)."""
    from filelock import FileLock

    from mmgen.runtime.run.simulate import default_solver_dir, load_solver

    directory = Path(solver_output) if solver_output is not None else default_solver_dir()
    key = (shape.as_tuple(), str(directory))
    if key in _READY:
        return load_solver(shape, solver_output)
    with _BUILD_LOCK:
        if key not in _READY:
            directory.mkdir(parents=True, exist_ok=True)
            with FileLock(str(directory / f".{shape.name}.campaign.lock")):
                load_solver(shape, solver_output)
            _READY.add(key)
    return load_solver(shape, solver_output)


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by an interrupt: not a finished run, no row."""


def run_one(spec, solver_output=None) -> dict:
    """The results row of ``spec`` (a RunSpec); see the module docstring."""
    started = time.perf_counter()
    worker = worker_name()
    try:
        from mmgen.runtime.scenario.checks import validate
        from mmgen.runtime.run.simulate import simulate

        scenario = spec.scenario()
        if spec.changes_base:
            problems = validate(scenario)
            if problems:
                return error_row(spec, "invalid scenario: " + "; ".join(problems), time.perf_counter() - started,
                                 worker)
        built = time.perf_counter() - started
        ensure_solver(scenario.shape, solver_output)
        # a row reads the run's account, never its dense output: keep that only for a saved result
        # (an N = 16 run that stalls to its end time keeps gigabytes of it)
        result = simulate(scenario, solver_output=solver_output, keep_dense=spec.record != "none",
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


__all__ = ["run_one", "run_batch", "run_here", "ensure_solver", "RunInterrupted", "worker_name"]
