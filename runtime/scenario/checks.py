"""Every problem that keeps a scenario from running, one line each.

:func:`validate` checks in three steps, each only when the one before found
nothing (a later step would only repeat an earlier problem in other words):

1. the values: array sizes for the shape, every parameter in its range;
2. the start, with the model: every avoidance value finite and > 0 (each
   body strictly inside the workspace, outside every ellipse, rod and other
   robot, speeds below their limits, joints away from the singularities),
   and L(x(0)) finite, with the term that overflows named;
3. the targets: each reachable, with room for the gripper in its whole
   target disk (clearance rt_i + l_n + e3 from walls, ellipses, rods and
   other targets).

The model is evaluated in numpy doubles with floating-point errors silenced:
a value of 1e308 or 5e-324 gives inf or nan, which is reported by name,
never an OverflowError.  :func:`solver_start_problems` adds what needs the
compiled solver: the controls and xdot at x(0).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from mmgen import model
from mmgen.layout import avoidance_padding, parameter_layout, parameter_padding, robot_pairs
from mmgen.shape import Shape

from mmgen.runtime.base.names import (WALL_SIDES, body_name, describe_avoidance, fmt, joint_name, point, speed_name,
                    state_component_name)
from mmgen.runtime.scenario.data import RunSettings, Scenario, sampled_run_problems, samples_problem


class QuietOps:
    """The model's math interface in numpy doubles: inf and nan instead of exceptions."""

    name = "numpy"
    pi = np.float64(math.pi)
    sin, cos, tan, sqrt, fabs = np.sin, np.cos, np.tan, np.sqrt, np.fabs

    @staticmethod
    def clip01(x):      # np.clip's values (nan stays nan) without its argument handling (5-10 us a call)
        return np.minimum(np.maximum(x, 0.0), 1.0)


def _doubles(values) -> list:
    return [np.float64(v) for v in np.asarray(values, dtype=float).ravel()]


# ------------------------------------------------------------ 1. values

_RULES = {"eta": "> 0", "link_length": "> 0", "platform_width": "> 0", "clearance": ">= 0",
          "vmax": "> 0", "phi_max": "(0, pi/2)", "wmax": "> 0", "limit_floor": ">= 0",
          "target": "finite", "ellipse": "finite", "rod": "finite", "alpha": "> 0", "gamma": "> 0",
          "sigma": "> 0", "phi": "> 0", "beta": "> 0", "xi": "> 0", "delta": "> 0"}


def _array(value, what: str, problems: list) -> np.ndarray | None:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        problems.append(f"{what}: expected an array of numbers, got {type(value).__name__}")
        return None


@lru_cache(maxsize=64)
def _rule_slots(shape: Shape) -> dict:
    """rule -> indices of p its fields hold (the unused phi entries of a robot against itself left out)."""
    layout = parameter_layout(shape)
    unused = _unused_parameters(shape)
    slots = {rule: [] for rule in set(_RULES.values())}
    for f in layout:
        indices = np.arange(f.slice().start, f.slice().stop)
        slots[_RULES[f.name]].append(indices[~unused[f.slice()]])
    slots = {rule: np.concatenate(parts) if parts else np.zeros(0, int) for rule, parts in slots.items()}
    slots["every"] = np.concatenate(list(slots.values()))
    return slots


@lru_cache(maxsize=64)
def _unused_parameters(shape: Shape) -> np.ndarray:
    """Which entries of p are unused (any value): phi of a robot against itself, and the padding of
    a mixed fleet (the bodies, links, speeds and joints a robot does not have)."""
    unused = np.zeros(parameter_layout(shape).size, bool)
    unused[parameter_layout(shape)["phi"].slice()] = _unused_phi(shape)
    unused[list(parameter_padding(shape))] = True
    unused.flags.writeable = False
    return unused


@lru_cache(maxsize=64)
def _unused_phi(shape: Shape) -> np.ndarray:
    """Which entries of the flat phi field are a robot against itself (unused, any value)."""
    N, B = shape.N, shape.max_links + 1
    unused = np.zeros((N, N, B, B), bool)
    for i in range(N):
        unused[i, i] = True
    unused = unused.ravel()
    unused.flags.writeable = False
    return unused


