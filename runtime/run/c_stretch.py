"""ctypes binding of the generated C integrator (<prefix>_integrator.h).

One call into C advances the run by at most ``chunk_steps`` step attempts,
and by fewer at shapes where attempts are slow: a call is meant to last about
``CALL_SECONDS`` at most (:func:`call_budget`, from the shape alone).  Between calls the progress object is
updated and Ctrl-C can land, so an interrupted run keeps every row recorded
so far, and a stop waits for one call at most whatever the shape.  The rows (grid samples and
step rows) go into buffers that are drained into chunks whenever the
integrator asks for room, so memory grows with what the run records, never
with end_time / output_interval up front.

The library describes itself: the names of its return codes and rejection
reasons come from ``<prefix>_integrator_outcome`` / ``_rejection``, and the
structs declared here from mmgen.integrator_interface (the description the
header renders its structs from) are checked on load against where the
library's compiler put every member (``<prefix>_integrator_field``).
"""
from __future__ import annotations

import ctypes
import math
from itertools import zip_longest

import numpy as np

from mmgen.integrator_interface import C_TYPES, STRUCTS
from mmgen.layout import AVOIDANCE_FAMILIES
from mmgen.shape import Shape

from mmgen.runtime.result.account import extrema_size
from mmgen.runtime.result.terms import family_minima
from mmgen.runtime.run.integration import SimulationError, notify

# Step attempts per call into C: about 5-10 ms on the paper's shape, so the
# progress bar moves and Ctrl-C is seen promptly.
CHUNK_STEPS = 200
# ... and about this long at most: at large shapes 200 attempts take minutes (about 0.5 s each at
# 800,001 ellipses), and a stop is seen only between calls.
CALL_SECONDS = 0.25
# an attempt costs about this many evaluations of the rhs (six stages, the checks, the accounting) ...
EVALUATIONS_PER_ATTEMPT = 10
# ... and an evaluation about this long per interaction (measured on this project's 2-core machines:
# 3.7 us for the paper's 336 interactions, 64 ms for the 3.2 million of 800,001 ellipses)
RHS_SECONDS_PER_INTERACTION = 11e-9
# Rows a buffer starts with; it is drained when full and grown only when one
# step needs more rows than it holds.
INITIAL_ROWS = 4096
ROW_FIELDS = ("t", "x", "controls", "lyapunov", "lyapunov_scale", "clearance")


def _c_types(N: int):
    """Settings, Status, Samples, Extrema as ctypes structures, from mmgen.integrator_interface (the
    description the header's structs are rendered from)."""
    structures = []
    for struct in STRUCTS:
        fields = []
        for field in struct.fields():
            name, pointer = C_TYPES[field.ctype]
            ctype = getattr(ctypes, name)
            ctype = ctypes.POINTER(ctype) if pointer else ctype
            fields.append((field.name, ctype * field.count(N) if field.extent else ctype))
        structures.append(type(struct.name.capitalize(), (ctypes.Structure,), {"_fields_": fields}))
    return tuple(structures)


def _check_structs(lib, prefix: str, structs, library) -> None:
    """Refuse a library whose structs differ from these declarations: every member's name, offset and
    size as its compiler laid them out (<prefix>_integrator_field), and each struct's size."""
    struct_size = getattr(lib, f"{prefix}_integrator_struct_size")
    struct_size.restype, struct_size.argtypes = ctypes.c_long, [ctypes.c_int]
    try:
        member = getattr(lib, f"{prefix}_integrator_field")
    except AttributeError:
        raise RuntimeError(f"{library}: it does not describe its structs ({prefix}_integrator_field): the library "
                           f"is from another mmgen version; regenerate it") from None
    member.restype = ctypes.c_char_p
    member.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_long)]
    for which, struct in enumerate(structs):
        if struct_size(which) != ctypes.sizeof(struct):
            raise RuntimeError(f"{library}: its {struct.__name__} struct has {struct_size(which)} bytes, this "
                               f"binding expects {ctypes.sizeof(struct)}: the library is from another mmgen "
                               f"version; regenerate it")
        offset, size, theirs = ctypes.c_long(), ctypes.c_long(), []
        while (name := member(which, len(theirs), ctypes.byref(offset), ctypes.byref(size))) is not None:
            theirs.append((name.decode(), offset.value, size.value))
        ours = [(name, getattr(struct, name).offset, getattr(struct, name).size) for name, _ in struct._fields_]
        if theirs != ours:
            library_has, binding_has = next(pair for pair in zip_longest(theirs, ours) if pair[0] != pair[1])
            raise RuntimeError(f"{library}: its {struct.__name__} struct differs from this binding's (member "
                               f"name, offset, size: the library has {library_has}, the binding {binding_has}): "
                               f"the library is from another mmgen version; regenerate it")


