"""The names of things in messages: bodies, state components, avoidance functions, values, paths.

One place, so that a scenario check, a run's summary and an integrator's
report call the same body the same thing ("robot 2 link 3 (gripper)").
This module imports nothing of the runtime: every other runtime module may
use it.
"""
from __future__ import annotations

import math

import numpy as np

from mmgen.layout import avoidance_layout, robot_pairs
from mmgen.shape import Shape

WALL_SIDES = ("left", "lower", "right", "upper")
# The unit of each obstacle family's avoidance value (> 0 is clear), as the model writes it:
# a wall's is a distance, an ellipse's a ratio, a rod's and a pair's half a difference of squares.
AVOIDANCE_UNITS = {"wall": "units", "ellipse": "dimensionless", "rod": "units^2", "robot_pair": "units^2"}


def fmt(value) -> str:
    """A number as messages print it (6 significant digits)."""
    try:
        return f"{float(value):.6g}"
    except (OverflowError, TypeError, ValueError):
        return str(value)


def point(xy) -> str:
    return f"({fmt(xy[0])}, {fmt(xy[1])})"


def body_name(shape: Shape, i: int, m: int) -> str:
    """Body m of robot i (0-based): 0 the platform, 1..n_i the links, n_i the gripper."""
    if m == 0:
        return "platform"
    return f"link {m} (gripper)" if m == shape.robot_links(i) else f"link {m}"


def speed_name(r: int) -> str:
    """The quantity bounded by speed limit r (U_i,r+1)."""
    return {0: "v (platform speed)", 1: "w_0 (platform turning rate)"}.get(r, f"w_{r - 1} (link {r - 1})")


def joint_name(shape: Shape, i: int, k: int) -> str:
    """What joint-limit value k (S_i,k+1) of robot i (0-based) keeps away from."""
    if k == 2 * shape.robot_links(i) - 2:
        return "link 1 within +-pi/2 of the platform"
    m = 2 + k // 2
    return f"link {m} not straight (|th_{m}| > 0)" if k % 2 == 0 else f"link {m} not folded (|th_{m}| < pi)"


def state_component_name(shape: Shape, j: int) -> str:
    """Component j of the flat state x, e.g. "robot 2 th_1"."""
    i, k = shape.robot_of_state(j)
    n = shape.robot_links(i)
    names = ["x", "y"] + [f"th_{m}" for m in range(n + 1)] + ["v"] + [f"w_{m}" for m in range(n + 1)]
    return f"robot {i + 1} {names[k]}"


def describe_avoidance(shape: Shape, index: int) -> dict:
    """What avoidance value ``index`` (avoidance layout order) measures.

    Returns {"family", "robots" (0-based indices), "text"}.
    """
    for f in avoidance_layout(shape):
        if f.offset <= index < f.offset + f.size:
            idx = [int(v) for v in np.unravel_index(index - f.offset, f.extents)]
            break
    else:
        raise IndexError(f"avoidance index {index} outside 0..{avoidance_layout(shape).size - 1}")
    family = f.name
    if family == "robot_pair":
        i, j = robot_pairs(shape.N)[idx[0]]
        return {"family": family, "robots": (i, j),
                "text": f"robot {i + 1} {body_name(shape, i, idx[1])} against robot {j + 1} "
                        f"{body_name(shape, j, idx[2])}"}
    i = idx[0]
    if family == "wall":
        text = f"robot {i + 1} {body_name(shape, i, idx[1])} against the {WALL_SIDES[idx[2]]} wall"
    elif family == "ellipse":
        text = f"robot {i + 1} {body_name(shape, i, idx[1])} against ellipse {idx[2] + 1}"
    elif family == "rod":
        text = f"robot {i + 1} {body_name(shape, i, idx[1])} against rod {idx[2] + 1}"
    elif family == "speed":
        text = f"robot {i + 1} speed limit on {speed_name(idx[1])}"
    else:
        text = f"robot {i + 1} joint limit: {joint_name(shape, i, idx[1])}"
    return {"family": family, "robots": (i,), "text": text}


def kind(value) -> str:
    """What a value read from a file is, for "expected X, got <kind>" messages."""
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, int):
        return f"the number {value}" if abs(value) < 10 ** 20 else "an integer too large for a double"
    if isinstance(value, float):
        return f"the number {value}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"the string {shown!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def interval(low=None, high=None, low_open=True, high_open=True) -> str:
    """Words for the accepted range of a number."""
    if low is None and high is None:
        return "a finite number"
    if high is None:
        return f"a number {'>' if low_open else '>='} {fmt(low)}"
    if low is None:
        return f"a number {'<' if high_open else '<='} {fmt(high)}"
    left, right = "(" if low_open else "[", ")" if high_open else "]"
    return f"a number in {left}{fmt(low)}, {fmt(high)}{right}"


def inside(value: float, low=None, high=None, low_open=True, high_open=True) -> bool:
    """``value`` finite and within the interval."""
    if not math.isfinite(value):
        return False
    if low is not None and (value <= low if low_open else value < low):
        return False
    if high is not None and (value >= high if high_open else value > high):
        return False
    return True
