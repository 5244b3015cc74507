"""A C run as stretches: the loop that starts the integrator again whenever a target changes.

Without detours a run is one stretch from t = 0.  With them (``[run]
detours = K``) the detour planner watches the run between chunks of steps;
each of its target changes ends a stretch, and the next one starts at the
same state and time with the targets in force then.  The loop keeps what
the earlier stretches said (counters, L at the very start, the largest rise,
extrema, arrivals carried across a start) and returns the whole run as one
:class:`~mmgen.runtime.run.integration.Run`.  The planner alone knows each
robot's real target; the loop asks it which robots are on a waypoint.
"""
from __future__ import annotations

import math

import numpy as np

from mmgen.shape import Shape

from mmgen.runtime.result.account import LYAPUNOV_RTOL
from mmgen.runtime.run.c_stretch import CHUNK_STEPS, ROW_FIELDS, _sample_row
from mmgen.runtime.run.integration import Run

# the counters of the integrator's status that add up over the stretches of a run
COUNTERS = ("accepted", "rejected", "rejected_error", "rejected_domain", "rejected_lyapunov", "evaluations",
             "located_evaluations", "searches", "attempts")


def run_in_stretches(integrator, scenario, progress=None, lyapunov_rtol=LYAPUNOV_RTOL, chunk_steps=CHUNK_STEPS,
                     max_step=0.0, keep_dense=True, account=True, detours=None) -> Run:
    """The whole run of ``scenario`` on ``integrator`` (a :class:`~mmgen.runtime.run.c_stretch.CIntegrator`).

    ``keep_dense``: also keep each step's dense-output coefficients; ``account=False``: no step rows
    and no extrema (what the accounting costs, for benchmarks); ``detours``: a
    :class:`mmgen.runtime.run.detours.DetourPlanner` watching the run between chunks (each of its
    target changes starts the integrator again at the current state and time).
    """
    shape = integrator.shape
    settings = integrator.settings(scenario, lyapunov_rtol, max_step)
    status = integrator.Status()
    x = np.array(scenario.initial_state, dtype=float)
    p = np.array(scenario.parameters, dtype=float)
    work = np.zeros(integrator.work_size)
    samples, steps, (extrema_value, extrema_time, extrema_index), extrema = integrator.buffers(settings, keep_dense)
    watch = (lambda t: detours.after_chunk(t, x, p)) if detours is not None else None
    earlier = EarlierStretches(shape)
    t0 = 0.0
    while True:
        # robots whose target in force is a waypoint: the planner alone knows the real targets
        on_waypoint = detours.on_waypoint() if detours is not None else np.zeros(shape.N, bool)
        code, outcome, again = integrator.stretch(settings, status, t0, x, p, work, samples, steps, extrema,
                                                  account=account, chunk_steps=chunk_steps, progress=progress,
                                                  watch=watch)
        if outcome is None and not again and detours is not None:
            # every robot arrived, one at its waypoint, at end_time: no start can follow
            ended = integrator.outcomes[code] if status.t < settings.end_time else "end_time"
            again = detours.after_segment(status.t, p, ended)
        if not again:
            break
        # the next stretch starts where this one stopped: keep what its counters and extrema say,
        # and its end as a sample (the next start's sample holds the new targets' values)
        earlier.add(status, on_waypoint, extrema_value, extrema_time, extrema_index)
        if account:
            samples.append_row(steps, float(status.t))
        t0 = float(status.t)
        if settings.max_steps > 0:
            settings.max_steps = max(1, settings.max_steps - int(status.attempts))
    if earlier.merge_into(status, on_waypoint, extrema_value, extrema_time, extrema_index) \
            and outcome is None and integrator.outcomes[code] == "arrived":
        outcome = "end_time"        # every robot arrived, one of them at a waypoint, at end_time
    rows, step_rows = samples.rows(), steps.rows()
    if outcome is None:
        outcome = integrator.outcomes[code]
    if outcome in ("interrupted", "left_domain") and (not len(rows["t"]) or rows["t"][-1] < status.t):
        # the state at status.t is accepted (or the initial state): keep it as the last sample
        last = _sample_row(integrator.solver, shape, x, p, status.t)
        rows = {name: np.concatenate([rows[name], last[name]]) for name in ROW_FIELDS}
        if not len(step_rows["t"]) or step_rows["t"][-1] < status.t:
            if keep_dense:
                last["dense"] = np.full((1, 5 * shape.state_size), np.nan)
            step_rows = {name: np.concatenate([step_rows[name], last[name]]) for name in step_rows}
    if outcome == "left_domain" or not np.isfinite(extrema_time).any():
        extrema_value, extrema_time, extrema_index = None, None, None
    arrived = np.array([bool(v) for v in status.arrived])
    reason = integrator.rejections.get(status.last_rejection)
    rejection = None
    if reason not in (None, "none"):
        rejection = {"reason": reason, "index": int(status.last_rejection_index),
                     "value": float(status.last_rejection_value),
                     "time": float(status.last_rejection_time), "step": float(status.last_rejection_step),
                     "rise": float(status.last_rejection_rise)}
    statistics = {**{name: int(getattr(status, name)) + earlier.counts[name] for name in COUNTERS},
                  "last_step": float(status.h), "final_time": float(status.t),
                  "lyapunov_rtol": float(lyapunov_rtol)}
    if detours is not None:
        statistics["detours"] = detours.records
        statistics["stretches"] = earlier.stretches + 1
    order = np.argsort(step_rows["t"], kind="stable")
    return Run(rows["t"], rows["x"], rows["controls"], rows["lyapunov"], rows["lyapunov_scale"],
               rows["clearance"], outcome, arrived,
               np.array([float(v) for v in status.arrival_time]), statistics, rejection,
               steps={name: values[order] for name, values in step_rows.items()},
               extrema_value=extrema_value, extrema_time=extrema_time, extrema_index=extrema_index,
               lyapunov_start=earlier.lyapunov_start if earlier.stretches else float(status.lyapunov_start),
               largest_rise=(max(earlier.largest_rise, float(status.largest_rise)) if status.accepted
                             else earlier.largest_rise if earlier.stretches else 0.0))


