"""Shapes too large to index, hold or generate are refused at once, in one line.

The refusal happens in Shape itself, so the CLI, the Python API and the
scenario reader all refuse before any work (no derivation, no allocation,
no output folder).
"""
from __future__ import annotations

import sys
import tracemalloc
from contextlib import contextmanager

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mmgen
from mmgen.emit import solver_work_size
from mmgen.layout import avoidance_layout, parameter_layout
from mmgen.shape import INDEX_LIMIT, MAX_LINKS

from support import run_mmgen


class TooMuchWork(AssertionError):
    pass


@contextmanager
def at_most(lines: int, allocated: int):
    """Fail if the block runs more than ``lines`` Python lines or holds more than ``allocated`` bytes at once.

    "Refused at once" measured in work, not in seconds: a refusal that loops
    over the robots or allocates the arrays is caught on any machine, loaded or not.
    """
    count = 0

    def local(frame, event, arg):
        nonlocal count
        if event == "line":
            count += 1
            if count > lines:
                raise TooMuchWork(f"more than {lines} Python lines")
        return local

    tracemalloc.start()
    sys.settrace(lambda frame, event, arg: local)
    try:
        yield
    finally:
        sys.settrace(None)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peak <= allocated, f"{peak} bytes allocated"


@settings(max_examples=80, deadline=None)
@given(N=st.integers(1, 12), n=st.integers(1, 9), q=st.integers(0, 12), z=st.integers(0, 12))
def test_array_sizes_are_the_layouts_sizes(N, n, q, z):
    shape = mmgen.Shape(N, n, q, z)
    sizes = shape.array_sizes()
    assert sizes["parameters"] == parameter_layout(shape).size
    assert sizes["avoidance values"] == avoidance_layout(shape).size
    assert sizes["state"] == shape.state_size
    assert sizes["work"] == max(solver_work_size(shape, c) for c in ("exact", "printed"))


@pytest.mark.parametrize("counts, needle", [
    ((3_000_000_000, 3, 7, 7), "parameters would have 1.44e+20 entries"),
    ((4, 1_000_000_000, 7, 7), f"links (n) must be <= {MAX_LINKS}"),
    ((4, MAX_LINKS + 1, 0, 0), f"links (n) must be <= {MAX_LINKS}"),
    ((4, 3, 10**10, 0), "more than a C int index reaches"),
    ((1, 1, 0, INDEX_LIMIT), "more than a C int index reaches"),
    ((23_170, 1, 0, 0), "more than a C int index reaches"),      # N^2 B^2 phi weights
    (((2**64) // 3, 1, 0, 0), "too large"),
])
def test_oversized_shapes_are_refused(counts, needle):
    with pytest.raises(mmgen.ShapeError, match="too large") as error, at_most(lines=2000, allocated=1 << 20):
        mmgen.Shape(*counts)
    assert needle in str(error.value)
    assert "\n" not in str(error.value)


def test_shapes_at_the_limits_are_accepted():
    mmgen.Shape(4, MAX_LINKS, 0, 0)
    mmgen.Shape(1, 1, 0, 10_000_000)


def test_a_shape_beyond_memory_is_refused(monkeypatch):
    from mmgen import shape as shape_module

    monkeypatch.setattr(shape_module, "_physical_memory", lambda: 2**30)
    with pytest.raises(mmgen.ShapeError, match=r"needs \d+\.\d GiB of arrays, more than this machine's 1.0 GiB"):
        mmgen.Shape(4000, 3, 0, 0)
    mmgen.Shape(4, 3, 7, 7)


@pytest.mark.parametrize("args", [("--robots", "3000000000"), ("--links", "1000000000")])
def test_cli_refuses_oversized_shapes_before_any_work(tmp_path, args):
    proc = run_mmgen(*args, "--output", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "too large" in lines[0], proc.stderr
    assert not (tmp_path / "out").exists()          # refused before any work
