"""Lane kernels: one kernel evaluated at LANES states side by side.

The batched right-hand side (templates/solver_batch.c.j2) keeps every value
that depends on the state in a structure-of-arrays layout: element j of lane
l (the l-th of LANES states) is ``name[LANES * j + l]``.  Values that depend
on p only (link lengths, obstacles, weights) are shared by the lanes and keep
their scalar layout.  A lane kernel is the scalar kernel's statements, with
the state-dependent names re-indexed, inside one loop over the lane index:
plain C99 that compilers turn into SIMD instructions (SSE2 on any x86-64,
AVX or NEON where the build allows) wherever the body has no calls, and that
runs as the scalar loop where it has (sin, cos in the robot kernels).

Each lane runs exactly the scalar kernel's operations in the scalar kernel's
order, so a batch gives the single call's bits: nothing is reassociated, and
the statements carry one operation each, so no compiler can contract them
into a fused multiply-add differently in the two versions.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .backends.common import KernelCode

LANES = 4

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
    locals: list
    statements: list
    unused_inputs: list


def lane_kernel(kernel: KernelCode) -> LaneKernel:
    """The lane version of ``kernel``: same arguments, state-dependent ones in the lane layout."""
    lane_names = [name for name, _ in kernel.inputs if name in STATE_INPUTS]
    lane_names += [name for name, _ in kernel.outputs]
    pattern = re.compile(r"\b(" + "|".join(re.escape(n) for n in lane_names) + r")\[(\d+)\]")

    def reindex(match):
        offset = LANES * int(match.group(2))
        return f"{match.group(1)}[{offset} + l]" if offset else f"{match.group(1)}[l]"

    return LaneKernel(
        name=kernel.name, inputs=list(kernel.inputs), outputs=list(kernel.outputs),
        lane_inputs=[name for name, _ in kernel.inputs if name in STATE_INPUTS],
        locals=list(kernel.locals), statements=[pattern.sub(reindex, s) for s in kernel.statements],
        unused_inputs=list(kernel.unused_inputs))


def lane_kernels(kernels: list) -> list:
    return [lane_kernel(k) for k in kernels if k.name in LANE_KERNELS]


def batch_work_size(shape, controller: str, terms_size: int) -> int:
    """Doubles of scratch the batch uses (the layout in solver_batch.c.j2)."""
    B, N, RS, NC, NJ = shape.bodies, shape.N, shape.robot_state_size, shape.n + 2, 2 * shape.n - 1
    tables = B + 2 * shape.q * (1 + B) + 4 * shape.z
    per_lane = (N * (4 * B + 2) + (2 * N * B if controller == "printed" else 0)
                + 3 * RS + 2 * NC + terms_size + 1 + NJ)
    return tables + LANES * per_lane
