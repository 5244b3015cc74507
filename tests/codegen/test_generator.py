"""The generator as a user meets it: the CLI, the Python API, the emitted files."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

import mmgen
from mmgen import build, sampling
from mmgen.emit import CodegenConfig, render
from mmgen.layout import avoidance_layout, parameter_layout

from support import run_mmgen

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-c"]


def compilers():
    return [c for c in ("gcc", "clang") if shutil.which(c)]


@pytest.mark.parametrize("shape_tuple", [(1, 1, 0, 0), (1, 2, 0, 3), (2, 1, 4, 0), (3, 4, 2, 2)])
@pytest.mark.parametrize("backend", ["casadi", "sympy"])
def test_emitted_c_is_warning_free_c99(tmp_path, shape_tuple, backend):
    config = CodegenConfig(mmgen.Shape(*shape_tuple), backend)
    for name, text in render(config).files.items():
        (tmp_path / name).write_text(text)
    for compiler in compilers():
        for source in sorted(tmp_path.glob("*.c")):
            proc = subprocess.run([compiler, *STRICT, str(source), "-o", str(tmp_path / "x.o")],
                                  capture_output=True, text=True)
            assert proc.returncode == 0, f"{compiler} {source.name}:\n{proc.stderr}"


def test_generation_is_deterministic():
    config = CodegenConfig(mmgen.Shape(3, 2, 2, 1))
    assert render(config).files == render(config).files


def test_header_documents_the_layout_the_wrapper_uses(tmp_path):
    shape = mmgen.Shape(2, 3, 1, 2)
    report = mmgen.generate(2, 3, 1, 2, output=tmp_path, compile=False)
    header = (report.directory / f"{report.config.prefix}.h").read_text()
    prefix = report.config.prefix.upper()
    for field in parameter_layout(shape):
        assert f"#define {prefix}_P_{field.name.upper()} {field.offset}\n" in header
    for field in avoidance_layout(shape):
        assert f"#define {prefix}_A_{field.name.upper()} {field.offset}\n" in header
    assert f"#define {prefix}_PARAM_SIZE {parameter_layout(shape).size}\n" in header
    assert f"#define {prefix}_STATE_SIZE {shape.state_size}\n" in header
    assert "malloc" not in (report.directory / f"{report.config.prefix}.c").read_text()


def test_kernel_comments_carry_operation_counts(tmp_path):
    report = mmgen.generate(2, 2, 1, 1, output=tmp_path, compile=False)
    source = (report.directory / f"{report.config.prefix}.c").read_text()
    counts = re.findall(r"\* (\d+) operations after CSE", source)
    assert len(counts) >= 6 and all(int(c) > 0 for c in counts)
    total = int(re.search(r"Operations per right-hand side .*: (\d+)", source).group(1))
    assert total == report.operations > 0


def test_cli_generates_compiles_and_reuses(tmp_path):
    out = tmp_path / "out"
    first = run_mmgen("--links", 2, "--robots", 2, "--ellipses", 1, "--rods", 1, "--output", out)
    assert first.returncode == 0, first.stderr
    folder = out / "mm_N2_n2_q1_z1"
    for name in ("mm_N2_n2_q1_z1.h", "mm_N2_n2_q1_z1.c", "mm_N2_n2_q1_z1.py",
                 "mm_N2_n2_q1_z1_layout.json", "libmm_N2_n2_q1_z1.so"):
        assert name in first.stdout or name.startswith("lib")
    assert "compiled libmm_N2_n2_q1_z1.so" in first.stdout
    # what was written works: the standalone wrapper loads the library beside it and
    # computes L and xdot of an independent oracle problem
    import importlib.util

    import oracle

    spec = importlib.util.spec_from_file_location("cli_written_wrapper", folder / "mm_N2_n2_q1_z1.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    written = module.Solver()
    P, x = oracle.random_problem((2, 2, 1, 1), seed=4)
    assert written.lyapunov(x, oracle.pack(P)) == pytest.approx(oracle.lyapunov(P, x), rel=1e-12)
    np.testing.assert_allclose(written.rhs(x, oracle.pack(P)), oracle.controls_and_xdot(P, x)[1], rtol=1e-10,
                               atol=1e-12)
    layout = json.loads((folder / "mm_N2_n2_q1_z1_layout.json").read_text())
    fields = [(f["name"], f["offset"], f["size"]) for f in layout["parameters"]]
    names = ["eta", "link_length", "platform_width", "clearance", "vmax", "phi_max", "wmax", "limit_floor", "target",
             "ellipse", "rod", "alpha", "gamma", "sigma", "phi", "beta", "xi", "delta"]
    # N = 2, n = 2, q = z = 1, B = 3; geometry and limits per robot
    sizes = [2, 6, 2, 6, 2, 2, 4, 2, 4, 5, 4, 24, 6, 6, 36, 8, 6, 8]
    assert fields == [(name, sum(sizes[:k]), size) for k, (name, size) in enumerate(zip(names, sizes))]
    second = run_mmgen("--links", 2, "--robots", 2, "--ellipses", 1, "--rods", 1, "--output", out)
    assert second.returncode == 0
    assert "up to date" in second.stdout


def test_cli_default_is_the_papers_shape(tmp_path):
    proc = run_mmgen("--links", 3, "--robots", 4, "--no-compile", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "generated" / "mm_N4_n3_q7_z7" / "mm_N4_n3_q7_z7.c").exists()
    assert not (tmp_path / "generated" / "mm_N4_n3_q7_z7" / "libmm_N4_n3_q7_z7.so").exists()


@pytest.mark.parametrize("args, needle", [
    (["--links", "0"], "--links"),
    (["--robots", "0"], "--robots"),
    (["--robots", "2.5"], "integer"),
    (["--ellipses", "-1"], "--ellipses"),
    (["--rods", "x"], "--rods"),
    (["--robots", "\u0663"], "--robots"),          # an Arabic-Indic 3: int() would take it
    (["--links", "1_000"], "--links"),
    (["--ellipses", "1e3"], "--ellipses"),
    (["--backend", "maple"], "--backend"),
    (["--robots", "3000000000"], "too large"),
    (["--links", "1000000000"], "too large"),
    (["frobnicate"], "unknown command"),
])
def test_cli_bad_input_gives_one_line_and_exit_2(tmp_path, args, needle):
    proc = run_mmgen(*args, "--no-compile", cwd=tmp_path) if args[0] != "frobnicate" \
        else run_mmgen(*args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_unwritable_output_is_an_environment_error(tmp_path):
    proc = run_mmgen("--output", "/proc/forbidden", "--no-compile", cwd=tmp_path)
    assert proc.returncode == 3
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "output folder" in lines[0], proc.stderr


def test_python_api_returns_a_loaded_solver(tmp_path):
    solver = mmgen.solver(robots=1, links=2, ellipses=1, rods=0, output=tmp_path)
    shape = mmgen.Shape(1, 2, 1, 0)
    p, (x,) = sampling.random_problem(shape, seed=0)
    assert solver.rhs(x, p).shape == (shape.state_size,)
    import oracle

    P = oracle.unpack(shape.as_tuple(), p)
    np.testing.assert_allclose(solver.rhs(x, p), oracle.controls_and_xdot(P, x)[1], rtol=1e-10, atol=1e-12)
    again = mmgen.solver(robots=1, links=2, ellipses=1, rods=0, output=tmp_path)
    assert again.report.rebuilt is False


def test_wrapper_rejects_bad_shapes_and_dtypes(make_solver):
    solver = make_solver(1, 1)
    shape = mmgen.Shape(1, 1)
    p, (x,) = sampling.random_problem(shape, seed=0)
    error = solver.module.SolverError
    with pytest.raises(error, match=r"state x must have shape \(7,\)"):
        solver.rhs(x[:-1], p)
    with pytest.raises(error, match="parameters p must have shape"):
        solver.rhs(x, p[:-1])
    with pytest.raises(error, match="real numbers"):
        solver.rhs(np.array(["a"] * 7), p)
    with pytest.raises(error, match="parameters p must have shape"):
        solver.rhs(x, np.stack([p, p]))
    np.testing.assert_array_equal(solver.rhs(x.astype(np.float32), p),
                                  solver.rhs(x.astype(np.float32).astype(float), p))


def test_missing_compiler_is_explained(monkeypatch):
    monkeypatch.setenv("CC", "")
    monkeypatch.setattr(build.shutil, "which", lambda name: None)
    with pytest.raises(build.CompilerError, match="no C compiler found.*install"):
        build.find_compiler()


def test_shape_rejects_bad_counts():
    with pytest.raises(mmgen.ShapeError, match="links"):
        mmgen.Shape(1, 0)
    with pytest.raises(mmgen.ShapeError, match="rods"):
        mmgen.Shape(1, 1, 0, -2)
    with pytest.raises(mmgen.ShapeError, match="robots"):
        mmgen.Shape(True, 1)


def test_python_api_shows_real_signatures():
    import inspect
    import pydoc

    from mmgen import api

    for name in ("solver", "generate"):
        function = getattr(mmgen, name)
        assert function is getattr(api, name)
        parameters = inspect.signature(function).parameters
        assert list(parameters)[:4] == ["robots", "links", "ellipses", "rods"]
        assert not any(p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in parameters.values())
    assert "(robots: 'int' = 4, links: 'int' = 3" in pydoc.render_doc(mmgen.solver, renderer=pydoc.plaintext)


def test_submodules_are_attributes_of_a_fresh_import():
    code = ("import sys, mmgen; assert 'mmgen.layout' not in sys.modules; "
            "print(mmgen.layout.parameter_layout(mmgen.Shape(1, 1)).size, mmgen.solver.__module__)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["33", "mmgen.api"]
    proc = subprocess.run([sys.executable, "-c", "import mmgen; mmgen.nonsense"],
                          capture_output=True, text=True)
    assert "has no attribute 'nonsense'" in proc.stderr


def test_help_states_the_exit_status_scheme():
    from mmgen import exits

    proc = run_mmgen("--help")
    assert proc.returncode == exits.DONE
    text = " ".join(proc.stdout.split())
    assert (f"exit status: {exits.DONE} done, {exits.NOT_CONVERGED} ran but did not converge, "
            f"{exits.USAGE} bad input or usage, {exits.ENVIRONMENT} environment") in text
    # generate cannot "not converge": its help lists only what it can return (issue 23, item 10)
    proc = run_mmgen("generate", "--help")
    assert proc.returncode == exits.DONE
    text = " ".join(proc.stdout.split())
    assert (f"exit status: {exits.DONE} done, {exits.USAGE} bad input or usage, {exits.ENVIRONMENT} environment"
            in text) and "did not converge" not in text


def test_slow_steps_are_announced_only_on_a_terminal(tmp_path, monkeypatch):
    """Off a terminal stderr holds nothing but errors, however slow the compiler."""
    import threading

    from mmgen.commands.progress import Progress

    slow = tmp_path / "slow-cc"
    slow.write_text('#!/bin/sh\nsleep 1.5\nexec cc "$@"\n')
    slow.chmod(0o755)
    monkeypatch.setenv("CC", str(slow))
    proc = run_mmgen("-N", 1, "-n", 1, "-q", 0, "-z", 0, "--output", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""

    class Terminal(list):
        def __init__(self):
            super().__init__()
            self.flushed = threading.Event()

        write = list.append

        def isatty(self):
            return True

        def flush(self):
            self.flushed.set()

    terminal = Terminal()
    progress = Progress(terminal)
    progress("compiling")
    assert terminal.flushed.wait(timeout=600)       # the announcement of a step still running
    progress.done()
    assert "".join(terminal) == "  ... compiling\n"
