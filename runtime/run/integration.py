"""What the two integration paths share: the run record and the acceptance rules.

The C integrator (templates/integrator.c.j2) and the scipy path
(mmgen.runtime.run.scipy_stretch) accept a step only inside the domain of L
and with L non-increasing within round-off; the arrival test and the
joint-sign test are written here once for the Python side.  The rise allowance
(LYAPUNOV_RTOL) and the EXTREMA layout are the account's (mmgen.runtime.result.account).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# The dip search of both paths takes its numbers from the description the C header's #defines are
# rendered from.
from mmgen.integrator_interface import EXTREMA_DEPTH, EXTREMA_GAIN
from mmgen.layout import avoidance_layout
from mmgen.shape import Shape


class SimulationError(ValueError):
    """A scenario or setting the integrator cannot run (one line, user facing)."""


@dataclass
class Run:
    """What an integration path hands to the result builder."""

    t: list
    states: list
    controls: list
    lyapunov: list
    scale: list
    clearance: list          # rows of len(AVOIDANCE_FAMILIES)
    outcome: str             # arrived, end_time, step_collapse, max_steps, left_domain, interrupted
    arrived: np.ndarray      # bool per robot at the end
    arrival_time: np.ndarray
    statistics: dict
    rejection: dict | None   # the last rejected step: reason, index, value, time, step, rise
    steps: dict | None = None            # step rows: t, x, controls, lyapunov, lyapunov_scale, clearance
    extrema_value: np.ndarray | None = None   # EXTREMA layout (see result.account.extrema_values), run minima
    extrema_time: np.ndarray | None = None
    extrema_index: np.ndarray | None = None   # avoidance index of each robot-family minimum
    lyapunov_start: float = math.nan
    largest_rise: float = 0.0                 # max (L_b - L_a) / max(s_a, s_b) over accepted comparisons
    robot_clearance: np.ndarray | None = None  # (samples, N, families), when the path has them already




def hermite_searches(f0, r0, f1, r1, h: float, running) -> list[tuple[int, float, float]]:
    """(entry, theta, depth) of every entry to search inside a step of size h (the C rule); depth is
    the modelled dip over the value (below EXTREMA_SHALLOW: take the model's minimiser, no search).

    f0, r0, f1, r1: the EXTREMA layout and its time derivative at the step's
    start and end; running: the run's minima including the end.  The cubic
    Hermite model of each entry over the step must have an interior local
    minimum that lowers the value by more than EXTREMA_GAIN of it, and that,
    EXTREMA_DEPTH times deeper, would reach the running minimum; theta is
    the model's minimiser (a step fraction).
    """
    f0, f1 = np.asarray(f0, float), np.asarray(f1, float)
    d0, d1 = h * np.asarray(r0, float), h * np.asarray(r1, float)
    best_s = np.full(f0.shape, np.nan)
    best_v = np.full(f0.shape, np.inf)
    # an entry infinite at both ends (an empty family is +inf) gives NaN coefficients, and every test
    # below is false for NaN: such an entry is never searched, as in the C rule
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a = 2.0 * (f0 - f1) + d0 + d1
        b = 3.0 * (f1 - f0) - 2.0 * d0 - d1
        c = d0
        disc = b * b - 3.0 * a * c
        root = np.sqrt(np.where(disc >= 0, disc, np.nan))
        q = -(b + np.where(b >= 0, root, -root))
        cubic = np.abs(a) >= 1e-300
        candidates = [np.where(cubic, q / (3.0 * a), np.where(b > 0, -c / (2.0 * b), np.nan)),
                      np.where(cubic & (q != 0), c / q, np.nan)]
        for s_ in candidates:
            ok = (s_ > 0) & (s_ < 1) & (6.0 * a * s_ + 2.0 * b > 0)
            v = ((a * s_ + b) * s_ + c) * s_ + f0
            better = ok & (v < best_v)
            best_s, best_v = np.where(better, s_, best_s), np.where(better, v, best_v)
        ends = np.minimum(f0, f1)
        gain = ends - best_v
        search = (np.isfinite(best_v) & ((d0 < 0) | (d1 > 0)) & (gain > EXTREMA_GAIN * np.abs(ends))
                  & (best_v - (EXTREMA_DEPTH - 1.0) * gain <= running))
    return [(int(e), float(best_s[e]), float(gain[e] / abs(ends[e])) if ends[e] else math.inf)
            for e in np.flatnonzero(search)]


def robot_arrival(shape: Shape, x, p_view, radius, speed_tolerance):
    """Per robot: end-effector within its target radius and every speed below the tolerance."""
    out = np.zeros(shape.N, dtype=bool)
    for i in range(shape.N):
        tx, ty = p_view.target(i)
        robot = x[shape.robot_state_slice(i)]
        inside = (robot[0] - tx) ** 2 + (robot[1] - ty) ** 2 < radius[i] ** 2
        out[i] = inside and bool(np.all(np.abs(robot[shape.robot_links(i) + 3:]) < speed_tolerance))
    return out


def joint_crossing(shape: Shape, a, b) -> int:
    """Avoidance index of |th_m| for the first th_m (m >= 2) changing sign from a to b, or -1."""
    layout = avoidance_layout(shape)
    for i, start in enumerate(shape.robot_state_starts):
        for m in range(2, shape.robot_links(i) + 1):
            j = start + 2 + m
            if (a[j] > 0.0) != (b[j] > 0.0):
                return layout["joint"].index(i, 2 * (m - 2))
    return -1


def notify(progress, value):
    """Tell a progress bar (``.update(t)``) or a callable where the run is."""
    if progress is None:
        return
    if hasattr(progress, "update"):
        progress.update(value)
    else:
        progress(value)
