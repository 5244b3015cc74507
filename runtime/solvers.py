"""The one place the runtime gets a compiled solver.

``load_solver(shape)`` generates and compiles the shape's solver into the
cache folder once and loads it once per process: threads asking at once
(Dask workers, optuna's n_jobs) wait on that solver's thread lock, and
processes building into one folder wait on its file lock, which
:func:`mmgen.solver` takes (codegen/build.py: one build per solver and
folder, a warm cache loaded without a lock or a compiler).  The loaded
Solver is safe to share between threads (per-thread work arrays).
"""
from __future__ import annotations

import os
import threading
from pathlib import Path

from mmgen.shape import Shape

_SOLVERS: dict = {}
_LOCKS: dict = {}
_LOCKS_LOCK = threading.Lock()


def default_solver_dir() -> Path:
    """Where compiled solvers are cached: $MMGEN_CACHE_DIR, else the user's cache folder."""
    if os.environ.get("MMGEN_CACHE_DIR"):
        return Path(os.environ["MMGEN_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mmgen" / "solvers"


def solver_dir_option(solver_output=None) -> str:
    """How the user named the solver folder, for messages: the option, the variable or the default."""
    if solver_output is not None:
        return "--solver-dir"
    return "$MMGEN_CACHE_DIR" if os.environ.get("MMGEN_CACHE_DIR") else "the solver cache"


def solver_dir_problem(shapes, solver_output=None) -> str | None:
    """The line saying why the solver folder cannot hold the solvers of ``shapes``, or None.

    The generator's own rule (mmgen.paths, as :func:`mmgen.generate` applies it
    before any work), applied here before a command starts working: a file
    given as the folder, a path through a file, a name or a path too long.
    Bad usage (exit 2); a folder that cannot be written shows when building.
    """
    from mmgen.api import check_output_folder
    from mmgen.emit import CodegenConfig
    from mmgen.paths import OutputPathError

    directory = Path(solver_output) if solver_output is not None else default_solver_dir()
    for shape in shapes:
        try:
            check_output_folder(directory, CodegenConfig(shape).prefix)
        except OutputPathError as exc:
            return exc.line(solver_dir_option(solver_output))
    return None


def load_solver(shape: Shape, solver_output=None):
    """The compiled solver of ``shape`` in ``solver_output`` (default :func:`default_solver_dir`)."""
    import mmgen

    directory = Path(solver_output) if solver_output is not None else default_solver_dir()
    key = (shape.as_tuple(), str(directory.resolve()))
    with _LOCKS_LOCK:
        lock = _LOCKS.setdefault(key, threading.Lock())
    with lock:
        if key not in _SOLVERS:
            _SOLVERS[key] = mmgen.solver(*shape.as_tuple(), output=directory)
        return _SOLVERS[key]


__all__ = ["load_solver", "default_solver_dir", "solver_dir_problem", "solver_dir_option"]
