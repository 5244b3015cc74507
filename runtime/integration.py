"""What the two integration paths share: the run record and the acceptance rules.

The C integrator (templates/integrator.c.j2) and the scipy path
(mmgen.runtime.scipy_integrator) accept a step only inside the domain of L
and with L non-increasing within round-off; the arrival test and the
joint-sign test are written here once for the Python side.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmgen.layout import avoidance_layout
from mmgen.shape import Shape


class SimulationError(ValueError):
    """A scenario or setting the integrator cannot run (one line, user facing)."""


# A rise of L between two compared states is allowed up to this multiple of
# L's round-off scale s(x) = L + sum_j |x_j dL/dx_j|.  Measured on random
# states of the paper's shape: perturbing every component of x by up to two
# ulps moves L by at most 1.8 eps s(x); two evaluations compared against each
# other differ by twice that, and 64 eps leaves a margin of about 10 over it.
LYAPUNOV_RTOL = 64 * np.finfo(float).eps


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


def robot_arrival(shape: Shape, x, p_view, radius, speed_tolerance):
    """Per robot: end-effector within its target radius and every speed below the tolerance."""
    out = np.zeros(shape.N, dtype=bool)
    n, rs = shape.n, shape.robot_state_size
    for i in range(shape.N):
        tx, ty = p_view.target(i)
        robot = x[i * rs:(i + 1) * rs]
        inside = (robot[0] - tx) ** 2 + (robot[1] - ty) ** 2 < radius[i] ** 2
        out[i] = inside and bool(np.all(np.abs(robot[n + 3:]) < speed_tolerance))
    return out


def joint_crossing(shape: Shape, a, b) -> int:
    """Avoidance index of |th_m| for the first th_m (m >= 2) changing sign from a to b, or -1."""
    layout = avoidance_layout(shape)
    rs, nj = shape.robot_state_size, 2 * shape.n - 1
    for i in range(shape.N):
        for m in range(2, shape.n + 1):
            j = i * rs + 2 + m
            if (a[j] > 0.0) != (b[j] > 0.0):
                return layout["joint"].offset + nj * i + 2 * (m - 2)
    return -1


def notify(progress, value):
    """Tell a progress bar (``.update(t)``) or a callable where the run is."""
    if progress is None:
        return
    if hasattr(progress, "update"):
        progress.update(value)
    else:
        progress(value)
