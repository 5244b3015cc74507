"""The small math interface the model is written against.

The model in :mod:`mmgen.model` never imports a numeric or symbolic library:
it receives one of these objects and calls ``ops.sin``, ``ops.clip01`` and so
on.  The same model code therefore builds CasADi SX graphs (for reverse-mode
gradients and C emission), sympy expressions (the second, independent
backend) and plain Python floats (the independent evaluation tests difference
against).  Arithmetic (+, -, *, /, **) is the host type's own.
"""
from __future__ import annotations

import math


class FloatOps:
    """Plain double-precision evaluation with the standard library."""

    name = "float"
    pi = math.pi

    @staticmethod
    def sin(x):
        return math.sin(x)

    @staticmethod
    def cos(x):
        return math.cos(x)

    @staticmethod
    def tan(x):
        return math.tan(x)

    @staticmethod
    def sqrt(x):
        return math.sqrt(x)

    @staticmethod
    def fabs(x):
        return abs(x)

    @staticmethod
    def clip01(x):
        return min(max(x, 0.0), 1.0)


class CasadiOps:
    """CasADi SX expressions."""

    name = "casadi"

    def __init__(self):
        import casadi

        self._ca = casadi
        self.pi = casadi.pi

    def sin(self, x):
        return self._ca.sin(x)

    def cos(self, x):
        return self._ca.cos(x)

    def tan(self, x):
        return self._ca.tan(x)

    def sqrt(self, x):
        return self._ca.sqrt(x)

    def fabs(self, x):
        return self._ca.fabs(x)

    def clip01(self, x):
        # if_else rather than fmin/fmax: CasADi differentiates fmin/fmax into
        # tie-splitting subgradients (two extra divisions per rod and body).
        ca = self._ca
        return ca.if_else(x < 0, 0, ca.if_else(x > 1, 1, x))


class SympyOps:
    """sympy expressions.

    The saturation is a Piecewise so that ``diff`` gives the piecewise
    derivative directly (Min/Max would differentiate into Heaviside terms that
    do not print as C).
    """

    name = "sympy"

    def __init__(self):
        import sympy

        self._sp = sympy
        self.pi = sympy.pi

    def sin(self, x):
        return self._sp.sin(x)

    def cos(self, x):
        return self._sp.cos(x)

    def tan(self, x):
        return self._sp.tan(x)

    def sqrt(self, x):
        return self._sp.sqrt(x)

    def fabs(self, x):
        return self._sp.Abs(x)

    def clip01(self, x):
        sp = self._sp
        return sp.Piecewise((0, x < 0), (1, x > 1), (x, True))
