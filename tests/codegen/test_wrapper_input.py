"""Whatever a caller passes, the generated wrapper answers with a result or one SolverError line.

The wrapper's public surface (Solver(library), load, rhs, controls, lyapunov,
gradient, terms, avoidance, outside_count, evaluate, function_pointer) takes
arbitrary Python objects.  Before issue 24 a ragged list ended in numpy's
"setting an array element with a sequence" and an unknown function name in
ctypes' AttributeError.  The contract these tests hold: an argument numpy
reads as real numbers (dtype kind f, i or u) of the documented shape gives
the result of the same numbers as a float64 array, whatever its dtype,
order, strides or writability; anything else raises SolverInputError (a
SolverError, ValueError and TypeError) whose message is one line naming the
argument.
"""
from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import mmgen
from mmgen import sampling

from support import SMALL, assert_one_line, numpy_arrays, python_values

METHODS = ["rhs", "controls", "lyapunov", "gradient", "terms", "avoidance", "outside_count", "evaluate"]
SHAPE = mmgen.Shape(*SMALL)
STATE, PARAMS = SHAPE.state_size, None     # PARAMS: set from the solver below
P0, (X0,) = sampling.random_problem(SHAPE, seed=0)
PARAMS = P0.size


@pytest.fixture(scope="module")
def solver(make_solver):
    return make_solver(*SMALL)


def contract(value, size, batch):
    """The documented reading of an argument: its float64 array, or None if the wrapper must refuse it."""
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            array = np.asarray(value)
            if array.dtype.kind not in "fiu":
                return None
            if array.shape == (size,) or (batch and array.ndim == 2 and array.shape[1] == size):
                return array.astype(np.float64)
    except Exception:
        return None
    return None


def same(got, expected):
    """Equal results, NaN equal to NaN, the same Python types (float, int, dict, ndarray)."""
    assert type(got) is type(expected), (type(got), type(expected))
    if isinstance(expected, dict):
        assert got.keys() == expected.keys()
        for key in expected:
            same(got[key], expected[key])
    else:
        np.testing.assert_array_equal(got, expected)


def vectors(size, batch):
    """Arguments for a vector of ``size`` (or a (K, size) batch): right, nearly right and anything."""
    rows = hnp.arrays(np.float64, st.integers(0, 3).map(lambda k: (k, size)),
                      elements=st.floats(-1e3, 1e3) | st.sampled_from([np.nan, np.inf, 0.0]))
    one = st.just(X0 if size == STATE else P0)
    real = st.sampled_from(["float64", "float32", "float16", "int64", "uint8", ">f8", "longdouble"])
    right = st.one_of(
        one,
        st.tuples(one, real).map(lambda a: a[0].astype(a[1])),
        one.map(list),
        one.map(lambda v: [float(e) for e in v]),
        numpy_arrays(st.just((size,))),
        *([rows, rows.map(np.asfortranarray), rows.map(lambda r: r.tolist()),
           numpy_arrays(st.integers(0, 3).map(lambda k: (k, size)))] if batch else []))
    nearly = st.one_of(
        st.tuples(one, st.integers(0, size + 2)).map(lambda a: list(a[0][:a[1]])),         # too short / long
        st.tuples(one, st.integers(1, size)).map(lambda a: [list(a[0]), list(a[0][:a[1]])]),  # ragged
        one.map(lambda v: [list(v), list(v)] + [[list(v)]]),                                # ragged depth
        one.map(lambda v: np.stack([v, v]).T),                                               # transposed batch
        one.map(lambda v: v[None, None, :]),                                                 # 3-D
        one.map(lambda v: v.astype(complex)),
        one.map(lambda v: v.astype(object)),
        one.map(lambda v: v.astype(bool)),
        one.map(lambda v: v.astype(str)),
        one.map(lambda v: list(v[:-1]) + [None]),
        one.map(lambda v: list(v[:-1]) + ["1.0"]),
        one.map(lambda v: list(v[:-1]) + [2 ** 200]),
        one.map(lambda v: v[0]))
    return st.one_of(right, right, nearly, python_values())     # right twice: half the draws are valid


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                   HealthCheck.function_scoped_fixture])
@given(method=st.sampled_from(METHODS), x=vectors(STATE, batch=True), p=st.just(P0) | vectors(PARAMS, batch=False))
@example(method="rhs", x=[list(X0), list(X0[:3])], p=P0)       # the issue's ragged batch
@example(method="evaluate", x=np.zeros((0, STATE)), p=P0)      # an empty batch is a batch
def test_every_method_gives_the_result_of_the_float64_reading_or_one_solver_error_line(solver, method, x, p):
    call = getattr(solver, method)
    clean_x, clean_p = contract(x, STATE, True), contract(p, PARAMS, False)
    if clean_x is not None and clean_p is not None:
        event("accepted")
        same(call(x, p), call(clean_x, clean_p))
        return
    event("refused")
    with pytest.raises(solver.module.SolverError) as info:
        call(x, p)
    assert isinstance(info.value, (ValueError, TypeError)) and isinstance(info.value, solver.module.SolverInputError)
    assert_one_line(info.value)
    assert ("state x" if clean_x is None else "parameters p") in str(info.value), str(info.value)


