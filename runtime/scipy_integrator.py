"""The scipy path: a solve_ivp method on the compiled rhs, with the C integrator's rules."""
from __future__ import annotations

import ctypes
import math

import numpy as np

from mmgen import model
from mmgen.shape import Shape

from .integration import LYAPUNOV_RTOL, Run, SimulationError, joint_crossing, notify, robot_arrival
from .result import family_minima

SCIPY_METHODS = ("RK45", "DOP853", "RK23", "Radau", "BDF", "LSODA")


class ScipyIntegrator:
    """A solve_ivp method stepped by hand, with the C integrator's acceptance rules.

    The compiled rhs is called through ctypes directly.  Any evaluation
    outside the domain of L during a step (a stage of the accepted attempt,
    or one of scipy's own rejected attempts: it cannot tell them apart),
    an end state or output sample outside the domain, a joint angle changing
    sign, or L rising beyond round-off rejects the step: the method restarts
    from the last accepted state with half the step as first step and as
    step cap, and the cap is lifted after ``RELEASE`` accepted steps.
    """

    RELEASE = 10

    def __init__(self, solver, shape: Shape, method: str = "RK45"):
        import scipy.integrate

        if method not in SCIPY_METHODS:
            raise SimulationError(f"unknown scipy method {method!r}: expected one of {', '.join(SCIPY_METHODS)}")
        self.method_class = getattr(scipy.integrate, method)
        self.method = method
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
        self.evaluations = 0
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
        """(outside count, L, round-off scale, avoidance) at x; controls written in place."""
        x = np.ascontiguousarray(x, dtype=float)
        L = np.zeros(1)
        outside = self._evaluate(x.ctypes.data, p.ctypes.data, None, self._gradient.ctypes.data,
                                 controls.ctypes.data, None, L.ctypes.data, self._avoidance.ctypes.data,
                                 self._work.ctypes.data)
        self.evaluations += 1
        scale = abs(L[0]) + float(np.sum(np.abs(x * self._gradient)))
        return outside, float(L[0]), scale, self._avoidance

    def run(self, scenario, progress=None, lyapunov_rtol=LYAPUNOV_RTOL, max_step=np.inf) -> Run:
        shape = self.shape
        s = scenario.settings
        nu = shape.N * (shape.n + 2)
        p = np.ascontiguousarray(scenario.parameters, dtype=float)
        p_view = model.ParameterView(shape, [float(v) for v in p])
        radius = np.asarray(scenario.target_radius, float)
        x = np.array(scenario.initial_state, dtype=float)
        end, dt = float(s.end_time), float(s.output_interval)
        last_index = int(math.floor(end / dt + 1e-9))
        grid = lambda k: min(k * dt, end)  # noqa: E731
        fun = self.rhs_function(p)
        stats = {"accepted": 0, "rejected": 0, "rejected_error": 0, "rejected_domain": 0,
                 "rejected_lyapunov": 0, "attempts": 0, "lyapunov_rtol": float(lyapunov_rtol)}
        rows = {"t": [], "x": [], "controls": [], "lyapunov": [], "scale": [], "clearance": []}
        rejection = None

        def record(t, y, controls, L, scale, avoidance):
            rows["t"].append(t)
            rows["x"].append(np.array(y))
            rows["controls"].append(controls.copy())
            rows["lyapunov"].append(L)
            rows["scale"].append(scale)
            rows["clearance"].append(family_minima(shape, avoidance))

        controls = np.zeros(nu)
        outside, L, scale, avoidance = self.evaluate(x, p, controls)
        record(0.0, x, controls, L, scale, avoidance)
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
                message = integrator.step()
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
                if self.outside_seen:
                    _, _, _, avoidance = self.evaluate(self.outside_state, p, np.zeros(nu))
                    reason, index = "domain", int(np.argmin(avoidance))
                    value = float(avoidance[index])
                out_new, L_new, scale_new, avoidance = (None, None, None, None)
                if reason is None:
                    controls_new = np.zeros(nu)
                    out_new, L_new, scale_new, avoidance = self.evaluate(y_new, p, controls_new)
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
                        pending.append((ts, np.array(ys), c_s, L_s, scale_s, avoidance.copy()))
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
                for row in pending:
                    record(*row)
                next_sample += len(pending)
                t, x, L, scale = t_new, y_new, L_new, scale_new
                now = robot_arrival(shape, x, p_view, radius, s.arrival_speed)
                arrival_time = np.where(now & ~arrived, t, arrival_time)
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
        if rows["t"][-1] < t:
            controls = np.zeros(nu)
            _, L_f, scale_f, avoidance = self.evaluate(x, p, controls)
            record(t, x, controls, L_f, scale_f, avoidance)
        stats["evaluations"] = self.evaluations
        stats["final_time"] = float(t)
        stats["last_step"] = float(integrator.step_size or 0.0) if integrator is not None else 0.0
        return Run(np.array(rows["t"]), np.array(rows["x"]), np.array(rows["controls"]),
                   np.array(rows["lyapunov"]), np.array(rows["scale"]), np.array(rows["clearance"]),
                   outcome, arrived, arrival_time, stats, rejection)
