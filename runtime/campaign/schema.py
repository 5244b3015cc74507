"""One results schema: the columns of a campaign's rows, their types, and how a run fills them.

Every executor, the store, the report and the tuner use these columns; a
row is a plain dict keyed by them.  The Parquet files carry
``mmgen.campaign.schema_version`` in their metadata.

What the numbers are (read from the whole run, not from printed output):

- ``status``: one of :data:`STATUS_WORDS`' values: "arrived" (every robot in
  its target disk with every speed below arrival_speed), "stalled" (a robot
  stopped closing in on its target over the last 10% of the run), "settling"
  (end_time reached with every robot inside its target disk, some still faster
  than arrival_speed), "time limit" (end_time reached otherwise), "left the domain" (the initial state
  is outside the domain of L), "step collapse" (the step size fell below
  min_step or max_steps was used up), "error" (the run raised: ``message``
  has the exception).  ``success`` is status == "arrived".
- ``arrival_time``: per robot, the time the integrator located its arrival
  (NaN if it never arrived); ``last_arrival`` the largest (NaN unless all
  arrived).  ``final_error``: end-effector distance to the target at the end.
- ``detours_taken``: detours the run took (``[run] detours``, mmgen.runtime.run.detours);
  0 for a run without them.
- ``accounting``: "exact" when the run's numbers come from the integrator's
  whole-run account (issue 8: minima and peaks over every accepted step,
  refined between step ends where the dense output dips), "samples" when they
  are read off the output samples (every output_interval: a closer pass or a
  higher peak between two samples is missed).
- ``min_<family>`` / ``min_<family>_time`` / ``min_<family>_pair``: the
  smallest avoidance value of each family (walls, ellipses, rods, other
  robots, speed limits, joint limits; > 0 is clear; NaN when the shape has
  none), when, and which robot, body and obstacle (exact accounting only).
  ``min_clearance`` is the smallest of walls, ellipses, rods and other robots.
- ``peak_control``, ``peak_speed``: per robot, the largest |u| and the largest
  |v|, |w_m| over the run.
- ``effort``: per robot, the integral of |u_i|^2 over the run (exact for a sampled run, the
  trapezoid rule over the step ends for the continuous one; NaN from the output samples);
  ``saturated_time``: per robot, how long some control of it was clipped to its accel_limit.
- ``event_family``, ``event_time``, ``closing_speed``: a sampled run that left the domain of L
  (status contact, speed limit, joint limit): the family of the avoidance value that reached 0
  (wall, ellipse, rod, robot_pair, speed, joint), when (located to 1e-10) and how fast it closed;
  null otherwise.
- ``lyapunov_start``, ``lyapunov_end``: L(x(0)), L at the end;
  ``lyapunov_rise``: the largest rise of L as a multiple of its round-off
  allowance (<= 1: non-increasing), between compared points of accepted steps
  (exact) or between consecutive samples (samples).
- ``steps``, ``rejections``, ``rhs_calls``: accepted steps, rejected step
  attempts (null when a scipy method does not tell), right-hand side
  evaluations of the integration, counted by the integrator.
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
from mmgen.runtime.result.account import speed_indices
from mmgen.runtime.result.detour import taken_detours
from mmgen.runtime.result.status import ROW_WORDS

SCHEMA_VERSION = 3             # 2: the detours column; 3: effort, saturated_time
VERSION_KEY = b"mmgen.campaign.schema_version"

# status -> the word a row stores: a run's status (mmgen.runtime.result.status, the ``row`` column of
# its table), a word already (rows read back), the run outcome "max_steps", or "error" (the run raised)
STATUS_WORDS = {**ROW_WORDS, **{word: word for word in ROW_WORDS.values()},
                "max_steps": ROW_WORDS["step_collapse"], "error": "error"}
OBSTACLE_FAMILIES = ("wall", "ellipse", "rod", "robot_pair")

_F, _I, _S, _B = pa.float64(), pa.int64(), pa.string(), pa.bool_()
_FL = pa.list_(pa.float64())

IDENTITY = [("run_id", _S), ("run_index", _I), ("replicate", _I), ("seed", _I),
            ("N", _I), ("n", _I), ("q", _I), ("z", _I), ("method", _S)]
OUTCOME = ([("status", _S), ("message", _S), ("success", _B), ("robots_arrived", _I),
            ("arrival_time", _FL), ("last_arrival", _F), ("final_error", _FL), ("final_time", _F)]
           + [("detours_taken", _I), ("accounting", _S)]
           + [(f"min_{family}", _F) for family in AVOIDANCE_FAMILIES]
           + [(f"min_{family}_time", _F) for family in AVOIDANCE_FAMILIES]
           + [(f"min_{family}_pair", _S) for family in AVOIDANCE_FAMILIES]
           + [("min_clearance", _F), ("peak_control", _FL), ("peak_speed", _FL),
              ("effort", _FL), ("saturated_time", _FL),
              ("event_family", _S), ("event_time", _F), ("closing_speed", _F),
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
           "N": shape.N, "n": shape.max_links, "q": shape.q, "z": shape.z, "method": spec.method}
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
    """The row of one finished run (``result``: a SimulationResult of ``spec.scenario()``).

    With the run's exact account (``result.account``, the integrators' whole-run
    minima, peaks and located arrivals) the row takes every number from it
    (``accounting`` = "exact"); a result without one gives the same columns
    over its output samples (``accounting`` = "samples").
    """
    scenario = result.scenario
    shape = scenario.shape
    row = _identity(spec, shape)
    status = STATUS_WORDS.get(result.status, result.status)
    account = getattr(result, "account", None)
    row.update(_exact(shape, account) if account is not None else _sampled(shape, result))
    arrival = np.asarray(row.pop("_arrival"), dtype=float)
    starts = np.asarray(shape.robot_state_starts)
    states = np.asarray(result.states, dtype=float)
    x0 = np.asarray(scenario.initial_state, dtype=float)
    x_end = states[-1] if states.size else x0
    eta = scenario.view().eta
    obstacle = [row[f"min_{f}"] for f in OBSTACLE_FAMILIES if not math.isnan(row[f"min_{f}"])]
    row.update(status=status, message=result.message, success=status == "arrived",
               robots_arrived=int(np.isfinite(arrival).sum()), arrival_time=_floats(arrival),
               last_arrival=float(arrival.max()) if np.isfinite(arrival).all() else math.nan,
               final_error=_floats(result.final_error), min_clearance=min(obstacle) if obstacle else math.nan,
               start_x=_floats(x0[starts]), start_y=_floats(x0[starts + 1]),
               final_x=_floats(x_end[starts]), final_y=_floats(x_end[starts + 1]),
               workspace_x=float(eta[0]), workspace_y=float(eta[1]),
               detours_taken=len(taken_detours(result.statistics)),
               **_event(result.statistics.get("event")),
               wall_time=float(result.wall_time), build_time=build_time, run_time=run_time, worker=worker)
    return row


def _event(event) -> dict:
    """The columns of the event that ended a sampled run (None: no event)."""
    if not event:
        return {"event_family": None, "event_time": None, "closing_speed": None}
    return {"event_family": event["family"], "event_time": float(event["time"]),
            "closing_speed": float(event["closing_speed"])}


def _exact(shape, account) -> dict:
    """The columns from a RunAccount (issue 8): every number over the whole solution."""
    out = {"accounting": "exact", "_arrival": account.arrival_time, "final_time": float(account.final_time)}
    minima = account.family_minimum()
    for family in AVOIDANCE_FAMILIES:
        e = minima.get(family)
        out[f"min_{family}"] = e.value if e is not None else math.nan
        out[f"min_{family}_time"] = e.time if e is not None else math.nan
        out[f"min_{family}_pair"] = e.text if e is not None else None
    rejected = account.steps_rejected
    out.update(peak_control=[account.peak_control(i).value for i in range(shape.N)],
               peak_speed=[account.peak_speed(i).value for i in range(shape.N)],
               effort=[account.effort(i) for i in range(shape.N)],
               saturated_time=_floats(account.saturated_time),
               lyapunov_start=float(account.lyapunov_start), lyapunov_end=float(account.lyapunov_end),
               lyapunov_rise=float(account.lyapunov_largest_rise), steps=int(account.steps_accepted),
               rejections=None if rejected is None else int(rejected), rhs_calls=int(account.rhs_evaluations))
    return out


def _sampled(shape, result) -> dict:
    """The same columns over the output samples (a result without an exact account)."""
    t = np.asarray(result.t, dtype=float)
    out = {"accounting": "samples", "_arrival": result.arrival_time, "final_time": float(t[-1]) if t.size else 0.0}
    for family in AVOIDANCE_FAMILIES:
        values = result.clearance.get(family)
        out[f"min_{family}_pair"] = None
        if values is None or not len(values):
            out[f"min_{family}"] = out[f"min_{family}_time"] = math.nan
            continue
        k = int(np.argmin(values))
        out[f"min_{family}"], out[f"min_{family}_time"] = float(values[k]), float(t[k])
    controls = np.asarray(result.controls, dtype=float)
    states = np.asarray(result.states, dtype=float)
    if controls.size:
        control_peaks, speed_peaks = np.abs(controls).max(axis=0), np.abs(states[:, speed_indices(shape)]).max(axis=0)
        starts = np.asarray(shape.robot_control_starts)      # the speeds in the controls' order
        peaks = np.maximum.reduceat(control_peaks, starts)
        speeds = np.maximum.reduceat(speed_peaks, starts)
    else:
        peaks = speeds = np.full(shape.N, math.nan)
    L = np.asarray(result.lyapunov, dtype=float)
    stats = result.statistics
    out.update(peak_control=_floats(peaks), peak_speed=_floats(speeds), effort=_floats(np.full(shape.N, math.nan)),
               saturated_time=_floats(np.full(shape.N, math.nan)),
               lyapunov_start=float(L[0]) if L.size else math.nan,
               lyapunov_end=float(L[-1]) if L.size else math.nan,
               lyapunov_rise=float(result.lyapunov_rise()[0]),
               steps=int(stats.get("accepted", 0)), rejections=int(stats.get("rejected", 0)),
               rhs_calls=int(stats.get("evaluations", 0)))
    return out


def untimed(row: dict) -> dict:
    """A row without its TIMING columns (what two runs of one campaign agree on)."""
    return {k: v for k, v in row.items() if k not in TIMING}
