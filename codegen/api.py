"""The Python entry points: generate a solver's files, or get it loaded."""
from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from .build import OutputError, acquire, compile_solver, library_name, solver_lock
from .emit import FILE_TEMPLATES, JACOBIAN_TEMPLATES, CodegenConfig, render
from .fileio import atomic_write_bytes
from .paths import OutputPathError, check_output
from .shape import Shape

__all__ = ["generate", "solver", "load_wrapper", "write_files", "GenerationReport", "OutputError",
           "OutputPathError", "check_output_folder"]


@dataclass
class GenerationReport:
    config: CodegenConfig
    directory: Path
    files: list                      # [(path, size in bytes, written: bool)]
    timings: dict = field(default_factory=dict)
    library: Path | None = None
    rebuilt: bool = False
    operations: int = 0


def default_output() -> Path:
    return Path.cwd() / "generated"


def changed_files(directory: Path, files: dict) -> list:
    """Names of ``files`` whose content differs from what ``directory`` holds."""
    changed = []
    for name, text in sorted(files.items()):
        try:
            same = (directory / name).read_bytes() == text.encode()
        except OSError:
            same = False
        if not same:
            changed.append(name)
    return changed


def make_folder(directory: Path) -> None:
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output folder {directory}: {exc.strerror or exc}") from None


def write_files(directory: Path, files: dict) -> list:
    """Write only files whose content changed (keeps timestamps and builds stable).

    Each file is replaced atomically (mmgen.fileio): a reader, a compiler or
    an interrupted run sees the old file or the new one, never a mix.
    """
    changed = set(changed_files(directory, files))
    if changed:
        make_folder(directory)
    written = []
    for name, text in sorted(files.items()):
        path = directory / name
        data = text.encode()
        if name in changed:
            try:
                atomic_write_bytes(path, data)
            except OSError as exc:
                raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        written.append((path, len(data), name in changed))
    return written


def solver_file_names(prefix: str) -> list[str]:
    """Every name the generator and the build write into a solver's folder."""
    library = library_name(prefix)
    return [target.format(prefix=prefix) for _, target in FILE_TEMPLATES + JACOBIAN_TEMPLATES] + [
        f"{prefix}_layout.json", library, f".{library}.hash", f".{prefix}.lock",
        f"__pycache__/{prefix}.cpython-{sys.version_info.major}{sys.version_info.minor}.pyc"]


def check_output_folder(output, prefix: str) -> None:
    """OutputPathError if ``output`` cannot hold the solver ``prefix`` (mmgen.paths: bad usage)."""
    check_output(output, folder=True, inside=[f"{prefix}/{name}" for name in solver_file_names(prefix)])


def generate(robots: int = 4, links: int = 3, ellipses: int = 7, rods: int = 7, *,
             backend: str = "casadi", controller: str = "exact", output=None,
             compile: bool = True, progress=None) -> GenerationReport:
    """Generate (and by default compile) the solver of one shape.

    Files go to ``output/<solver name>/`` (``output`` defaults to
    ``./generated``).  Returns a report with the paths, sizes and timings.
    Raises OutputPathError (a ValueError) before any work when ``output`` is
    unusable as given (mmgen.paths: a file, a path through a file, a name or
    a path too long), OutputError when writing fails (permission, a full or
    read-only file system: the machine).
    """
    config = CodegenConfig(Shape(robots, links, ellipses, rods), backend, controller)
    base = Path(output) if output is not None else default_output()
    directory = base / config.prefix
    check_output_folder(base, config.prefix)        # the path as given, before any work
    started = time.perf_counter()
    solver = render(config, progress=progress)
    timings = dict(solver.timings)
    t0 = time.perf_counter()
    sources = [name for name in solver.files if name.endswith(".c")]
    if compile and changed_files(directory, solver.files):
        # Writing and building under the folder's lock: a process building
        # the same solver never compiles a half-replaced set of sources.
        make_folder(directory)
        with acquire(solver_lock(directory, config.prefix), directory):
            files = write_files(directory, solver.files)
            timings["write"] = time.perf_counter() - t0
            build = _build(directory, config.prefix, sources, progress)
    else:
        # Unchanged sources (a warm cache, perhaps read-only) need no lock.
        files = write_files(directory, solver.files)
        timings["write"] = time.perf_counter() - t0
        build = _build(directory, config.prefix, sources, progress) if compile else None
    report = GenerationReport(config, directory, files, timings)
    report.operations = solver.operations
    if build is not None:
        report.library = build.library
        report.rebuilt = build.rebuilt
        timings["compile"] = build.seconds
        timings["compiler"] = build.compiler
    timings["total"] = time.perf_counter() - started
    return report


def _build(directory: Path, prefix: str, sources: list, progress):
    if progress:
        progress("compiling")
    return compile_solver(directory, prefix, sources=sources)


_WRAPPERS_LOCK = threading.Lock()


def load_wrapper(directory: Path, prefix: str):
    """Import the generated ctypes wrapper module from its folder."""
    path = Path(directory) / f"{prefix}.py"
    digest = hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:12]
    module_name = f"mmgen_generated_{prefix}_{digest}"
    with _WRAPPERS_LOCK:    # threads loading one solver get one module
        if module_name in sys.modules:
            return sys.modules[module_name]
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[module_name] = module
        return module


def solver(robots: int = 4, links: int = 3, ellipses: int = 7, rods: int = 7, *,
           backend: str = "casadi", controller: str = "exact", output=None, progress=None):
    """Generate and compile (or reuse) a solver and return it loaded.

    >>> import mmgen
    >>> from mmgen import sampling
    >>> s = mmgen.solver(robots=2, links=2, ellipses=1, rods=1)   # doctest: +SKIP
    >>> p, (x,) = sampling.random_problem(mmgen.Shape(2, 2, 1, 1), seed=0)
    >>> s.rhs(x, p).shape                                           # doctest: +SKIP
    (18,)

    The returned object is the generated wrapper's ``Solver`` (methods rhs,
    controls, lyapunov, gradient, terms, avoidance, evaluate), with
    ``.report`` holding the generation report.  One Solver may be shared by
    threads (each gets its own work array).  Raises ShapeError (a shape
    that cannot be built), CompilerError (no usable compiler), OutputPathError
    (an output path unusable as given) or OutputError (a folder that cannot
    be written).
    """
    report = generate(robots, links, ellipses, rods, backend=backend, controller=controller,
                      output=output, compile=True, progress=progress)
    module = load_wrapper(report.directory, report.config.prefix)
    loaded = module.Solver(str(report.library))
    loaded.report = report
    loaded.module = module
    return loaded
