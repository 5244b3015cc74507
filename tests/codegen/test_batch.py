"""<prefix>_rhs_batch runs LANES states side by side and must give each state the single call's bits.

The batch has its own code (lane kernels, a structure-of-arrays layout, its
own outside counts), so it is checked against <prefix>_evaluate state by
state: xdot bit for bit (the lanes do the single call's operations in its
order), for counts below, at and above the lane width and not a multiple of
it, and the count it returns against the single calls' verdicts, with
states outside the domain and NaNs in p placed in some lanes only.
"""
from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

import mmgen
from mmgen import sampling
from mmgen.lanes import LANES
from support import REPO

SHAPES = {
    "N4n3q7z7": ((4, 3, 7, 7), "casadi", "exact"),
    "N1n1q0z0": ((1, 1, 0, 0), "casadi", "exact"),
    "N2n2q1z1-printed": ((2, 2, 1, 1), "casadi", "printed"),
    "N3n1q2z1-sympy": ((3, 1, 2, 1), "sympy", "exact"),
}
COUNTS = [0, 1, LANES - 1, LANES, LANES + 1, 17]


def call_batch(solver, states, p, library=None):
    """(xdot, count) of <prefix>_rhs_batch over ``states`` ((K, STATE_SIZE))."""
    states = np.ascontiguousarray(states, dtype=float).reshape(-1, solver.module.STATE_SIZE)
    p = np.ascontiguousarray(p, dtype=float)
    xdot = np.full_like(states, np.nan)
    batch = solver._batch if library is None else getattr(library, f"{solver.report.config.prefix}_rhs_batch")
    work = np.full(solver.module.WORK_SIZE, np.nan)      # garbage scratch must not matter
    count = batch(ctypes.c_size_t(states.shape[0]), ctypes.c_void_p(states.ctypes.data),
                  ctypes.c_void_p(p.ctypes.data), ctypes.c_void_p(xdot.ctypes.data),
                  ctypes.c_void_p(work.ctypes.data))
    return xdot, count


@pytest.fixture(scope="module", params=list(SHAPES.values()), ids=list(SHAPES))
def problem(request, make_solver):
    shape_tuple, backend, controller = request.param
    shape = mmgen.Shape(*shape_tuple)
    solver = make_solver(*shape_tuple, backend=backend, controller=controller)
    p, states = sampling.random_problem(shape, seed=3, states=max(COUNTS), fleet=True)
    return shape, solver, p, np.array(states)


@pytest.mark.parametrize("count", COUNTS)
def test_batch_gives_the_single_calls_bits(problem, count):
    shape, solver, p, states = problem
    states = states[:count]
    xdot, outside = call_batch(solver, states, p)
    single = np.array([solver.rhs(x, p) for x in states]).reshape(xdot.shape)
    assert outside == 0
    assert xdot.tobytes() == single.tobytes(), (
        f"max |batch - single| = {np.max(np.abs(xdot - single)) if count else 0}")
    assert np.array_equal(solver.rhs(states.reshape(count, shape.state_size), p), single)


def test_batch_counts_the_states_outside_lane_by_lane(problem):
    shape, solver, p, states = problem
    states = states.copy()
    # body 0 of robot 0 beyond the left wall in states 1 and 6; a NaN velocity in state 9
    states[[1, 6], 0] = -50.0
    states[9, -1] = np.nan
    verdicts = [solver.outside_count(x, p) != 0 for x in states]
    assert [k for k, v in enumerate(verdicts) if v] == [1, 6, 9]
    xdot, outside = call_batch(solver, states, p)
    assert outside == 3
    inside = [k for k, v in enumerate(verdicts) if not v]
    single = np.array([solver.rhs(states[k], p) for k in inside])
    assert xdot[inside].tobytes() == single.tobytes()


def test_a_nan_in_any_parameter_slot_puts_every_lane_outside(problem):
    shape, solver, p, states = problem
    states = states[:LANES + 1]
    missed = []
    for k in range(len(p)):
        bad = p.copy()
        bad[k] = np.nan
        if call_batch(solver, states, bad)[1] != len(states):
            missed.append(k)
    assert not missed, f"batch reports a NaN in p slots {missed[:10]} as inside for some state"


def avx2_available() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            return " avx2" in f.read()
    except OSError:
        return False


@pytest.mark.skipif(not (sys.platform.startswith("linux") and shutil.which("gcc") and avx2_available()),
                    reason="needs gcc and an AVX2 machine (Linux)")
def test_a_wider_simd_build_gives_the_same_bits(make_solver, tmp_path):
    """Built with -mavx2 (4 lanes per instruction instead of SSE2's 2) the batch still gives the single call's bits."""
    from mmgen.build import FLAGS

    shape = mmgen.Shape(4, 3, 7, 7)
    solver = make_solver(4, 3, 7, 7)
    prefix = solver.report.config.prefix
    library = tmp_path / "libwide.so"
    sources = sorted(str(path) for path in solver.report.directory.glob(f"{prefix}*.c"))
    subprocess.run(["gcc", *FLAGS, "-mavx2", "-o", str(library), *sources, "-lm"], check=True)
    wide = ctypes.CDLL(str(library))
    p, states = sampling.random_problem(shape, seed=11, states=17)
    xdot, outside = call_batch(solver, np.array(states), p, library=wide)
    assert outside == 0
    assert xdot.tobytes() == np.array([solver.rhs(x, p) for x in states]).tobytes()


@pytest.mark.skipif(not shutil.which("gcc"), reason="needs gcc (its -fopt-info report)")
def test_gcc_vectorizes_every_lane_loop_without_a_library_call(tmp_path):
    """The batch's speed rests on gcc -O2 vectorizing the lane loops (benchmarks/README.md, "The C").

    A quiet comparison turned back into '<', a select left in the loop that
    computes its arm, or a call left among vector statements each make gcc
    give up on a loop, silently: the bits stay right and only the speed goes.
    """
    from mmgen.build import FLAGS

    source = REPO / "generated" / "mm_N4_n3_q7_z7" / "mm_N4_n3_q7_z7.c"
    lines = source.read_text().splitlines()
    lane_loops, inside, loop, calls = {}, None, None, re.compile(r"\b(sin|cos|tan|sqrt)\(")
    for number, line in enumerate(lines, 1):
        if line.startswith("static void kl_"):
            inside, loop = line.split("(")[0].split()[-1], None
        elif line.startswith("}"):
            inside = None
        elif inside and line.strip() == "for (l = 0; l < LANES; ++l) {":
            lane_loops[number], loop = inside, number
        elif inside and loop and calls.search(line):
            lane_loops[loop] = None          # a loop of library calls stays scalar
    vector_loops = {number: name for number, name in lane_loops.items() if name}
    assert len(set(vector_loops.values())) == 6, lane_loops      # the six lane kernels of the exact controller
    report = subprocess.run(["gcc", *FLAGS, "-fopt-info-vec-optimized", "-o", str(tmp_path / "lib.so"),
                             str(source), "-lm"], capture_output=True, text=True, check=True).stderr
    vectorized = {int(m.group(1)) for m in re.finditer(rf"{source.name}:(\d+):\d+: optimized: loop vectorized",
                                                       report)}
    missed = {number: name for number, name in vector_loops.items() if number not in vectorized}
    assert not missed, f"gcc did not vectorize the lane loops at lines {missed}"
