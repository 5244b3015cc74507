"""The C integrator's interface, described once: its structs and its search constants.

``<prefix>_integrator.h`` renders its struct declarations and its numeric
``#define``s from this module (templates/integrator.h.j2, through the render
context of mmgen.emit); the generated library exports each field's name,
offset and size (``<prefix>_integrator_field``, rendered from the same
lists), and the Python binding (runtime/run/c_stretch.py) builds its
ctypes structures from it and compares them with the library's on load.  The
scipy path (runtime/run/scipy_stretch.py) takes the constants from here, so
both integrators search extrema and locate arrivals with the same numbers.

A struct is a tuple of :class:`Declaration` lines, each one C declaration
(``double rtol, atol;``) with the comment the header prints beside it.
Extents are scalar (``None``) or ``"robots"`` (one entry per robot, N of the
shape).  In comments, ``{P}`` stands for the upper-case prefix of the macros.
"""
from __future__ import annotations

from dataclasses import dataclass

# C type -> (ctypes name, pointer?): what the binding declares for it.
C_TYPES = {
    "double": ("c_double", False),
    "long": ("c_long", False),
    "int": ("c_int", False),
    "double *": ("c_double", True),
    "long *": ("c_long", True),
}
EXTENTS = (None, "robots")
# Where a declaration's comment starts, counted from the line's start (it moves right past a long declaration).
COMMENT_COLUMN = 31


@dataclass(frozen=True)
class Declaration:
    """One line of a struct: ``ctype name[, name...][extent];  /* doc */``."""

    ctype: str
    names: tuple
    doc: str = ""            # may hold several lines (continued under the first, with " * ")
    extent: str | None = None

    def __post_init__(self):
        if self.ctype not in C_TYPES:
            raise ValueError(f"{self.names}: C type {self.ctype!r} is not one of {sorted(C_TYPES)}")
        if self.extent not in EXTENTS:
            raise ValueError(f"{self.names}: extent {self.extent!r} is not one of {EXTENTS}")


@dataclass(frozen=True)
class Field:
    """One member of a struct, in declaration order."""

    name: str
    ctype: str
    extent: str | None

    def count(self, robots: int) -> int:
        """Elements of the member (1 for a scalar)."""
        return robots if self.extent == "robots" else 1


@dataclass(frozen=True)
class Struct:
    name: str                # short name: settings, status, samples, extrema
    c_name: str              # the typedef, with {prefix}
    doc: str                 # the comment above the typedef ("" for none)
    declarations: tuple

    def fields(self) -> list[Field]:
        return [Field(name, d.ctype, d.extent) for d in self.declarations for name in d.names]

    def typedef(self, prefix: str) -> str:
        return self.c_name.format(prefix=prefix)

    def c_lines(self, P: str, robots: int) -> list[str]:
        """The member lines of the typedef, indented, with their comments."""
        lines = []
        for d in self.declarations:
            extent = f"[{robots}]" if d.extent == "robots" else ""
            star = "*" if d.ctype.endswith("*") else ""
            base = d.ctype.rstrip(" *")
            text = f"    {base} " + ", ".join(f"{star}{name}{extent}" for name in d.names) + ";"
            if not d.doc:
                lines.append(text)
                continue
            first, *more = d.doc.format(P=P).split("\n")
            column = max(COMMENT_COLUMN, len(text) + 2)
            if not more:
                lines.append(f"{text.ljust(column)}/* {first} */")
                continue
            lines.append(f"{text.ljust(column)}/* {first}")
            lines.extend(" " * (column + 1) + f"* {line}" for line in more[:-1])
            lines.append(" " * (column + 1) + f"* {more[-1]} */")
        return lines


@dataclass(frozen=True)
class Constant:
    """A number the C integrator (a ``#define`` of the header) and the Python side share."""

    name: str
    value: float | int
    c_text: str              # how the header spells it
    doc: str                 # the header's comment: what it bounds and why

    def __post_init__(self):
        if type(self.value)(self.c_text) != self.value:
            raise ValueError(f"{self.name}: {self.c_text!r} does not spell {self.value!r}")


