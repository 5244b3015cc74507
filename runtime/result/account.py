"""What a run reports, taken over the whole solution by the integrator: :class:`RunAccount`.

The integrators keep the run's extrema in one flat EXTREMA layout
(:func:`extrema_size`; the C values are in <prefix>_integrator.h):
robot-family minima of the avoidance values, then -|u_k|, -|speed_k| and
-|xdot_i|, every entry minimised; :meth:`RunAccount.from_extrema` reads it.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from mmgen.layout import AVOIDANCE_FAMILIES
from mmgen.shape import Shape

from mmgen.runtime.base.names import describe_avoidance, speed_name
from mmgen.runtime.result.terms import robot_family_groups

# A rise of L between two compared states is allowed up to this multiple of
# L's round-off scale s(x) = L + sum_j |x_j dL/dx_j|.  Measured on random
# states of the paper's shape: perturbing every component of x by up to two
# ulps moves L by at most 1.8 eps s(x); two evaluations compared against each
# other differ by twice that, and 64 eps leaves a margin of about 10 over it.
LYAPUNOV_RTOL = 64 * np.finfo(float).eps


def extrema_size(shape: Shape) -> int:
    """Entries of the EXTREMA layout: robot-family minima, -|u|, -|speed|, -|xdot_i|."""
    return shape.N * len(AVOIDANCE_FAMILIES) + 2 * shape.control_size + shape.N


def extrema_values(shape: Shape, x, xdot, controls, avoidance, groups=None) -> tuple[np.ndarray, np.ndarray]:
    """The EXTREMA layout at one state (see <prefix>_integrator.h), every entry minimised, and the
    avoidance index of each robot-family minimum (-1 for an empty family)."""
    groups = robot_family_groups(shape) if groups is None else groups
    x, xdot = np.asarray(x, float), np.asarray(xdot, float)
    avoidance = np.asarray(avoidance, float)
    where = np.array([g[np.argmin(avoidance[g])] if g.size else -1 for g in groups], dtype=np.int64)
    minima = np.where(where >= 0, avoidance[np.maximum(where, 0)], np.inf)
    values = np.concatenate([minima, -np.abs(np.asarray(controls, float)), -np.abs(x[speed_indices(shape)]),
                             -robot_rates(shape, xdot)])
    return values, where


@dataclass(frozen=True)
class Extremum:
    """One extremum of the run: its value, when, which entry of its layout and what that is."""

    value: float
    time: float
    index: int               # into the avoidance layout, or into the controls layout (peaks)
    text: str                # e.g. "robot 1 link 3 against ellipse 4", "robot 1 u_1,2"
    robots: tuple            # 0-based robots it concerns


@lru_cache(maxsize=64)
def speed_indices(shape: Shape) -> np.ndarray:
    """Where (v, w_0..w_n) of every robot lie in the flat state, robot after robot: the last
    n_i + 2 slots of each robot's block, in the order of the controls that drive them."""
    out = np.concatenate([np.arange(block.start, block.stop) for block in
                          map(shape.robot_speed_slice, range(shape.N))])
    out.flags.writeable = False
    return out


def robot_rates(shape: Shape, xdot) -> np.ndarray:
    """|xdot_i| of every robot: of one state (N values) or of each row of a (rows, state size) array."""
    xdot = np.asarray(xdot, float)
    if shape.uniform:    # one row a robot: the sum as every saved run's accounts took it
        return np.sqrt(np.sum((xdot * xdot).reshape(*xdot.shape[:-1], shape.N, -1), axis=-1))
    return np.sqrt(np.stack([np.sum(xdot[..., shape.robot_state_slice(i)] ** 2, axis=-1)
                             for i in range(shape.N)], axis=-1))


def _control_name(shape: Shape, k: int) -> str:
    i, r = shape.robot_of_control(k)
    return f"robot {i + 1} u_{i + 1},{r + 1}"


def _speed_component_name(shape: Shape, k: int) -> str:
    i, r = shape.robot_of_control(k)
    return f"robot {i + 1} {speed_name(r).split(' ')[0]}"


