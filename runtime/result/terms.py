"""The avoidance terms of L by robot: which robots each value concerns, its weight, the smallest per family.

Read by the account (robot-family minima), the outcome text (what holds a
stalled robot), the detour planner (what a resting robot rests against) and
the plots (each robot's clearances).
"""
from __future__ import annotations

import numpy as np

from mmgen.layout import AVOIDANCE_FAMILIES, avoidance_layout, parameter_layout, robot_pairs
from mmgen.shape import Shape


def avoidance_robots(shape: Shape) -> np.ndarray:
    """(AVOIDANCE_SIZE, 2) robots each avoidance value concerns (second = first unless a robot pair)."""
    layout = avoidance_layout(shape)
    out = np.zeros((layout.size, 2), dtype=np.int64)
    for f in layout:
        if not f.size:
            continue
        rows = np.arange(f.size)
        if f.name == "robot_pair":
            pairs = np.array(robot_pairs(shape.N), dtype=np.int64).reshape(-1, 2)
            out[f.slice()] = pairs[rows // (f.size // len(pairs))]
        else:
            robot = rows // (f.size // shape.N)
            out[f.slice()] = np.stack([robot, robot], axis=1)
    return out


def robot_family_groups(shape: Shape) -> list:
    """Per (robot, family), row-major: the avoidance indices robot i's family-f minimum is taken over."""
    layout = avoidance_layout(shape)
    groups = []
    for i in range(shape.N):
        for f in layout:
            if not f.size:
                groups.append(np.zeros(0, dtype=np.int64))
            elif f.name == "robot_pair":
                pairs = np.array(robot_pairs(shape.N)).reshape(-1, 2)
                block = f.size // len(pairs)
                mine = np.flatnonzero((pairs == i).any(axis=1))
                groups.append((f.offset + mine[:, None] * block + np.arange(block)).ravel())
            else:
                block = f.size // shape.N
                groups.append(f.offset + i * block + np.arange(block))
    return groups


def family_minima(shape: Shape, avoidance) -> np.ndarray:
    """Smallest value of each family (AVOIDANCE_FAMILIES order; +inf if empty)."""
    values = np.asarray(avoidance, dtype=float)
    out = np.full(len(AVOIDANCE_FAMILIES), np.inf)
    for k, f in enumerate(avoidance_layout(shape)):
        if f.size:
            out[k] = values[..., f.slice()].min()
    return out


def robot_clearances(shape: Shape, avoidance) -> np.ndarray:
    """(rows, N, len(AVOIDANCE_FAMILIES)): robot i's smallest avoidance value of family f in each row of
    ``avoidance`` (rows, AVOIDANCE_SIZE); a robot pair counts for both robots; +inf where robot i has none."""
    values = np.asarray(avoidance, dtype=float).reshape(-1, avoidance_layout(shape).size)
    groups = robot_family_groups(shape)
    out = np.full((values.shape[0], len(groups)), np.inf)
    for k, g in enumerate(groups):
        if g.size:
            out[:, k] = values[:, g].min(axis=1)
    return out.reshape(values.shape[0], shape.N, len(AVOIDANCE_FAMILIES))


def obstacle_weights(shape: Shape, p) -> np.ndarray:
    """The weight of each wall, ellipse, rod and robot-pair value in L (avoidance order; 0 elsewhere)."""
    params = parameter_layout(shape)
    layout = avoidance_layout(shape)
    p = np.asarray(p, float)
    N, B = shape.N, shape.max_links + 1           # p and the avoidance values are padded alike
    field = lambda name: p[params[name].slice()]  # noqa: E731
    weights = np.zeros(layout.size)
    weights[layout["wall"].slice()] = field("alpha")
    weights[layout["ellipse"].slice()] = field("gamma")
    weights[layout["rod"].slice()] = field("sigma")
    phi = field("phi").reshape(N, N, B, B)
    pairs = [phi[i, j] + phi[j, i].T for i, j in robot_pairs(N)]
    if pairs:
        weights[layout["robot_pair"].slice()] = np.ravel(pairs)
    return weights


def pushing_hardest(shape: Shape, avoidance, p, robot: int) -> int:
    """The avoidance index of the wall, ellipse, rod or robot body pushing hardest on ``robot``
    (largest weight / value among its positive values), or -1 if none."""
    values = np.asarray(avoidance, float)
    weights = obstacle_weights(shape, p)
    robots = avoidance_robots(shape)
    mine = ((robots[:, 0] == robot) | (robots[:, 1] == robot)) & (weights > 0) & (values > 0)
    if not mine.any():
        return -1
    push = np.where(mine, weights / np.where(values > 0, values, 1.0), -np.inf)
    return int(np.argmax(push))
