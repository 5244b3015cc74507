"""sympy backend: the same kernels differentiated by a computer algebra system.

It shares nothing with the CasADi path but the model, so agreement between
the two solvers is a real check of both derivations.
"""
from __future__ import annotations

import math

import sympy as sp
from sympy.printing.c import C99CodePrinter

from ..kernels import KernelSpec
from ..mathops import SympyOps
from .common import KernelCode, c_double


class _KernelPrinter(C99CodePrinter):
    """C99 with exact double literals and sign() spelled out."""

    def _print_Float(self, expr):
        return c_double(float(expr))

    def _print_Rational(self, expr):
        return f"({c_double(float(expr.p))} / {c_double(float(expr.q))})"

    def _print_Integer(self, expr):
        return c_double(float(expr))

    def _print_sign(self, expr):
        a = self._print(expr.args[0])
        return f"(({a}) > 0.0 ? 1.0 : (({a}) < 0.0 ? -1.0 : 0.0))"

    def _print_Piecewise(self, expr):
        # One line: the default printer spreads nested ternaries over many lines.
        text = self._print(expr.args[-1].expr)
        for branch, condition in reversed(expr.args[:-1]):
            text = f"(({self._print(condition)}) ? ({self._print(branch)}) : ({text}))"
        return text

    def _print_DiracDelta(self, expr):
        # The derivative of sign(|th|'s slope), which second derivatives (the Jacobian's
        # tangent kernels) meet: zero wherever it is defined, as CasADi differentiates sign.
        return "0.0"

    def _print_Pi(self, expr):
        return c_double(float(sp.pi))


def _gradient(expr, variables):
    return [sp.diff(expr, v) for v in variables]


def build_expressions(spec: KernelSpec, shape):
    """(arguments, symbol lists, {output: [sympy expr]}) of one kernel."""
    ops = SympyOps()
    lists = {name: [sp.Symbol(f"{name}[{k}]", real=True) for k in range(size)]
             for name, size in spec.inputs}
    outputs = spec.build(ops, _gradient, lists)
    outputs = {name: [sp.sympify(v) for v in outputs[name]] for name, _ in spec.outputs}
    arguments = [name for name, _ in spec.inputs]
    for eliminated, replace in spec.eliminate:
        replacement = dict(zip(lists[eliminated], replace(ops, lists)))
        outputs = {name: [v.xreplace(replacement) for v in vals] for name, vals in outputs.items()}
        arguments.remove(eliminated)
    return arguments, lists, outputs


def derive(spec: KernelSpec, shape) -> KernelCode:
    arguments, lists, outputs = build_expressions(spec, shape)
    flat, targets = [], []
    for name, size in spec.outputs:
        for k, v in enumerate(outputs[name]):
            flat.append(v)
            targets.append(f"{name}[{k}]")
    # pi as a double literal: C99 has no M_PI, and sympy would print M_PI_2.
    flat = [v.xreplace({sp.pi: sp.Float(math.pi, 17)}) for v in flat]
    names = sp.numbered_symbols("t")
    replacements, reduced = sp.cse(flat, symbols=names, order="canonical")
    printer = _KernelPrinter()
    statements, locals_ = [], []
    operations = 0
    for sym, expr in replacements:
        locals_.append(str(sym))
        statements.append(f"{sym} = {printer.doprint(expr)};")
        operations += sp.count_ops(expr)
    for target, expr in zip(targets, reduced):
        statements.append(f"{target} = {printer.doprint(expr)};")
        operations += sp.count_ops(expr)
    used = set()
    for expr in list(reduced) + [e for _, e in replacements]:
        used.update(str(s).split("[")[0] for s in expr.free_symbols)
    sizes = dict(spec.inputs)
    return KernelCode(
        name=spec.name, doc=spec.doc,
        inputs=[(a, sizes[a]) for a in arguments], outputs=list(spec.outputs),
        locals=locals_, statements=statements, operations=int(operations),
        unused_inputs=[a for a in arguments if a not in used])
