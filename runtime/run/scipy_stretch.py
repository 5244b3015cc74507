"""The scipy path: a solve_ivp method on the compiled rhs, with the C integrator's rules.

It keeps the same accounts as the C integrator: step rows, the run's extrema
of the EXTREMA layout (every accepted step's end, and a bounded Brent search
on the dense output where an entry's cubic Hermite model over the step dips
near its running minimum; see mmgen.runtime.run.integration.hermite_searches),
arrival times located by bisection on the dense output, and rejected steps,
its own and (for the explicit Runge-Kutta methods) scipy's.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np

from mmgen import model
from mmgen.integrator_interface import (ARRIVAL_TOLERANCE, EXTREMA_BRACKET, EXTREMA_EVALUATIONS, EXTREMA_SHALLOW,
                                        EXTREMA_TOLERANCE, RATE_STEP)
from mmgen.shape import Shape

from mmgen.runtime.result.account import LYAPUNOV_RTOL, extrema_values
from mmgen.runtime.result.terms import family_minima, robot_family_groups
from mmgen.runtime.run.integration import (Run, SimulationError, hermite_searches, joint_crossing, notify,
                                           robot_arrival)

SCIPY_METHODS = ("RK45", "DOP853", "RK23", "Radau", "BDF", "LSODA")
ROW_FIELDS = ("t", "x", "controls", "lyapunov", "lyapunov_scale", "clearance")


class ScipyIntegrator:
    """A solve_ivp method stepped by hand, with the C integrator's acceptance rules.

    The compiled rhs is called through ctypes directly.  Any evaluation
    outside the domain of L during a step (a stage of the accepted attempt,
    or one of scipy's own rejected attempts: it cannot tell them apart),
    an end state or output sample outside the domain, a joint angle changing
    sign, or L rising beyond round-off rejects the step: the method restarts
    from the last accepted state with half the step as first step and as
    step cap, and the cap is lifted after ``RELEASE`` accepted steps.

    scipy's own error rejections happen inside ``step()``: for the explicit
    Runge-Kutta methods each attempt calls the rhs ``n_stages`` times, so
    they are counted from the calls; the implicit methods do not expose them
    (statistics["rejected_error"] is None).
    """

    RELEASE = 10

    def __init__(self, solver, shape: Shape, method: str = "RK45"):
        import scipy.integrate

        if method not in SCIPY_METHODS:
            raise SimulationError(f"unknown scipy method {method!r}: expected one of {', '.join(SCIPY_METHODS)}")
        self.method_class = getattr(scipy.integrate, method)
        self.method = method
        self.stages = getattr(self.method_class, "n_stages", None)
        self.solver = solver
        self.shape = shape
        lib = ctypes.CDLL(solver.library_path)
        self._rhs = getattr(lib, f"{solver.name}_rhs")
        self._rhs.restype = ctypes.c_int
        self._rhs.argtypes = [ctypes.c_void_p] * 4
        self._evaluate = getattr(lib, f"{solver.name}_evaluate")
        self._evaluate.restype = ctypes.c_int
        self._evaluate.argtypes = [ctypes.c_void_p] * 9
        module = solver.module
        self._work = np.zeros(module.WORK_SIZE)
        self._avoidance = np.zeros(module.AVOIDANCE_SIZE)
        self._gradient = np.zeros(module.STATE_SIZE)
        self._xdot = np.zeros(module.STATE_SIZE)
        self.evaluations = 0
        self.located_evaluations = 0
        self.outside_seen = 0
        self.outside_state = None

    def rhs_function(self, p):
        """f(t, y) for scipy; counts evaluations that were outside the domain."""
        p_address = p.ctypes.data
        work = self._work.ctypes.data
        nx = self.shape.state_size

        def fun(t, y):
            y = np.ascontiguousarray(y, dtype=float)
            out = np.empty(nx)
            if self._rhs(y.ctypes.data, p_address, out.ctypes.data, work):
                self.outside_seen += 1
                self.outside_state = y.copy()
            self.evaluations += 1
            return out

        return fun

    def evaluate(self, x, p, controls):
        """(outside count, L, round-off scale, avoidance) at x; controls written in place, xdot in self._xdot."""
        x = np.ascontiguousarray(x, dtype=float)
        L = np.zeros(1)
        outside = self._evaluate(x.ctypes.data, p.ctypes.data, self._xdot.ctypes.data, self._gradient.ctypes.data,
                                 controls.ctypes.data, None, L.ctypes.data, self._avoidance.ctypes.data,
                                 self._work.ctypes.data)
        self.evaluations += 1
        scale = abs(L[0]) + float(np.sum(np.abs(x * self._gradient)))
        return outside, float(L[0]), scale, self._avoidance

    def _row(self, t, y, p, controls=None, L=None, scale=None, avoidance=None) -> tuple:
        if controls is None:
            controls = np.zeros(self.shape.control_size)
            _, L, scale, avoidance = self.evaluate(y, p, controls)
        return (t, np.array(y), controls.copy(), L, scale, family_minima(self.shape, avoidance))

    def _values_at(self, y, p) -> tuple[np.ndarray, np.ndarray]:
        controls = np.zeros(self.shape.control_size)
        _, _, _, avoidance = self.evaluate(y, p, controls)
        return extrema_values(self.shape, y, self._xdot, controls, avoidance, self._groups)

    def _rate(self, y, xdot, values, h, p) -> np.ndarray:
        """Time derivative of the EXTREMA layout along the solution at y (forward difference)."""
        dt = RATE_STEP * h
        self.located_evaluations += 1
        # an entry infinite at both ends (an empty family is +inf) has a NaN rate, which the dip search skips
        with np.errstate(invalid="ignore"):
            return (self._values_at(y + dt * xdot, p)[0] - values) / dt

    @staticmethod
    def _lower(extrema, values, where, when):
        value, time, index = extrema
        better = values < value
        value[better], time[better] = values[better], when
        index[better[:index.size]] = where[better[:index.size]]

    def _account_step(self, t, h, dense, start, end, p, extrema, step_rows):
        """Folds the step into the extrema: its end, then Brent searches where the Hermite model dips."""
        from scipy.optimize import minimize_scalar

        value = extrema[0]
        self._lower(extrema, end[0], end[3], t + h)
        searches = hermite_searches(start[0], start[1], end[0], end[1], h, value)
        for e, theta, depth in searches:
            before = value[e]
            if depth < EXTREMA_SHALLOW:
                values, where = self._values_at(dense(t + theta * h), p)
                self.located_evaluations += 1
                self._lower(extrema, values, where, t + theta * h)
                continue

            def along(s_, e=e):
                values, where = self._values_at(dense(t + s_ * h), p)
                self.located_evaluations += 1
                self._lower(extrema, values, where, t + s_ * h)
                return values[e]

            found = minimize_scalar(along, bounds=(max(0.0, theta - EXTREMA_BRACKET), min(1.0, theta + EXTREMA_BRACKET)),
                                    method="bounded",
                                    options={"xatol": EXTREMA_TOLERANCE, "maxiter": EXTREMA_EVALUATIONS})
            if value[e] < before:
                step_rows.append(self._row(t + found.x * h, dense(t + found.x * h), p))
        return len(searches)

    def run(self, scenario, progress=None, lyapunov_rtol=LYAPUNOV_RTOL, max_step=np.inf) -> Run:
        shape = self.shape
        s = scenario.settings
        nu = shape.control_size
        p = np.ascontiguousarray(scenario.parameters, dtype=float)
        p_view = model.ParameterView(shape, [float(v) for v in p])
        radius = np.asarray(scenario.target_radius, float)
        x = np.array(scenario.initial_state, dtype=float)
        end, dt = float(s.end_time), float(s.output_interval)
        last_index = int(math.floor(end / dt + 1e-9))
        grid = lambda k: min(k * dt, end)  # noqa: E731
        fun = self.rhs_function(p)
        stats = {"accepted": 0, "rejected": 0, "rejected_error": 0 if self.stages else None, "rejected_domain": 0,
                 "rejected_lyapunov": 0, "attempts": 0, "searches": 0, "lyapunov_rtol": float(lyapunov_rtol)}
        rows, step_rows = [], []
        rejection = None

        controls = np.zeros(nu)
        outside, L, scale, avoidance = self.evaluate(x, p, controls)
        rows.append(self._row(0.0, x, p, controls, L, scale, avoidance))
        step_rows.append(rows[-1])
        self._groups = robot_family_groups(shape)
        values, where = extrema_values(shape, x, self._xdot, controls, avoidance, self._groups)
        start = (values, None, self._xdot.copy(), where)   # values, rate (from the first step), xdot, indices
        extrema = (values.copy(), np.zeros(values.size), where.copy())
        L_start, largest_rise = L, -math.inf
        arrived = np.zeros(shape.N, dtype=bool)
        arrival_time = np.zeros(shape.N)
        outcome = None
        if outside:
            k = int(np.argmin(avoidance))
            rejection = {"reason": "domain", "index": k, "value": float(avoidance[k]), "time": 0.0,
                         "step": 0.0, "rise": 0.0}
            outcome = "left_domain"
        t, next_sample = 0.0, 1
        cap, since_rejection, first_step = float(max_step), 0, None

        def restart(t0, y0, h0, h_cap):
            return self.method_class(fun, t0, y0, end, rtol=s.rtol, atol=s.atol, first_step=h0,
                                     max_step=h_cap)

        if outcome is None:
            now = robot_arrival(shape, x, p_view, radius, s.arrival_speed)
            arrived, arrival_time = now.copy(), np.where(now, 0.0, arrival_time)
            if arrived.all():
                outcome = "arrived"
        integrator = restart(t, x, first_step, cap) if outcome is None else None
        try:
            while outcome is None:
                if s.max_steps and stats["attempts"] >= s.max_steps:
                    outcome = "max_steps"
                    break
                stats["attempts"] += 1
                self.outside_seen = 0
                calls = self.evaluations
                message = integrator.step()
                if self.stages:
                    # each attempt inside step() is n_stages rhs calls; all but the last were rejected
                    attempts = max(1, (self.evaluations - calls) // self.stages)
                    stats["rejected_error"] += attempts - 1
                    stats["rejected"] += attempts - 1
                    stats["attempts"] += attempts - 1
                if integrator.status == "failed":
                    # scipy gave up on its own; keep our last rejection as the likely cause
                    outcome = "step_collapse"
                    rejection = dict(rejection or {"reason": "error", "index": -1, "value": float("nan"),
                                                   "time": t, "step": 0.0, "rise": 0.0})
                    rejection["message"] = f"scipy {self.method}: {message}"
                    break
                t_new, y_new, h = integrator.t, integrator.y.copy(), integrator.t - integrator.t_old
                reason, index, value, rise = None, -1, 0.0, 0.0
                pending = []
                step_rise = -math.inf
                if self.outside_seen:
                    _, _, _, avoidance = self.evaluate(self.outside_state, p, np.zeros(nu))
                    reason, index = "domain", int(np.argmin(avoidance))
                    value = float(avoidance[index])
                if reason is None:
                    controls_new = np.zeros(nu)
                    out_new, L_new, scale_new, avoidance = self.evaluate(y_new, p, controls_new)
                    end_values, end_where = extrema_values(shape, y_new, self._xdot, controls_new, avoidance,
                                                           self._groups)
                    xdot_new = self._xdot.copy()
                    crossing = joint_crossing(shape, x, y_new)
                    if out_new:
                        reason, index = "domain", int(np.argmin(avoidance))
                        value = float(avoidance[index])
                    elif crossing >= 0:
                        reason, index = "joint", crossing
                    avoidance_new = avoidance.copy()
                if reason is None:
                    dense = integrator.dense_output()
                    l_prev, s_prev = L, scale
                    k = next_sample
                    while k <= last_index and grid(k) <= t_new:
                        ts = grid(k)
                        ys = y_new if ts >= t_new else dense(ts)
                        c_s = np.zeros(nu)
                        out_s, L_s, scale_s, avoidance = self.evaluate(ys, p, c_s)
                        crossing = joint_crossing(shape, x, ys)
                        if out_s or crossing >= 0:
                            reason = "domain" if out_s else "joint"
                            index = int(np.argmin(avoidance)) if out_s else crossing
                            value = float(avoidance[index]) if out_s else 0.0
                            break
                        if not L_s - l_prev <= lyapunov_rtol * max(s_prev, scale_s):
                            reason, index = "lyapunov", int(np.argmin(avoidance))
                            value = float(avoidance[index])
                            rise = (L_s - l_prev) / (lyapunov_rtol * max(s_prev, scale_s) or 1.0)
                            break
                        step_rise = max(step_rise, (L_s - l_prev) / (max(s_prev, scale_s) or 1.0))
                        pending.append(self._row(ts, ys, p, c_s, L_s, scale_s, avoidance))
                        l_prev, s_prev = L_s, scale_s
                        k += 1
                    if reason is None and not L_new - l_prev <= lyapunov_rtol * max(s_prev, scale_new):
                        reason, index = "lyapunov", int(np.argmin(avoidance_new))
                        value = float(avoidance_new[index])
                        rise = (L_new - l_prev) / (lyapunov_rtol * max(s_prev, scale_new) or 1.0)
                if reason is not None:
                    stats["rejected"] += 1
                    stats["rejected_lyapunov" if reason == "lyapunov" else "rejected_domain"] += 1
                    rejection = {"reason": reason, "index": int(index), "value": float(value),
                                 "time": float(t), "step": float(h), "rise": float(rise)}
                    h_next = 0.5 * h
                    if h_next < s.min_step:
                        outcome = "step_collapse"
                        break
                    since_rejection = 0
                    integrator = restart(t, x, h_next, h_next)
                    continue
                # accepted
                stats["accepted"] += 1
                step_rise = max(step_rise, (L_new - l_prev) / (max(s_prev, scale_new) or 1.0))
                largest_rise = max(largest_rise, step_rise)
                rows.extend(pending)
                step_rows.append(self._row(t_new, y_new, p, controls_new, L_new, scale_new, avoidance_new))
                if start[1] is None:
                    start = (start[0], self._rate(x, start[2], start[0], h, p), start[2], start[3])
                finish = (end_values, self._rate(y_new, xdot_new, end_values, h, p), xdot_new, end_where)
                stats["searches"] += self._account_step(t, h, dense, start, finish, p, extrema, step_rows)
                start = finish
                next_sample += len(pending)
                now = robot_arrival(shape, y_new, p_view, radius, s.arrival_speed)
                for i in np.flatnonzero(now & ~arrived):
                    arrival_time[i] = self._locate_arrival(shape, dense, t, h, p_view, radius, s.arrival_speed, i)
                t, x, L, scale = t_new, y_new, L_new, scale_new
                arrived = now
                since_rejection += 1
                if since_rejection == self.RELEASE:
                    integrator.max_step = cap
                if stats["accepted"] % 10 == 0:
                    notify(progress, t)
                if arrived.all():
                    outcome = "arrived"
                elif t >= end:
                    outcome = "end_time"
                elif h < s.min_step:
                    outcome = "step_collapse"
                    rejection = rejection or {"reason": "error", "index": -1, "value": float("nan"),
                                              "time": t, "step": h, "rise": 0.0}
            notify(progress, t)
        except KeyboardInterrupt:
            outcome = "interrupted"
        if rows[-1][0] < t:
            rows.append(self._row(t, x, p))
        stats["evaluations"] = self.evaluations - self.located_evaluations
        stats["located_evaluations"] = self.located_evaluations
        stats["final_time"] = float(t)
        stats["last_step"] = float(integrator.step_size or 0.0) if integrator is not None else 0.0
        columns = [np.array(c) for c in zip(*rows)]
        order = np.argsort([r[0] for r in step_rows], kind="stable")
        steps = {name: np.array([step_rows[k][j] for k in order]) for j, name in enumerate(ROW_FIELDS)}
        left = outcome == "left_domain"
        return Run(*columns, outcome, arrived, arrival_time, stats, rejection, steps=steps,
                   extrema_value=None if left else extrema[0], extrema_time=None if left else extrema[1],
                   extrema_index=None if left else extrema[2],
                   lyapunov_start=L_start, largest_rise=largest_rise if stats["accepted"] else 0.0)

    @staticmethod
    def _locate_arrival(shape, dense, t, h, p_view, radius, speed, i) -> float:
        """When robot i starts to pass the arrival test inside the step [t, t + h] (bisection)."""
        lo, hi = 0.0, 1.0
        while (hi - lo) * h > ARRIVAL_TOLERANCE and hi - lo > 1e-15:
            middle = 0.5 * (lo + hi)
            if robot_arrival(shape, dense(t + middle * h), p_view, radius, speed)[i]:
                hi = middle
            else:
                lo = middle
        return t + hi * h
