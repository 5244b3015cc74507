"""The output-path rule (mmgen.paths) that the generator and the runtime commands share (issue 24, class A).

A path is unusable as given exactly when writing there would fail for a reason of the path itself
(a file in the way, a name too long): checked against really writing, on random path shapes.
"""
from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from mmgen.fileio import atomic_write_text
from mmgen.paths import OutputPathError, check_output, path_problem

from support import run_mmgen

# a component: a short name, one just fitting NAME_MAX, one too long; the tree before it: folders or a file
_names = st.sampled_from(["a", "b", "x" * 200, "y" * 255, "z" * 256, "w" * 300, "f.npz", "g." + "s" * 250])
_shapes = st.lists(st.tuples(_names, st.sampled_from(["folder", "file", "missing"])), min_size=1, max_size=4)


def _make(root: Path, shape) -> Path:
    """The path of ``shape`` under ``root``, its leading parts created as the shape says (where they can be)."""
    path = root
    for k, (name, kind) in enumerate(shape):
        path = path / name
        if k == len(shape) - 1 or kind == "missing":
            continue
        try:
            if kind == "folder":
                path.mkdir(exist_ok=True)
            elif not path.exists():
                path.write_text("in the way")
        except OSError as exc:            # under a file, or a name too long: the shape stops existing here
            assert exc.errno in (errno.ENOTDIR, errno.ENAMETOOLONG, errno.EEXIST, errno.ENOENT)
    last, kind = shape[-1]
    try:
        if kind == "folder":
            path.mkdir(exist_ok=True)
        elif kind == "file":
            path.write_text("in the way")
    except OSError:
        pass
    return path


def _write(path: Path, folder: bool) -> bool:
    """Whether writing the output there works (as the commands write: folders made, the file atomic)."""
    try:
        if folder:
            path.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path / "trajectory.csv", "t\n")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, "t\n")
    except OSError as exc:
        assert exc.errno in (errno.ENOTDIR, errno.ENAMETOOLONG, errno.EEXIST, errno.EISDIR), exc
        return False
    return True


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(shape=_shapes, folder=st.booleans())
def test_a_path_is_refused_exactly_when_writing_there_fails(tmp_path_factory, shape, folder):
    root = tmp_path_factory.mktemp("shape")
    path = _make(root, shape)
    problem = path_problem(path, folder=folder)
    assert (problem is None) == _write(path, folder), problem
    if problem is not None:
        assert "\n" not in problem and problem


def test_a_whole_path_too_long_is_refused(tmp_path):
    limit = os.pathconf(tmp_path, "PC_PATH_MAX")
    deep = tmp_path.joinpath(*["d" * 200] * (limit // 200 + 1))
    assert "the file system allows" in path_problem(deep, folder=True)
    assert "the file system allows" in path_problem(deep / "r.npz")


def test_the_generator_refuses_an_unusable_folder_before_any_work(tmp_path, monkeypatch):
    import mmgen.api

    (tmp_path / "afile").write_text("keep")
    monkeypatch.setattr(mmgen.api, "render", lambda *a, **k: pytest.fail("rendered before the check"))
    for output in (tmp_path / "afile", tmp_path / "afile" / "sub", tmp_path / ("x" * 300)):
        with pytest.raises(OutputPathError):
            mmgen.api.generate(1, 1, 0, 0, output=output, compile=False)
    assert (tmp_path / "afile").read_text() == "keep"


@pytest.mark.parametrize("output, expected", [
    ("afile", "--output afile: is a file, expected a folder"),
    ("afile/sub", "--output afile/sub: afile is not a folder"),
    ("x" * 300, "bytes long, the file system allows 255"),
])
def test_mmgen_generate_exits_2_for_an_unusable_output_path(tmp_path, output, expected):
    (tmp_path / "afile").write_text("keep")
    proc = run_mmgen("-N", "1", "-n", "1", "-o", output, "--no-compile", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], lines
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_check_output_accepts_a_usable_folder(tmp_path):
    check_output(tmp_path / "new" / "folder", folder=True)
    check_output(tmp_path / "r.npz")
