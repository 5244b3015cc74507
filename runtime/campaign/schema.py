"""One results schema: the columns of a campaign's rows, their types, and how a run fills them.

Every executor, the store, the report and the tuner use these columns; a
row is a plain dict keyed by them.  The Parquet files carry
``mmgen.campaign.schema_version`` in their metadata.

What the numbers are (read from the whole run, not from printed output):

- ``status``: one of :data:`STATUS_WORDS`' values: "arrived" (every robot in
  its target disk with every speed below arrival_speed), "stalled" (a robot
  stopped closing in on its target over the last 10% of the run), "time
  limit" (end_time reached otherwise), "left the domain" (the initial state
  is outside the domain of L), "step collapse" (the step size fell below
  min_step or max_steps was used up), "error" (the run raised: ``message``
  has the exception).  ``success`` is status == "arrived".
- ``arrival_time``: per robot, the time the integrator located its arrival
  (NaN if it never arrived); ``last_arrival`` the largest (NaN unless all
  arrived).  ``final_error``: end-effector distance to the target at the end.
- ``min_<family>`` / ``min_<family>_time``: the smallest avoidance value of
  each family (walls, ellipses, rods, other robots, speed limits, joint
  limits; > 0 is clear; NaN when the shape has none) and when.  NOTE: these
  are the minima over the output samples (every output_interval), so a
  closer pass between two samples is not seen; the exact per-step minima
  come with the run accounting of issue 8.  ``min_clearance`` is the
  smallest of walls, ellipses, rods and other robots.
- ``peak_control``: per robot, the largest |u| over the output samples (same
  caveat).
- ``lyapunov_start``, ``lyapunov_end``: L(x(0)), L at the end;
  ``lyapunov_rise``: the largest rise of L between two consecutive samples
  as a multiple of its round-off allowance (<= 1: non-increasing).
- ``steps``, ``rejections``, ``rhs_calls``: accepted steps, rejected step
  attempts, right-hand side evaluations, counted by the integrator.
- ``start_x``, ``start_y``, ``final_x``, ``final_y``: each robot's
  end-effector at the start and the end; ``workspace_x``, ``workspace_y``: the
  workspace size (for failure maps over runs with different workspaces).

:data:`TIMING` columns differ between two runs of the same campaign:
``wall_time`` (the integration, timed inside simulate), ``build_time``
(making and checking the run's scenario), ``run_time`` (the whole of
``run_one``), ``worker`` (host:pid); everything else is a function of the
campaign file.
"""
from __future__ import annotations

import math

import numpy as np
import pyarrow as pa

from mmgen.layout import AVOIDANCE_FAMILIES

SCHEMA_VERSION = 1
VERSION_KEY = b"mmgen.campaign.schema_version"

STATUS_WORDS = {
    "arrived": "arrived",
    "stalled": "stalled",
    "end_time": "time limit",
    "time limit": "time limit",
    "left_domain": "left the domain",
    "left the domain": "left the domain",
    "step_collapse": "step collapse",
    "step collapse": "step collapse",
    "max_steps": "step collapse",
    "error": "error",
}
OBSTACLE_FAMILIES = ("wall", "ellipse", "rod", "robot_pair")

_F, _I, _S, _B = pa.float64(), pa.int64(), pa.string(), pa.bool_()
_FL = pa.list_(pa.float64())

IDENTITY = [("run_id", _S), ("run_index", _I), ("replicate", _I), ("seed", _I),
            ("N", _I), ("n", _I), ("q", _I), ("z", _I), ("method", _S)]
OUTCOME = ([("status", _S), ("message", _S), ("success", _B), ("robots_arrived", _I),
            ("arrival_time", _FL), ("last_arrival", _F), ("final_error", _FL), ("final_time", _F)]
           + [(f"min_{family}", _F) for family in AVOIDANCE_FAMILIES]
           + [(f"min_{family}_time", _F) for family in AVOIDANCE_FAMILIES]
           + [("min_clearance", _F), ("peak_control", _FL),
              ("lyapunov_start", _F), ("lyapunov_end", _F), ("lyapunov_rise", _F),
              ("steps", _I), ("rejections", _I), ("rhs_calls", _I),
              ("start_x", _FL), ("start_y", _FL), ("final_x", _FL), ("final_y", _FL),
              ("workspace_x", _F), ("workspace_y", _F)])
TIMING_COLUMNS = [("wall_time", _F), ("build_time", _F), ("run_time", _F), ("worker", _S)]
TIMING = tuple(name for name, _ in TIMING_COLUMNS)
FIXED = tuple(name for name, _ in IDENTITY + OUTCOME + TIMING_COLUMNS)