def exported(solver) -> set[str]:
    """The functions the solver's headers declare, without the prefix."""
    names = set()
    for header in solver.report.directory.glob("*.h"):
        names |= set(re.findall(rf"\b{solver.name}_(\w+)\s*\(", header.read_text()))
    return names


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.one_of(st.sampled_from(["rhs", "rhs_batch", "evaluate", "integrate", "layout_digest"]),
                      st.sampled_from(["bogus", "", "rhs\0junk", "rhs ", "RHS", "mm_N2_n2_q1_z1_rhs", "__init__",
                                       "é", "_handle"]),
                      st.text(max_size=12), python_values()))
@example(name="bogus")                                              # the issue's
def test_function_pointer_gives_an_address_or_one_solver_error_line(solver, name):
    if isinstance(name, str) and name in exported(solver):
        address = solver.function_pointer(name)
        assert isinstance(address, int) and address > 0
        return
    with pytest.raises(solver.module.SolverInputError) as info:
        solver.function_pointer(name)
    assert_one_line(info.value)
    assert "function name" in str(info.value)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(library=st.one_of(st.sampled_from(["", "\0", "/", "no such library", "lib.so\0x"]),
                         python_values(st.text(max_size=12))))
@example(library=b"\x80")          # bytes that are no UTF-8 (os.fsdecode raised UnicodeDecodeError)
@example(library="no\nsuch\nlibrary")
def test_a_solver_is_loaded_from_a_path_or_refused_in_one_line(solver, library):
    for make in (solver.module.Solver, solver.module.load):
        if library is None:
            assert make(library).rhs(X0, P0).shape == (STATE,)
            continue
        with pytest.raises(solver.module.SolverError) as info:
            make(library)
        assert_one_line(info.value)


def test_a_library_path_may_be_str_bytes_or_pathlike(solver):
    from pathlib import Path

    path = solver.library_path
    for given_path in (path, Path(path), path.encode()):
        np.testing.assert_array_equal(solver.module.Solver(given_path).rhs(X0, P0), solver.rhs(X0, P0))


class Unreadable:
    """An object whose array conversion fails in its own way."""

    def __array__(self, dtype=None, copy=None):
        raise RuntimeError("no array\nhere")


class BadLength:
    def __len__(self):
        raise ZeroDivisionError("len")

    def __getitem__(self, k):
        raise KeyError(k)


def test_values_numpy_cannot_read_are_one_solver_error_line(solver):
    itself = []
    itself.append(itself)
    deep = [1.0]
    for _ in range(80):              # deeper than numpy's 64 dimensions
        deep = [deep]
    for value in (itself, deep, Unreadable(), BadLength(), [X0, Unreadable()], type("a\nb", (), {})(),
                  "x" * 10 ** 6, np.zeros(10 ** 5, dtype=[("f", "f8", (3,))])):
        for method in METHODS:
            with pytest.raises(solver.module.SolverInputError) as info:
                getattr(solver, method)(value, P0)
            assert_one_line(info.value)
            assert len(str(info.value)) <= 400
            assert "state x" in str(info.value)


def test_the_issue_examples_name_the_argument_what_it_must_be_and_what_it_was(solver):
    with pytest.raises(solver.module.SolverError, match=rf"^state x must be real numbers of shape \({STATE},\) "
                       rf"or \(K, {STATE}\), got a list of 2 items that is not an array"):
        solver.rhs([list(X0), list(X0[:3])], P0)
    with pytest.raises(solver.module.SolverError, match=r"^function name must be the name of a function of "
                       r"mm_N2_n2_q1_z1 without its prefix \(e\.g\. 'rhs'\), got 'bogus': .* exports no "
                       r"mm_N2_n2_q1_z1_bogus$"):
        solver.function_pointer("bogus")
    assert not issubclass(solver.module.SolverError, ValueError)   # a load failure is not an argument error
