"""A robot's weight blocks as a scenario file writes them: the accepted written forms of each weight,
a robot's own block (its n_i links) and the block in p's layout (padded to the largest robot for a
fleet whose robots have different numbers of links: codegen/layout.py).  Read by the scenario
file's reader and its writer (toml_format, toml_writer).
"""
from __future__ import annotations

import math

import numpy as np

from mmgen.layout import parameter_layout
from mmgen.shape import Shape

WEIGHT_KEYS = ("alpha", "beta", "gamma", "sigma", "phi", "xi", "delta")


def weight_forms(shape: Shape, name: str, robot: int = 0):
    """Accepted written shapes of weight ``name`` for robot ``robot`` (0-based; its own n_i links),
    each with its expansion to the robot's own block (the first form, one number, sets every
    entry).  A mixed fleet's phi is one number or the whole padded block (:func:`pad_block`)."""
    n, q, z, N = shape.robot_links(robot), shape.q, shape.z, shape.N
    B = n + 1
    if name == "alpha":
        full = (B, 4)
        forms = [((4,), "4 numbers (left, lower, right, upper wall; every body)",
                  lambda a: np.tile(a, (B, 1))),
                 ((B, 4), f"{B} rows of 4 (body x wall side)", lambda a: a)]
    elif name in ("beta", "delta"):
        full = (n + 2,)
        label = "speed limits of v, w_0, w_1..w_n" if name == "beta" else "h = 1..n+2: v, w_0, w_1..w_n"
        forms = [((n + 2,), f"{n + 2} numbers ({label})", lambda a: a)]
    elif name == "xi":
        full = (2 * n - 1,)
        forms = [((2 * n - 1,), f"{2 * n - 1} numbers (joint limits p = 1..2n-1)", lambda a: a)]
    elif name in ("gamma", "sigma"):
        count, what = (q, "ellipse") if name == "gamma" else (z, "rod")
        full = (B, count)
        forms = [((count,), f"{count} numbers (one per {what}, every body)", lambda a: np.tile(a, (B, 1))),
                 ((B, count), f"{B} rows of {count} (body x {what})", lambda a: a)]
    elif shape.uniform:  # phi: body m of this robot against body u of another
        full = (N, B, B)
        forms = [((B, B), f"{B} rows of {B} (this robot's body x the other's body; every other robot)",
                  lambda a: np.broadcast_to(a, (N, B, B)).copy()),
                 ((N, B, B), f"{N} blocks of {B} x {B} (other robot x body x body)", lambda a: a)]
    else:                # a mixed fleet's phi: one number, or per other robot j a block B_i x B_j
        return [((), "one number (every entry)", lambda a: pad_block(shape, "phi", robot, [
            np.full((B, shape.robot_bodies(j)), float(a)) for j in range(N)]))]
    return [((), "one number (every entry)", lambda a: np.full(full, float(a)))] + forms


def pad_block(shape: Shape, name: str, robot: int, block: np.ndarray) -> np.ndarray:
    """Robot ``robot``'s own block of weight ``name`` in p's padded layout (the identity for a
    uniform fleet; a mixed fleet's padding is 0: codegen/layout.py)."""
    if shape.uniform:
        return block
    field = parameter_layout(shape)[name]
    out = np.zeros(field.extents[1:])
    if name == "phi":                                           # a list of N blocks B_i x B_j, or padded
        for j, own in enumerate(block):
            own = np.asarray(own, float)[:shape.robot_bodies(robot), :shape.robot_bodies(j)]
            out[j, :own.shape[0], :own.shape[1]] = own
        return out
    block = np.asarray(block, float)
    if block.ndim == 2 and out.ndim == 2:                       # gamma, sigma: bodies x obstacles
        out[:block.shape[0]] = block
    else:                                                       # alpha (4 per body), beta, xi, delta
        out[:block.size] = block.ravel()
    return out


def own_block(shape: Shape, name: str, robot: int, padded: np.ndarray) -> np.ndarray:
    """The inverse of :func:`pad_block`: robot ``robot``'s own block out of its padded one."""
    padded = np.asarray(padded, float).reshape(parameter_layout(shape)[name].extents[1:])
    if shape.uniform:
        return padded.reshape(weight_block_shape(shape, name))
    if name == "phi":
        return [padded[j, :shape.robot_bodies(robot), :shape.robot_bodies(j)] for j in range(shape.N)]
    own = weight_block_shape(shape, name, robot)
    if padded.ndim == 2:
        return padded[:own[0]]
    return padded[:math.prod(own)].reshape(own)


def weight_block_shape(shape: Shape, name: str, robot: int = 0) -> tuple:
    """The full block of weight ``name`` of robot ``robot`` (what the one-number form expands to)."""
    return np.shape(weight_forms(shape, name, robot)[0][2](np.float64(0)))