def _in_range(shape: Shape, p: np.ndarray) -> bool:
    """Whether every parameter obeys its _RULES entry, and every ellipse and rod has its size, in
    a few vector operations (the common case; value_problems words the exceptions field by field)."""
    slots = _rule_slots(shape)
    with np.errstate(all="ignore"):
        if not np.isfinite(p[slots["every"]]).all():
            return False
        if not ((p[slots["> 0"]] > 0).all() and (p[slots[">= 0"]] >= 0).all()):
            return False
        phi_max = p[slots["(0, pi/2)"]]
        if not ((phi_max > 0) & (phi_max < math.pi / 2)).all():
            return False
    layout = parameter_layout(shape)
    if shape.q and not (layout["ellipse"].view(p)[:, 2:4] > 0).all():
        return False
    if shape.z:
        rods = layout["rod"].view(p)
        if ((rods[:, 0] == rods[:, 2]) & (rods[:, 1] == rods[:, 3])).any():
            return False
    return True


def _field_problems(shape: Shape, layout, p: np.ndarray) -> list[str]:
    """Each parameter field against its _RULES entry, and each ellipse's and rod's size, in words."""
    problems = []
    for f in layout:
        values = p[f.slice()]
        rule = _RULES[f.name]
        ok = np.isfinite(values)
        if rule == "> 0":
            ok &= values > 0
        elif rule == ">= 0":
            ok &= values >= 0
        elif rule == "(0, pi/2)":
            ok &= (values > 0) & (values < math.pi / 2)
        ok |= _unused_parameters(shape)[f.slice()]      # phi of a robot against itself, padding
        if not ok.all():
            bad = np.flatnonzero(~ok)
            wording = "in (0, pi/2)" if rule == "(0, pi/2)" else rule
            if values.size > 1 and bad.size == values.size and np.array_equal(values, values[:1].repeat(values.size),
                                                                             equal_nan=True):
                # one value for every robot (a [vary] value, a file's single number): say it once, not
                # as 'vmax[robot=0] = -1, vmax[robot=1] = -1, vmax[robot=2] = -1 and 1 more'
                problems.append(f"parameter {f.name} must be {wording}, got {fmt(values[0])} "
                                f"(every one of its {values.size} entries)")
                continue
            names = f.slot_names()
            first = ", ".join(f"{names[k]} = {fmt(values[k])}" for k in bad[:3])
            more = f" and {len(bad) - 3} more" if len(bad) > 3 else ""
            problems.append(f"parameter {f.name} must be {wording}: {first}{more}")
    if layout["ellipse"].size:
        axes = layout["ellipse"].view(p)[:, 2:4]
        for l in np.flatnonzero(~(axes > 0).all(axis=1)):
            problems.append(f"ellipse {l + 1}: semi-axes must be > 0, got {fmt(axes[l, 0])}, {fmt(axes[l, 1])}")
    if layout["rod"].size:
        rods = layout["rod"].view(p)
        same = (rods[:, 0] == rods[:, 2]) & (rods[:, 1] == rods[:, 3])
        for k in np.flatnonzero(same):
            problems.append(f"rod {k + 1}: start and end are the same point; a rod needs length > 0")
    return problems


def value_problems(scenario: Scenario) -> list[str]:
    """Sizes and ranges of every parameter, the state and the target radii."""
    shape, problems = scenario.shape, []
    if not isinstance(shape, Shape):
        return [f"shape: expected a mmgen.Shape, got {type(shape).__name__}"]
    if not isinstance(scenario.settings, RunSettings):
        problems.append(f"settings: expected a RunSettings, got {type(scenario.settings).__name__}")
    layout = parameter_layout(shape)
    p = _array(scenario.parameters, "parameters", problems)
    x0 = _array(scenario.initial_state, "initial_state", problems)
    radius = _array(scenario.target_radius, "target_radius", problems)
    if problems:
        return problems
    if p.shape != (layout.size,):
        return [f"parameters: expected {layout.size} values for {shape.name}, got shape {p.shape}"]
    if x0.shape != (shape.state_size,):
        return [f"initial_state: expected {shape.state_size} values for {shape.name}, got shape {x0.shape}"]
    if radius.shape != (shape.N,):
        return [f"target_radius: expected {shape.N} values, got shape {radius.shape}"]
    if isinstance(scenario.settings, RunSettings):
        problem = samples_problem(shape, scenario.settings)
        if problem:
            problems.append(problem)
    if not _in_range(shape, p):
        problems += _field_problems(shape, layout, p)
    for k in np.flatnonzero(~np.isfinite(x0)):
        problems.append(f"initial_state[{k}] ({state_component_name(shape, int(k))}) must be finite, "
                        f"got {x0[k]}")
    for i in np.flatnonzero(~(np.isfinite(radius) & (radius > 0))):
        problems.append(f"robot {i + 1} target_radius must be > 0, got {fmt(radius[i])}")
    return problems


