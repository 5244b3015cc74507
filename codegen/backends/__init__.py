"""Symbolic backends behind one interface.

A backend turns a :class:`mmgen.kernels.KernelSpec` into a
:class:`KernelCode`: it builds the kernel with its own symbols through the
model, differentiates it exactly, runs one CSE pass over all of the kernel's
outputs and prints C99 statements.  CasADi (reverse mode on the expression
graph) is the default; sympy is the independent second opinion.
"""
from __future__ import annotations

# KernelCode and c_double live in .common, which the backends import too (they
# cannot import them from here: this package imports the backends).
from .common import KernelCode, c_double

__all__ = ["BACKENDS", "BackendError", "KernelCode", "c_double", "get_backend"]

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

