"""ctypes binding of the generated C integrator (<prefix>_integrator.h).

One call into C advances the run by at most ``chunk_steps`` step attempts;
between calls the progress object is updated and Ctrl-C can land, so an
interrupted run keeps every sample recorded so far.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np

from mmgen.layout import AVOIDANCE_FAMILIES
from mmgen.shape import Shape

from .integration import LYAPUNOV_RTOL, Run, SimulationError, notify
from .result import family_minima

# Step attempts per call into C: about 5-10 ms on the paper's shape, so the
# progress bar moves and Ctrl-C is seen promptly.
CHUNK_STEPS = 200

REJECTIONS = {0: None, 1: "error", 2: "domain", 3: "joint", 4: "lyapunov"}
C_OUTCOMES = {1: "arrived", 2: "end_time", 3: "step_collapse", 4: "max_steps", 5: "left_domain"}


def _c_types(N: int):
    class Settings(ctypes.Structure):
        _fields_ = [("end_time", ctypes.c_double), ("output_interval", ctypes.c_double),
                    ("rtol", ctypes.c_double), ("atol", ctypes.c_double),
                    ("min_step", ctypes.c_double), ("max_step", ctypes.c_double),
                    ("initial_step", ctypes.c_double), ("lyapunov_rtol", ctypes.c_double),
                    ("arrival_speed", ctypes.c_double), ("target_radius", ctypes.c_double * N),
                    ("max_steps", ctypes.c_long)]

    class Status(ctypes.Structure):
        _fields_ = [("t0", ctypes.c_double), ("t", ctypes.c_double), ("h", ctypes.c_double),
                    ("lyapunov", ctypes.c_double), ("lyapunov_scale", ctypes.c_double),
                    ("error_memory", ctypes.c_double), ("next_sample", ctypes.c_long),
                    ("attempts", ctypes.c_long), ("accepted", ctypes.c_long), ("rejected", ctypes.c_long),
                    ("rejected_error", ctypes.c_long), ("rejected_domain", ctypes.c_long),
                    ("rejected_lyapunov", ctypes.c_long), ("evaluations", ctypes.c_long),
                    ("code", ctypes.c_int), ("last_rejection", ctypes.c_int),
                    ("last_rejection_index", ctypes.c_int), ("last_rejection_value", ctypes.c_double),
                    ("last_rejection_time", ctypes.c_double), ("last_rejection_step", ctypes.c_double),
                    ("last_rejection_rise", ctypes.c_double), ("arrived", ctypes.c_int * N),
                    ("arrival_time", ctypes.c_double * N)]

    double_p = ctypes.POINTER(ctypes.c_double)

    class Samples(ctypes.Structure):
        _fields_ = [("capacity", ctypes.c_long), ("count", ctypes.c_long), ("t", double_p),
                    ("x", double_p), ("controls", double_p), ("lyapunov", double_p),
                    ("lyapunov_scale", double_p), ("clearance", double_p)]

    return Settings, Status, Samples


class CIntegrator:
    """ctypes binding of <prefix>_integrator_start / _integrate of a compiled solver."""

    def __init__(self, solver, shape: Shape):
        self.solver = solver
        self.shape = shape
        prefix = solver.name
        lib = ctypes.CDLL(solver.library_path)
        self.Settings, self.Status, self.Samples = _c_types(shape.N)
        double_p = ctypes.POINTER(ctypes.c_double)
        self._start = getattr(lib, f"{prefix}_integrator_start")
        self._start.restype = ctypes.c_int
        self._start.argtypes = [ctypes.POINTER(self.Settings), ctypes.POINTER(self.Status),
                                ctypes.c_double, double_p, double_p, double_p]
        self._integrate = getattr(lib, f"{prefix}_integrate")
        self._integrate.restype = ctypes.c_int
        self._integrate.argtypes = [ctypes.POINTER(self.Settings), ctypes.POINTER(self.Status),
                                    double_p, double_p, ctypes.c_long, ctypes.POINTER(self.Samples),
                                    double_p]
        self._capacity = getattr(lib, f"{prefix}_sample_capacity")
        self._capacity.restype = ctypes.c_long
        self._capacity.argtypes = [ctypes.POINTER(self.Settings), ctypes.c_double]
        work_size = getattr(lib, f"{prefix}_integrator_work_size")
        work_size.restype = ctypes.c_long
        self.work_size = int(work_size())

    def settings(self, scenario, lyapunov_rtol, max_step=0.0):
        s = scenario.settings
        c = self.Settings()
        c.end_time = s.end_time
        c.output_interval = s.output_interval
        c.rtol, c.atol = s.rtol, s.atol
        c.min_step = s.min_step
        c.max_step = max_step if max_step and math.isfinite(max_step) else 0.0
        c.initial_step = 0.0
        c.lyapunov_rtol = lyapunov_rtol
        c.arrival_speed = s.arrival_speed
        for i, r in enumerate(np.asarray(scenario.target_radius, float)):
            c.target_radius[i] = r
        c.max_steps = int(s.max_steps) if s.max_steps and s.max_steps > 0 else 0
        return c

    def run(self, scenario, progress=None, lyapunov_rtol=LYAPUNOV_RTOL, chunk_steps=CHUNK_STEPS,
            max_step=0.0) -> Run:
        shape = self.shape
        nx, nu, nf = shape.state_size, shape.N * (shape.n + 2), len(AVOIDANCE_FAMILIES)
        settings = self.settings(scenario, lyapunov_rtol, max_step)
        status = self.Status()
        x = np.array(scenario.initial_state, dtype=float)
        p = np.ascontiguousarray(scenario.parameters, dtype=float)
        work = np.zeros(self.work_size)
        capacity = int(self._capacity(ctypes.byref(settings), 0.0))
        buffers = {"t": np.zeros(capacity), "x": np.zeros((capacity, nx)), "controls": np.zeros((capacity, nu)),
                   "lyapunov": np.zeros(capacity), "lyapunov_scale": np.zeros(capacity),
                   "clearance": np.zeros((capacity, nf))}
        samples = self.Samples()
        samples.capacity, samples.count = capacity, 0
        for name, array in buffers.items():
            setattr(samples, name, array.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        ptr = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
        code = self._start(ctypes.byref(settings), ctypes.byref(status), 0.0, ptr(x), ptr(p), ptr(work))
        if code == 7:
            raise SimulationError("the integrator rejected the run settings (end_time, output_interval, "
                                  "rtol/atol, min_step, arrival_speed or a target radius out of range)")
        outcome = None
        if code == 5:
            outcome = "left_domain"
        else:
            try:
                while True:
                    code = self._integrate(ctypes.byref(settings), ctypes.byref(status), ptr(x), ptr(p),
                                           chunk_steps, ctypes.byref(samples), ptr(work))
                    notify(progress, status.t)
                    if code != 0:
                        break
            except KeyboardInterrupt:
                outcome = "interrupted"
            if code == 6:
                raise RuntimeError(f"internal error: sample buffers of {capacity} rows too small")
        count = samples.count
        rows = {name: array[:count].copy() for name, array in buffers.items()}
        if outcome is None:
            outcome = C_OUTCOMES[code]
        if outcome == "interrupted" and (count == 0 or rows["t"][-1] < status.t):
            # the state at status.t is accepted: keep it as the last sample
            controls, L, scale, clearance = _sample_row(self.solver, shape, x, p)
            rows = {"t": np.append(rows["t"], status.t), "x": np.vstack([rows["x"], x]),
                    "controls": np.vstack([rows["controls"], controls]),
                    "lyapunov": np.append(rows["lyapunov"], L), "lyapunov_scale": np.append(rows["lyapunov_scale"], scale),
                    "clearance": np.vstack([rows["clearance"], clearance])}
        if outcome == "left_domain":
            controls, L, scale, clearance = _sample_row(self.solver, shape, x, p)
            rows = {"t": np.array([0.0]), "x": x[None, :], "controls": controls[None, :],
                    "lyapunov": np.array([L]), "lyapunov_scale": np.array([scale]),
                    "clearance": clearance[None, :]}
        arrived = np.array([bool(v) for v in status.arrived])
        reason = REJECTIONS.get(status.last_rejection)
        rejection = None
        if reason is not None:
            rejection = {"reason": reason, "index": int(status.last_rejection_index),
                         "value": float(status.last_rejection_value),
                         "time": float(status.last_rejection_time), "step": float(status.last_rejection_step),
                         "rise": float(status.last_rejection_rise)}
        statistics = {"accepted": status.accepted, "rejected": status.rejected,
                      "rejected_error": status.rejected_error, "rejected_domain": status.rejected_domain,
                      "rejected_lyapunov": status.rejected_lyapunov, "evaluations": status.evaluations,
                      "attempts": status.attempts, "last_step": float(status.h),
                      "final_time": float(status.t), "lyapunov_rtol": float(lyapunov_rtol)}
        return Run(rows["t"], rows["x"], rows["controls"], rows["lyapunov"], rows["lyapunov_scale"],
                   rows["clearance"], outcome, arrived,
                   np.array([float(v) for v in status.arrival_time]), statistics, rejection)


def _sample_row(solver, shape, x, p):
    """(controls, L, round-off scale, family minima) at x from the compiled solver."""
    out = solver.evaluate(x, p)
    L = float(np.ravel(out["lyapunov"])[0])
    scale = abs(L) + float(np.sum(np.abs(x * out["gradient"])))
    return out["controls"], L, scale, family_minima(shape, out["avoidance"])
