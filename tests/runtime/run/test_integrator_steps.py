"""The C integrator driven through its C API directly (ctypes, one step attempt per call where it
matters): its step sizes against Hairer's DOPRI5 (Hairer, Norsett, Wanner, "Solving Ordinary
Differential Equations I", Sec. II.4, and their Fortran code dopri5.f), and the combinations of
optional outputs the header allows.

The references are the book's algorithms written out here in numpy on the compiled right-hand
side (the model is the input, not what is tested): HINIT for the first step size, with
Euclidean sums of the scaled components as in dopri5.f and h <= hmax = end_time - t0, and the
PI step-size controller.
"""
from __future__ import annotations

import ctypes
import dataclasses

import numpy as np
import pytest

import mmgen
from mmgen.layout import AVOIDANCE_FAMILIES
from mmgen.runtime.run.c_stretch import CIntegrator
from mmgen.runtime.solvers import load_solver
from mmgen.runtime.result.account import LYAPUNOV_RTOL
from mmgen.runtime.scenario import random_scenario

SHAPE = mmgen.Shape(2, 2, 1, 1)


def hairer_hinit(f, x, rtol, atol, hmax, order=5):
    """dopri5.f's HINIT: the first step size for the state x (Euclidean norms of the scaled vectors)."""
    sk = atol + rtol * np.abs(x)
    f0 = f(x)
    dnf = np.sum((f0 / sk) ** 2)
    dny = np.sum((x / sk) ** 2)
    h = 1e-6 if dnf <= 1e-10 or dny <= 1e-10 else np.sqrt(dny / dnf) * 0.01
    h = min(h, hmax)
    f1 = f(x + h * f0)                                       # an explicit Euler step
    der2 = np.sqrt(np.sum(((f1 - f0) / sk) ** 2)) / h        # the second derivative of the solution
    der12 = max(abs(der2), np.sqrt(dnf))
    # h^order max(|f0|, |der2|) = 0.01
    h1 = max(1e-6, h * 1e-3) if der12 <= 1e-15 else (0.01 / der12) ** (1.0 / order)
    return min(100 * h, h1, hmax)


def doubles(array):
    return array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class Started:
    """One run through the C API after <prefix>_integrator_start: its settings, status, state x,
    parameters p and work array, which every later call passes again (``code``: the start's)."""

    def __init__(self, integrator, scenario):
        self.integrator = integrator
        self.settings = integrator.settings(scenario, LYAPUNOV_RTOL)
        self.status = integrator.Status()
        self.x = np.array(scenario.initial_state, float)
        self.p = np.ascontiguousarray(scenario.parameters, float)
        self.work = np.zeros(integrator.work_size)
        self.code = integrator._start(ctypes.byref(self.settings), ctypes.byref(self.status), 0.0,
                                      doubles(self.x), doubles(self.p), doubles(self.work))

    def sample_capacity(self) -> int:
        return int(self.integrator._capacity(ctypes.byref(self.settings), 0.0))

    def extrema(self, shape):
        """An extrema struct over arrays this run keeps alive, every entry unset."""
        self._value = np.full(self.integrator.extrema_size, np.inf)
        self._time = np.full(self.integrator.extrema_size, np.nan)
        self._index = np.full(shape.N * len(AVOIDANCE_FAMILIES), -1, dtype=np.int_)
        return self.integrator.Extrema(doubles(self._value), doubles(self._time),
                                       self._index.ctypes.data_as(ctypes.POINTER(ctypes.c_long)))

    def integrate(self, step_budget, samples, steps=None, extrema=None) -> int:
        """One <prefix>_integrate call (steps, extrema: None passes NULL); its return code."""
        return self.integrator._integrate(
            ctypes.byref(self.settings), ctypes.byref(self.status), doubles(self.x), doubles(self.p), step_budget,
            ctypes.byref(samples.struct), None if steps is None else ctypes.byref(steps.struct),
            None if extrema is None else ctypes.byref(extrema), doubles(self.work))


def start(integrator, scenario):
    """status.h after <prefix>_integrator_start, and the start's return code name."""
    run = Started(integrator, scenario)
    return integrator.outcomes[run.code], run.status.h


@pytest.fixture(scope="module")
def integrator(solver_dir):
    return CIntegrator(load_solver(SHAPE, solver_dir), SHAPE)


