"""The run's solution at any time: the dense output of every accepted step, as the integrator used it."""
from __future__ import annotations

import numpy as np


def dense_from_rows(x, corrections) -> np.ndarray:
    """The step rows' dense coefficients from their states (r1, r2) and the saved r3..r5."""
    corrections = np.asarray(corrections, float)
    ends = np.flatnonzero(np.isfinite(corrections[:, 0]))
    starts = np.concatenate([[0], ends[:-1]])
    dense = np.full((len(x), 5 * x.shape[1]), np.nan)
    nx = x.shape[1]
    dense[ends, :nx] = x[starts]
    dense[ends, nx:2 * nx] = x[ends] - x[starts]
    dense[ends, 2 * nx:] = corrections[ends]
    return dense


class Solution:
    """The run's solution at any time: the dense output of every accepted step.

    Built from the step rows' ``dense`` coefficients (the C integrator
    records them): ``solution(t)`` evaluates the same 4th-order interpolant
    the integrator used, at one time or an array of times inside the run.
    """

    def __init__(self, steps: dict):
        dense = np.asarray(steps["dense"], float)
        t = np.asarray(steps["t"], float)
        ends = np.flatnonzero(np.isfinite(dense[:, 0]))
        if not ends.size:
            raise ValueError("the run kept no dense output")
        nx = dense.shape[1] // 5
        self.end = t[ends]
        self.start = np.concatenate([[t[0]], self.end[:-1]])
        self.coefficients = dense[ends].reshape(-1, 5, nx)

    def __call__(self, t):
        t = np.asarray(t, float)
        k = np.clip(np.searchsorted(self.end, t, side="left"), 0, len(self.end) - 1)
        s = ((t - self.start[k]) / (self.end[k] - self.start[k]))[..., None]
        r = self.coefficients[k]
        r1, r2, r3, r4, r5 = (r[..., j, :] for j in range(5))
        return r1 + s * (r2 + (1 - s) * (r3 + s * (r4 + (1 - s) * r5)))