# ------------------------------------------------------------ 2. the start

class _Start:
    """The model at x(0) in quiet doubles: L, avoidance values, body centres and radii."""

    def __init__(self, scenario: Scenario):
        shape = self.shape = scenario.shape
        self.p = _doubles(scenario.parameters)
        self.view = model.ParameterView(shape, self.p)
        with np.errstate(all="ignore"):
            self.q_state, self.nu = model.split_state(shape, _doubles(scenario.initial_state))
            self.kinetic = [model.kinetic_variables(s) for s in self.nu]
            self.L, self.values = model.lyapunov_parts(QuietOps, shape, self.q_state, self.kinetic, self.p)
            self.robots = self.view.robots()          # each robot's own geometry and limits
            self.radii = [robot.radii(QuietOps) for robot in self.robots]
            self.centres = [model.body_centres(QuietOps, q[0], q[1], self.robots[i].link_length, list(q[2:]))
                            for i, q in enumerate(self.q_state)]


_INPUTS = {
    "wall": "its position and angles, the body radius ([geometry]) or the workspace size",
    "ellipse": "its position and angles, the body radius or the ellipse's centre, semi_axes",
    "rod": "its position and angles, the body radius or the rod's start and end",
    "robot_pair": "the two robots' positions and angles or the body radii",
    "speed": "its v, omega or the limits vmax, phi_max, wmax, platform_length",
    "joint": "its theta",
}


def _without_padding(shape: Shape, values) -> np.ndarray:
    """The avoidance values with a mixed fleet's padding (+inf: no constraint, codegen/layout.py) read
    as a clear 1.0, so that the finite and > 0 tests see only the robots' own values."""
    values = np.array(values, dtype=float)
    padding = avoidance_padding(shape)
    if padding:
        values[list(padding)] = 1.0
    return values


def _nonfinite_avoidance(start: _Start) -> list[str]:
    values = _without_padding(start.shape, model.flatten_avoidance(start.values, start.shape))
    problems = []
    for k in np.flatnonzero(np.isnan(values) | (values == np.inf)):     # -inf is outside: _domain_problems
        what = describe_avoidance(start.shape, int(k))
        problems.append(f"{what['text']}: its avoidance value at the start is {values[k]} (must be finite; "
                        f"a value among {_INPUTS[what['family']]} is too large or too small)")
    return problems


def _joint_problem(i: int, theta, k: int, n: int) -> str:
    """Words for joint-limit value k (S_i,k+1) of robot i being <= 0."""
    if k == 2 * n - 2:
        return (f"robot {i + 1} theta[1] (th_1) = {fmt(theta[1])}: link 1 must stay strictly within "
                f"(-pi/2, pi/2) of the platform")
    m = 2 + k // 2
    what = "straight (th_m = 0)" if k % 2 == 0 else "folded back (|th_m| = pi)"
    return (f"robot {i + 1} theta[{m}] (th_{m}) = {fmt(theta[m])}: link {m} is {what}, a singularity; "
            f"links 2..n need 0 < |th_m| < pi")


