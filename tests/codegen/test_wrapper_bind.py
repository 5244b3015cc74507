"""solver.bind(p): the fast path for loops with one p gives Solver's numbers, refuses in one line.

BoundSolver.rhs(x, out) and .controls(x, out) write into the caller's array and keep the
address of the last out (and Solver.rhs that of the last p) beside a reference to it; these
tests hold that the kept address never gives a stale or silently wrong answer: an array whose
dtype, shape or strides change in place is checked again, a p changed in place is read as it
is now, the bound p is a copy, and threads sharing one bound object get the serial values.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import mmgen
from mmgen import sampling

import oracle
from support import SMALL, assert_one_line, numpy_arrays, python_values, relative
from test_solver_threads import run_in_threads

SHAPE = mmgen.Shape(*SMALL)
P0, STATES = sampling.random_problem(SHAPE, seed=1, states=12)
STATES = [np.asarray(x, dtype=np.float64) for x in STATES]
X0 = STATES[0]


@pytest.fixture(scope="module")
def solver(make_solver):
    return make_solver(*SMALL)


@pytest.fixture(scope="module")
def paper(make_solver):
    shape = mmgen.Shape(4, 3, 7, 7)
    p, states = sampling.random_problem(shape, seed=5, states=24)
    return make_solver(4, 3, 7, 7), np.asarray(p, dtype=np.float64), [np.asarray(x, float) for x in states]


def test_bound_rhs_and_controls_are_solver_values_bit_for_bit_at_random_states(paper):
    solver, p, states = paper
    bound = solver.bind(p)
    out, controls = np.empty(solver.state_size), np.empty(solver.module.CONTROL_SIZE)
    expected = solver.evaluate(np.array(states), p)
    for k, x in enumerate(states):
        assert bound.rhs(x, out) is out
        np.testing.assert_array_equal(out, expected["xdot"][k])
        assert bound.controls(x, controls) is controls
        np.testing.assert_array_equal(controls, expected["controls"][k])
        np.testing.assert_array_equal(solver.rhs(x, p), expected["xdot"][k])


def test_bound_rhs_and_controls_match_theorem_1_from_the_oracle(solver):
    """The paper's closed loop written independently (tests/oracle.py), not another wrapper path."""
    for seed in (1, 2):
        P, x = oracle.random_problem(SMALL, seed=seed)
        bound = solver.bind(oracle.pack(P))
        u, xdot = oracle.controls_and_xdot(P, x)
        assert relative(bound.rhs(x, np.empty(SHAPE.state_size)), xdot) < 1e-11
        assert relative(bound.controls(x, np.empty(solver.module.CONTROL_SIZE)), u) < 1e-11


def test_bind_copies_p_and_solver_rhs_reads_p_as_it_is_now(solver):
    p = P0.copy()
    bound = solver.bind(p)
    before = solver.rhs(X0, p)
    p[:] = p * 1.5                      # positive weights and sizes stay positive
    after = solver.rhs(X0, p)            # the same p object, changed in place: read again
    assert not np.array_equal(before, after)
    np.testing.assert_array_equal(after, solver.rhs(X0, p.copy()))
    np.testing.assert_array_equal(bound.rhs(X0, np.empty(SHAPE.state_size)), before)
    np.testing.assert_array_equal(bound.p, P0)


def test_a_kept_array_changed_in_place_is_checked_again(solver):
    p = P0.copy()
    x = X0.copy()
    expected = solver.rhs(x, p)
    solver.rhs(x, p)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        p.dtype = np.int64               # the same object, its bytes read as int64 now
        np.testing.assert_array_equal(solver.rhs(x, p), solver.rhs(x, p.astype(np.float64)))
        p.dtype = np.float64
        np.testing.assert_array_equal(solver.rhs(x, p), expected)
        p.shape = (1, p.size)
        with pytest.raises(solver.module.SolverInputError, match="parameters p"):
            solver.rhs(x, p)
        p.shape = (p.size,)

        bound = solver.bind(P0)
        out = np.empty(2 * SHAPE.state_size)[:SHAPE.state_size]
        bound.rhs(x, out)
        out.shape = (1, SHAPE.state_size)
        with pytest.raises(solver.module.SolverInputError, match="out must be"):
            bound.rhs(x, out)
        out.shape = (SHAPE.state_size,)
        out.dtype = np.int64
        with pytest.raises(solver.module.SolverInputError, match="out must be"):
            bound.rhs(x, out)
        out.dtype = np.float64
        wide = np.zeros(2 * SHAPE.state_size)
        view = wide[:SHAPE.state_size]
        bound.rhs(x, view)
        view.strides = (16,)             # deprecated in numpy 2.4, still possible: the same object, strided
        with pytest.raises(solver.module.SolverInputError, match="C-contiguous"):
            bound.rhs(x, view)

    for method, size in (("rhs", SHAPE.state_size), ("controls", SHAPE.N * (SHAPE.n + 2))):
        kept = np.zeros(size)
        getattr(bound, method)(x, kept)
        kept[:] = 7.0
        kept.flags.writeable = False     # the same object, made read-only after its first use
        with pytest.raises(solver.module.SolverInputError, match="writable"):
            getattr(bound, method)(x, kept)
        assert (kept == 7.0).all()


