"""A NaN anywhere in p or x makes the C functions report the state as outside.

The count the C functions return is the only thing a caller (the runtime's
integrators, an embedding program) consults before trusting the outputs.
These tests put a NaN into every slot of p and x, one at a time, at several
feasible states of shapes built with both backends and both controllers,
and check that the count is > 0 while the same state with clean p is
inside.  A NaN in a weight (alpha, gamma, sigma, phi, beta, xi, delta), a
target or limit_floor leaves every avoidance value finite, so only the
finiteness checks of the generated code can report it.
"""
from __future__ import annotations

import ctypes

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mmgen
from mmgen import sampling
from mmgen.layout import parameter_layout, state_slot_names

SHAPES = {
    "N2n2q1z1": ((2, 2, 1, 1), "casadi", "exact"),
    "N3n1q2z1-sympy": ((3, 1, 2, 1), "sympy", "exact"),
    "N2n2q1z1-printed": ((2, 2, 1, 1), "casadi", "printed"),
    "N1n3q0z2": ((1, 3, 0, 2), "casadi", "exact"),
}
STATES = 3


def batch_outside(solver, x, p) -> int:
    """What <prefix>_rhs_batch returns (how many of the states are outside)."""
    x = np.ascontiguousarray(np.atleast_2d(x), dtype=float)
    p = np.ascontiguousarray(p, dtype=float)
    xdot = np.empty_like(x)
    return solver._batch(x.shape[0], x.ctypes.data, p.ctypes.data, xdot.ctypes.data, solver._work())


@pytest.fixture(scope="module", params=list(SHAPES.values()), ids=list(SHAPES))
def problem(request, make_solver):
    shape_tuple, backend, controller = request.param
    shape = mmgen.Shape(*shape_tuple)
    solver = make_solver(*shape_tuple, backend=backend, controller=controller)
    p, states = sampling.random_problem(shape, seed=5, states=STATES)
    for x in states:
        assert solver.outside_count(x, p) == 0
    return shape, solver, p, states


def test_a_nan_in_any_parameter_slot_is_outside(problem):
    shape, solver, p, states = problem
    names = parameter_layout(shape).slot_names()
    missed = []
    for k in range(len(p)):
        bad = p.copy()
        bad[k] = np.nan
        for x in states:
            if solver.outside_count(x, bad) == 0 or batch_outside(solver, x, bad) != 1:
                missed.append(names[k])
                break
    assert not missed, f"NaN reported as inside in {len(missed)} slots: {missed[:10]}"


def test_a_nan_in_any_state_slot_is_outside(problem):
    shape, solver, p, states = problem
    names = state_slot_names(shape)
    missed = [names[k] for k in range(shape.state_size)
              if any(solver.outside_count(np.where(np.arange(len(x)) == k, np.nan, x), p) == 0
                     for x in states)]
    assert not missed, missed


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), value=st.sampled_from([np.nan, -np.nan]),
       data=st.data())
def test_nan_in_p_anywhere_at_random_states(make_solver, seed, value, data):
    shape = mmgen.Shape(2, 1, 2, 1)
    solver = make_solver(*shape.as_tuple())
    p, (x,) = sampling.random_problem(shape, seed=seed)
    slots = data.draw(st.sets(st.integers(0, len(p) - 1), min_size=1, max_size=4))
    bad = p.copy()
    bad[list(slots)] = value
    assert solver.outside_count(x, bad) > 0
    assert solver.outside_count(x, p) == 0


def test_every_c_entry_point_reports_it(make_solver):
    shape = mmgen.Shape(2, 2, 1, 1)
    solver = make_solver(*shape.as_tuple())
    p, (x,) = sampling.random_problem(shape, seed=1)
    bad = p.copy()
    bad[parameter_layout(shape)["delta"].offset] = np.nan
    lib = ctypes.CDLL(solver.library_path)
    sizes = {"rhs": shape.state_size, "controls": solver.module.CONTROL_SIZE, "lyapunov": 1,
             "gradient": shape.state_size, "terms": solver.module.TERMS_SIZE,
             "avoidance": solver.module.AVOIDANCE_SIZE}
    work = np.zeros(solver.module.WORK_SIZE)
    for name, size in sizes.items():
        function = getattr(lib, f"{solver.name}_{name}")
        function.restype = ctypes.c_int
        function.argtypes = [ctypes.c_void_p] * 4
        out = np.zeros(size)
        clean = function(x.ctypes.data, p.ctypes.data, out.ctypes.data, work.ctypes.data)
        dirty = function(x.ctypes.data, bad.ctypes.data, out.ctypes.data, work.ctypes.data)
        assert (clean, dirty > 0) == (0, True), name