def _names(function) -> dict:
    """code -> name from a <prefix>_integrator_outcome/_rejection function."""
    function.restype = ctypes.c_char_p
    function.argtypes = [ctypes.c_int]
    names, code = {}, 0
    while (name := function(code)) is not None:
        names[code] = name.decode()
        code += 1
    return names


def interactions(shape: Shape) -> int:
    """Kernel calls of one rhs that couple two things: body-wall, body-obstacle, body-body."""
    bodies = [shape.robot_bodies(i) for i in range(shape.N)]
    return (sum(bodies) * (1 + shape.q + shape.z)
            + sum(bodies[i] * bodies[j] for i in range(shape.N) for j in range(i + 1, shape.N)))


def attempt_seconds(shape: Shape) -> float:
    """The nominal cost of one step attempt at ``shape``: a function of the shape alone."""
    return EVALUATIONS_PER_ATTEMPT * RHS_SECONDS_PER_INTERACTION * max(1, interactions(shape))


def call_budget(shape: Shape, chunk_steps: int, seconds: float = CALL_SECONDS) -> int:
    """How many step attempts one call into C may make: at most ``chunk_steps``, and about ``seconds``
    at the nominal cost of an attempt at this shape.

    Where the budget is below ``chunk_steps`` the run is cut into more calls; the integrator
    carries its whole state from call to call, so the run is the same bit for bit (each call
    evaluates the rhs once more at its start, which ``statistics["evaluations"]`` counts).  From
    the shape, not from a measured time, so that where calls end, and every count a run reports,
    is the same on every machine, under any load and in any worker (a measured budget made a
    campaign's rows depend on the number of workers): at the paper's shape every call stays at
    ``chunk_steps``; at 800,001 ellipses a call is one attempt.
    """
    if chunk_steps <= 0:
        return chunk_steps
    return max(1, min(chunk_steps, int(seconds / attempt_seconds(shape))))


class IntegratorFault(RuntimeError):
    """The compiled integrator broke its calling contract (a bug in the library, not in the input)."""


class RowBuffer:
    """Caller-owned rows for the C integrator, drained into chunks on demand."""

    def __init__(self, struct_type, shape: Shape, capacity: int, dense: bool = False):
        self.widths = {"t": 0, "x": shape.state_size, "controls": shape.control_size,
                       "lyapunov": 0, "lyapunov_scale": 0, "clearance": len(AVOIDANCE_FAMILIES)}
        if dense:
            self.widths["dense"] = 5 * shape.state_size
        self.struct = struct_type()
        self.chunks = []
        self._allocate(capacity)

    def _allocate(self, capacity: int):
        # empty, not zeros: the integrator writes every row it counts, and only those are read
        self.arrays = {name: np.empty((capacity, w) if w else capacity) for name, w in self.widths.items()}
        self.struct.capacity, self.struct.count = capacity, 0
        for name, array in self.arrays.items():
            setattr(self.struct, name, array.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))

    def drain(self, room: int = 0):
        """Move the written rows into a chunk; the buffer holds at least ``room`` rows afterwards.

        The written rows are handed over as they are (views) and the buffer is
        replaced, not copied out of: a run's step rows with dense output are
        megabytes, and every copy of them is fresh memory whose page faults
        cost as much as a fifth of the integration (benchmarks/README.md, "The C").
        """
        count = self.struct.count
        capacity = self.struct.capacity
        if count:
            self.chunks.append({name: array[:count] for name, array in self.arrays.items()})
            self._allocate(max(room, 2 * capacity) if room > capacity else capacity)
        elif room > capacity:
            self._allocate(max(room, 2 * capacity))

    def append_row(self, source: "RowBuffer", t: float):
        """Append ``source``'s last row at time t (an accepted step's end), unless this buffer's last
        row is already at t."""
        written = np.flatnonzero(source.arrays["t"][:source.struct.count] == t)
        last = (self.arrays["t"][self.struct.count - 1] if self.struct.count
                else self.chunks[-1]["t"][-1] if self.chunks else None)
        if not written.size or last == t:
            return
        if self.struct.count >= self.struct.capacity:
            self.drain()
        for name in ROW_FIELDS:
            self.arrays[name][self.struct.count] = source.arrays[name][written[-1]]
        self.struct.count += 1

    def rows(self) -> dict:
        self.drain()
        if not self.chunks:
            return {name: np.zeros((0, w) if w else 0) for name, w in self.widths.items()}
        if len(self.chunks) == 1:
            return dict(self.chunks[0])
        return {name: np.concatenate([c[name] for c in self.chunks]) for name in self.widths}


