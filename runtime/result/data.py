"""The data of one run: :class:`SimulationResult` (rows, account, how it ended) and what is derived from it.

Two kinds of data come out of a run:

- rows for plotting: the grid samples every output_interval (``t``,
  ``states``, ...), and the step rows (``steps``: the start, every accepted
  step's end and the located extremum points: the solution as computed);
- :class:`RunAccount`: what the run reports (closest approaches, peak
  controls and speeds, arrival times, L, step counts), taken over the whole
  solution by the integrator, never from the rows.

Saving and reading are in :mod:`.files`, the summary text in :mod:`.summary`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mmgen.runtime.result import files
from mmgen.runtime.result.account import LYAPUNOV_RTOL, RunAccount
from mmgen.runtime.result.detour import taken_detours
from mmgen.runtime.result.solution import Solution
from mmgen.runtime.result.summary import summary_text


def across_changes(t, changes) -> np.ndarray:
    """Per pair of consecutive rows at times t: does it span a target change (so that the two L
    values are of different targets)?  The rows of one change time hold the state twice."""
    t = np.asarray(t, float)
    out = np.zeros(max(t.size - 1, 0), dtype=bool)
    for s in np.asarray(changes, float):
        out |= ((t[:-1] < s) & (s <= t[1:])) | ((t[:-1] == s) & (t[1:] == s))
    return out



@dataclass
class SimulationResult:
    """Rows of one run, its exact account, and how it ended.

    ``t``, ``states``, ``controls``, ``lyapunov``, ``clearance`` are the grid
    samples (every output_interval, for plotting and export); ``clearance``
    maps each avoidance family the shape has to its smallest value at each
    sample.  ``steps`` holds the step rows (t, x, controls, lyapunov,
    lyapunov_scale, clearance as arrays; see the module docstring).
    ``robot_clearance`` (samples, N, len(AVOIDANCE_FAMILIES)) is robot i's
    smallest avoidance value of family f at each sample (a robot pair counts
    for both robots; +inf where robot i has none; None for a run saved before
    file format 2), and ``steps["robot_clearance"]`` the same at each step row.
    ``account`` (:class:`RunAccount`) is what the run reports.  ``status``
    is one of :data:`STATUSES`; ``message`` says why in words (which robot,
    which constraint, when, how far from its target).
    """

    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    lyapunov: np.ndarray
    clearance: dict
    status: str
    message: str
    arrival_time: np.ndarray
    final_error: np.ndarray
    scenario: object
    method: str
    wall_time: float
    lyapunov_scale: np.ndarray | None = None
    statistics: dict = field(default_factory=dict)
    failure: dict | None = None
    steps: dict | None = None
    account: RunAccount | None = None
    robot_clearance: np.ndarray | None = None

    # ------------------------------------------------------- derived
    @property
    def converged(self) -> bool:
        return self.status == "arrived"

    def lyapunov_rise(self) -> tuple[float, int]:
        """Largest rise of L between consecutive grid samples over its allowance, and where.

        The allowance is lyapunov_rtol times L's round-off scale (or times L
        when the scale was not recorded); a ratio <= 1 means non-increasing.
        The whole-run figure is ``account.lyapunov_largest_rise``.
        """
        L = np.asarray(self.lyapunov, dtype=float)
        if L.size < 2:
            return 0.0, 0
        rtol = float(self.statistics.get("lyapunov_rtol", LYAPUNOV_RTOL))
        scale = np.asarray(self.lyapunov_scale if self.lyapunov_scale is not None else np.abs(L), float)
        allowance = rtol * np.maximum(scale[:-1], scale[1:])
        rise = np.diff(L)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(allowance > 0, rise / allowance, np.where(rise > 0, np.inf, 0.0))
        ratio[across_changes(np.asarray(self.t, float), self.target_changes())] = -np.inf
        k = int(np.argmax(ratio))
        return float(ratio[k]), k

    def target_changes(self) -> np.ndarray:
        """Times at which a detour moved a robot's target to a waypoint or back (L changes there)."""
        times = []
        for record in taken_detours(self.statistics):
            times.append(record.time)
            if record.ended is not None:
                times.append(record.ended)
        return np.array(sorted(set(times)), float)

    def solution(self) -> Solution | None:
        """The solution at any time (:class:`Solution`), if the run kept its dense output."""
        if not self.steps or "dense" not in self.steps or not np.isfinite(self.steps["dense"][:, 0]).any():
            return None
        return Solution(self.steps)

    def lyapunov_non_increasing(self) -> bool:
        if self.account is not None:
            return self.account.lyapunov_largest_rise <= 1.0
        return self.lyapunov_rise()[0] <= 1.0

    def closest_approach(self) -> dict:
        """family -> {"value", "time", "text"}: the smallest value over the whole run and whose it is."""
        if self.account is None:
            return {}
        return {family: {"value": e.value, "time": e.time, "text": e.text}
                for family, e in self.account.family_minimum().items()}

    def summary(self) -> str:
        """A few lines for a terminal: outcome, per robot, per family, L; every number from the account."""
        return summary_text(self)

    # ------------------------------------------------------- saving
    def save_npz(self, path) -> Path:
        """Everything in one .npz (numpy reads it; keys in :data:`.files.KEYS`), written atomically."""
        return files.write_npz(self, path)

    def save_csv(self, directory) -> list[Path]:
        """trajectory.csv (one row per sample) and robots.csv (arrival, final error)."""
        return files.write_csv(self, directory)


def load_result(path) -> SimulationResult:
    """A result saved by :meth:`SimulationResult.save_npz`, with its scenario."""
    return SimulationResult(**files.read_npz(path))
