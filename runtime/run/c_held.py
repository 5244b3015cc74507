"""ctypes binding of the generated held-interval integrator (<prefix>_held.h) and of the controller.

One call integrates the plant with the accelerations held from t to the next instant at which the
sampled loop changes something (a sample, an actuation); the rows it writes (each accepted step's end
and its dense-output coefficients) are drained into chunks here.
"""
from __future__ import annotations

import ctypes

import numpy as np

from mmgen.shape import Shape

from mmgen.runtime.run.integration import SimulationError

REACHED, EVENT, STEP_COLLAPSE, NEED_ROOM, BAD_ARGUMENTS = range(5)
ROWS = 4096
_ADDRESS = ctypes.c_void_p
_LONG = np.dtype(f"i{ctypes.sizeof(ctypes.c_long)}")      # what the C side declares long


def _bind(lib, name, restype, argtypes, library):
    try:
        function = getattr(lib, name)
    except AttributeError:
        raise SimulationError(f"{library} exports no {name}: the solver is from an mmgen version without the "
                              f"sampled loop; regenerate it (delete it from the solver folder)") from None
    function.restype, function.argtypes = restype, argtypes
    return function


class HeldPlant:
    """<prefix>_held_interval and <prefix>_controls of one compiled solver, with their buffers."""

    def __init__(self, solver, shape: Shape, rows: int = ROWS):
        self.shape, self.capacity = shape, rows
        prefix, library = solver.name, solver.library_path
        lib = ctypes.CDLL(library)
        self._held = _bind(lib, f"{prefix}_held_interval", ctypes.c_int,
                           [_ADDRESS, ctypes.c_double, _ADDRESS, _ADDRESS, _ADDRESS, ctypes.c_double,
                            ctypes.c_double, _ADDRESS, ctypes.c_long, _ADDRESS, _ADDRESS, _ADDRESS, _ADDRESS,
                            _ADDRESS, _ADDRESS, _ADDRESS], library)
        work_size = _bind(lib, f"{prefix}_held_work_size", ctypes.c_long, [], library)
        self._controls = _bind(lib, f"{prefix}_controls", ctypes.c_int, [_ADDRESS] * 4, library)
        self._plant = _bind(lib, f"{prefix}_plant_rhs", ctypes.c_int, [_ADDRESS] * 4, library)
        self._evaluate = _bind(lib, f"{prefix}_evaluate", ctypes.c_int, [_ADDRESS] * 9, library)
        self.avoidance_size = int(_bind(lib, f"{prefix}_avoidance_size", ctypes.c_long, [], library)())
        self.work = np.zeros(int(work_size()))
        self._solver_work = np.zeros(self.work.size)        # at least the solver's WORK_SIZE
        nx = shape.state_size
        self._t = np.zeros(rows)
        self._x = np.zeros((rows, nx))
        self._dense = np.zeros((rows, 5 * nx))
        self._count = np.zeros(1, dtype=_LONG)
        self.counters = np.zeros(4, dtype=_LONG)    # accepted, rejected, plant evaluations, avoidance evaluations
        self._event = np.zeros(1, dtype=_LONG)
        self._time = np.zeros(1)
        self._h = np.zeros(1)
        self.chunks = []
        # the addresses of the buffers, once (numpy's .ctypes costs microseconds a call)
        self._fixed = [a.ctypes.data for a in (self._time, self._h, self._count, self._t, self._x, self._dense,
                                               self.counters, self._event, self.work)]
        self._solver_address = self._solver_work.ctypes.data

    def evaluate_rows(self, x: np.ndarray, p: np.ndarray) -> dict:
        """L, grad L and the avoidance values at each row of x (rows, STATE_SIZE), one C call per row
        with the addresses computed here (the wrapper's per-call checks cost more than the call)."""
        x = np.ascontiguousarray(x, dtype=float)
        rows = x.shape[0]
        out = {"lyapunov": np.empty(rows), "gradient": np.empty_like(x),
               "avoidance": np.empty((rows, self.avoidance_size))}
        base_x, base_l, base_g, base_a = (a.ctypes.data for a in (x, out["lyapunov"], out["gradient"],
                                                                  out["avoidance"]))
        sx, sa, p_address, work = 8 * x.shape[1], 8 * self.avoidance_size, p.ctypes.data, self._solver_address
        evaluate = self._evaluate
        for k in range(rows):
            evaluate(base_x + k * sx, p_address, None, base_g + k * sx, None, None, base_l + 8 * k,
                     base_a + k * sa, work)
        return out

    def plant_rows(self, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The plant's xdot at each row of x with the accelerations of the same row of u."""
        x, u = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float)
        xdot = np.empty_like(x)
        base_x, base_u, base_f = x.ctypes.data, u.ctypes.data, xdot.ctypes.data
        sx, su, plant = 8 * x.shape[1], 8 * u.shape[1], self._plant
        for k in range(x.shape[0]):
            plant(base_x + k * sx, base_u + k * su, p.ctypes.data, base_f + k * sx)
        return xdot

    def controls(self, x: np.ndarray, p: np.ndarray, out: np.ndarray) -> int:
        """u(x) of Theorem 1 into ``out``; returns how many avoidance values are <= 0 at x."""
        return int(self._controls(x.ctypes.data, p.ctypes.data, out.ctypes.data, self._solver_address))

    def bind(self, x: np.ndarray, u: np.ndarray, p: np.ndarray, rtol: float, atol: float,
             measured: np.ndarray, command: np.ndarray) -> None:
        """Fix the arrays of a run (the sampled loop's hot path, :meth:`advance` and :meth:`control`,
        then costs no address look-up): x advanced in place, u the acting input, measured the state
        the controller sees, command where its output goes."""
        self._bound = (x.ctypes.data, u.ctypes.data, p.ctypes.data, float(rtol), float(atol))
        self._control_arguments = (measured.ctypes.data, p.ctypes.data, command.ctypes.data, self._solver_address)

    def control(self) -> int:
        """u(measured) into the bound command buffer; how many avoidance values are <= 0 there."""
        return self._controls(*self._control_arguments)

    def interval(self, t: float, t_end: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, rtol: float,
                 atol: float) -> tuple[int, float, int]:
        """(code, time reached, event index) of the plant from (t, x) to t_end with u held; x is advanced."""
        self._bound = (x.ctypes.data, u.ctypes.data, p.ctypes.data, float(rtol), float(atol))
        return self.advance(t, t_end)

    def advance(self, t: float, t_end: float) -> tuple[int, float, int]:
        """:meth:`interval` on the bound arrays (which must stay alive and in place)."""
        self._time[0] = t
        time, h, count, row_t, row_x, dense, counters, event, work = self._fixed
        x, u, p, rtol, atol = self._bound
        while True:
            code = self._held(time, t_end, x, u, p, rtol, atol, h, self.capacity, count,
                              row_t, row_x, dense, counters, event, work)
            if code == NEED_ROOM:
                self.drain()
                continue
            if code == BAD_ARGUMENTS:
                raise SimulationError(f"the held-interval integrator refused [{t!r}, {t_end!r}] (rtol, atol >= 0, "
                                      f"not both 0, and an interval of positive length)")
            return code, float(self._time[0]), int(self._event[0])

    def drain(self):
        count = int(self._count[0])
        if count:
            self.chunks.append((self._t[:count].copy(), self._x[:count].copy(), self._dense[:count].copy()))
        self._count[0] = 0

    def rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, x, dense) of every step row written so far."""
        self.drain()
        nx = self.shape.state_size
        if not self.chunks:
            return np.zeros(0), np.zeros((0, nx)), np.zeros((0, 5 * nx))
        return tuple(np.concatenate([c[k] for c in self.chunks]) for k in range(3))
