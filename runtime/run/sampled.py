"""The controller as a robot runs it: the sampled loop of a scenario's ``[implementation]``.

At t_k = k T the state is measured (the true state plus the seeded noise),
the controller evaluated on it, its accelerations clipped to accel_limit and
queued to act from t_k + delay until the next input acts (zero-order hold; before
the first one acts, the input is zero).  Between those instants the plant
alone (system (1) with the accelerations held) is integrated by the generated
held-interval integrator (<prefix>_held.h): every sample and actuation instant
is a step boundary.  Nothing rejects a step at the boundary of the domain of
L: the first time an avoidance value reaches 0 on the dense output ends the
run (located to 1e-10 in t) with a status that names it (contact, speed limit
exceeded, joint limit reached; :mod:`mmgen.runtime.run.contact`).

The rules a robot would need written down (docs/implementation.md):

- saturation clips each component (dv/dt, dw_m/dt) to its robot's limit: each is
  its own motor with its own bound, and the clipped input keeps the sign of every
  component the controller asked for;
- a measured state outside the domain of L (noise can put it there while the true
  state is inside), or controls that are not finite there, gives the braking input
  u = -nu_measured / T for every robot, which would stop each measured speed within
  one period, then clipped like any input: L is not evaluated outside its domain;
- arrival is tested on the true state at the end of every held interval (every sample and
  actuation instant, at most T apart): inside the target disk with
  every speed below [run] arrival_speed, continuously for arrival_dwell; the arrival
  time is when that started.  The run ends when every robot has arrived.

Effort (per control, over the run, of the input acting on the plant): the peak |u|, the
integral of u^2 (exact: the input is piecewise constant) and the time it was saturated.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from mmgen.layout import AVOIDANCE_FAMILIES, avoidance_layout

from mmgen.runtime.result.account import robot_rates, speed_indices
from mmgen.runtime.result.solution import Solution
from mmgen.runtime.result.terms import robot_clearances, robot_family_groups
from mmgen.runtime.run import c_held
from mmgen.runtime.run.contact import describe_event
from mmgen.runtime.run.integration import Run, notify
from mmgen.runtime.run.noise import normals


class SampledLoop:
    """One sampled run of ``scenario`` on ``solver`` (see the module docstring)."""

    def __init__(self, solver, scenario):
        self.solver, self.scenario = solver, scenario
        self.shape = shape = scenario.shape
        self.imp = scenario.implementation
        self.p = np.ascontiguousarray(scenario.parameters, dtype=float)
        self.plant = c_held.HeldPlant(solver, shape)
        self.limit = np.repeat(self.imp.limits(shape.N), shape.robot_control_sizes)
        self.sigma = self.imp.noise_scale(shape)
        self.speed_index = speed_indices(shape)

        self.noisy, self.limited = bool(self.sigma.any()), bool(np.isfinite(self.limit).any())
        nx, nu = shape.state_size, self.limit.size
        # the buffers the C calls see (HeldPlant.bind): the true state, the acting input, the
        # measured state, the controller's output
        self.x, self.acting = np.zeros(nx), np.zeros(nu)
        self.measured, self.output = np.zeros(nx), np.zeros(nu)
        self.unclipped = np.zeros(nu, dtype=bool)
        self.plant.bind(self.x, self.acting, self.p, scenario.settings.rtol, scenario.settings.atol, self.measured,
                        self.output)

    def command(self, x_true: np.ndarray, sample: int = 0) -> tuple[np.ndarray, np.ndarray, bool]:
        """(input after saturation, which components were clipped, braking?) from the measurement of
        x_true at sample ``sample`` (its noise: :func:`mmgen.runtime.run.noise.normals`)."""
        measured = self.measured
        if self.noisy:
            np.add(x_true, self.sigma * normals(self.imp.noise_seed, sample, x_true.size), out=measured)
        else:
            measured[:] = x_true
        # the count is of avoidance values <= 0 and of robots whose L or controls are not finite
        braking = self.plant.control() != 0
        u = self.output.copy()
        if braking:
            u = -measured[self.speed_index] / self.imp.control_period
        if not self.limited:
            return u, self.unclipped, braking
        held = np.clip(u, -self.limit, self.limit)
        return held, held != u, braking

    def run(self, progress=None) -> Run:
        shape, settings, imp = self.shape, self.scenario.settings, self.imp
        T, delay, end = imp.control_period, imp.delay, settings.end_time
        x = self.x
        x[:] = self.scenario.initial_state
        start = self.solver.evaluate(x, self.p)
        if start["outside"]:
            return self._left_domain(x, start)
        nu = self.limit.size
        u_now, clipped_now = np.zeros(nu), np.zeros(nu, dtype=bool)
        queue: deque = deque()
        segments = []                    # (start, end, input, clipped) of every held interval
        arrival = ArrivalWatch(shape, self.p, np.asarray(self.scenario.target_radius, float), settings.arrival_speed,
                               imp.arrival_dwell)
        outcome, event, samples, braking = None, None, 0, 0
        counters = self.plant.counters
        t = 0.0
        try:
            while outcome is None:
                if samples * T <= t:             # a sample instant (t is exactly k T here)
                    u, clipped, brake = self.command(x, samples)
                    braking += brake
                    queue.append((samples * T + delay, u, clipped))
                    samples += 1
                if queue and queue[0][0] <= t:
                    while queue and queue[0][0] <= t:
                        _, u_now, clipped_now = queue.popleft()
                    self.acting[:] = u_now
                t_next = min(samples * T, queue[0][0] if queue else math.inf, end)
                code, t_new, index = self.plant.advance(t, t_next)
                segments.append((t, t_new, u_now, clipped_now))
                all_arrived = arrival.watch(t_new, x)
                t = t_new
                notify(progress, t)
                if code == c_held.EVENT:
                    outcome, event = "event", index
                elif code == c_held.STEP_COLLAPSE:
                    outcome = "step_collapse"
                elif all_arrived:
                    outcome = "arrived"
                elif t >= end:
                    outcome = "end_time"
                elif 0 < settings.max_steps <= counters[0] + counters[1]:     # accepted + rejected attempts
                    outcome = "max_steps"
        except KeyboardInterrupt:
            outcome = "interrupted"
        return self._record(outcome, event, x.copy(), t, segments, arrival, samples, braking)

    def effort(self, segments) -> dict:
        """Per control, of the input acting on the plant: peak |u| and when it started to act, the integral
        of u^2 (exact for a piecewise constant input) and the time spent saturated (per control, and
        per robot: some control of it clipped)."""
        start = np.array([s[0] for s in segments])
        duration = np.array([s[1] - s[0] for s in segments])
        u = np.array([s[2] for s in segments])
        clipped = np.array([s[3] for s in segments])
        magnitude = np.abs(u)
        first = np.argmax(magnitude, axis=0)
        any_clipped = np.logical_or.reduceat(clipped, np.asarray(self.shape.robot_control_starts), axis=1)
        return {"peak": magnitude.max(axis=0), "peak_time": start[first],
                "square_integral": (u * u * duration[:, None]).sum(axis=0),
                "saturated_time": (clipped * duration[:, None]).sum(axis=0),
                "robot_saturated_time": (any_clipped * duration[:, None]).sum(axis=0)}

    def _left_domain(self, x, start) -> Run:
        k = int(np.argmin(start["avoidance"]))
        row = self._rows(np.zeros(1), x[None, :], [(0.0, 0.0, np.zeros(self.limit.size), None)])
        return Run(row["t"], row["x"], row["controls"], row["lyapunov"], row["lyapunov_scale"], row["clearance"],
                   "left_domain", np.zeros(self.shape.N, bool), np.full(self.shape.N, np.nan),
                   {"accepted": 0, "rejected": 0, "evaluations": 1},
                   {"reason": "domain", "index": k, "value": float(start["avoidance"][k]), "time": 0.0,
                    "step": 0.0, "rise": 0.0}, lyapunov_start=float(start["lyapunov"][0]))

    def _rows(self, t, x, segments) -> dict:
        """t, x, the input acting, L, its round-off scale and the family clearances at each (t, x)."""
        out = self.plant.evaluate_rows(x, self.p)
        starts = np.array([s[0] for s in segments])
        inputs = np.array([s[2] for s in segments])
        # the input acting at t: the one of the last interval starting at or before t (at an instant
        # where it changes, the new one; at the very end, the last one)
        which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(segments) - 1)
        lyapunov = out["lyapunov"]
        return {"t": t, "x": x, "controls": inputs[which], "lyapunov": lyapunov,
                "lyapunov_scale": np.abs(lyapunov) + np.sum(np.abs(x * out["gradient"]), axis=1),
                "clearance": self._family_minima(out["avoidance"]),
                "robot_clearance": robot_clearances(self.shape, out["avoidance"]),
                "avoidance": out["avoidance"]}

    def _record(self, outcome, event, x, t, segments, arrival, samples, braking) -> Run:
        shape, settings = self.shape, self.scenario.settings
        step_t, step_x, dense = self.plant.rows()
        x0 = np.asarray(self.scenario.initial_state, float)
        step_t, step_x = np.concatenate([[0.0], step_t]), np.vstack([x0[None, :], step_x])
        dense = np.vstack([np.full((1, dense.shape[1]), np.nan), dense])
        steps = self._rows(step_t, step_x, segments)
        steps["dense"] = dense
        grid = np.arange(0.0, t + 1e-12, settings.output_interval)
        grid = grid[grid <= t]
        if not grid.size or grid[-1] < t:
            grid = np.append(grid, t)
        solution = Solution(steps) if len(step_t) > 1 else None
        grid_x = solution(grid) if solution is not None else np.repeat(x0[None, :], grid.size, axis=0)
        grid_x[0], grid_x[-1] = x0, step_x[-1]
        rows = self._rows(grid, grid_x, segments)
        value, time, index = self._extrema(steps)
        counters = self.plant.counters
        statistics = {"accepted": int(counters[0]), "rejected": int(counters[1]), "rejected_error": int(counters[1]),
                      "rejected_domain": 0, "rejected_lyapunov": 0,
                      "evaluations": int(counters[2]) + int(counters[3]) + samples + 1,
                      "plant_evaluations": int(counters[2]), "avoidance_evaluations": int(counters[3]),
                      "located_evaluations": 0, "searches": 0, "final_time": float(t),
                      "control_samples": samples, "braking_samples": braking,
                      "effort": {k: v.tolist() for k, v in self.effort(segments).items()}}
        rejection = None
        if outcome == "event":
            statistics["event"] = describe_event(self.solver, shape, self.p, event, step_t[-1], step_x[-1],
                                                 segments[-1][2])
            outcome = statistics["event"]["status"]
        elif outcome == "step_collapse":
            rejection = {"reason": "error", "index": -1, "value": float("nan"), "time": float(t), "step": 0.0,
                         "rise": 0.0, "message": "the plant's local error could not be controlled"}
        del steps["avoidance"]
        for row in (rows, steps):
            row.pop("avoidance", None)
        sample_clearance = rows.pop("robot_clearance")
        return Run(rows["t"], rows["x"], rows["controls"], rows["lyapunov"], rows["lyapunov_scale"],
                   rows["clearance"], outcome, arrival.arrived_array(), arrival.arrival_time(), statistics, rejection,
                   robot_clearance=sample_clearance,
                   steps=steps, extrema_value=value, extrema_time=time, extrema_index=index,
                   lyapunov_start=float(steps["lyapunov"][0]),
                   largest_rise=float(np.max(np.diff(steps["lyapunov"]) / np.maximum(
                       steps["lyapunov_scale"][1:], steps["lyapunov_scale"][:-1]), initial=0.0)))

    def _family_minima(self, avoidance) -> np.ndarray:
        """(rows, len(AVOIDANCE_FAMILIES)): each family's smallest value per row (+inf if empty)."""
        out = np.full((avoidance.shape[0], len(AVOIDANCE_FAMILIES)), np.inf)
        for k, f in enumerate(avoidance_layout(self.shape)):
            if f.size:
                out[:, k] = avoidance[:, f.slice()].min(axis=1)
        return out

    def _step_end_rates(self, steps) -> np.ndarray:
        """xdot at every step row, from the dense output: its derivative at a step's end is h f there
        (r2 - r3 - r4 in the rows' form, see <prefix>_held.h), so f = (r2 - r3 - r4) / h, to round-off,
        without evaluating the plant again; the first row's (t = 0) from the plant."""
        t, dense, nx = steps["t"], steps["dense"], self.shape.state_size
        xdot = np.empty((len(t), nx))
        xdot[0] = self.plant.plant_rows(steps["x"][:1], steps["controls"][:1], self.p)[0]
        if len(t) > 1:
            r2, r3, r4 = dense[1:, nx:2 * nx], dense[1:, 2 * nx:3 * nx], dense[1:, 3 * nx:4 * nx]
            xdot[1:] = (r2 - r3 - r4) / np.diff(t)[:, None]
        return xdot

    def _extrema(self, steps):
        """The EXTREMA layout's minima over the step rows (step ends and the located event; not searched
        inside steps as the continuous integrator does)."""
        shape, t = self.shape, steps["t"]
        avoidance, x = steps["avoidance"], steps["x"]
        xdot = self._step_end_rates(steps)
        groups = robot_family_groups(shape)
        minima = steps["robot_clearance"].reshape(len(t), len(groups))       # each group's minimum per row
        rows_of_minimum = np.argmin(minima, axis=0)
        # which avoidance value took each group's minimum, at the row where the minimum is
        where = np.array([g[np.argmin(avoidance[r, g])] if g.size else -1
                          for g, r in zip(groups, rows_of_minimum)], dtype=np.int64)
        values = np.hstack([minima, -np.abs(steps["controls"]), -np.abs(x[:, speed_indices(shape)]),
                            -robot_rates(shape, xdot)])
        first = np.argmin(values, axis=0)            # the first row taking each minimum
        columns = np.arange(values.shape[1])
        return values[first, columns], t[first], where