class EarlierStretches:
    """What the stretches of a run before its last start said (a run with detours starts again
    whenever a target changes): their counters, L at the very start, the largest rise, their
    extrema, and the arrival times of robots that stayed arrived across a start."""

    def __init__(self, shape: Shape):
        self.shape = shape
        self.stretches = 0
        self.counts = {name: 0 for name in COUNTERS}
        self.lyapunov_start = math.nan
        self.largest_rise = -math.inf
        self.extrema = None
        self.arrival = np.full(shape.N, np.nan)     # arrived since before the last start, and when

    def add(self, status, on_waypoint, value, time, index):
        if not self.stretches:
            self.lyapunov_start = float(status.lyapunov_start)
        self.stretches += 1
        for name in COUNTERS:
            self.counts[name] += int(getattr(status, name))
        if status.accepted:
            self.largest_rise = max(self.largest_rise, float(status.largest_rise))
        self._keep_extrema(value, time, index)
        for i in range(self.shape.N):
            # arrived at the end of this stretch: since its located arrival, or, if that was the
            # stretch's start, since the arrival carried into it
            if status.arrived[i] and not on_waypoint[i]:
                here = float(status.arrival_time[i])
                if not (here == status.t0 and np.isfinite(self.arrival[i])):
                    self.arrival[i] = here
            else:
                self.arrival[i] = np.nan

    def _keep_extrema(self, value, time, index):
        if self.extrema is None:
            self.extrema = (value.copy(), time.copy(), index.copy())
            return
        kept_value, kept_time, kept_index = self.extrema
        better = value < kept_value
        kept_value[better], kept_time[better] = value[better], time[better]
        families = better[:index.size]
        kept_index[families] = index[families]

    def merge_into(self, status, on_waypoint, value, time, index) -> bool:
        """The whole run's extrema and arrival times, from the last stretch's and the earlier ones';
        True when a robot counted as arrived had arrived at a waypoint, not at its target."""
        waypoint_arrival = False
        for i in range(self.shape.N):
            if on_waypoint[i] and status.arrived[i]:
                status.arrived[i], waypoint_arrival = 0, True
        if not self.stretches:
            return waypoint_arrival
        if self.extrema is not None:
            kept_value, kept_time, kept_index = self.extrema
            earlier = kept_value <= value
            value[earlier], time[earlier] = kept_value[earlier], kept_time[earlier]
            families = earlier[:index.size]
            index[families] = kept_index[families]
        for i in range(self.shape.N):
            if status.arrived[i] and status.arrival_time[i] == status.t0 and np.isfinite(self.arrival[i]):
                status.arrival_time[i] = self.arrival[i]
        return waypoint_arrival
