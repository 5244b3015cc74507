"""What the curves are drawn from (grid samples and step rows merged in time), and what every figure notes.

Curves are drawn from the solution, not from the output samples alone: the
grid samples, every accepted step's end and the located extremum points
(``result.steps``), merged in time, so a control spike or a clearance dip
shows at its true height.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmgen.layout import AVOIDANCE_FAMILIES
from mmgen.runtime.result.status import STATUS_WORDS

from mmgen.runtime.plots.scene import robot_name


@dataclass(frozen=True)
class Timeline:
    """What the curves are drawn from: grid samples and step rows, merged in time."""

    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    lyapunov: np.ndarray
    clearance: dict            # family -> values (families the rows carry)
    robot_clearance: np.ndarray | None = None   # (rows, N, families): each robot's; None if not carried


def timeline(result) -> Timeline:
    """The grid samples plus every step row (accepted step ends, located extrema), sorted by time."""
    t = np.asarray(result.t, float)
    states, controls = np.asarray(result.states, float), np.asarray(result.controls, float)
    lyapunov = np.asarray(result.lyapunov, float)
    clearance = {f: np.asarray(v, float) for f, v in result.clearance.items() if np.size(v) == t.size}
    robots = getattr(result, "robot_clearance", None)
    robots = np.asarray(robots, float) if robots is not None and len(robots) == t.size else None
    steps = getattr(result, "steps", None)
    if steps and len(steps.get("t", ())):
        columns = [AVOIDANCE_FAMILIES.index(f) for f in clearance]
        t = np.concatenate([t, steps["t"]])
        states = np.vstack([states, steps["x"]])
        controls = np.vstack([controls, steps["controls"]])
        lyapunov = np.concatenate([lyapunov, steps["lyapunov"]])
        clearance = {f: np.concatenate([v, np.asarray(steps["clearance"])[:, c]])
                     for (f, v), c in zip(clearance.items(), columns)}
        step_robots = steps.get("robot_clearance")
        robots = (np.concatenate([robots, np.asarray(step_robots, float)])
                  if robots is not None and step_robots is not None and len(step_robots) == len(steps["t"])
                  else None)
        order = np.argsort(t, kind="stable")
        later = np.diff(t[order]) > 0
        # one row per time, but two at a target change (detours): the end of one stretch, the start
        # of the next (the first and the last row of that time; L and the controls jump there)
        changes = result.target_changes() if hasattr(result, "target_changes") else np.zeros(0)
        keep = order[np.concatenate([[True], later])
                     | (np.concatenate([later, [True]]) & np.isin(t[order], changes))]
        t, states, controls, lyapunov = t[keep], states[keep], controls[keep], lyapunov[keep]
        clearance = {f: v[keep] for f, v in clearance.items()}
        robots = robots[keep] if robots is not None else None
    return Timeline(t, states, controls, lyapunov, clearance, robots)


def check_run(result) -> None:
    """A run to draw has samples, and states and controls of its scenario's shape."""
    shape = result.scenario.shape
    t = np.asarray(result.t)
    if t.ndim != 1 or t.size == 0:
        raise ValueError("the run has no samples to draw (result.t is empty)")
    expected = {"states": shape.state_size, "controls": shape.control_size}
    for name, width in expected.items():
        got = np.shape(getattr(result, name))
        if got != (t.size, width):
            raise ValueError(f"result.{name} has shape {got}, expected ({t.size}, {width}) for {shape.name}")


def status_line(result) -> str:
    """How the run ended, in the summary's words ("time limit", "settling"), and its time span."""
    code = getattr(result, "status", "")
    status = STATUS_WORDS.get(code, code)
    t = np.asarray(result.t)
    return f"{status}, t = {t[0]:g} .. {t[-1]:.4g}" if t.size else str(status)


def mark_arrival(ax, result, i: int):
    arrival = getattr(result, "arrival_time", None)
    if arrival is not None and i < len(arrival) and np.isfinite(arrival[i]):
        ax.axvline(arrival[i], color="0.4", linestyle=":", linewidth=1.0,
                   label=f"{robot_name(i)} arrives (t = {arrival[i]:.3g})")
