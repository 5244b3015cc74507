"""Running a scenario: the closed loop integrated inside the domain of L.

``simulate(scenario)`` compiles (or reuses) the scenario shape's solver and
integrates xdot = f(x, p) from the scenario's initial state with

- ``method="c"``: the generated Dormand-Prince 5(4) integrator
  (templates/integrator.c.j2), the whole run in C, called in chunks of
  step attempts so that a progress bar moves and Ctrl-C stops it between
  chunks with everything up to there kept;
- ``method="scipy"``: one of scipy.integrate.solve_ivp's methods (RK45,
  DOP853, Radau, BDF, LSODA, RK23) on the compiled right-hand side.  The
  method object is stepped the way solve_ivp steps it, so that each step can
  be checked like the C integrator checks it and, if it fails, rejected and
  retried smaller from the last accepted state.

Both paths apply the same acceptance rules (see the integrator header): a
step whose stages, end or output samples leave the domain of L (any
avoidance value <= 0, or a joint angle th_m, m >= 2, changing sign), or
along which L rises by more than round-off, is never accepted.  Both record
samples on the grid k * output_interval from the method's dense output (for
plotting), step rows (every accepted step), and the run's exact account:
extrema of every avoidance value, control, speed and |xdot| over the whole
solution and arrival times located on the dense output (see the integrator
header).

The result (:class:`SimulationResult`) holds the rows, the account
(:class:`RunAccount`), how the run ended and why, and saves itself as .npz
and CSV.
"""
from __future__ import annotations

import math
import time

import numpy as np

from mmgen import model
from mmgen.layout import AVOIDANCE_FAMILIES, avoidance_layout
from mmgen.shape import Shape

from mmgen.runtime.run.c_stretch import CHUNK_STEPS, CIntegrator
from mmgen.runtime.run.detours import DetourPlanner, detour_summary, pushing_hardest
from mmgen.runtime.run.integration import LYAPUNOV_RTOL, STALL_FRACTION, Run, SimulationError, extrema_values
from mmgen.runtime.result import (FAMILY_NAMES, STATUS_WORDS, STATUSES, RunAccount, SimulationResult, describe_avoidance,
                     load_result, state_component_name)
from mmgen.runtime.run.scipy_stretch import SCIPY_METHODS, ScipyIntegrator
from mmgen.runtime.solvers import load_solver

__all__ = ["simulate", "SimulationError", "SCIPY_METHODS"]

# Stalled, in words that are true.  At the time limit, a robot that has not
# arrived has stalled when over the last STALL_WINDOW of the simulated time
# (a fraction of the run, at least STALL_MIN_WINDOW time units) its
# end-effector came no closer to its target than it had been before, by more
# than STALL_FRACTION of the remaining distance, and it is not closing in at
# the end (closer than it was earlier in that window by as much: a robot
# that swung past and is coming back has its next approach still to come);
# otherwise the run was cut while it made progress or still moved ("time
# limit").  A stalled robot sits at a local minimum of L only if the
# gradient of L over its configuration (x, y, th_0..th_n) at the end is below
# LOCAL_MINIMUM_GRADIENT times its value at the start; otherwise it is "no
# progress: held by" the obstacle term pushing hardest on it.  All of this reads the step rows (the solution), not the grid.
STALL_WINDOW = 0.1
STALL_MIN_WINDOW = 1.0
LOCAL_MINIMUM_GRADIENT = 1e-3


def _check_settings(scenario):
    """Sizes and ranges of the scenario's arrays (its RunSettings checked themselves when made)."""
    from mmgen.runtime.scenario.checks import value_problems

    problems = value_problems(scenario)
    if problems:
        raise SimulationError("; ".join(problems))


# ------------------------------------------------------------ the outcome in words

def _distance_to_target(shape, p_view, x):
    rs = shape.robot_state_size
    return np.array([math.hypot(x[i * rs] - p_view.target(i)[0], x[i * rs + 1] - p_view.target(i)[1])
                     for i in range(shape.N)])