def _domain_problems(start: _Start) -> list[str]:
    """Every avoidance function of L at the initial state that is <= 0, in words (nan: _nonfinite_avoidance)."""
    shape, view, values, radii, centres = start.shape, start.view, start.values, start.radii, start.centres
    problems = []
    sides = [f"{side} wall: {formula}" for side, formula in
             zip(WALL_SIDES, ("x_c - r", "y_c - r", "eta1 - (x_c + r)", "eta2 - (y_c + r)"))]
    for i in range(shape.N):
        for m in range(shape.robot_bodies(i)):
            body = f"robot {i + 1} {body_name(shape, i, m)}"
            for s, value in enumerate(values["wall"][i][m]):
                if value <= 0:
                    problems.append(f"{body} starts outside the workspace: its protective circle "
                                    f"(radius {fmt(radii[i][m])}) at {point(centres[i][m])} crosses the "
                                    f"{sides[s]} = {fmt(value)} (must be > 0)")
            for l, value in enumerate(values["ellipse"][i][m]):
                if value <= 0:
                    problems.append(f"{body} starts inside ellipse {l + 1} (grown by the body radius "
                                    f"{fmt(radii[i][m])}): EO = {fmt(value)} (must be > 0)")
            for k, value in enumerate(values["rod"][i][m]):
                if value <= 0:
                    problems.append(f"{body} starts on rod {k + 1}: its centre {point(centres[i][m])} is "
                                    f"closer to the rod than its radius {fmt(radii[i][m])} "
                                    f"(RO = {fmt(value)}, must be > 0)")
    for pair, (i, j) in enumerate(robot_pairs(shape.N)):
        for m in range(shape.robot_bodies(i)):
            for u in range(shape.robot_bodies(j)):
                value = values["robot_pair"][pair][m][u]
                if value <= 0:
                    a, b = centres[i][m], centres[j][u]
                    distance = np.hypot(a[0] - b[0], a[1] - b[1])
                    problems.append(f"robot {i + 1} {body_name(shape, i, m)} overlaps robot {j + 1} "
                                    f"{body_name(shape, j, u)}: centres {fmt(distance)} apart, "
                                    f"radii sum {fmt(radii[i][m] + radii[j][u])} (MO = {fmt(value)}, must be > 0)")
    for i in range(shape.N):
        robot = start.robots[i]
        with np.errstate(all="ignore"):
            w0_max = robot.vmax * np.tan(robot.phi_max) / robot.link_length[0]
        limits = [("v", "vmax", robot.vmax), ("omega[0] (w_0)", "vmax tan(phi_max) / l_0", w0_max)]
        limits += [(f"omega[{m}] (w_{m})", f"wmax[{m - 1}]", robot.wmax[m - 1]) for m in range(1, shape.robot_links(i) + 1)]
        for r, value in enumerate(values["speed"][i]):
            if value <= 0:
                label, limit_name, limit = limits[r]
                problems.append(f"robot {i + 1} {label} = {fmt(start.nu[i][r])}: its size must be below "
                                f"{limit_name} = {fmt(limit)}")
        theta = [float(t) for t in start.q_state[i][2:]]
        for k, value in enumerate(values["joint"][i]):
            if value <= 0:
                problems.append(_joint_problem(i, theta, k, shape.robot_links(i)))
    return problems


def _barrier_terms(start: _Start):
    """(robot, words, weight name, weight, value name, value) of every barrier term w / a of L."""
    shape, view, values = start.shape, start.view, start.values
    for i in range(shape.N):
        for m in range(shape.robot_bodies(i)):
            body = f"robot {i + 1} {body_name(shape, i, m)}"
            for s, a in enumerate(values["wall"][i][m]):
                yield i, f"{body} against the {WALL_SIDES[s]} wall", "alpha", view.alpha(i, m)[s], "W", a
            for l, a in enumerate(values["ellipse"][i][m]):
                yield i, f"{body} against ellipse {l + 1}", "gamma", view.gamma(i, m, l), "EO", a
            for k, a in enumerate(values["rod"][i][m]):
                yield i, f"{body} against rod {k + 1}", "sigma", view.sigma(i, m, k), "RO", a
        for r, a in enumerate(values["speed"][i]):
            yield i, f"robot {i + 1} speed limit on {speed_name(r)}", "beta", view.beta(i)[r], "U", a
        for k, a in enumerate(values["joint"][i]):
            yield i, f"robot {i + 1} joint limit ({joint_name(shape, i, k)})", "xi", view.xi(i)[k], "S", a
    for pair, (i, j) in enumerate(robot_pairs(shape.N)):
        for m in range(shape.robot_bodies(i)):
            for u in range(shape.robot_bodies(j)):
                a = values["robot_pair"][pair][m][u]
                text = f"robot {i + 1} {body_name(shape, i, m)} against robot {j + 1} {body_name(shape, j, u)}"
                yield i, text, "phi", view.phi(i, j, m, u), "MO", a
                yield j, text, "phi", view.phi(j, i, u, m), "MO", a


