"""Threads sharing one compiled Solver get exactly the serial results.

ctypes releases the GIL during a C call, so two threads are inside the C
code of one Solver at once; the C functions keep their scratch in the work
array they are given.  The wrapper gives each thread its own work array;
with one array per Solver (the bug these tests hold off) the threads
overwrite each other's scratch and some results come out wrong.
"""
from __future__ import annotations

import threading

import numpy as np
import pytest

import mmgen
from mmgen import sampling

THREADS = 4


def run_in_threads(work, count=THREADS):
    """Run work(thread_index) in ``count`` threads started together; their results."""
    barrier = threading.Barrier(count)
    results, errors = [None] * count, []

    def body(k):
        try:
            barrier.wait()
            results[k] = work(k)
        except BaseException as exc:      # reported below, with the thread's index
            errors.append((k, exc))

    threads = [threading.Thread(target=body, args=(k,)) for k in range(count)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    return results


@pytest.fixture(scope="module")
def paper_shaped(make_solver):
    """The paper's shape (the largest work array of the test shapes) and 64 feasible states."""
    shape = mmgen.Shape(4, 3, 7, 7)
    p, states = sampling.random_problem(shape, seed=3, states=64)
    return make_solver(4, 3, 7, 7), p, np.array(states)


def test_threads_calling_rhs_get_the_serial_values_bit_for_bit(paper_shaped):
    solver, p, states = paper_shaped
    serial = np.array([solver.rhs(x, p) for x in states])
    rounds = 300

    def work(k):
        order = np.random.default_rng(k).permutation(len(states))
        out = np.empty((rounds, len(states), states.shape[1]))
        for r in range(rounds):
            for s in order:
                out[r, s] = solver.rhs(states[s], p)
        return out

    for out in run_in_threads(work):
        wrong = np.argwhere(np.any(out != serial[None], axis=2))
        assert wrong.size == 0, f"{len(wrong)} of {rounds * len(states)} rhs calls differ"


def test_threads_calling_batched_rows_get_the_serial_values_bit_for_bit(paper_shaped):
    solver, p, states = paper_shaped
    serial = solver.rhs(states, p)
    rows = {"controls": solver.controls(states, p), "lyapunov": solver.lyapunov(states, p),
            "gradient": solver.gradient(states, p)}

    def work(k):
        got = [solver.rhs(states[k::2], p) for _ in range(60)]
        got += [solver.rhs(states, p) for _ in range(20)]
        return got, {name: getattr(solver, name)(states, p) for name in rows}

    for k, (batches, others) in enumerate(run_in_threads(work)):
        for b, batch in enumerate(batches):
            expected = serial[k::2] if b < 60 else serial
            assert np.array_equal(batch, expected), f"thread {k}, batch {b} differs"
        for name, value in others.items():
            assert np.array_equal(value, rows[name]), f"thread {k}: batched {name} differs"


def test_each_thread_has_its_own_work_array(paper_shaped):
    solver = paper_shaped[0]
    addresses = run_in_threads(lambda k: solver._work())
    assert len(set(addresses)) == THREADS
    assert solver._work() == solver._work()          # reused within a thread, not per call


def test_load_solver_from_threads_builds_once_and_shares_it(tmp_path):
    from mmgen.runtime.solvers import load_solver

    shape = mmgen.Shape(2, 1, 1, 0)
    loaded = run_in_threads(lambda k: load_solver(shape, solver_output=tmp_path))
    assert all(s is loaded[0] for s in loaded)
    library = tmp_path / shape.name / f"lib{shape.name}.so"
    assert library.exists()
    leftovers = [p.name for p in library.parent.iterdir() if p.name.startswith(f".{library.name}.")]
    assert leftovers == [f".{library.name}.hash"]       # the stamp, no temporary


def test_threads_building_one_fresh_solver_build_it_once(tmp_path):
    """Without load_solver's cache: the folder's file lock also excludes threads of one process."""
    shape = mmgen.Shape(1, 2, 0, 1)
    p, (x,) = sampling.random_problem(shape, seed=0)
    solvers = run_in_threads(lambda k: mmgen.solver(*shape.as_tuple(), output=tmp_path))
    assert sum(s.report.rebuilt for s in solvers) == 1
    assert all(np.array_equal(s.rhs(x, p), solvers[0].rhs(x, p)) for s in solvers)