SETTINGS = Struct("settings", "{prefix}_integrator_settings", "", (
    Declaration("double", ("end_time",), "integrate up to this time"),
    Declaration("double", ("output_interval",), "sample spacing (> 0)"),
    Declaration("double", ("rtol", "atol"), "local error tolerance per component: atol + rtol |x_j|"),
    Declaration("double", ("min_step",), "step-size floor (> 0): below it the run ends"),
    Declaration("double", ("max_step",), "step-size ceiling; <= 0: none"),
    Declaration("double", ("initial_step",), "first step size to try; <= 0: chosen from the rhs"),
    Declaration("double", ("lyapunov_rtol",), "allowed rise of L per comparison, times its round-off scale"),
    Declaration("double", ("arrival_speed",), "speed tolerance of the arrival test"),
    Declaration("double", ("target_radius",), "target disk radius rt_i per robot", "robots"),
    Declaration("long", ("max_steps",), "step attempts (accepted + rejected) per run; <= 0: no limit"),
))

STATUS = Struct("status", "{prefix}_integrator_status", "", (
    Declaration("double", ("t0",), "start time of the run"),
    Declaration("double", ("t",), "time of the state x"),
    Declaration("double", ("h",), "step size the next attempt starts from"),
    Declaration("double", ("last_step",), "size of the last accepted step"),
    Declaration("double", ("lyapunov",), "L(x)"),
    Declaration("double", ("lyapunov_scale",), "round-off scale of L at x (see above)"),
    Declaration("double", ("lyapunov_start",), "L(x(t0))"),
    Declaration("double", ("largest_rise",), "max over accepted comparisons of (L_b - L_a) / max(s_a, s_b)"),
    Declaration("double", ("error_memory",), "step-size controller memory"),
    Declaration("double", ("last_sample_time",), "time of the last grid or final sample recorded"),
    Declaration("long", ("next_sample",), "grid index k of the next sample to record"),
    Declaration("long", ("attempts", "accepted", "rejected")),
    Declaration("long", ("rejected_error", "rejected_domain", "rejected_lyapunov")),
    Declaration("long", ("evaluations",), "right-hand side evaluations (integration)"),
    Declaration("long", ("located_evaluations",), "interpolant evaluations of the extremum searches"),
    Declaration("long", ("searches",), "extremum searches made"),
    Declaration("long", ("samples_needed",), "NEED_ROOM: free sample rows the next step needs"),
    Declaration("long", ("steps_needed",), "NEED_ROOM: free step rows the next step needs"),
    Declaration("int", ("code",), "{P}_RUNNING or how the run ended"),
    Declaration("int", ("last_rejection",), "{P}_REJECT_* of the latest rejected step"),
    Declaration("int", ("last_rejection_index",), "see the REJECT codes; -1 if none"),
    Declaration("int", ("previous_rejected",), "the latest attempt was rejected (the next step may not grow)"),
    Declaration("double", ("last_rejection_value",),
                "that avoidance value (REJECT_JOINT: th_m; REJECT_ERROR: scaled error)"),
    Declaration("double", ("last_rejection_time",), "start time of the rejected step"),
    Declaration("double", ("last_rejection_step",), "its size"),
    Declaration("double", ("last_rejection_rise",), "REJECT_LYAPUNOV: the rise of L over the allowed rise"),
    Declaration("int", ("arrived",), "robot i satisfies the arrival test at t", "robots"),
    Declaration("double", ("arrival_time",), "when it last started to (located; valid if arrived)", "robots"),
))