def _lyapunov_problems(start: _Start) -> list[str]:
    """Why L(x(0)) is not finite: the terms that overflow, by name (empty when it is finite)."""
    if np.isfinite(start.L):
        return []
    shape, view = start.shape, start.view
    problems = []
    barrier = [np.float64(0.0)] * shape.N
    limit = [np.float64(0.0)] * shape.N
    largest: dict = {}           # (robot, "barrier" or "limit") -> (term, words) of its largest term
    with np.errstate(all="ignore"):
        for i, text, weight_name, w, value_name, a in _barrier_terms(start):
            term = w / a
            words = f"{text}: {weight_name} / {value_name} = {fmt(w)} / {fmt(a)}"
            family = "limit" if weight_name in ("beta", "xi") else "barrier"
            if family == "limit":
                limit[i] = limit[i] + term
            else:
                barrier[i] = barrier[i] + term
            if not np.isfinite(term):
                problems.append(f"L(x(0)) is not finite: {words} = {term} (a weight too large or a value "
                                f"too close to 0)")
            elif (i, family) not in largest or abs(term) > largest[i, family][0]:
                largest[i, family] = (abs(term), words)
        if problems:
            return problems[:5] + ([f"... and {len(problems) - 5} more terms of L that overflow"]
                                   if len(problems) > 5 else [])

        def biggest(i, family):
            return f"; its largest term: {largest[i, family][1]}" if (i, family) in largest else ""

        for i in range(shape.N):
            x, y = start.q_state[i][0], start.q_state[i][1]
            target = view.target(i)
            F = model.target_attraction(x, y, target)
            kinetic = sum(start.kinetic[i])
            parts = [("F_i = |end-effector - target|^2 / 2",
                      F, f"end-effector {point((x, y))}, target {point(target)}"),
                     ("the kinetic energy (v^2 + |w|^2) / 2", kinetic, "v and omega too large"),
                     ("F_i R_i (attraction times the obstacle barriers)", F * barrier[i],
                      f"F_i = {fmt(F)}, R_i = {fmt(barrier[i])}{biggest(i, 'barrier')}"),
                     ("(F_i + limit_floor) R_i^lim (the speed and joint barriers)",
                      (F + start.robots[i].limit_floor) * limit[i],
                      f"F_i + limit_floor = {fmt(F + start.robots[i].limit_floor)}, R_i^lim = {fmt(limit[i])}"
                      f"{biggest(i, 'limit')}")]
            for what, value, why in parts:
                if not np.isfinite(value):
                    problems.append(f"L(x(0)) is not finite: robot {i + 1} {what} = {value} ({why})")
                    break
    return problems or [f"L(x(0)) = {start.L}: the sum of its finite terms overflows"]


def start_problems(scenario: Scenario) -> list[str]:
    """Step 2 of :func:`validate` (assumes step 1 passed)."""
    start = _Start(scenario)
    problems = _nonfinite_avoidance(start) + _domain_problems(start)
    return problems or _lyapunov_problems(start)


# ------------------------------------------------------------ 3. the targets

def target_clearance_radius(scenario: Scenario) -> np.ndarray:
    """rt_i + l_n + e3 of robot i: its gripper's circle fits around any point of target disk i."""
    shape = scenario.shape
    layout = parameter_layout(shape)
    p = np.asarray(scenario.parameters, dtype=float)
    # each robot's own last link: a mixed fleet's shorter arms end before the padded block does
    gripper = layout["link_length"].view(p)[np.arange(shape.N), list(shape.link_counts)]
    return np.asarray(scenario.target_radius, float) + gripper + layout["clearance"].view(p)[:, 2]