def scenario_for(seed, rtol, atol, moving):
    """A random start (at rest), or the same with every speed of each robot set to 0.1 (v, w_0, ..., w_n)."""
    scenario = random_scenario(SHAPE, seed=seed)
    x = np.array(scenario.initial_state, float)
    size = SHAPE.robot_state_size                       # x, y, th_0..th_n, v, w_0..w_n
    speeds = [i * size + k for i in range(SHAPE.N) for k in range(SHAPE.n + 3, size)]
    assert np.all(x[speeds] == 0.0)
    if moving:
        x[speeds] = 0.1
    return dataclasses.replace(scenario, initial_state=x,
                               settings=dataclasses.replace(scenario.settings, rtol=rtol, atol=atol))


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("tolerances", [(1e-6, 1e-9), (1e-3, 1e-6), (1e-9, 1e-12)])
def test_the_first_step_is_hairers_starting_step(integrator, seed, moving, tolerances):
    scenario = scenario_for(seed, *tolerances, moving)
    solver, p, s = integrator.solver, scenario.parameters, scenario.settings
    expected = hairer_hinit(lambda y: solver.rhs(y, p), scenario.initial_state, s.rtol, s.atol, s.end_time)
    code, h = start(integrator, scenario)
    assert code == "running"
    assert h == pytest.approx(expected, rel=1e-9)


def test_the_first_step_at_rest_is_a_hundred_euler_probes(integrator):
    """Robots at rest (v = w = 0): the speeds' scale is atol alone, so |f0| is large in the error
    norm, the Euler probe h0 is small and HINIT's min(100 h0, h1) takes 100 h0."""
    scenario = scenario_for(1, 1e-6, 1e-9, moving=False)
    solver, p, s = integrator.solver, scenario.parameters, scenario.settings
    x = scenario.initial_state
    f = lambda y: solver.rhs(y, p)  # noqa: E731
    sk = s.atol + s.rtol * np.abs(x)
    h0 = 0.01 * np.sqrt(np.sum((x / sk) ** 2) / np.sum((f(x) / sk) ** 2))
    expected = hairer_hinit(f, x, s.rtol, s.atol, s.end_time)
    assert expected == pytest.approx(100 * h0)                # the case is the one it says
    code, h = start(integrator, scenario)
    assert code == "running" and h == pytest.approx(100 * h0, rel=1e-9)


def step_by_step(integrator, scenario, calls=400):
    """One step attempt per call into C: (status before, status after, state before) of every attempt."""
    from mmgen.runtime.run.c_stretch import RowBuffer

    run = Started(integrator, scenario)
    assert run.code == 0
    samples = RowBuffer(integrator.Samples, scenario.shape, run.sample_capacity())
    attempts = []
    for _ in range(calls):
        before = integrator.Status.from_buffer_copy(run.status)
        start_state = run.x.copy()
        code = run.integrate(1, samples)
        attempts.append((before, integrator.Status.from_buffer_copy(run.status), start_state))
        if code != integrator.code["running"]:
            break
    return attempts


def test_the_step_size_controller_is_hairers_pi_controller(integrator):
    """dopri5.f after an accepted step with error err (the RMS of the scaled error estimate):
    fac = err^(0.2 - 0.75 beta) / facold^beta / safe, limited to [1/10, 5] (fac1 = 0.2, fac2 = 10),
    h_new = h / fac, not larger than h right after a rejection, and facold = max(err, 1e-4);
    after an error rejection h_new = h / min(5, err^(0.2 - 0.75 beta) / safe); beta = 0.04, safe = 0.9.
    A domain, joint or L rejection halves h (mmgen's rule; this run has error rejections only, and no
    step reaches the growth limit: test_integrator_rules.py makes the other rejections)."""
    beta, safe = 0.04, 0.9
    scenario = scenario_for(2, 1e-3, 1e-6, moving=True)
    accepted = rejected = known = 0
    for before, after, _ in step_by_step(integrator, scenario):
        if after.accepted == before.accepted + 1:
            accepted += 1
            h = after.last_step
            assert after.error_memory >= 1e-4
            if after.error_memory > 1e-4:            # then it is this step's err
                known += 1
                fac = after.error_memory ** (0.2 - 0.75 * beta) / before.error_memory ** beta / safe
                expected = h / min(5.0, max(0.1, fac))
                if before.previous_rejected:
                    expected = min(expected, h)
                assert after.h == pytest.approx(expected, rel=1e-12), (accepted, h, after.error_memory)
            else:
                # err <= 1e-4: the step grows by the factor fac gives at err = 1e-4 at least
                assert after.h >= h / max(0.1, 1e-4 ** (0.2 - 0.75 * beta) / before.error_memory ** beta / safe) \
                    * (1 - 1e-12) or before.previous_rejected
        else:
            assert after.rejected == before.rejected + 1
            rejected += 1
            h = after.last_rejection_step
            if after.last_rejection == 1:             # error: last_rejection_value is err
                fac = after.last_rejection_value ** (0.2 - 0.75 * beta) / safe
                assert after.h == pytest.approx(h / min(5.0, fac), rel=1e-12)
            else:
                assert after.h == pytest.approx(0.5 * h, rel=1e-15)
            assert after.error_memory == before.error_memory
    assert accepted > 50 and rejected > 0 and known > 20


