"""What ended a sampled run at the boundary of the domain of L: which value reached 0, and how fast.

An avoidance value of a body against a wall, an ellipse, a rod or another robot's body reaching 0
is a contact (the protective circle touches the grown obstacle); a speed limit's, the speed limit
exceeded; a joint's, the joint limit reached.  The closing speed is how fast the gap was closing at
that instant, in the units of what it measures:

- contact: the speed of the body's centre towards the obstacle (against another robot: the relative
  speed of the two centres along the line joining them), -dA/dt / |grad_c A| with grad_c A the
  gradient of the avoidance value A in the body centre (1 for a wall; r_m for a rod and r_a + r_b
  against a robot at contact, where RO and MO are half the squared gap minus the squared radius);
- speed limit: d|s|/dt of the speed s at its limit (the acceleration acting);
- joint limit: the rate at which the angle approached its limit (|dth_m/dt|).
dA/dt is the value's rate along the plant with the input acting there (a forward difference).
"""
from __future__ import annotations

import math

import numpy as np

from mmgen import model
from mmgen.layout import avoidance_layout, robot_pairs
from mmgen.mathops import FloatOps

from mmgen.runtime.base.names import describe_avoidance

# status of a run ended by a value of this family reaching 0
EVENT_STATUS = {"wall": "contact", "ellipse": "contact", "rod": "contact", "robot_pair": "contact",
                "speed": "speed_limit", "joint": "joint_limit"}
# the forward difference of dA/dt, in time units
RATE_STEP = 1e-7


def _entry(shape, index):
    for f in avoidance_layout(shape):
        if f.offset <= index < f.offset + f.size:
            return f.name, [int(v) for v in np.unravel_index(index - f.offset, f.extents)]
    raise IndexError(index)


def _gradient_norm(shape, p, x, family, idx) -> float:
    """|d A / d (what closes)| at x, see the module docstring."""
    ops = FloatOps()
    view = model.ParameterView(shape, [float(v) for v in p])
    if family == "wall":
        return 1.0
    if family == "rod":
        return view.radii(ops, idx[0])[idx[1]]
    if family == "robot_pair":
        i, j = robot_pairs(shape.N)[idx[0]]
        return view.radii(ops, i)[idx[1]] + view.radii(ops, j)[idx[2]]
    if family == "ellipse":
        i, m, l = idx
        radii = view.radii(ops, i)
        xe, ye, theta, _, _ = model.split_robot_state(shape, list(x), i)
        cx, cy = model.body_centres(ops, xe, ye, view.robot(i).link_length, list(theta))[m]
        o1, o2, A, B, psi = view.ellipse(l)
        c, s = math.cos(psi), math.sin(psi)
        sa, sb = model.ellipse_scales(A, B, radii[m])
        along, across = (cx - o1) * c + (cy - o2) * s, -(cx - o1) * s + (cy - o2) * c
        return math.hypot(along * sa * c - across * sb * s, along * sa * s + across * sb * c)
    if family == "speed":
        i, r = idx
        return max(abs(x[shape.robot_state_starts[i] + shape.robot_links(i) + 3 + r]), np.finfo(float).tiny)
    i, k = idx                                        # joint: |th_m|, pi - |th_m|, or link 1's product
    if k == 2 * shape.robot_links(i) - 2:
        return max(abs(x[shape.robot_state_starts[i] + 3]), np.finfo(float).tiny)
    return 1.0


def describe_event(solver, shape, p, index: int, t: float, x, u) -> dict:
    """The run's ending event as a record: status, where (in words), robots, time, value, closing speed
    and the message of the summary."""
    family, idx = _entry(shape, index)
    what = describe_avoidance(shape, index)
    x = np.asarray(x, float)
    xdot = solver.plant_rhs(x, u, p)
    value = float(solver.avoidance(x, p)[index])
    ahead = float(solver.avoidance(x + RATE_STEP * xdot, p)[index])
    rate = (ahead - value) / RATE_STEP
    closing = -rate / _gradient_norm(shape, p, x, family, idx)
    status = EVENT_STATUS[family]
    unit = {"contact": "closing speed", "speed_limit": "acceleration", "joint_limit": "joint rate"}[status]
    robots = list(what["robots"])
    if family == "robot_pair":             # the two bodies, robot by robot
        bodies = [[robots[0], idx[1]], [robots[1], idx[2]]]
    elif family in ("wall", "ellipse", "rod"):
        bodies = [[robots[0], idx[1]]]
    else:                                  # a speed or joint limit: the robot's platform marks it
        bodies = [[robots[0], 0]]
    return {"status": status, "family": family, "index": int(index), "where": what["text"],
            "robots": [r + 1 for r in robots], "bodies": bodies, "time": float(t), "value": value,
            "closing_speed": float(closing),
            # the summary prints the status in words before it ("contact: robot 1 link 2 against ...")
            "message": f"{what['text']} at t = {t:.9f} ({unit} {closing:.4g})"}
