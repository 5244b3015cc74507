"""Lane kernels: one kernel evaluated at LANES states side by side.

The batched right-hand side (templates/solver_batch.c.j2) keeps every value
that depends on the state in a structure-of-arrays layout: element j of lane
l (the l-th of LANES states) is ``name[LANES * j + l]``.  Values that depend
on p only (link lengths, obstacles, weights) are shared by the lanes and keep
their scalar layout.  A lane kernel is the scalar kernel's statements, with
the state-dependent names re-indexed, in loops over the lane index: plain
C99 that compilers turn into SIMD instructions (SSE2 on any x86-64, AVX2
with -mavx2, NEON on arm64).  A loop with a library call (sin, cos, tan)
does not vectorize, so the calls get loops of their own (_split_at_calls)
and everything between them vectorizes.

Each lane runs exactly the scalar kernel's operations on the same operands,
so a batch gives the single call's bits: nothing is reassociated, and the
statements carry one operation each, so no compiler can contract them into
a fused multiply-add differently in the two versions.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .backends.common import KernelCode
from .shape import BATCH_LANES

# 8 lanes: two AVX2 (four SSE2) vectors per operation; measured as fast as 4
# (benchmarks/batch_benchmark.py) with room for wider units.
LANES = BATCH_LANES

# Kernels the batch evaluates per lane (the obstacle tables depend on p only
# and are computed once per batch with the scalar kernels).
LANE_KERNELS = ("robot_kinematics", "body_wall", "body_ellipse", "body_rod", "body_pair",
                "robot_closure", "printed_body_wall", "printed_body_ellipse", "printed_body_rod",
                "printed_body_pair")

# Kernel inputs that depend on the state (every output does).
STATE_INPUTS = frozenset({"state", "centre", "centre_a", "centre_b", "weight", "weight_a",
                          "weight_b", "barrier", "adjoint", "printed_adjoint"})


@dataclass
class LaneKernel:
    name: str
    inputs: list            # [(name, size)], the C arguments in order, as the scalar kernel's
    outputs: list
    lane_inputs: list       # the inputs in the lane layout
    accumulated: list       # the outputs added into (ACCUMULATED), not written
    shared_reads: list      # "name_k = name[k]": shared values read before the lane loops
    invariants: list        # "w_k = ...;": values the same in every lane, computed once before the loops
    lane_locals: list       # locals live across lane loops: arrays of LANES
    segments: list          # [LaneLoop], in the scalar kernel's order
    unused_inputs: list


@dataclass
class LaneLoop:
    """One loop over the lanes: vector statements, or the calls between them."""
    calls: bool             # True: statements that call the C library (sin, cos, ...)
    locals: list            # locals this loop alone uses, declared inside it
    statements: list


# Outputs of the body kernels that the batch sums over interactions (barrier
# values, adjoints): a lane kernel adds into the sum itself ("+=", the single
# call's addition with its operands, in its order for each sum) instead of
# writing a value that a separate loop then adds.
ACCUMULATED = frozenset({"value", "value_a", "value_b", "adjoint", "adjoint_a", "adjoint_b",
                         "printed", "printed_a", "printed_b"})


def lane_kernel(kernel: KernelCode) -> LaneKernel:
    """The lane version of ``kernel``: same arguments, state-dependent ones in the lane layout."""
    lane_names = [name for name, _ in kernel.inputs if name in STATE_INPUTS]
    lane_names += [name for name, _ in kernel.outputs]
    pattern = re.compile(r"\b(" + "|".join(re.escape(n) for n in lane_names) + r")\[(\d+)\]")

    def reindex(match):
        offset = LANES * int(match.group(2))
        return f"{match.group(1)}[{offset} + l]" if offset else f"{match.group(1)}[l]"

    statements = [pattern.sub(reindex, s) for s in kernel.statements]
    accumulated = [name for name, _ in kernel.outputs
                   if name in ACCUMULATED and kernel.name.startswith(("body_", "printed_body_"))]
    if accumulated:
        store = re.compile(r"^(\s*(?:" + "|".join(accumulated) + r")\[[^\]]*\]) = ")
        statements = [store.sub(r"\1 += ", s) for s in statements]
    # Shared values are read once, before the lane loop: gcc sinks a load
    # into the branch of a select that uses it, and a load there may fault,
    # so the loop could not be if-converted and vectorized.
    shared_names = [name for name, _ in kernel.inputs if name not in STATE_INPUTS]
    hoisted = []
    if shared_names:
        shared = re.compile(r"\b(" + "|".join(re.escape(n) for n in shared_names) + r")\[(\d+)\]")
        hoisted = sorted({m.groups() for s in statements for m in shared.finditer(s)},
                         key=lambda g: (shared_names.index(g[0]), int(g[1])))
        statements = [shared.sub(lambda m: f"{m.group(1)}_{m.group(2)}", s) for s in statements]
    invariants, lane_locals, segments = _split_at_calls(statements, list(kernel.locals))
    return LaneKernel(
        name=kernel.name, inputs=list(kernel.inputs), outputs=list(kernel.outputs),
        lane_inputs=[name for name, _ in kernel.inputs if name in STATE_INPUTS], accumulated=accumulated,
        shared_reads=[f"{name}_{index} = {name}[{index}]" for name, index in hoisted],
        invariants=invariants, lane_locals=lane_locals, segments=segments,
        unused_inputs=list(kernel.unused_inputs))


# Functions a vector loop may contain: the compiler inlines them as
# instructions.  Any other call (sin, cos, tan; sqrt, which sets errno) is
# an opaque library call that stops vectorization of the loop around it.
_INLINE = frozenset({"fabs", "double"})
_CALL = re.compile(r"\b([A-Za-z_]\w*)\(")
_ASSIGNMENT = re.compile(r"^\s*(\w+) = (.*);\s*$")
_NAME = re.compile(r"\b[A-Za-z_]\w*\b")


def _calls(statement: str) -> bool:
    return any(name not in _INLINE for name in _CALL.findall(statement))


# A select "c ? a : 0.0" whose arm a is computed in the same loop: gcc turns
# the select and the arithmetic around it into branches (in the rod kernel
# "b + (c ? a : 0.0)" became "c ? b + a : b + 0.0"), a floating-point
# operation in a branch may trap under the default -ftrapping-math, and so
# gcc cannot if-convert the loop and does not vectorize it (its ifcvt dump:
# "tree could trap").  Such a select starts a new loop, so its arms are read
# from the previous loop's arrays.
_SELECT = re.compile(r"\? ([A-Za-z_]\w*) :|: ([A-Za-z_]\w*)\)")


def _select_arms(statement: str) -> set:
    return {name for match in _SELECT.finditer(statement) for name in match.groups() if name}


def _split_at_calls(statements: list, names: list) -> tuple:
    """Loop fission at the library calls: runs of call-free statements become
    vector loops, the calls scalar loops between them (and a select of a
    variable computed in the loop starts a new one, see _SELECT).  Lanes are independent,
    so running each loop over every lane before the next keeps every lane's
    operations and their order.

    The scalar kernels reuse a few locals for many values; here every
    assignment gets its own name (w3_2: the second value of w3), so that
    only the values read in a later loop than the one that computes them
    need arrays of LANES, and that statements can move: a call joins the
    first loop of calls after its arguments exist, so the robot kernels'
    sin and cos of all angles share one loop (and the compiler makes one
    sincos of each pair, as in the scalar kernel).  Moving a statement
    before another that neither reads its value nor writes what it reads
    does not change what either computes.  A value that is the same in
    every lane (from constants and shared inputs only) is computed once,
    before the loops, by the same operations.  Returns (those statements,
    the array locals, the loops)."""
    local_set = set(names)
    current, count, renamed, declared = {}, {}, [], []
    for s in statements:
        match = _ASSIGNMENT.match(s)

        def read(m):
            return current.get(m.group(0), m.group(0)) if m.group(0) in local_set else m.group(0)

        if match and match.group(1) in local_set:
            target = match.group(1)
            expression = _NAME.sub(read, match.group(2))
            count[target] = count.get(target, 0) + 1
            current[target] = version = f"{target}_{count[target]}"
            declared.append(version)
            renamed.append((version, f"{version} = {expression};"))
        else:
            renamed.append((None, _NAME.sub(read, s)))
    every_version = set(declared)
    invariant, prologue, lanes = set(), [], []
    for target, s in renamed:
        expression = s.split(" = ", 1)[-1]
        if target and "[" not in expression and all(
                name in invariant for name in _NAME.findall(expression) if name in every_version):
            invariant.add(target)
            prologue.append(s)
        else:
            lanes.append((target, s))
    renamed = lanes
    versions = set(declared) - invariant

    def operands(statement):
        expression = statement.split(" = ", 1)[1] if " = " in statement else statement
        return {name for name in _NAME.findall(expression) if name in versions}

    # Stages: a call depends on calls of earlier stages only, a vector
    # statement on those of its own or earlier stages; the loops run vector
    # statements of stage 0, its calls, vector statements of stage 1, ...
    # Statements that write (or read) the kernel's arrays keep their order.
    level, from_call, stage, chain = {}, {}, [], 0
    for target, s in renamed:
        calls = _calls(s)
        needed = max((level[name] + (from_call[name] and not calls) for name in operands(s)), default=0)
        if target is None:
            needed = chain = max(needed, chain)
        else:
            level[target], from_call[target] = needed, calls
        stage.append((2 * needed + calls, target, s))
    merged = []                     # [calls, [(target, statement)], stage key]
    in_loop = set()
    for key, target, s in sorted(stage, key=lambda item: item[0]):
        calls = bool(key % 2)
        if merged and merged[-1][2] == key and not (_select_arms(s) & in_loop):
            merged[-1][1].append((target, s))
        else:
            merged.append([calls, [(target, s)], key])
            in_loop = set()
        in_loop.add(target)
    defined_in = {target: r for r, (_, run, _) in enumerate(merged) for target, _ in run if target}
    carried = {name for r, (_, run, _) in enumerate(merged) for _, s in run for name in operands(s)
               if defined_in[name] != r}
    arrays = re.compile(r"\b(" + "|".join(sorted(carried, key=len, reverse=True)) + r")\b") if carried else None
    loops = []
    for r, (calls, run, _) in enumerate(merged):
        body = [arrays.sub(r"\1[l]", s) if arrays else s for _, s in run]
        loops.append(LaneLoop(calls=calls, statements=body,
                              locals=[t for t, _ in run if t and t not in carried]))
    return prologue, [name for name in declared if name in carried], loops


def lane_kernels(kernels: list) -> list:
    return [lane_kernel(k) for k in kernels if k.name in LANE_KERNELS]


def batch_work_size(shape, controller: str, terms_size: int) -> int:
    """Doubles of scratch the batch uses (the layout in solver_batch.c.j2)."""
    B, N, RS, NC, NJ = shape.bodies, shape.N, shape.robot_state_size, shape.n + 2, 2 * shape.n - 1
    tables = shape.table_size
    per_lane = (N * (4 * B + 2) + (2 * N * B if controller == "printed" else 0)
                + 3 * RS + 2 * NC + terms_size + 1 + NJ)
    return tables + LANES * per_lane
