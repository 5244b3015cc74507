"""How a run ended, in words: its status, the message that says why, and the failure record.

Read from the integrator's run record (``mmgen.runtime.run.integration.Run``:
outcome, rows, the last rejected step) and the solver's outputs at the end;
what the words mean is documented with each rule below.
"""
from __future__ import annotations

import math

import numpy as np

from mmgen import model

from mmgen.runtime.base.names import describe_avoidance, state_component_name
from mmgen.runtime.result.detour import detour_summary
from mmgen.runtime.result.terms import pushing_hardest

# Closing in, for the stall rule (below) and the detours'
# rest rule (mmgen.runtime.run.detours): coming closer to the target by more than
# this fraction of the distance still left.
STALL_FRACTION = 0.01

# Stalled, in words that are true.  At the time limit, a robot that has not
# arrived has stalled when over the last STALL_WINDOW of the simulated time
# (a fraction of the run, at least STALL_MIN_WINDOW time units) its
# end-effector came no closer to its target than it had been before, by more
# than STALL_FRACTION of the remaining distance, and it is not closing in at
# the end (closer than it was earlier in that window by as much: a robot
# that swung past and is coming back has its next approach still to come);
# otherwise the run was cut while it made progress or still moved ("time
# limit"), or, when every robot that has not arrived is inside its target
# disk over that whole window and only moves faster than arrival_speed, while
# it settles ("settling"; a robot swinging through its target is not).
# A stalled robot sits at a local minimum of L only if the gradient of L
# over its configuration (x, y, th_0..th_n) at the end is below
# LOCAL_MINIMUM_GRADIENT times its value at the start; otherwise it is "no
# progress: held by" the obstacle term pushing hardest on it.  All of this reads the step rows (the
# solution), not the grid.
STALL_WINDOW = 0.1
STALL_MIN_WINDOW = 1.0
LOCAL_MINIMUM_GRADIENT = 1e-3


def distance_to_target(shape, p_view, x):
    starts = shape.robot_state_starts
    return np.array([math.hypot(x[starts[i]] - p_view.target(i)[0], x[starts[i] + 1] - p_view.target(i)[1])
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
        failure.update(robots=[shape.robot_of_state(index)[0] + 1], where=state_component_name(shape, index))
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
    starts = np.asarray(shape.robot_state_starts)
    targets = np.array([p_view.target(i) for i in range(shape.N)])
    distance = np.hypot(states[:, starts] - targets[:, 0], states[:, starts + 1] - targets[:, 1])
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


def _settled_inside(shape, p_view, t, states, radius, robots) -> bool:
    """Whether each of ``robots`` stayed inside its target disk over the whole last window of the run
    (the stall rule's window): creeping in at the end, not swinging through its target."""
    t = np.asarray(t, float)
    if not robots or len(t) < 2:
        return False
    window = t >= t[-1] - max(STALL_WINDOW * (t[-1] - t[0]), STALL_MIN_WINDOW)
    if window.all():                     # a run shorter than the window: not long enough to tell
        return False
    for i in robots:
        target, start = p_view.target(i), shape.robot_state_starts[i]
        d = np.hypot(states[window, start] - target[0], states[window, start + 1] - target[1])
        if not np.all(d < radius[i]):
            return False
    return True


def _blocking_obstacle(shape, avoidance, p, robot) -> str:
    """The wall, ellipse, rod or robot body pushing hardest on ``robot`` (see terms.pushing_hardest)."""
    k = pushing_hardest(shape, avoidance, p, robot)
    if k < 0:
        return "none"
    return f"{describe_avoidance(shape, k)['text']}, value {np.asarray(avoidance, float)[k]:.3g}"


def _configuration_gradient(shape, gradient, robot) -> float:
    """|dL/d(x, y, th_0..th_n)| of one robot."""
    start = shape.robot_state_starts[robot]
    return float(np.linalg.norm(np.asarray(gradient)[start:start + shape.robot_links(robot) + 3]))


def describe_outcome(scenario, run, solver, final, distance) -> tuple[str, str, dict | None]:
    """(status, message, failure) of ``run``: ``final`` is the solver's evaluation at the run's last
    state, ``distance`` each end-effector's distance to its target there."""
    shape = scenario.shape
    p = np.asarray(scenario.parameters, float)
    p_view = model.ParameterView(shape, [float(v) for v in p])
    radius = np.asarray(scenario.target_radius, float)
    solution = run.steps if run.steps is not None and len(run.steps["t"]) else {"t": run.t, "x": run.states}
    x_final = np.asarray(solution["x"][-1])
    t_final = float(solution["t"][-1])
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
    elif outcome in ("contact", "speed_limit", "joint_limit"):
        failure = dict(run.statistics["event"])
        failure["distance_to_target"] = distance.tolist()
        message = f"{failure['message']}; distance to target: {far}"
    elif outcome == "interrupted":
        message = f"interrupted at t = {t_final:.6g} (of {scenario.settings.end_time:g}); distance to target: {far}"
    else:
        stalled, swinging = _stalled_robots(shape, p_view, solution["t"], np.asarray(solution["x"]), run.arrived,
                                            radius)
        pending = [i for i in range(shape.N) if not run.arrived[i]]
        starts = shape.robot_state_starts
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
                parts.append(f"robot {i + 1} stalled at ({x_final[starts[i]]:.3f}, {x_final[starts[i] + 1]:.3f}), "
                             f"{distance[i]:.3g} from its target, no closer over the last {window:.3g} time "
                             f"units: {verdict}")
            failure = {"stalled": [i + 1 for i, _ in stalled], "distance_to_target": distance.tolist()}
            message = f"time limit t = {t_final:g} reached; " + "; ".join(parts)
        elif _settled_inside(shape, p_view, solution["t"], np.asarray(solution["x"]), radius, pending):
            status = "settling"
            parts = [f"robot {i + 1} largest speed {float(np.abs(x_final[shape.robot_speed_slice(i)]).max()):.3g}"
                     for i in pending]
            message = (f"time limit t = {t_final:g} reached with every robot inside its target disk, still "
                       f"moving faster than arrival_speed = {scenario.settings.arrival_speed:g}: "
                       + ", ".join(parts))
        else:
            parts = []
            swings = {i: (closest, when) for i, closest, when in swinging}
            for i in pending:
                speed = float(np.abs(x_final[shape.robot_speed_slice(i)]).max())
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
    braked = run.statistics.get("braking_samples")
    if braked:          # a stall or time limit reached by braking is not the controller's own doing
        message += (f"; the controller braked at {braked} of {run.statistics['control_samples']} samples "
                    f"(the measured state outside the domain of L)")
    return status, message, failure