class CIntegrator:
    """ctypes binding of <prefix>_integrator_start / _integrate of a compiled solver."""

    def __init__(self, solver, shape: Shape):
        self.solver = solver
        self.shape = shape
        prefix = solver.name
        lib = ctypes.CDLL(solver.library_path)
        self.Settings, self.Status, self.Samples, self.Extrema = _c_types(shape.N)
        _check_structs(lib, prefix, (self.Settings, self.Status, self.Samples, self.Extrema),
                       solver.library_path)
        self.outcomes = _names(getattr(lib, f"{prefix}_integrator_outcome"))
        self.rejections = _names(getattr(lib, f"{prefix}_integrator_rejection"))
        self.code = {name: code for code, name in self.outcomes.items()}
        double_p = ctypes.POINTER(ctypes.c_double)
        self._start = getattr(lib, f"{prefix}_integrator_start")
        self._start.restype = ctypes.c_int
        self._start.argtypes = [ctypes.POINTER(self.Settings), ctypes.POINTER(self.Status),
                                ctypes.c_double, double_p, double_p, double_p]
        self._integrate = getattr(lib, f"{prefix}_integrate")
        self._integrate.restype = ctypes.c_int
        self._integrate.argtypes = [ctypes.POINTER(self.Settings), ctypes.POINTER(self.Status),
                                    double_p, double_p, ctypes.c_long, ctypes.POINTER(self.Samples),
                                    ctypes.POINTER(self.Samples), ctypes.POINTER(self.Extrema), double_p]
        self._capacity = getattr(lib, f"{prefix}_sample_capacity")
        self._capacity.restype = ctypes.c_long
        self._capacity.argtypes = [ctypes.POINTER(self.Settings), ctypes.c_double]
        work_size = getattr(lib, f"{prefix}_integrator_work_size")
        work_size.restype = ctypes.c_long
        self.work_size = int(work_size())
        self.extrema_size = extrema_size(shape)

    def _check_progress(self, code, status, attempts, samples, steps):
        """The watchdog of the call loop: a call that returns RUNNING or NEED_ROOM must have moved.

        NEED_ROOM asks for free rows the buffers lack; asking for rows they already have would
        be asked again on every call, and RUNNING without a step attempt would repeat too: both
        are a fault of the library, raised instead of looping forever.
        """
        library = self.solver.library_path
        if code == self.code["need_room"]:
            lacking = _free(samples) < status.samples_needed or (steps is not None
                                                                  and _free(steps) < status.steps_needed)
            if not lacking:
                free = f"{_free(samples)} free sample rows" + (
                    f" and {_free(steps)} free step rows" if steps is not None else "")
                raise IntegratorFault(
                    f"internal error in {library}: the integrator asked for room (NEED_ROOM: "
                    f"{status.samples_needed} sample rows, {status.steps_needed} step rows) with {free} "
                    f"at t = {status.t:.17g}; calling it again would loop forever")
        elif status.attempts <= attempts:
            raise IntegratorFault(f"internal error in {library}: the integrator returned RUNNING without "
                                  f"a step attempt at t = {status.t:.17g}; calling it again would loop forever")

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

    def buffers(self, settings, keep_dense: bool):
        """The sample and step-row buffers of one run (sized from its settings), and its extrema arrays
        with the Extrema struct pointing at them."""
        grid_rows = int(self._capacity(ctypes.byref(settings), 0.0))
        samples = RowBuffer(self.Samples, self.shape, max(2, min(grid_rows, INITIAL_ROWS)))
        steps = RowBuffer(self.Samples, self.shape, INITIAL_ROWS, dense=keep_dense)
        value, time = np.full(self.extrema_size, np.inf), np.full(self.extrema_size, np.nan)
        index = np.full(self.shape.N * len(AVOIDANCE_FAMILIES), -1, dtype=np.int_)
        extrema = self.Extrema(value.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                               time.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                               index.ctypes.data_as(ctypes.POINTER(ctypes.c_long)))
        return samples, steps, (value, time, index), extrema

    def stretch(self, settings, status, t0: float, x, p, work, samples, steps, extrema, *, account=True,
                chunk_steps=CHUNK_STEPS, progress=None, watch=None, call_seconds=None):
        """One stretch from (t0, x) with the targets p holds: ``(code, outcome, cut)``.

        Calls into C chunk by chunk until the integrator stops (``code``: its last return code) or,
        at every ``chunk_steps``-th attempt, ``watch(t)`` says the targets in p changed (``cut``: the
        next stretch starts at status.t).  A call makes at most ``chunk_steps`` attempts and lasts
        about ``call_seconds`` (default CALL_SECONDS) at the shape's nominal cost (:func:`call_budget`).  ``outcome``: "left_domain" at the start,
        "interrupted" on Ctrl-C, else None (the code says how it ended).  ``account=False``: no step
        rows and no extrema.
        """
        budget_per_call = call_budget(self.shape, chunk_steps, CALL_SECONDS if call_seconds is None else call_seconds)
        code = self._start(ctypes.byref(settings), ctypes.byref(status), t0, _pointer(x), _pointer(p),
                           _pointer(work))
        if code == self.code["bad_settings"]:
            raise SimulationError("the integrator rejected the run settings (end_time, output_interval, "
                                  "rtol/atol, min_step, arrival_speed or a target radius out of range)")
        if code == self.code["left_domain"]:
            return code, "left_domain", False
        running = (self.code["running"], self.code["need_room"])
        try:
            while True:
                attempts = status.attempts
                budget = budget_per_call
                if watch is not None and chunk_steps > 0:
                    # watched, a call ends at every chunk_steps-th attempt of the stretch even after a
                    # call cut short for room or time: the rule is checked at the same steps whatever
                    # the buffers (output_interval, end_time) and the machine are
                    budget = min(budget, chunk_steps - attempts % chunk_steps)
                code = self._integrate(ctypes.byref(settings), ctypes.byref(status), _pointer(x), _pointer(p),
                                       budget, ctypes.byref(samples.struct),
                                       ctypes.byref(steps.struct) if account else None,
                                       ctypes.byref(extrema) if account else None, _pointer(work))
                if code in running:
                    self._check_progress(code, status, attempts, samples, steps if account else None)
                if code == self.code["need_room"]:
                    samples.drain(int(status.samples_needed))
                    steps.drain(int(status.steps_needed))
                notify(progress, status.t)
                if code not in running:
                    return code, None, False
                # no decision once every step attempt is used: the next call ends the run
                # (max_steps counts the attempts of every stretch together); none between the
                # chunk_steps-th attempts either (a call cut short for time)
                if code == self.code["running"] and watch is not None and status.t < settings.end_time \
                        and (chunk_steps <= 0 or status.attempts % chunk_steps == 0) \
                        and not (0 < settings.max_steps <= status.attempts) and watch(status.t):
                    return code, None, True
        except KeyboardInterrupt:
            return code, "interrupted", False


def _pointer(array):
    return array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _free(buffer: RowBuffer) -> int:
    return int(buffer.struct.capacity - buffer.struct.count)


def _sample_row(solver, shape, x, p, t) -> dict:
    """One row (ROW_FIELDS) at state x and time t from the compiled solver."""
    out = solver.evaluate(x, p)
    L = float(np.ravel(out["lyapunov"])[0])
    scale = abs(L) + float(np.sum(np.abs(x * out["gradient"])))
    return {"t": np.array([t]), "x": np.array(x)[None, :], "controls": np.asarray(out["controls"])[None, :],
            "lyapunov": np.array([L]), "lyapunov_scale": np.array([scale]),
            "clearance": family_minima(shape, out["avoidance"])[None, :]}
