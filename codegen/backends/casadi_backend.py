"""CasADi backend: SX graphs, reverse-mode gradients, CSE, and a C printer.

The printer walks the instruction list of a CSE'd SX Function (the same
algorithm CasADi's own code generator emits) and writes one C assignment per
instruction into a small set of locals, so kernels stay readable and carry no
CasADi runtime.
"""
from __future__ import annotations

import casadi as ca

from ..kernels import KernelSpec
from ..mathops import CasadiOps
from .common import KernelCode, c_double

_BINARY = {
    ca.OP_ADD: "{0} + {1}", ca.OP_SUB: "{0} - {1}", ca.OP_MUL: "{0} * {1}",
    ca.OP_DIV: "{0} / {1}", ca.OP_POW: "pow({0}, {1})", ca.OP_CONSTPOW: "pow({0}, {1})",
    ca.OP_FMIN: "fmin({0}, {1})", ca.OP_FMAX: "fmax({0}, {1})",
    ca.OP_LT: "(double)({0} < {1})", ca.OP_LE: "(double)({0} <= {1})",
    ca.OP_EQ: "(double)({0} == {1})", ca.OP_NE: "(double)({0} != {1})",
    ca.OP_AND: "(double)({0} && {1})", ca.OP_OR: "(double)({0} || {1})",
    ca.OP_IF_ELSE_ZERO: "({0} ? {1} : 0.0)", ca.OP_ATAN2: "atan2({0}, {1})",
    ca.OP_COPYSIGN: "copysign({0}, {1})", ca.OP_HYPOT: "hypot({0}, {1})",
    ca.OP_FMOD: "fmod({0}, {1})",
}
_UNARY = {
    ca.OP_ASSIGN: "{0}", ca.OP_NEG: "-{0}", ca.OP_EXP: "exp({0})", ca.OP_LOG: "log({0})",
    ca.OP_SQRT: "sqrt({0})", ca.OP_SQ: "{0} * {0}", ca.OP_TWICE: "2.0 * {0}",
    ca.OP_SIN: "sin({0})", ca.OP_COS: "cos({0})", ca.OP_TAN: "tan({0})",
    ca.OP_ASIN: "asin({0})", ca.OP_ACOS: "acos({0})", ca.OP_ATAN: "atan({0})",
    ca.OP_FABS: "fabs({0})", ca.OP_FLOOR: "floor({0})", ca.OP_CEIL: "ceil({0})",
    ca.OP_INV: "1.0 / {0}", ca.OP_NOT: "(double)(!{0})",
    ca.OP_SIGN: "({0} > 0.0 ? 1.0 : ({0} < 0.0 ? -1.0 : 0.0))",
    ca.OP_SINH: "sinh({0})", ca.OP_COSH: "cosh({0})", ca.OP_TANH: "tanh({0})",
    ca.OP_ERF: "erf({0})",
}


def _gradient(expr, variables):
    g = ca.gradient(expr, ca.vertcat(*variables))
    return [g[k] for k in range(g.shape[0])]


def build_function(spec: KernelSpec, shape):
    """The kernel as a CSE'd casadi.Function over its C arguments."""
    ops = CasadiOps()
    symbols = {name: ca.SX.sym(name, size) for name, size in spec.inputs}
    lists = {name: [symbols[name][k] for k in range(size)] for name, size in spec.inputs}
    outputs = spec.build(ops, _gradient, lists)
    out_exprs = [ca.vertcat(*[ca.SX(v) for v in outputs[name]]) for name, _ in spec.outputs]
    arguments = [name for name, _ in spec.inputs]
    for eliminated, replace in spec.eliminate:
        replacement = ca.vertcat(*[ca.SX(v) for v in replace(ops, lists)])
        out_exprs = ca.substitute(out_exprs, [symbols[eliminated]], [replacement])
        arguments.remove(eliminated)
    fn = ca.Function(spec.name, [symbols[a] for a in arguments], out_exprs,
                     arguments, [name for name, _ in spec.outputs], {"cse": True})
    return fn, arguments


def _shared_divisors(fn):
    """Divisions by the same value (same work slot, same assignment) more than once.

    Reverse mode differentiates a / c into another division by c, so every
    barrier term w / A and its gradient divide by A in a chain; one reciprocal
    and multiplications take the divisions off the critical path.
    """
    version, uses = {}, {}
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins, outs = fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_DIV:
            key = (ins[1], version.get(ins[1], 0))
            uses[key] = uses.get(key, 0) + 1
        if op != ca.OP_OUTPUT:
            version[outs[0]] = version.get(outs[0], 0) + 1
    return {key for key, count in uses.items() if count > 1}


def derive(spec: KernelSpec, shape) -> KernelCode:
    fn, arguments = build_function(spec, shape)
    sizes = dict(spec.inputs)
    in_names = arguments
    out_names = [name for name, _ in spec.outputs]
    statements, used_inputs, work = [], set(), set()
    operations = 0
    shared = _shared_divisors(fn)
    reciprocal, version = {}, {}
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins = fn.instruction_input(k)
        outs = fn.instruction_output(k)
        if op == ca.OP_DIV and (ins[1], version.get(ins[1], 0)) in shared:
            key = (ins[1], version.get(ins[1], 0))
            if key not in reciprocal:
                reciprocal[key] = f"r{len(reciprocal)}"
                statements.append(f"{reciprocal[key]} = 1.0 / w{ins[1]};")
                operations += 1
            statements.append(f"w{outs[0]} = w{ins[0]} * {reciprocal[key]};")
            work.add(outs[0])
            operations += 1
            version[outs[0]] = version.get(outs[0], 0) + 1
            continue
        if op != ca.OP_OUTPUT:
            version[outs[0]] = version.get(outs[0], 0) + 1
        if op == ca.OP_INPUT:
            used_inputs.add(in_names[ins[0]])
            statements.append(f"w{outs[0]} = {in_names[ins[0]]}[{ins[1]}];")
            work.add(outs[0])
        elif op == ca.OP_OUTPUT:
            statements.append(f"{out_names[outs[0]]}[{outs[1]}] = w{ins[0]};")
        elif op == ca.OP_CONST:
            statements.append(f"w{outs[0]} = {c_double(fn.instruction_constant(k))};")
            work.add(outs[0])
        elif op in _BINARY:
            statements.append(f"w{outs[0]} = " + _BINARY[op].format(f"w{ins[0]}", f"w{ins[1]}") + ";")
            work.add(outs[0])
            operations += 1
        elif op in _UNARY:
            statements.append(f"w{outs[0]} = " + _UNARY[op].format(f"w{ins[0]}") + ";")
            work.add(outs[0])
            operations += op != ca.OP_ASSIGN
        else:
            raise NotImplementedError(f"kernel {spec.name}: CasADi operation {op} has no C form")
    return KernelCode(
        name=spec.name, doc=spec.doc,
        inputs=[(a, sizes[a]) for a in arguments], outputs=list(spec.outputs),
        locals=[f"w{k}" for k in sorted(work)] + sorted(reciprocal.values(), key=lambda r: int(r[1:])),
        statements=statements,
        operations=operations,
        unused_inputs=[a for a in arguments if a not in used_inputs])