class ArrivalWatch:
    """Arrival on the true state: inside the target disk, every speed below the bound, for the dwell time."""

    def __init__(self, shape, p, radius, speed, dwell):
        from mmgen import model

        view = model.ParameterView(shape, [float(v) for v in p])
        self.shape, self.speed, self.dwell = shape, speed, dwell
        self.targets = [tuple(float(c) for c in view.target(i)) for i in range(shape.N)]
        self.radius2 = [float(r) * float(r) for r in radius]
        self.since = [math.nan] * shape.N
        self.arrived = [False] * shape.N
        self.starts = shape.robot_state_starts
        self.speeds = [shape.robot_speed_slice(i) for i in range(shape.N)]

    def watch(self, t: float, x: np.ndarray) -> bool:
        """Update with the true state x at the end t of a held interval; True when every robot has arrived.
        Plain floats: a few robots, called at every interval (numpy's per-call cost is larger here)."""
        values = x.tolist()
        for i, (tx, ty) in enumerate(self.targets):
            start, speeds = self.starts[i], self.speeds[i]
            dx, dy = values[start] - tx, values[start + 1] - ty
            holds = dx * dx + dy * dy < self.radius2[i] and max(map(abs, values[speeds])) < self.speed
            if not holds:
                self.since[i] = math.nan
            elif math.isnan(self.since[i]):
                self.since[i] = t
            self.arrived[i] = holds and t - self.since[i] >= self.dwell
        return all(self.arrived)

    def arrival_time(self) -> np.ndarray:
        return np.where(self.arrived, self.since, np.nan)

    def arrived_array(self) -> np.ndarray:
        return np.array(self.arrived, dtype=bool)