@dataclass(frozen=True)
class RunAccount:
    """What a run reports, taken over the whole solution (see the integrator header).

    Stable fields (a campaign reads them; :meth:`row` flattens them):

    - ``status``: one of :data:`STATUSES`; ``final_time``;
    - ``arrival_time`` (N,): located arrival time of each robot, NaN if it has not arrived;
    - ``clearance_minimum``, ``clearance_minimum_time``, ``clearance_minimum_index``
      (N, len(AVOIDANCE_FAMILIES)): robot i's smallest avoidance value of family f
      over the run (a robot pair counts for both robots; +inf, NaN, -1 for a family
      the shape lacks), when, and which avoidance value (avoidance layout) it was;
    - ``control_peak``, ``control_peak_time`` (CONTROL_SIZE,): max |u_k|;
    - ``speed_peak``, ``speed_peak_time`` (CONTROL_SIZE,): max |v_i|, |w_i0|, ..., |w_in|;
    - ``rate_peak``, ``rate_peak_time`` (N,): max |xdot_i| (Euclidean norm of robot i's block);
    - ``lyapunov_start``, ``lyapunov_end``: L(x(0)), L(x(final_time));
    - ``lyapunov_largest_rise``: the largest rise of L between two compared
      points of accepted steps over L's round-off scale (a run accepts only
      rises up to lyapunov_rtol; negative: it fell everywhere);
    - ``steps_accepted``, ``steps_rejected`` (None if the method does not
      tell), ``rhs_evaluations`` (integration), ``located_evaluations``
      (rates and extremum searches);
    - ``control_square_integral`` (CONTROL_SIZE,): the integral of u_k^2 over the run (a sampled
      run: exact, its input is piecewise constant; the continuous loop: the trapezoid rule over the
      accepted step ends), :func:`effort_of_steps`;
    - ``saturated_time`` (N,): how long some control of robot i was clipped to its accel_limit (0
      without a limit).  Both are NaN in files written before they existed.
    """

    shape: Shape
    status: str
    final_time: float
    arrival_time: np.ndarray
    clearance_minimum: np.ndarray
    clearance_minimum_time: np.ndarray
    clearance_minimum_index: np.ndarray
    control_peak: np.ndarray
    control_peak_time: np.ndarray
    speed_peak: np.ndarray
    speed_peak_time: np.ndarray
    rate_peak: np.ndarray
    rate_peak_time: np.ndarray
    lyapunov_start: float
    lyapunov_end: float
    lyapunov_largest_rise: float
    steps_accepted: int
    steps_rejected: int | None
    rhs_evaluations: int
    located_evaluations: int
    control_square_integral: np.ndarray | None = None
    saturated_time: np.ndarray | None = None

    ARRAYS = ("arrival_time", "clearance_minimum", "clearance_minimum_time", "clearance_minimum_index",
              "control_peak", "control_peak_time", "speed_peak", "speed_peak_time", "rate_peak", "rate_peak_time")
    EFFORT = ("control_square_integral", "saturated_time")
    SCALARS = ("status", "final_time", "lyapunov_start", "lyapunov_end", "lyapunov_largest_rise",
               "steps_accepted", "steps_rejected", "rhs_evaluations", "located_evaluations")

    @classmethod
    def from_extrema(cls, shape: Shape, value, time, index, **scalars) -> "RunAccount":
        """From the integrators' EXTREMA layout (maxima stored negated) and robot-family indices."""
        nf, nu = len(AVOIDANCE_FAMILIES), shape.control_size
        value, time = np.asarray(value, float), np.asarray(time, float)
        cut = np.cumsum([shape.N * nf, nu, nu])
        clear, control, speed, rate = np.split(value, cut)
        t_clear, t_control, t_speed, t_rate = np.split(time, cut)
        index = np.asarray(index, np.int64).reshape(shape.N, nf)
        t_clear = np.where(index >= 0, t_clear.reshape(shape.N, nf), np.nan)
        return cls(shape=shape, clearance_minimum=clear.reshape(shape.N, nf), clearance_minimum_time=t_clear,
                   clearance_minimum_index=index, control_peak=-control, control_peak_time=t_control,
                   speed_peak=-speed, speed_peak_time=t_speed, rate_peak=-rate, rate_peak_time=t_rate, **scalars)

    def family_minimum(self) -> dict:
        """family -> :class:`Extremum` for every family the shape has (AVOIDANCE_FAMILIES order)."""
        out = {}
        for c, family in enumerate(AVOIDANCE_FAMILIES):
            column = self.clearance_minimum[:, c]
            if self.clearance_minimum_index[:, c].max() < 0:
                continue
            i = int(np.argmin(column))
            k = int(self.clearance_minimum_index[i, c])
            what = describe_avoidance(self.shape, k)
            out[family] = Extremum(float(column[i]), float(self.clearance_minimum_time[i, c]), k, what["text"],
                                   tuple(what["robots"]))
        return out

    def robot_family_minimum(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, time, avoidance index), each (N, len(AVOIDANCE_FAMILIES)); +inf / NaN / -1 if empty."""
        return self.clearance_minimum, self.clearance_minimum_time, self.clearance_minimum_index

    def peak_control(self, robot: int) -> Extremum:
        """The largest |u_i,r| of robot i (0-based) over the run."""
        block = self.shape.robot_control_slice(robot)
        k = block.start + int(np.argmax(self.control_peak[block]))
        return Extremum(float(self.control_peak[k]), float(self.control_peak_time[k]), k,
                        _control_name(self.shape, k), (robot,))

    def peak_speed(self, robot: int) -> Extremum:
        """The largest |v_i| or |w_im| of robot i (0-based) over the run."""
        block = self.shape.robot_control_slice(robot)
        k = block.start + int(np.argmax(self.speed_peak[block]))
        return Extremum(float(self.speed_peak[k]), float(self.speed_peak_time[k]), k,
                        _speed_component_name(self.shape, k), (robot,))

    def __post_init__(self):
        nu, N = self.shape.control_size, self.shape.N
        for name, size in zip(self.EFFORT, (nu, N)):
            value = getattr(self, name)
            object.__setattr__(self, name, np.full(size, np.nan) if value is None else np.asarray(value, float))

    def effort(self, robot: int) -> float:
        """The integral of |u_i|^2 (every control of robot i, 0-based) over the run."""
        return float(np.sum(self.control_square_integral[self.shape.robot_control_slice(robot)]))

    def row(self) -> dict:
        """Flat scalars (one table row): the stable fields above, per family and per robot."""
        out = {name: getattr(self, name) for name in self.SCALARS}
        for family, e in self.family_minimum().items():
            out[f"min_{family}"] = e.value
            out[f"min_{family}_time"] = e.time
            out[f"min_{family}_pair"] = e.text
        for i in range(self.shape.N):
            out[f"arrival_time_{i + 1}"] = float(self.arrival_time[i])
            peak = self.peak_control(i)
            out[f"peak_control_{i + 1}"] = peak.value
            out[f"peak_control_{i + 1}_time"] = peak.time
            out[f"peak_speed_{i + 1}"] = self.peak_speed(i).value
            out[f"peak_rate_{i + 1}"] = float(self.rate_peak[i])
            out[f"effort_{i + 1}"] = self.effort(i)
            out[f"saturated_time_{i + 1}"] = float(self.saturated_time[i])
        return out

    def to_arrays(self) -> dict:
        """npz-ready arrays (prefix ``account_``)."""
        out = {f"account_{name}": np.asarray(getattr(self, name)) for name in self.ARRAYS + self.EFFORT}
        out["account_scalars"] = np.str_(json.dumps({name: getattr(self, name) for name in self.SCALARS}))
        return out

    @classmethod
    def from_arrays(cls, shape: Shape, data) -> "RunAccount | None":
        if "account_scalars" not in data:
            return None
        return cls(shape=shape, **{name: data[f"account_{name}"].copy() for name in cls.ARRAYS},
                   **{name: data[f"account_{name}"].copy() for name in cls.EFFORT if f"account_{name}" in data},
                   **json.loads(str(data["account_scalars"])))


def effort_of_steps(shape: Shape, t, controls) -> tuple[np.ndarray, np.ndarray]:
    """(integral of u_k^2, saturated time per robot) of a continuous run from its step rows: the
    trapezoid rule over the accepted step ends (the controls are smooth along a step), no limit."""
    t = np.asarray(t, float)
    u2 = np.asarray(controls, float) ** 2
    if t.size < 2:
        return np.zeros(shape.control_size), np.zeros(shape.N)
    return np.sum(0.5 * (u2[1:] + u2[:-1]) * np.diff(t)[:, None], axis=0), np.zeros(shape.N)