def test_out_may_be_x_itself(solver):
    bound = solver.bind(P0)
    x = X0.copy()
    expected = solver.rhs(X0, P0)
    assert bound.rhs(x, x) is x
    np.testing.assert_array_equal(x, expected)


def outs(size):
    """Arguments for out: right (fresh arrays), and arrays it must refuse."""
    right = st.just(size).map(np.empty)
    wrong = st.one_of(
        st.just(np.empty(size + 1)), st.just(np.empty((1, size))), st.just(np.empty(size, np.float32)),
        st.just(np.empty(size, ">f8")), st.just(np.empty(2 * size)[::2]),
        st.just(size).map(lambda s: np.frombuffer(bytes(8 * s), np.float64)),                  # read-only
        st.just(size).map(lambda s: np.frombuffer(bytearray(8 * s + 1), np.float64, s, 1)),    # unaligned
        st.just(size).map(lambda s: list(np.zeros(s))), numpy_arrays(st.just((size,))), python_values())
    return st.one_of(right, right, wrong)


def states():
    right = st.one_of(st.sampled_from(STATES), st.sampled_from(STATES).map(list),
                      st.sampled_from(STATES).map(lambda x: x.astype(np.float32)),
                      st.sampled_from(STATES).map(lambda x: np.repeat(x, 2)[::2]))
    return st.one_of(right, right, numpy_arrays(st.just((SHAPE.state_size,))), python_values(),
                     st.just(np.array(STATES)))          # a batch: bound methods take one state


def usable_out(out, size) -> bool:
    return (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.dtype.isnative and out.shape == (size,)
            and out.flags.c_contiguous and out.flags.writeable and out.flags.aligned)


def readable_state(x):
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            array = np.asarray(x)
            if array.dtype.kind in "fiu" and array.shape == (SHAPE.state_size,):
                return array.astype(np.float64)
    except Exception:
        return None
    return None


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(method=st.sampled_from(["rhs", "controls"]), x=states(), data=st.data())
def test_bound_methods_give_solver_values_or_one_solver_error_line(solver, method, x, data):
    size = SHAPE.state_size if method == "rhs" else solver.module.CONTROL_SIZE
    out = data.draw(outs(size))
    bound = solver.bind(P0)
    clean = readable_state(x)
    if clean is not None and usable_out(out, size):
        event("accepted")
        assert getattr(bound, method)(x, out) is out
        np.testing.assert_array_equal(out, getattr(solver, method)(clean, P0))
        return
    event("refused")
    with pytest.raises(solver.module.SolverInputError) as info:
        getattr(bound, method)(x, out)
    assert_one_line(info.value)
    # out is checked first: the message names the first argument that cannot be used
    assert str(info.value).startswith("out must be" if not usable_out(out, size) else "state x must"), str(info.value)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(p=st.one_of(st.just(P0).map(list), st.just(P0).map(lambda v: v.astype(np.float32)),
                   numpy_arrays(st.just(P0.shape)), python_values(), st.just(np.stack([P0, P0]))))
def test_bind_takes_what_solver_takes_as_p_or_refuses_in_one_line(solver, p):
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            expected = solver.rhs(X0, p)
    except solver.module.SolverInputError:
        with pytest.raises(solver.module.SolverInputError) as info:
            solver.bind(p)
        assert_one_line(info.value)
        assert "parameters p" in str(info.value)
        return
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        bound = solver.bind(p)
    np.testing.assert_array_equal(bound.rhs(X0, np.empty(SHAPE.state_size)), expected)


def test_a_bound_solver_is_shared_by_threads_with_the_serial_values_bit_for_bit(paper):
    solver, p, states = paper
    bound = solver.bind(p)
    serial = solver.evaluate(np.array(states), p)
    rounds = 200

    def work(k):
        out, controls = np.empty(solver.state_size), np.empty(solver.module.CONTROL_SIZE)
        order = np.random.default_rng(k).permutation(len(states))
        wrong = 0
        for _ in range(rounds):
            for s in order:
                bound.rhs(states[s], out)
                bound.controls(states[s], controls)
                wrong += not np.array_equal(out, serial["xdot"][s])
                wrong += not np.array_equal(controls, serial["controls"][s])
        return wrong

    assert run_in_threads(work) == [0] * 4