SAMPLES = Struct("samples", "{prefix}_samples", "Caller-owned output rows; count is advanced by the integrator.", (
    Declaration("long", ("capacity",), "rows available in every buffer"),
    Declaration("long", ("count",), "rows written so far (the caller may reset it to 0)"),
    Declaration("double *", ("t",), "[capacity]"),
    Declaration("double *", ("x",), "[capacity][{P}_STATE_SIZE]"),
    Declaration("double *", ("controls",), "[capacity][{P}_CONTROL_SIZE]"),
    Declaration("double *", ("lyapunov",), "[capacity]"),
    Declaration("double *", ("lyapunov_scale",), "[capacity]: round-off scale of L (NULL: not recorded)"),
    Declaration("double *", ("clearance",), "[capacity][{P}_FAMILIES]; +inf for a family the shape lacks"),
    Declaration("double *", ("dense",),
                "[capacity][5][{P}_STATE_SIZE] (NULL: not recorded; step rows only):\n"
                "at the end row of the step [t, t + h], its dense output\n"
                "x(t + s h) = r1 + s (r2 + (1 - s) (r3 + s (r4 + (1 - s) r5)));\n"
                "NaN in every other row"),
))

EXTREMA = Struct("extrema", "{prefix}_extrema",
                 "Caller-owned extrema of the run (EXTREMA layout); filled on the first call.", (
                     Declaration("double *", ("value",), "[{P}_EXTREMA_SIZE] smallest value so far"),
                     Declaration("double *", ("time",), "[{P}_EXTREMA_SIZE] when it was taken"),
                     Declaration("long *", ("index",),
                                 "[ROBOTS * FAMILIES] avoidance index of each robot-family minimum"),
                 ))

# In the order of <prefix>_integrator_struct_size(which) and _integrator_field(which, ...).
STRUCTS = (SETTINGS, STATUS, SAMPLES, EXTREMA)

# The extremum search and the arrival bisection, the same in both integrators.
CONSTANTS = (
    Constant("EXTREMA_DEPTH", 2.0, "2.0",
             "A dip is searched for when, this many times deeper than its model predicts,\n"
             "it would reach the running minimum."),
    Constant("EXTREMA_GAIN", 1e-4, "1e-4",
             "A dip is searched for only if it may lower the value by this fraction of it."),
    Constant("EXTREMA_SHALLOW", 1e-2, "1e-2",
             "A dip the model puts below its ends by less than this fraction of the value is\n"
             "taken at the model's minimiser (one evaluation) instead of searched."),
    Constant("RATE_STEP", 1e-6, "1e-6", "Forward-difference step of the rates, as a fraction of the step size."),
    Constant("EXTREMA_EVALUATIONS", 10, "10", "Interpolant evaluations per Brent search, at most."),
    Constant("EXTREMA_TOLERANCE", 1e-4, "1e-4", "The Brent search's tolerance, in step fractions."),
    Constant("EXTREMA_BRACKET", 0.15, "0.15",
             "The search brackets the model's minimum by this many step fractions each side."),
    Constant("LOCATED_ROWS", 8, "8", "Located points saved as step rows per step, at most."),
    Constant("ARRIVAL_TOLERANCE", 1e-10, "1e-10", "Bisection of an arrival time stops below this (absolute, in t)."),
)
VALUES = {c.name: c.value for c in CONSTANTS}

EXTREMA_DEPTH = VALUES["EXTREMA_DEPTH"]
EXTREMA_GAIN = VALUES["EXTREMA_GAIN"]
EXTREMA_SHALLOW = VALUES["EXTREMA_SHALLOW"]
RATE_STEP = VALUES["RATE_STEP"]
EXTREMA_EVALUATIONS = VALUES["EXTREMA_EVALUATIONS"]
EXTREMA_TOLERANCE = VALUES["EXTREMA_TOLERANCE"]
EXTREMA_BRACKET = VALUES["EXTREMA_BRACKET"]
LOCATED_ROWS = VALUES["LOCATED_ROWS"]
ARRIVAL_TOLERANCE = VALUES["ARRIVAL_TOLERANCE"]


def constant_lines(P: str) -> list[str]:
    """The header's ``#define``s of CONSTANTS, each under its comment."""
    lines = []
    for c in CONSTANTS:
        first, *more = c.doc.split("\n")
        lines.append(f"/* {first}" + ("" if more else " */"))
        lines.extend(f" * {line}" + (" */" if k == len(more) - 1 else "") for k, line in enumerate(more))
        lines.append(f"#define {P}_{c.name} {c.c_text}")
    return lines