def whole_run(integrator, scenario, keep_steps, keep_extrema):
    """The run through the C API with step rows and extrema each kept or not (NULL): the step rows."""
    from mmgen.runtime.run.c_stretch import RowBuffer

    run = Started(integrator, scenario)
    assert run.code == 0
    shape = scenario.shape
    samples = RowBuffer(integrator.Samples, shape, run.sample_capacity())
    steps = RowBuffer(integrator.Samples, shape, 20000)
    code = run.integrate(0, samples, steps if keep_steps else None, run.extrema(shape) if keep_extrema else None)
    assert integrator.outcomes[code] == "arrived"
    return samples.rows(), steps.rows() if keep_steps else None


def test_step_rows_without_extrema_are_the_step_rows_with_them(integrator):
    """The header lets a caller keep step rows and pass no extrema (NULL): the rows at the step ends
    (every column: the controls and clearances are those of each step's end) are the same."""
    scenario = scenario_for(0, 1e-6, 1e-9, moving=False)
    samples_both, both = whole_run(integrator, scenario, True, True)
    samples_rows, rows = whole_run(integrator, scenario, True, False)
    samples_none, _ = whole_run(integrator, scenario, False, False)
    for name in samples_both:                     # the samples never depend on what else is kept
        np.testing.assert_array_equal(samples_rows[name], samples_both[name])
        np.testing.assert_array_equal(samples_none[name], samples_both[name])
    # with extrema, located minima add rows between the step ends: compare the step ends
    ends = np.isin(both["t"], rows["t"])
    assert len(rows["t"]) > 10 and ends.sum() == len(rows["t"])
    for name in ("t", "x", "controls", "lyapunov", "lyapunov_scale", "clearance"):
        np.testing.assert_array_equal(rows[name], both[name][ends], err_msg=name)


@pytest.mark.parametrize("end_time, interval", [(1.0, 0.1), (4.0, 0.25), (3.7, 0.1)])
def test_a_buffer_of_sample_capacity_rows_never_needs_draining(integrator, end_time, interval):
    """<prefix>_sample_capacity: "a buffer this large never needs draining": one call with no step
    budget runs to end_time, the buffer ends with every grid sample (and one final sample when the end
    is off the grid), and the integrator never asked for room."""
    from mmgen.runtime.run.c_stretch import RowBuffer

    scenario = scenario_for(0, 1e-6, 1e-9, moving=False)
    scenario = dataclasses.replace(scenario, settings=dataclasses.replace(
        scenario.settings, end_time=end_time, output_interval=interval))
    run = Started(integrator, scenario)
    assert run.code == 0
    capacity = run.sample_capacity()
    grid = int(np.floor(end_time / interval + 1e-9)) + 1           # t = 0, interval, ... <= end_time
    on_grid = abs(end_time / interval - round(end_time / interval)) < 1e-9
    assert capacity == grid + 1
    samples = RowBuffer(integrator.Samples, scenario.shape, capacity)
    code = run.integrate(0, samples)
    assert integrator.outcomes[code] == "end_time"
    assert samples.struct.count == grid + (0 if on_grid else 1)