def _rejection_text(shape, rejection) -> tuple[str, dict]:
    """Why steps were rejected, in words, and the structured failure record."""
    reason, index = rejection["reason"], rejection["index"]
    failure = dict(rejection)
    if reason in ("domain", "joint", "lyapunov") and index >= 0:
        what = describe_avoidance(shape, index)
        failure.update(family=what["family"], robots=[r + 1 for r in what["robots"]], where=what["text"])
        if reason == "domain":
            text = f"the steps kept leaving the domain of L: {what['text']} (value {rejection['value']:.3g})"
        elif reason == "joint":
            text = f"the steps kept crossing a joint singularity: {what['text']}"
        else:
            text = (f"L kept rising ({rejection['rise']:.3g} times its round-off allowance); smallest "
                    f"avoidance value there: {what['text']} ({rejection['value']:.3g})")
    elif reason == "error" and index >= 0:
        text = f"the local error of {state_component_name(shape, index)} could not be controlled"
        failure.update(robots=[index // shape.robot_state_size + 1], where=state_component_name(shape, index))
    else:
        text = "the local error could not be controlled"
    if rejection.get("message"):
        text = f"{rejection['message']}; last rejected step: {text}"
    return text, failure


def _stalled_robots(shape, p_view, t, states, arrived, radius):
    """(stalled, swinging): [(robot, distance to its target)] of robots that have stalled (see
    STALL_WINDOW), and [(robot, closest distance so far, when)] of those that came no closer
    but are closing in again, so the run cannot tell yet."""
    t = np.asarray(t, float)
    if len(t) < 3:
        return [], []
    duration = t[-1] - t[0]
    window = t >= t[-1] - max(STALL_WINDOW * duration, STALL_MIN_WINDOW)
    if window.all() or not window.any():
        return [], []
    rs = shape.robot_state_size
    targets = np.array([p_view.target(i) for i in range(shape.N)])
    distance = np.hypot(states[:, 0::rs][:, :shape.N] - targets[:, 0], states[:, 1::rs][:, :shape.N] - targets[:, 1])
    before, recent = distance[~window].min(axis=0), distance[window].min(axis=0)
    farthest = distance[window].max(axis=0)
    stalled, swinging = [], []
    for i in range(shape.N):
        if arrived[i] or distance[-1, i] < radius[i]:       # arrived, or inside and settling
            continue
        slack = STALL_FRACTION * max(distance[-1, i] - radius[i], 0.0)
        if recent[i] <= before[i] - slack:                   # closer than ever: progress
            continue
        # closer now than earlier in the window: it swung past its target (or off an obstacle)
        # and is coming back, its next approach still to come (an underdamped robot's swing can
        # outlast the window of a short run)
        if distance[-1, i] < farthest[i] - slack:
            k = int(np.argmin(distance[:, i]))
            swinging.append((i, float(distance[k, i]), float(t[k])))
        else:
            stalled.append((i, float(distance[-1, i])))
    return stalled, swinging


def _blocking_obstacle(shape, avoidance, p, robot) -> str:
    """The wall, ellipse, rod or robot body pushing hardest on ``robot`` (see detours.pushing_hardest)."""
    k = pushing_hardest(shape, avoidance, p, robot)
    if k < 0:
        return "none"
    return f"{describe_avoidance(shape, k)['text']}, value {np.asarray(avoidance, float)[k]:.3g}"


def _configuration_gradient(shape, gradient, robot) -> float:
    """|dL/d(x, y, th_0..th_n)| of one robot."""
    rs = shape.robot_state_size
    return float(np.linalg.norm(np.asarray(gradient)[robot * rs:robot * rs + shape.n + 3]))


def _build_result(scenario, run: Run, method: str, wall_time: float, solver) -> SimulationResult:
    shape = scenario.shape
    p = np.asarray(scenario.parameters, float)
    p_view = model.ParameterView(shape, [float(v) for v in p])
    radius = np.asarray(scenario.target_radius, float)
    solution = run.steps if run.steps is not None and len(run.steps["t"]) else {"t": run.t, "x": run.states}
    x_final = np.asarray(solution["x"][-1])
    t_final = float(solution["t"][-1])
    final = solver.evaluate(x_final, p)
    distance = _distance_to_target(shape, p_view, x_final)
    arrival = np.where(run.arrived, run.arrival_time, np.nan)
    failure = None
    outcome = run.outcome
    status = outcome
    far = ", ".join(f"robot {i + 1} {distance[i]:.3g}" for i in range(shape.N))
    if outcome == "arrived":
        message = (f"every robot inside its target with speeds below {scenario.settings.arrival_speed:g} "
                   f"at t = {t_final:.6f}")
    elif outcome in ("step_collapse", "max_steps"):
        status = "step_collapse"
        text, failure = (_rejection_text(shape, run.rejection) if run.rejection else
                         (f"no step was rejected, the error control shrank the step to "
                          f"{run.statistics.get('last_step', float('nan')):.3g}", {}))
        failure["distance_to_target"] = distance.tolist()
        head = (f"step size fell below min_step = {scenario.settings.min_step:g}" if outcome == "step_collapse"
                else f"gave up after max_steps = {scenario.settings.max_steps} step attempts")
        when = run.rejection["time"] if run.rejection else t_final
        message = f"{head} at t = {when:.6g}: {text}; distance to target: {far}"
        failure["outcome"] = outcome
    elif outcome == "left_domain":
        text, failure = _rejection_text(shape, run.rejection)
        message = f"the initial state is not inside the domain of L: {failure.get('where', '?')} " \
                  f"(value {run.rejection['value']:.3g})"
    elif outcome == "interrupted":
        message = f"interrupted at t = {t_final:.6g} (of {scenario.settings.end_time:g}); distance to target: {far}"
    else:
        stalled, swinging = _stalled_robots(shape, p_view, solution["t"], np.asarray(solution["x"]), run.arrived,
                                            radius)
        pending = [i for i in range(shape.N) if not run.arrived[i]]
        rs, n = shape.robot_state_size, shape.n
        if stalled:
            status = "stalled"
            start_gradient = solver.evaluate(np.asarray(scenario.initial_state, float), p)["gradient"]
            parts = []
            for i, _ in stalled:
                held = _blocking_obstacle(shape, final["avoidance"], p, i)
                ratio = _configuration_gradient(shape, final["gradient"], i) / max(
                    _configuration_gradient(shape, start_gradient, i), np.finfo(float).tiny)
                verdict = (f"a local minimum of L (|grad L| of its configuration {ratio:.2g} of its start "
                           f"value; held by {held})" if ratio <= LOCAL_MINIMUM_GRADIENT else
                           f"no progress: held by {held} (|grad L| of its configuration still {ratio:.2g} of "
                           f"its start value, so not a local minimum)")
                window = max(STALL_WINDOW * t_final, STALL_MIN_WINDOW)
                parts.append(f"robot {i + 1} stalled at ({x_final[i * rs]:.3f}, {x_final[i * rs + 1]:.3f}), "
                             f"{distance[i]:.3g} from its target, no closer over the last {window:.3g} time "
                             f"units: {verdict}")
            failure = {"stalled": [i + 1 for i, _ in stalled], "distance_to_target": distance.tolist()}
            message = f"time limit t = {t_final:g} reached; " + "; ".join(parts)
        else:
            parts = []
            swings = {i: (closest, when) for i, closest, when in swinging}
            for i in pending:
                speed = float(np.abs(x_final[i * rs + n + 3:(i + 1) * rs]).max())
                if distance[i] < radius[i]:
                    parts.append(f"robot {i + 1} (inside its target, largest speed {speed:.3g} >= "
                                 f"{scenario.settings.arrival_speed:g})")
                elif i in swings:
                    parts.append(f"robot {i + 1} ({distance[i]:.3g} from its target, largest speed {speed:.3g}, "
                                 f"closing in again after its closest approach {swings[i][0]:.3g} at "
                                 f"t = {swings[i][1]:.3g})")
                else:
                    parts.append(f"robot {i + 1} ({distance[i]:.3g} from its target, largest speed {speed:.3g})")
            how = "were still moving" if swinging else "still made progress"
            message = f"time limit t = {t_final:g} reached while the robots {how}; not arrived: " + ", ".join(parts)
    if run.statistics.get("detours"):
        message += f"; detours: {detour_summary(run.statistics['detours'])}"
    clearance = {family: run.clearance[:, k] for k, family in enumerate(AVOIDANCE_FAMILIES)
                 if avoidance_layout(shape)[family].size}
    if run.extrema_value is not None:
        value, time_, index = run.extrema_value, run.extrema_time, run.extrema_index
    else:       # no step taken (outside the domain at the start): the initial state is the whole run
        start = solver.evaluate(np.asarray(scenario.initial_state, float), p)
        value, index = extrema_values(shape, scenario.initial_state, start["xdot"], start["controls"],
                                      start["avoidance"])
        time_ = np.zeros(value.size)
    account = RunAccount.from_extrema(
        shape, value, time_, index, status=status, final_time=t_final, arrival_time=arrival,
        lyapunov_start=float(run.lyapunov_start if np.isfinite(run.lyapunov_start) else run.lyapunov[0]),
        lyapunov_end=float(np.ravel(final["lyapunov"])[0]), lyapunov_largest_rise=float(run.largest_rise),
        steps_accepted=int(run.statistics.get("accepted", 0)),
        steps_rejected=(None if run.statistics.get("rejected_error", 0) is None
                        else int(run.statistics.get("rejected", 0))),
        rhs_evaluations=int(run.statistics.get("evaluations", 0)),
        located_evaluations=int(run.statistics.get("located_evaluations", 0)))
    return SimulationResult(t=np.asarray(run.t), states=np.asarray(run.states), controls=np.asarray(run.controls),
                            lyapunov=np.asarray(run.lyapunov), clearance=clearance, status=status,
                            message=message, arrival_time=arrival, final_error=distance, scenario=scenario,
                            method=method, wall_time=wall_time, lyapunov_scale=np.asarray(run.scale),
                            statistics=run.statistics, failure=failure, steps=run.steps, account=account)


# ------------------------------------------------------------ entry point

def simulate(scenario, method: str = "c", scipy_method: str = "RK45", progress=None, solver_output=None,
             *, solver=None, lyapunov_rtol: float = LYAPUNOV_RTOL, max_step: float = 0.0,
             chunk_steps: int = CHUNK_STEPS, keep_dense: bool = True) -> SimulationResult:
    """Integrate ``scenario`` from its initial state; see the module docstring.

    ``progress``: an object with ``.update(t)`` (e.g. mmgen.runtime.base.progress's
    bar over the end time) or a callable taking t.  ``solver_output``: folder of
    the compiled solvers (default :func:`mmgen.runtime.solvers.default_solver_dir`);
    ``solver``: the shape's loaded solver, for a caller that already has it
    (a command that loaded it to report a build failure in its own words).  ``max_step``
    bounds the step size (0: none).  ``keep_dense``: keep every step's dense
    output (C path), so that ``result.solution()`` evaluates the solution at
    any time.  Ctrl-C returns the run so far with status "interrupted".
    """
    from mmgen.runtime.base.signals import ctrl_c_between_steps

    if method not in ("c", "scipy"):
        raise SimulationError(f"unknown method {method!r}: expected 'c' or 'scipy'")
    if method == "scipy" and scenario.settings.detours:
        raise SimulationError(f"[run] detours = {scenario.settings.detours}: detours are taken by the C "
                              f"integrator only; use method 'c' or set detours = 0")
    _check_settings(scenario)
    shape = scenario.shape
    # Ctrl-C before the run raises at once; during it, between steps (the
    # integrator keeps the run so far); after the loop it waits for the account
    with ctrl_c_between_steps() as received:
        started = time.perf_counter()
        if solver is None:
            solver = load_solver(shape, solver_output)
        setup = time.perf_counter() - started
        if received is not None:
            progress = received.running(progress)
        if method == "c":
            integrator = CIntegrator(solver, shape)
            detours = (DetourPlanner(shape, scenario, solver, scenario.settings.detours)
                       if scenario.settings.detours else None)
            started = time.perf_counter()
            run = integrator.run(scenario, progress, lyapunov_rtol, chunk_steps, max_step, keep_dense,
                                 detours=detours)
            label = "c (Dormand-Prince 5(4))"
        else:
            integrator = ScipyIntegrator(solver, shape, scipy_method)
            started = time.perf_counter()
            run = integrator.run(scenario, progress, lyapunov_rtol, max_step if max_step > 0 else np.inf)
            label = f"scipy ({scipy_method})"
        wall_time = time.perf_counter() - started
        if received is not None:
            received.hold()
        run.statistics["setup_time"] = setup
        started = time.perf_counter()
        result = _build_result(scenario, run, label, wall_time, solver)
        run.statistics["accounting_time"] = time.perf_counter() - started
    if received is not None and received.signal is not None and result.status != "interrupted":
        result = _interrupted_as_it_ended(result)
    return result


def _interrupted_as_it_ended(result: SimulationResult) -> SimulationResult:
    """The whole run, marked "interrupted": Ctrl-C came after its last step, while it was accounted.

    The caller learns of the Ctrl-C the way it learns of one during the run
    (a campaign stops, storing no row); the message and ``statistics["ended_as"]``
    keep how the run itself ended.
    """
    import dataclasses

    ended = result.status
    result.statistics["ended_as"] = ended
    return dataclasses.replace(
        result, status="interrupted",
        message=f"interrupted as the run ended (the whole run is kept; it had ended: "
                f"{STATUS_WORDS.get(ended, ended)}: {result.message})",
        account=dataclasses.replace(result.account, status="interrupted") if result.account else None)
