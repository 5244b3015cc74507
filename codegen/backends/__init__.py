"""Symbolic backends behind one interface.

A backend turns a :class:`mmgen.kernels.KernelSpec` into a
:class:`KernelCode`: it builds the kernel with its own symbols through the
model, differentiates it exactly, runs one CSE pass over all of the kernel's
outputs and prints C99 statements.  CasADi (reverse mode on the expression
graph) is the default; sympy is the independent second opinion.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class KernelCode:
    name: str
    doc: str
    inputs: list            # [(name, size)], the C arguments in order
    outputs: list           # [(name, size)]
    locals: list            # names of local doubles
    statements: list        # C statements (no trailing newline)
    operations: int         # arithmetic operations after CSE
    unused_inputs: list = field(default_factory=list)


BACKENDS = ("casadi", "sympy")


class BackendError(RuntimeError):
    pass


def get_backend(name: str):
    if name == "casadi":
        from . import casadi_backend

        return casadi_backend
    if name == "sympy":
        from . import sympy_backend

        return sympy_backend
    raise BackendError(f"unknown backend {name!r}: expected one of {', '.join(BACKENDS)}")


def c_double(value: float) -> str:
    """A C double literal that round-trips exactly."""
    value = float(value)
    if value != value:
        return "NAN"
    if value in (float("inf"), float("-inf")):
        return "INFINITY" if value > 0 else "-INFINITY"
    text = repr(value)
    if "." not in text and "e" not in text:
        text += ".0"
    return text