def _closest(target, rod):
    a1, b1, a2, b2 = rod
    da, db = a2 - a1, b2 - b1
    lam = min(max(((target[0] - a1) * da + (target[1] - b1) * db) / (da * da + db * db), 0.0), 1.0)
    return a1 + lam * da, b1 + lam * db


def target_problems(scenario: Scenario) -> list[str]:
    shape = scenario.shape
    view = model.ParameterView(shape, _doubles(scenario.parameters))
    eta1, eta2 = view.eta
    with np.errstate(all="ignore"):
        reach = _doubles(target_clearance_radius(scenario))
    problems = []
    needs = "rt + l_n + e3"
    with np.errstate(all="ignore"):
        for i in range(shape.N):
            target, R = view.target(i), reach[i]
            where = f"robot {i + 1} target {point(target)}"
            if not (0 < target[0] < eta1 and 0 < target[1] < eta2):
                problems.append(f"{where} is outside the workspace [0, {fmt(eta1)}] x [0, {fmt(eta2)}]")
                continue
            walls = model.wall_avoidance(target[0], target[1], R, eta1, eta2)
            if not min(walls) > 0:
                problems.append(f"{where} is too close to a wall: the gripper anywhere in the target disk "
                                f"needs {needs} = {fmt(R)} from every wall, it has {fmt(min(walls) + R)}")
            for l in range(shape.q):
                o1, o2, A, B, psi = view.ellipse(l)
                frame = model.ellipse_frame(QuietOps, psi)
                if not model.ellipse_avoidance(target[0], target[1], R, o1, o2, A, B, *frame) > 0:
                    inside = not model.ellipse_avoidance(target[0], target[1], 0.0, o1, o2, A, B, *frame) > 0
                    problems.append(f"{where} is {'inside' if inside else 'too close to'} ellipse {l + 1}: "
                                    f"the gripper anywhere in the target disk needs clearance {needs} = {fmt(R)}")
            for k in range(shape.z):
                rod = view.rod(k)
                if not model.rod_avoidance(QuietOps, target[0], target[1], R, *rod) > 0:
                    c, d = _closest(target, rod)
                    problems.append(f"{where} is too close to rod {k + 1}: "
                                    f"{fmt(np.hypot(target[0] - c, target[1] - d))} from it, the gripper "
                                    f"anywhere in the target disk needs {needs} = {fmt(R)}")
        for i, j in robot_pairs(shape.N):
            a, b = view.target(i), view.target(j)
            distance, need = np.hypot(a[0] - b[0], a[1] - b[1]), reach[i] + reach[j]
            if not distance > need:
                problems.append(f"robots {i + 1} and {j + 1} have targets {fmt(distance)} apart: both "
                                f"grippers fit only if they are more than {fmt(need)} apart")
    return problems


# ------------------------------------------------------------ all of it

def implementation_problems(scenario: Scenario) -> list[str]:
    """What [implementation] and [run] ask for together: a sampled loop takes no detours (they are
    planned for the continuous loop; docs/implementation.md)."""
    implementation = getattr(scenario, "implementation", None)
    if implementation is None or not implementation.sampled:
        return []
    settings = scenario.settings
    problems = []
    if settings.detours:
        problems.append(f"[run] detours = {settings.detours}: detours are planned for the continuous loop only; set "
                        f"[run] detours = 0 for a sampled run ([implementation] control_period = "
                        f"{implementation.control_period:g})")
    return problems + sampled_run_problems(settings, implementation)


def validate(scenario: Scenario) -> list[str]:
    """Every problem that keeps ``scenario`` from running, one line each (empty: it can run, and the
    scenario is marked ``validated``)."""
    problems = value_problems(scenario) + implementation_problems(scenario)
    if problems:
        return problems
    problems = start_problems(scenario) + target_problems(scenario)
    if not problems and isinstance(scenario, Scenario):
        object.__setattr__(scenario, "validated", True)
    return problems


@lru_cache(maxsize=64)
def _pair_indices(N: int):
    """(i, j) index arrays of robot_pairs(N)."""
    pairs = np.array(robot_pairs(N), dtype=int).reshape(-1, 2)
    return pairs[:, 0], pairs[:, 1]


