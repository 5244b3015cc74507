"""The Python entry points: generate a solver's files, or get it loaded."""
from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .build import compile_solver
from .emit import CodegenConfig, render
from .shape import Shape


class OutputError(RuntimeError):
    """The output folder cannot be created or written."""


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


def write_files(directory: Path, files: dict) -> list:
    """Write only files whose content changed (keeps timestamps and builds stable)."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output folder {directory}: {exc.strerror}") from None
    if not os.access(directory, os.W_OK):
        raise OutputError(f"output folder {directory} is not writable")
    written = []
    for name, text in sorted(files.items()):
        path = directory / name
        data = text.encode()
        changed = not path.exists() or path.read_bytes() != data
        if changed:
            try:
                path.write_bytes(data)
            except OSError as exc:
                raise OutputError(f"cannot write {path}: {exc.strerror}") from None
        written.append((path, len(data), changed))
    return written


def generate(robots: int = 4, links: int = 3, ellipses: int = 7, rods: int = 7, *,
             backend: str = "casadi", controller: str = "exact", output=None,
             compile: bool = True, progress=None) -> GenerationReport:
    """Generate (and by default compile) the solver of one shape.

    Files go to ``output/<solver name>/`` (``output`` defaults to
    ``./generated``).  Returns a report with the paths, sizes and timings.
    """
    config = CodegenConfig(Shape(robots, links, ellipses, rods), backend, controller)
    base = Path(output) if output is not None else default_output()
    directory = base / config.prefix
    started = time.perf_counter()
    solver = render(config, progress=progress)
    timings = dict(solver.timings)
    t0 = time.perf_counter()
    files = write_files(directory, solver.files)
    timings["write"] = time.perf_counter() - t0
    report = GenerationReport(config, directory, files, timings)
    report.operations = solver.operations
    if compile:
        if progress:
            progress("compiling")
        build = compile_solver(directory, config.prefix,
                               sources=[name for name in solver.files if name.endswith(".c")])
        report.library = build.library
        report.rebuilt = build.rebuilt
        timings["compile"] = build.seconds
        timings["compiler"] = build.compiler
    timings["total"] = time.perf_counter() - started
    return report


def load_wrapper(directory: Path, prefix: str):
    """Import the generated ctypes wrapper module from its folder."""
    path = Path(directory) / f"{prefix}.py"
    digest = hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:12]
    module_name = f"mmgen_generated_{prefix}_{digest}"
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
    >>> s = mmgen.solver(robots=2, links=2, ellipses=1, rods=1)   # doctest: +SKIP
    >>> xdot = s.rhs(x, p)                                          # doctest: +SKIP

    The returned object is the generated wrapper's ``Solver`` (methods rhs,
    controls, lyapunov, gradient, terms, avoidance, evaluate), with
    ``.report`` holding the generation report.
    """
    report = generate(robots, links, ellipses, rods, backend=backend, controller=controller,
                      output=output, compile=True, progress=progress)
    module = load_wrapper(report.directory, report.config.prefix)
    loaded = module.Solver(str(report.library))
    loaded.report = report
    loaded.module = module
    return loaded