def varied_columns(columns) -> list:
    """(name, integer?) of varied values that get their own column (the layout seed has one already)."""
    return [(name, integer) for name, integer in columns if name not in FIXED]


def arrow_schema(columns=()) -> pa.Schema:
    """The Parquet schema of a campaign whose varied values are ``columns`` [(name, integer?)]."""
    varied = [(name, _I if integer else _F) for name, integer in varied_columns(columns)]
    return pa.schema(IDENTITY + varied + OUTCOME + TIMING_COLUMNS,
                     metadata={VERSION_KEY: str(SCHEMA_VERSION).encode()})


def _identity(spec, shape) -> dict:
    row = {"run_id": spec.run_id, "run_index": spec.index, "replicate": spec.replicate, "seed": spec.seed,
           "N": shape.N, "n": shape.n, "q": shape.q, "z": shape.z, "method": spec.method}
    for name, value in spec.values:
        if name not in FIXED:
            row[name] = value
    return row


def error_row(spec, message: str, run_time: float, worker: str) -> dict:
    """The row of a run that raised: status "error", the outcome columns empty."""
    try:
        shape = spec.shape
    except Exception:                       # noqa: BLE001 - a broken base is an error row too
        shape = None
    row = _identity(spec, shape) if shape is not None else {"run_id": spec.run_id, "run_index": spec.index,
                                                             "replicate": spec.replicate, "seed": spec.seed,
                                                             "method": spec.method}
    if shape is None:
        row.update({name: value for name, value in spec.values if name not in FIXED})
    row.update(status="error", message=message, success=False, robots_arrived=0, wall_time=None,
               run_time=run_time, worker=worker)
    return row


def _floats(values) -> list:
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


def row_from_result(spec, result, run_time: float, worker: str, build_time: float | None = None) -> dict:
    """The row of one finished run (``result``: a SimulationResult of ``spec.scenario()``)."""
    scenario = result.scenario
    shape = scenario.shape
    row = _identity(spec, shape)
    status = STATUS_WORDS.get(result.status, result.status)
    arrival = np.asarray(result.arrival_time, dtype=float)
    t = np.asarray(result.t, dtype=float)
    rs, n = shape.robot_state_size, shape.n
    states = np.asarray(result.states, dtype=float)
    controls = np.asarray(result.controls, dtype=float)
    row.update(status=status, message=result.message, success=status == "arrived",
               robots_arrived=int(np.isfinite(arrival).sum()), arrival_time=_floats(arrival),
               last_arrival=float(arrival.max()) if np.isfinite(arrival).all() else math.nan,
               final_error=_floats(result.final_error), final_time=float(t[-1]) if t.size else 0.0)
    obstacle = []
    for family in AVOIDANCE_FAMILIES:
        values = result.clearance.get(family)
        if values is None or not len(values):
            row[f"min_{family}"] = row[f"min_{family}_time"] = math.nan
            continue
        k = int(np.argmin(values))
        row[f"min_{family}"], row[f"min_{family}_time"] = float(values[k]), float(t[k])
        if family in OBSTACLE_FAMILIES:
            obstacle.append(float(values[k]))
    row["min_clearance"] = min(obstacle) if obstacle else math.nan
    if controls.size:
        peaks = np.abs(controls.reshape(len(controls), shape.N, n + 2)).max(axis=(0, 2))
    else:
        peaks = np.full(shape.N, math.nan)
    L = np.asarray(result.lyapunov, dtype=float)
    stats = result.statistics
    x0 = np.asarray(scenario.initial_state, dtype=float)
    x_end = states[-1] if states.size else x0
    eta = scenario.view().eta
    row.update(peak_control=_floats(peaks),
               lyapunov_start=float(L[0]) if L.size else math.nan,
               lyapunov_end=float(L[-1]) if L.size else math.nan,
               lyapunov_rise=float(result.lyapunov_rise()[0]),
               steps=int(stats.get("accepted", 0)), rejections=int(stats.get("rejected", 0)),
               rhs_calls=int(stats.get("evaluations", 0)),
               start_x=_floats(x0[0::rs]), start_y=_floats(x0[1::rs]),
               final_x=_floats(x_end[0::rs]), final_y=_floats(x_end[1::rs]),
               workspace_x=float(eta[0]), workspace_y=float(eta[1]),
               wall_time=float(result.wall_time), build_time=build_time, run_time=run_time, worker=worker)
    return row


def untimed(row: dict) -> dict:
    """A row without its TIMING columns (what two runs of one campaign agree on)."""
    return {k: v for k, v in row.items() if k not in TIMING}