def targets_clear(scenario: Scenario) -> bool:
    """Whether :func:`target_problems` finds nothing, in one numpy expression per family.

    The same model functions and comparisons (a nan is a problem), applied to
    every target against every wall, ellipse, rod and other target at once.
    """
    shape = scenario.shape
    layout = parameter_layout(shape)
    p = np.asarray(scenario.parameters, dtype=float)
    eta1, eta2 = p[layout["eta"].slice()]
    targets = layout["target"].view(p)
    with np.errstate(all="ignore"):
        R = target_clearance_radius(scenario)
        x, y = targets[:, 0], targets[:, 1]
        if not ((0 < x) & (x < eta1) & (0 < y) & (y < eta2)).all():
            return False
        if not all((side > 0).all() for side in model.wall_avoidance(x, y, R, eta1, eta2)):
            return False
        x, y, R = x[:, None], y[:, None], R[:, None]
        if shape.q:
            o1, o2, A, B, psi = layout["ellipse"].view(p).T
            if not (model.ellipse_avoidance(x, y, R, o1, o2, A, B, *model.ellipse_frame(QuietOps, psi)) > 0).all():
                return False
        if shape.z:
            if not (model.rod_avoidance(QuietOps, x, y, R, *layout["rod"].view(p).T) > 0).all():
                return False
        i, j = _pair_indices(shape.N)
        distance = np.hypot(targets[i, 0] - targets[j, 0], targets[i, 1] - targets[j, 1])
        return bool((distance > R[i, 0] + R[j, 0]).all())


def solver_feasible(scenario: Scenario, solver) -> bool:
    """:func:`validate`'s verdict (True: no problem) with the start checked by the compiled solver.

    The start's avoidance values come from one call of the solver's avoidance
    function and L from its lyapunov function (the generated code of the same
    model), instead of the model in Python; the values and the targets are
    checked as validate checks them (:func:`targets_clear`).  For a builder
    that draws many scenarios: a refused draw has no words here (call
    validate for them).  An accepted scenario is marked validated.
    """
    if value_problems(scenario):
        return False
    x = np.asarray(scenario.initial_state, dtype=float)
    p = np.asarray(scenario.parameters, dtype=float)
    with np.errstate(all="ignore"):
        values = _without_padding(scenario.shape, solver.avoidance(x, p))
        if not (np.isfinite(values) & (values > 0)).all() or not math.isfinite(solver.lyapunov(x, p)):
            return False
    if not targets_clear(scenario):
        return False
    object.__setattr__(scenario, "validated", True)
    return True


def solver_start_problems(scenario: Scenario, solver) -> list[str]:
    """What the compiled solver finds non-finite at x(0): L, avoidance values, controls, xdot.

    For a scenario :func:`validate` accepted; the generated code computes the
    controls from the exact derivative of L, which the Python model does not
    differentiate, so a control that overflows (a length of 1e-300) shows here.
    """
    shape = scenario.shape
    with np.errstate(all="ignore"):
        out = solver.evaluate(np.asarray(scenario.initial_state, float), np.asarray(scenario.parameters, float))
    problems = []
    if not np.isfinite(out["lyapunov"]).all():
        problems.append(f"L(x(0)) computed by the solver is {float(np.ravel(out['lyapunov'])[0])} (must be finite)")
    for k in np.flatnonzero(~np.isfinite(_without_padding(shape, out["avoidance"]))):
        problems.append(f"{describe_avoidance(shape, int(k))['text']}: the solver's avoidance value at the "
                        f"start is {out['avoidance'][k]} (must be finite)")
    controls = np.asarray(out["controls"], float)
    for k in np.flatnonzero(~np.isfinite(controls)):
        i, r = shape.robot_of_control(int(k))
        problems.append(f"robot {i + 1} control u_{r + 1} at the start is {controls[k]} (must be finite: "
                        f"a length, weight or angle is too large or too small for doubles)")
    if not problems:
        for k in np.flatnonzero(~np.isfinite(out["xdot"])):
            problems.append(f"xdot of {state_component_name(shape, int(k))} at the start is {out['xdot'][k]} "
                            f"(must be finite)")
    return problems


__all__ = ["validate", "value_problems", "start_problems", "target_problems", "target_clearance_radius",
           "targets_clear", "solver_feasible", "solver_start_problems", "QuietOps"]