def test_buffers_of_exactly_the_rows_asked_for_are_enough(integrator):
    """NEED_ROOM's samples_needed and steps_needed are enough: a caller that starts with one-row
    buffers and, on each NEED_ROOM, copies the rows out and provides exactly the rows asked for
    gets the run a large buffer gets, row for row (located minima included)."""
    from mmgen.runtime.run.c_stretch import RowBuffer

    scenario = scenario_for(0, 1e-6, 1e-9, moving=False)
    big_samples, big_steps = whole_run(integrator, scenario, True, True)
    run = Started(integrator, scenario)
    assert run.code == 0
    shape = scenario.shape
    samples, steps = RowBuffer(integrator.Samples, shape, 1), RowBuffer(integrator.Samples, shape, 1)
    extrema = run.extrema(shape)
    status = run.status
    asked = 0
    while True:
        code = run.integrate(0, samples, steps, extrema)
        if code != integrator.code["need_room"]:
            break
        asked += 1
        assert asked < 100000, (f"the integrator keeps asking for room at t = {status.t} "
                                f"({status.samples_needed} sample and {status.steps_needed} step rows)")
        for buffer, needed in ((samples, status.samples_needed), (steps, status.steps_needed)):
            buffer.drain()
            buffer._allocate(int(needed))           # exactly what it asked for
    assert integrator.outcomes[code] == "arrived" and asked > 10
    small_samples, small_steps = samples.rows(), steps.rows()
    for name in big_samples:
        np.testing.assert_array_equal(small_samples[name], big_samples[name], err_msg=name)
    for name in big_steps:
        np.testing.assert_array_equal(small_steps[name], big_steps[name], err_msg=name)


def test_a_joint_rejection_reports_the_angle_that_crossed_zero(solver_dir):
    """One 3-link arm turning th_3 towards 0 at w_3 = -1.8 behind a thin barrier (its xi = 1e-5): the
    steps that would carry th_3 through 0 are rejected as "joint", and each reports the trial's th_3
    (state index 5: x, y, th_0, th_1, th_2, th_3, ...), on the other side of 0 from the step's start."""
    import oracle
    from mmgen.runtime.scenario import RunSettings, Scenario

    P = oracle.Problem(
        N=1, n=3, eta=(20.0, 20.0), l=np.array([0.8, 0.5, 0.4, 0.3]), b0=0.5, e=(0.05, 0.07, 0.03),
        vmax=1.0, phimax=0.7, wmax=np.array([1.0, 2.0, 2.0]), eps=0.0, target=np.array([(14.0, 11.0)]),
        ellipses=np.zeros((0, 5)), rods=np.zeros((0, 4)), alpha=np.full((1, 4, 4), 0.05),
        gamma=np.zeros((1, 4, 0)), sigma=np.zeros((1, 4, 0)), phi=np.zeros((1, 1, 4, 4)),
        beta=np.full((1, 5), 0.05), xi=np.array([[0.05, 0.05, 1e-5, 0.05, 0.05]]), delta=np.full((1, 5), 1.0))
    shape = mmgen.Shape(1, 3, 0, 0)
    scenario = Scenario(name="arm", description="joint rule", shape=shape, parameters=oracle.pack(P),
                        initial_state=np.array([8.0, 8.0, 0.3, 0.4, 0.6, 0.05, 0.0, 0.0, 0.0, 0.0, -1.8]),
                        target_radius=np.array([0.2]),
                        settings=RunSettings(end_time=3.0, rtol=0.1, atol=0.1, output_interval=0.05))
    arm = CIntegrator(load_solver(shape, solver_dir), shape)
    joint = [(after, start) for before, after, start in step_by_step(arm, scenario, calls=3000)
             if after.rejected == before.rejected + 1 and arm.rejections[after.last_rejection] == "joint"]
    assert joint
    for after, start in joint:
        assert np.sign(after.last_rejection_value) == -np.sign(start[5]) != 0, (start[5], after.last_rejection_value)


def test_the_call_budget_is_a_function_of_the_shape_alone():
    """Where the calls into C end decides the evaluation counts a run reports: from the shape alone, the
    same on every machine and in every worker; full chunks at the paper's shape, one attempt a call at
    800,001 ellipses (a rhs of 64 ms), about CALL_SECONDS at the nominal cost in between."""
    from mmgen.runtime.run import c_stretch

    paper, huge, mid = mmgen.Shape(4, 3, 7, 7), mmgen.Shape(1, 3, 800_001, 0), mmgen.Shape(64, 3, 20, 20)
    assert c_stretch.call_budget(paper, 200) == 200
    assert c_stretch.call_budget(huge, 200) == 1
    budget = c_stretch.call_budget(mid, 200)
    assert 1 < budget < 200
    seconds = c_stretch.attempt_seconds(mid)
    assert budget * seconds <= c_stretch.CALL_SECONDS < (budget + 1) * seconds
    assert c_stretch.call_budget(mid, 200) == budget                 # no state, no clock
    assert c_stretch.call_budget(paper, 0) == 0                      # 0: the caller's "no limit"
    assert c_stretch.interactions(mmgen.Shape(2, 1, 3, 1)) == 2 * 2 * 5 + 1 * 4
