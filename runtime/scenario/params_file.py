"""``mmgen export-params``: one scenario as a plain-text file for C programs.

A program that embeds a generated solver (examples/closed_loop.c) needs the
parameter vector p, the initial state and a few run settings, and should not
need a TOML or JSON library to get them.  This module writes them in a
format that C reads with ``fscanf`` and ``strtod`` alone:

FORMAT (version 1)
------------------
* A ``#`` starts a comment that runs to the end of its line; comments may
  stand on their own lines anywhere (the writer uses them to name every
  field).
* Everything else is a sequence of whitespace-separated tokens: a keyword
  followed by its values.  Line breaks carry no meaning.
* Numbers are printed with ``%.17g``, so reading them back with ``strtod``
  (or ``%lf``) gives the same doubles bit for bit.
* The keywords, in the order the writer uses (a reader may accept any
  order, but each exactly once, and must reject unknown ones)::

      mmgen-params 1        format version (this is version 1)
      solver NAME           the solver name of the shape, e.g. mm_N4_n3_q7_z7
                            (informational: a solver of another backend
                            or controller has another name and the same layout)
      shape N n q z         robots, links per robot, ellipses, rods
      parameters COUNT      then COUNT numbers: p in the header's layout
      state COUNT           then COUNT numbers: the initial state x(0)
      target_radius COUNT   then COUNT (= N) numbers: radius of each target disk
      end_time T            the run stops at t = T at the latest
      step H                fixed step of the C program's integrator (RK4)
      arrival_speed S       robot i has arrived when its end-effector is inside
                            its target disk and |v_i|, |w_im| < S; the run
                            stops when all have arrived
      end                   end of data

  A reader checks that ``shape`` and the three counts match the macros of
  the header it was compiled with (``<PREFIX>_ROBOTS``, ``_PARAM_SIZE``,
  ``_STATE_SIZE`` ...), so a file of another shape is refused, not misread.

``parse_export(text)`` reads the format back (strictly, with the same rules
as the C reader), for tests and for Python callers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mmgen.layout import parameter_layout, robot_state_layout

FORMAT_VERSION = 1

# The fixed step of the C example's RK4 integrator unless --step says
# otherwise.  Measured on the paper scenario (closed_loop against the runtime's
# Dormand-Prince at rtol 1e-10): at the arrival time the final state differs
# by 7.8e-6 with h = 0.01, 3.5e-7 with 0.005, 1.3e-8 with 0.0025; steps of
# 0.04 leave the domain of L near t = 4.9.  0.005 keeps the example within
# the runtime's default tolerance (rtol 1e-6) at about 0.3 s for the run.
DEFAULT_STEP = 0.005

# The C example refuses runs of more steps (its step counter is a long).
MAX_STEPS = 2e9

SINGLE_VALUES = ("end_time", "step", "arrival_speed")
COUNTED_SECTIONS = ("parameters", "state", "target_radius")


class ExportFormatError(ValueError):
    """A parameter file that does not follow the format (one line, user facing)."""


@dataclass
class ExportedRun:
    """The content of a parameter file."""

    version: int
    solver: str
    shape: tuple                  # (N, n, q, z)
    parameters: np.ndarray
    state: np.ndarray
    target_radius: np.ndarray
    end_time: float
    step: float
    arrival_speed: float


def _number(value: float) -> str:
    return "%.17g" % float(value)


def _rows(values, width: int) -> list[str]:
    values = [_number(v) for v in np.asarray(values, dtype=float).ravel()]
    width = max(1, width)
    return [" ".join(values[k:k + width]) for k in range(0, len(values), width)]


def format_export(scenario, step: float = DEFAULT_STEP, end_time: float | None = None,
                  arrival_speed: float | None = None) -> str:
    """The parameter file of ``scenario`` (a :class:`mmgen.runtime.scenario.Scenario`).

    ``end_time`` and ``arrival_speed`` default to the scenario's run settings.
    """
    shape = scenario.shape
    settings = scenario.settings
    end_time = settings.end_time if end_time is None else end_time
    arrival_speed = settings.arrival_speed if arrival_speed is None else arrival_speed
    layout = parameter_layout(shape)
    p = np.asarray(scenario.parameters, dtype=float)
    x0 = np.asarray(scenario.initial_state, dtype=float)
    radius = np.asarray(scenario.target_radius, dtype=float)
    lines = [
        f"# mmgen parameter file, format {FORMAT_VERSION}: written by 'mmgen export-params',",
        "# read by examples/closed_loop.c.  '#' starts a comment; keywords and numbers are",
        "# separated by whitespace; numbers are %.17g (exact doubles).  The format is",
        "# described in the module mmgen.runtime.scenario.params_file (runtime/scenario/params_file.py) and in the README",
        "# (Embedding the generated C).",
        f"# scenario: {' '.join(str(scenario.name).split())}",
    ]
    for text in str(scenario.description or "").splitlines():
        lines.append(f"#   {text}".rstrip())
    lines += [
        f"mmgen-params {FORMAT_VERSION}",
        f"solver {shape.name}",
        "# robots N, links n, ellipses q, rods z",
        f"shape {shape.N} {shape.n} {shape.q} {shape.z}",
        "",
        f"parameters {layout.size}",
    ]
    for field in layout:
        dims = "".join(f"[{label}]" for label, _ in field.dims)
        lines.append(f"# {field.name}{dims} at offset {field.offset}, {field.size} value(s): {field.doc}")
        if field.size:
            lines += _rows(p[field.slice()], field.extents[-1] if field.extents else 1)
    names = " ".join(robot_state_layout(shape).slot_names())
    lines += ["", f"state {shape.state_size}",
              f"# one robot per line: {names}"]
    lines += _rows(x0, shape.robot_state_size)
    lines += ["", f"target_radius {shape.N}", "# one radius per robot"]
    lines += _rows(radius, shape.N)
    lines += [
        "",
        "# run settings of the C program",
        f"end_time {_number(end_time)}",
        f"step {_number(step)}",
        f"arrival_speed {_number(arrival_speed)}",
        "end",
    ]
    return "\n".join(lines) + "\n"


def _tokens(text: str):
    """(line number, token) pairs, comments removed."""
    for number, line in enumerate(text.splitlines(), start=1):
        for token in line.split("#", 1)[0].split():
            yield number, token


def parse_export(text: str) -> ExportedRun:
    """Read a parameter file back; raises :class:`ExportFormatError` (one line)."""
    tokens = _tokens(text)
    seen: dict = {}

    def take(what: str):
        try:
            return next(tokens)
        except StopIteration:
            raise ExportFormatError(f"unexpected end of file: expected {what}") from None

    def take_number(what: str) -> float:
        line, token = take(what)
        try:
            value = float(token)
        except ValueError:
            raise ExportFormatError(f"line {line}: expected {what}, got {token!r}") from None
        if not math.isfinite(value):
            raise ExportFormatError(f"line {line}: {what} must be finite, got {token}")
        return value

    def take_count(what: str) -> int:
        line, token = take(what)
        if not token.isdigit():
            raise ExportFormatError(f"line {line}: expected {what} (a count), got {token!r}")
        return int(token)

    while True:
        line, keyword = take("a keyword or 'end'")
        if keyword == "end":
            break
        if keyword in seen:
            raise ExportFormatError(f"line {line}: '{keyword}' appears twice")
        if keyword == "mmgen-params":
            version = take_count("the format version")
            if version != FORMAT_VERSION:
                raise ExportFormatError(f"line {line}: format version {version}, "
                                        f"this reader knows version {FORMAT_VERSION}")
            seen[keyword] = version
        elif keyword == "solver":
            seen[keyword] = take("the solver name")[1]
        elif keyword == "shape":
            seen[keyword] = tuple(take_count(f"shape value {k}") for k in "Nnqz")
        elif keyword in COUNTED_SECTIONS:
            count = take_count(f"the number of {keyword} values")
            seen[keyword] = np.array([take_number(f"{keyword} value {k + 1} of {count}")
                                      for k in range(count)])
        elif keyword in SINGLE_VALUES:
            seen[keyword] = take_number(f"the value of {keyword}")
        else:
            raise ExportFormatError(f"line {line}: unknown keyword {keyword!r}")
    extra = next(tokens, None)
    if extra is not None:
        raise ExportFormatError(f"line {extra[0]}: text after 'end': {extra[1]!r}")
    required = ("mmgen-params", "solver", "shape", *COUNTED_SECTIONS, *SINGLE_VALUES)
    missing = [k for k in required if k not in seen]
    if missing:
        raise ExportFormatError("missing section(s): " + ", ".join(missing))
    return ExportedRun(seen["mmgen-params"], seen["solver"], seen["shape"], seen["parameters"],
                       seen["state"], seen["target_radius"], seen["end_time"], seen["step"],
                       seen["arrival_speed"])
