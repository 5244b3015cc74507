"""The integrators' acceptance rules, each tested head-on in the C and the scipy path.

A step is accepted only if every stage, the end and every output sample lie
inside the domain of L, no joint angle th_m (m >= 2) changes sign, and L does
not rise beyond round-off.  Each test builds a one-robot problem where, with
loose tolerances, an unchecked step does break the rule (shown with plain
solve_ivp or with the rule switched off through the public lyapunov_rtol),
then requires that mmgen's run rejected such steps and that no saved sample
shows the violation.  The samples are judged by tests/oracle.py, not by the
model the integrators call.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mmgen
import oracle
from support import one_arm, wall_case
from mmgen.runtime.run import simulate as sim
from mmgen.runtime.scenario import RunSettings, Scenario

METHODS = ["c", "scipy"]


def plain_run(solver, scenario, tol):
    p = scenario.parameters
    return solve_ivp(lambda t, x: solver.rhs(x, p), (0.0, scenario.settings.end_time), scenario.initial_state,
                     rtol=tol, atol=tol).y.T


def oracle_lyapunov(P, states):
    return np.array([oracle.lyapunov(P, list(x)) for x in states])


def assert_non_increasing(P, result):
    """L by the oracle at the saved samples never rises beyond round-off (64 eps times its scale)."""
    L = oracle_lyapunov(P, result.states)
    scale = np.array([abs(v) + np.abs(x * oracle.gradient(P, x)).sum() for v, x in zip(L, result.states)])
    rise = np.diff(L) - 64 * np.finfo(float).eps * np.maximum(scale[1:], scale[:-1])
    assert rise.max() <= 0, f"L rises by {np.diff(L).max():.3g} between saved samples"


# ------------------------------------------------------------------ joint angle through 0

def joint_case(tol):
    # th_2 = 0.05 turning towards 0 at w_2 = -1.8 with a thin barrier (xi = 1e-5)
    return one_arm([8.0, 8.0, 0.3, 0.4, 0.05, 0.0, 0.0, 0.0, -1.8], tol, 3.0, xi_joint2=1e-5)


@pytest.mark.parametrize("tol", [1e-1, 1e-2])
def test_the_case_is_real_plain_steps_carry_th2_through_zero(make_solver, tol):
    P, scenario = joint_case(tol)
    states = plain_run(make_solver(1, 2, 0, 0), scenario, tol)
    assert states[:, 4].min() < -0.5                 # |th_2| > 0 on both sides: the values alone cannot see it


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("tol", [1e-1, 1e-2])
def test_a_step_carrying_a_joint_angle_through_zero_is_rejected(solver_dir, method, tol):
    P, scenario = joint_case(tol)
    result = sim.simulate(scenario, method, solver_output=solver_dir)
    assert result.status == "end_time", result.message
    assert result.t[-1] == pytest.approx(3.0)
    assert np.all(result.states[:, 4] > 0), "a saved sample has th_2 on the other side of 0"
    assert result.statistics["rejected_domain"] > 0
    assert min(oracle.flat_avoidance(P, x).min() for x in result.states) > 0
    assert_non_increasing(P, result)


# ------------------------------------------------------------------ leaving the domain, L rising


@pytest.mark.parametrize("tol", [1e-1, 1e-2])
def test_the_case_is_real_plain_steps_leave_the_domain(make_solver, tol):
    P, scenario = wall_case(tol)
    states = plain_run(make_solver(1, 2, 0, 0), scenario, tol)
    assert min(oracle.flat_avoidance(P, x).min() for x in states) < 0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("tol", [1e-1, 1e-2])
def test_a_step_leaving_the_domain_or_raising_L_is_rejected(solver_dir, method, tol):
    P, scenario = wall_case(tol)
    result = sim.simulate(scenario, method, solver_output=solver_dir)
    assert result.status == "stalled", result.message     # held by the wall it may not cross
    assert "robot 1 stalled" in result.message
    assert result.statistics["rejected_domain"] > 0
    assert result.statistics["rejected_lyapunov"] > 0
    values = np.array([oracle.flat_avoidance(P, x) for x in result.states])
    assert values.min() > 0, "a saved sample lies outside the domain of L"
    for family, series in result.clearance.items():
        np.testing.assert_allclose(series, values[:, oracle.family_slices(P)[family]].min(axis=1),
                                   rtol=1e-10, atol=1e-13, err_msg=family)
    assert_non_increasing(P, result)
    assert result.lyapunov_non_increasing()


@pytest.mark.parametrize("method", METHODS)
def test_without_the_lyapunov_rule_L_does_rise_here(solver_dir, method):
    """The same run with the rise allowance made enormous: L goes up between samples, so the rule is what stops it."""
    P, scenario = wall_case(1e-1)
    result = sim.simulate(scenario, method, solver_output=solver_dir, lyapunov_rtol=1e300)
    L = oracle_lyapunov(P, result.states)
    assert np.diff(L).max() > 1e-3
    assert result.statistics["rejected_lyapunov"] == 0


@pytest.mark.parametrize("method", METHODS)
def test_the_rise_allowance_is_a_round_off_multiple_not_a_tolerance(solver_dir, method):
    """lyapunov_rtol = 0 rejects every rise at all; the run still keeps every rule."""
    P, scenario = joint_case(1e-2)
    result = sim.simulate(dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings, end_time=1.0)),
                          method, solver_output=solver_dir, lyapunov_rtol=0.0)
    assert np.all(np.diff(result.lyapunov) <= 0)
    assert np.all(result.states[:, 4] > 0)
