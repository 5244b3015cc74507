"""What every backend hands back and how each prints a number: the kernel's C code and exact double literals.

Its own module (not the package ``__init__``) because the backends need it and
the package imports the backends: with these in ``__init__`` each backend
imported the package that imports it, a cycle.  Now ``__init__``,
:mod:`.casadi_backend` and :mod:`.sympy_backend` all import this, and it
imports none of them.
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
