"""A compiled solver describes itself, and the wrapper believes only a matching one.

A library that does not match its wrapper (left over from an older
generator, built for another shape, or simply another file) would compute
with the wrong offsets and work size: wrong numbers or memory corruption,
not an error.  The library exports its sizes and the SHA-256 of its
layout description; the wrapper compares them with its own constants on
load.
"""
from __future__ import annotations

import ctypes
import hashlib
import re
import shutil
import subprocess

import pytest

import mmgen
from mmgen.build import FLAGS, find_compiler
from mmgen.emit import solver_work_size
from mmgen.layout import avoidance_layout, parameter_layout

from support import REPO

SOLVER = "mm_N4_n3_q7_z7"
CHECKED_IN = REPO / "generated" / SOLVER


def compile_library(sources, output, *defines):
    subprocess.run([*find_compiler().split(), *FLAGS, *defines, "-o", str(output),
                    *map(str, sources), "-lm"], check=True, capture_output=True)
    return output


def test_library_reports_its_sizes_and_layout_digest(make_solver):
    solver = make_solver(2, 3, 1, 2)
    shape = mmgen.Shape(2, 3, 1, 2)
    lib = ctypes.CDLL(solver.library_path)
    expected = {"work_size": solver_work_size(shape, "exact"), "state_size": shape.state_size,
                "param_size": parameter_layout(shape).size, "control_size": shape.N * (shape.n + 2),
                "avoidance_size": avoidance_layout(shape).size,
                "terms_size": solver.module.TERMS_SIZE}
    for name, value in expected.items():
        function = getattr(lib, f"{solver.name}_{name}")
        function.restype = ctypes.c_long
        assert function() == value, name
    digest = getattr(lib, f"{solver.name}_layout_digest")
    digest.restype = ctypes.c_char_p
    layout_json = solver.report.directory / f"{solver.name}_layout.json"
    assert digest().decode() == hashlib.sha256(layout_json.read_bytes()).hexdigest()
    assert solver.module.LAYOUT_DIGEST == digest().decode()


def test_checked_in_header_names_the_digest_of_its_layout_file():
    header = (CHECKED_IN / f"{SOLVER}.h").read_text()
    found = re.search(rf'#define {SOLVER.upper()}_LAYOUT_DIGEST "([0-9a-f]{{64}})"', header)
    assert found, "the header does not define the layout digest"
    assert found.group(1) == hashlib.sha256((CHECKED_IN / f"{SOLVER}_layout.json").read_bytes()).hexdigest()


@pytest.fixture
def stale_copy(make_solver, tmp_path):
    """The wrapper of a (2,2,1,1) solver and a folder to build variants of its library in."""
    solver = make_solver(2, 2, 1, 1)
    folder = tmp_path / "variant"
    shutil.copytree(solver.report.directory, folder, ignore=shutil.ignore_patterns("*.so", ".*"))
    return solver, folder


def test_a_library_from_another_layout_is_refused(stale_copy):
    solver, folder = stale_copy
    header = folder / f"{solver.name}.h"
    text = header.read_text()
    header.write_text(re.sub(r'(_LAYOUT_DIGEST ")[0-9a-f]{8}', r"\g<1>00000000", text))
    library = compile_library(folder.glob("*.c"), folder / "libstale.so", f"-I{folder}")
    with pytest.raises(solver.module.SolverError, match="another layout.*stale or foreign.*rebuild"):
        solver.module.Solver(str(library))


def test_a_library_with_another_work_size_is_refused(stale_copy):
    solver, folder = stale_copy
    header = folder / f"{solver.name}.h"
    name = f"{solver.name.upper()}_WORK_SIZE"
    header.write_text(re.sub(rf"#define {name} (\d+)", lambda m: f"#define {name} {int(m.group(1)) - 1}",
                             header.read_text()))
    library = compile_library(folder.glob("*.c"), folder / "libsmall.so", f"-I{folder}")
    with pytest.raises(solver.module.SolverError, match="reports work_size"):
        solver.module.Solver(str(library))


def test_a_foreign_library_is_refused(make_solver):
    one, other = make_solver(2, 2, 1, 1), make_solver(1, 1, 0, 0)
    with pytest.raises(one.module.SolverError, match="is not a library of mm_N2_n2_q1_z1"):
        one.module.Solver(other.library_path)
    with pytest.raises(one.module.SolverError, match="cannot load"):
        one.module.Solver(str(one.report.directory / f"{one.name}.h"))
