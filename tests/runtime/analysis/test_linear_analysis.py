"""The linear analysis at a target (mmgen.runtime.analysis.linear) against independent computations.

- the eigenvalues against numpy's of a central-difference Jacobian of the rhs (no generated Jacobian);
- at the target under eps = 0, the closed form of the equations: F_i = 0 and grad F_i = 0 there,
  and L reads the angles only through F_i (R_i) and F_i + eps (R_i^lim), so every angle column of
  robot i's block is zero: n + 1 zero eigenvalues whose span is th_0..th_n, and none once eps > 0
  restores the joints;
- the distance to the linear equilibrium along a mode, against a state displaced from an equilibrium
  by a known step along that mode.
"""
from __future__ import annotations

import numpy as np
import pytest

from mmgen.runtime.analysis import linear_analysis, on_target
from mmgen.runtime.analysis.linear import AnalysisError, coordinate_names, robot_spectrum


def central_block(solver, x, p, robot, rs, h=1e-6):
    """Robot ``robot``'s block of d xdot / dx by central differences of the rhs."""
    own = slice(robot * rs, (robot + 1) * rs)
    block = np.empty((rs, rs))
    for k in range(rs):
        e = np.zeros(x.size)
        e[robot * rs + k] = h
        block[:, k] = ((solver.rhs(x + e, p) - solver.rhs(x - e, p)) / (2 * h))[own]
    return block


def with_floor(scenario, floor):
    return scenario.with_parameters(limit_floor=floor)


@pytest.fixture(scope="module")
def arrived(small, solver_dir):
    """(scenario, solver, the final state of its arriving C run)."""
    from mmgen.runtime.solvers import load_solver

    scenario, result = small
    assert result.status == "arrived"
    return scenario, load_solver(scenario.shape, solver_dir), result.states[-1]


@pytest.mark.parametrize("floor", [0.0, 0.01])
def test_eigenvalues_are_those_of_central_differences(arrived, floor):
    scenario, solver, x = arrived
    shape = scenario.shape
    analysis = linear_analysis(scenario, x, solver, (floor,))
    p = np.asarray(with_floor(scenario, floor).parameters, float)
    for i, spectrum in enumerate(analysis.spectra[0]):
        block = central_block(solver, x, p, i, shape.robot_state_size)
        independent = np.linalg.eigvals(block)
        scale = np.max(np.abs(block))
        # every eigenvalue has an independent one within the differences' error (1e-7 of the block)
        for value in spectrum.eigenvalues:
            assert np.min(np.abs(independent - value)) <= 1e-6 * scale, (i, value)
        slowest = min((-v.real for v in independent if -v.real > 1e-6 * scale), default=None)
        assert spectrum.slowest.rate == pytest.approx(slowest, rel=1e-2, abs=1e-6 * scale)


def test_on_target_eps0_leaves_every_angle_uncontrolled_and_a_floor_restores_the_joints(arrived):
    scenario, solver, x = arrived
    shape = scenario.shape
    target = on_target(scenario, x)
    assert np.max(np.abs(solver.rhs(target, np.asarray(scenario.parameters, float)))) == 0.0
    zero, floored = linear_analysis(scenario, target, solver, (0.0, 0.01)).spectra
    angles = {f"th_{m}" for m in range(shape.n + 1)}
    for spectrum in zero:
        assert len(spectrum.neutral) == shape.n + 1
        assert all(m.eigenvalue == 0 for m in spectrum.neutral)
        assert {name for name, share in spectrum.neutral_span if share > 0.999} == angles
    for spectrum in floored:
        # the joint barriers, (F + eps) R^lim, hold the links; what stays free is the heading about
        # the end-effector (no barrier reads th_0)
        assert len(spectrum.neutral) < shape.n + 1
        assert all(share < 0.01 for name, share in spectrum.neutral_span if name not in ("th_0",))


def test_distance_to_the_linear_equilibrium_along_the_slowest_mode(arrived):
    scenario, solver, x = arrived
    shape = scenario.shape
    rs = shape.robot_state_size
    equilibrium = on_target(scenario, x)
    p = np.asarray(scenario.parameters, float)
    values, vectors = np.linalg.eig(solver.jacobian(equilibrium, p)[:rs, :rs])
    for k in np.flatnonzero(values.real < 0):
        for step in (1e-6, 1e-5):
            direction = vectors[:, k].real
            displaced = equilibrium.copy()
            displaced[:rs] += step * direction
            moved = robot_spectrum(solver.jacobian(displaced, p), solver.rhs(displaced, p), shape, 0, 0.0)
            nearest = int(np.argmin(np.abs(moved.eigenvalues - values[k])))
            # the displacement lies in the mode's real invariant subspace: its length is what is left
            assert moved.distances[nearest] == pytest.approx(step * np.linalg.norm(direction), rel=1e-3)
    # at the equilibrium nothing is left along any mode
    assert not robot_spectrum(solver.jacobian(equilibrium, p), solver.rhs(equilibrium, p), shape, 0,
                              0.0).distances.any()


def test_coordinate_names_follow_the_state_layout():
    from mmgen.layout import robot_state_layout
    from mmgen.shape import Shape

    shape = Shape(1, 3)
    slots = robot_state_layout(shape).slot_names()
    names = coordinate_names(shape)
    assert len(names) == len(slots) == shape.robot_state_size
    assert names[:2] == ["x", "y"] and names[shape.n + 3] == "v"
    assert [slots[k] for k in (2, shape.n + 4)] == ["theta[body=0]", "omega[body=0]"]


def test_bad_states_and_floors_are_refused_in_one_line(arrived):
    scenario, solver, x = arrived
    shape = scenario.shape
    cases = [(x[:-1], (0.0,), rf"^the state has shape \({x.size - 1},\); {shape.name} needs \({x.size},\)$"),
             (np.where(np.arange(x.size) == 3, np.nan, x), (0.0,), r"^the state is not finite at 1 coordinates$"),
             (x, (-1.0,), r"^limit floor -1: expected a number >= 0$")]
    outside = x.copy()
    outside[0] = -1e3                      # robot 1's end-effector far beyond the left wall
    cases.append((outside, (0.0,), r"^the state is outside the domain of L \(\d+ avoidance values <= 0\)"))
    for state, floors, message in cases:
        with pytest.raises(AnalysisError, match=message):
            linear_analysis(scenario, state, solver, floors)
