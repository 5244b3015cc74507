"""The random builder's fast path (issue 22 item 4): the same scenarios, the same verdicts.

random_scenario now draws with rng.random() / rng.integers and, given the
compiled solver, checks a draw with solver_feasible (one avoidance call, the
targets vectorised) instead of the model in Python.  Held here:

- the draws are the builder's as it was before (``_builder_before``: its draw
  code verbatim, the Python check, with issue 20's defaults), bit for bit, with
  and without a solver, for both defaults;
- solver_feasible gives validate's verdict on draws pushed across every
  boundary validate checks (walls, ellipses, rods, other robots, speeds,
  joints, L, the targets, the value ranges);
- targets_clear agrees with target_problems on targets scattered everywhere.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import mmgen
from mmgen import model
from mmgen.layout import parameter_layout
from mmgen.mathops import FloatOps
from mmgen.runtime.scenario.checks import solver_feasible, target_problems, targets_clear, validate
from mmgen.runtime.scenario.defaults import NEW_SCENARIO_DEFAULTS, PAPER_L
from mmgen.runtime.scenario.paper import GEOMETRY, LIMITS, SETTINGS, assemble
from mmgen.runtime.scenario.random import random_scenario

SHAPES = [(1, 1, 0, 0), (2, 2, 1, 1), (3, 1, 0, 2), (2, 4, 3, 0), (2, 9, 1, 1)]


def _builder_before(shape, seed, attempts=100, defaults=NEW_SCENARIO_DEFAULTS):
    """runtime/scenario/random.py before issue 22 (5c5a7ce, with issue 20's defaults), draws and check unchanged."""
    rng = np.random.default_rng(seed)
    n = shape.n
    reach = GEOMETRY["platform_length"] + n * GEOMETRY["link"]
    cell = 2.0 * reach + 2.0
    cells = 2 * shape.N + shape.q + shape.z
    columns = max(2, math.ceil(math.sqrt(cells)))
    rows = max(1, math.ceil(cells / columns))
    size = (columns * cell, rows * cell)
    for _ in range(attempts):
        order = rng.permutation(columns * rows)[:cells]
        centres = [np.array([(k % columns + 0.5) * cell, (k // columns + 0.5) * cell]) for k in order]
        starts = []
        for i in range(shape.N):
            heading = rng.uniform(-math.pi, math.pi)
            arm = [rng.uniform(-0.6, 0.6)] + [rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 1.3)
                                              for _ in range(2, n + 1)]
            theta = [heading] + list(arm)
            links = [GEOMETRY["platform_length"]] + [GEOMETRY["link"]] * len(arm)
            mean = np.mean(np.array(model.body_centres(FloatOps, 0.0, 0.0, links, theta)), axis=0)
            xy = centres[i] + rng.uniform(-0.05, 0.05, 2) * cell - mean
            starts.append((float(xy[0]), float(xy[1]), *theta))
        targets = [centres[shape.N + i] + rng.uniform(-0.2, 0.2, 2) * cell for i in range(shape.N)]
        obstacle_cells = centres[2 * shape.N:]
        ellipses = []
        for l in range(shape.q):
            o = obstacle_cells[l] + rng.uniform(-0.1, 0.1, 2) * cell
            ellipses.append((o[0], o[1], *rng.uniform(0.08, 0.25, 2) * cell, rng.uniform(-math.pi, math.pi)))
        rods = []
        for k in range(shape.z):
            c = obstacle_cells[shape.q + k] + rng.uniform(-0.1, 0.1, 2) * cell
            half, angle = rng.uniform(0.1, 0.3) * cell, rng.uniform(-math.pi, math.pi)
            d = half * np.array([math.cos(angle), math.sin(angle)])
            rods.append((c[0] - d[0], c[1] - d[1], c[0] + d[0], c[1] + d[1]))
        low = np.nextafter(0.0, 1.0)
        scenario = assemble(shape, name="before", description="", size=size, geometry=GEOMETRY, limits=LIMITS,
                            starts=starts, targets=targets, ellipses=ellipses, rods=rods,
                            gamma=rng.uniform(low, 1.0, (shape.N, shape.bodies, shape.q)),
                            sigma=rng.uniform(low, 1.0, (shape.N, shape.bodies, shape.z)),
                            limit_floor=defaults.limit_floor, settings=SETTINGS.replace(detours=defaults.detours))
        if not validate(scenario):
            return scenario
    raise AssertionError("no feasible draw")


@pytest.mark.parametrize("shape_tuple", SHAPES)
def test_a_seed_gives_the_scenario_it_gave_before(shape_tuple, make_solver):
    shape = mmgen.Shape(*shape_tuple)
    solver = make_solver(*shape_tuple)
    for seed in range(25):
        defaults = (NEW_SCENARIO_DEFAULTS, PAPER_L)[seed % 2]
        before = _builder_before(shape, seed, defaults=defaults)
        for scenario in (random_scenario(shape, seed, defaults=defaults),
                         random_scenario(shape, seed, defaults=defaults, solver=solver)):
            assert scenario.parameters.tobytes() == before.parameters.tobytes(), (shape_tuple, seed)
            assert scenario.initial_state.tobytes() == before.initial_state.tobytes(), (shape_tuple, seed)
            assert scenario.target_radius.tobytes() == before.target_radius.tobytes()
            assert scenario.settings == before.settings
            assert scenario.validated


def _pushed(scenario, rng):
    """A copy of ``scenario`` with one thing moved, often across a boundary validate checks."""
    shape = scenario.shape
    layout = parameter_layout(shape)
    p, x = np.array(scenario.parameters), np.array(scenario.initial_state)
    rs = shape.robot_state_size
    i = rng.integers(shape.N)
    eta = p[layout["eta"].slice()]
    kind = rng.integers(9)
    if kind == 0:       # a robot anywhere, even off the workspace: walls, obstacles, other robots
        x[i * rs:i * rs + 2] = rng.uniform(-2.0, 1.0, 2) * eta + rng.uniform(0, 1) * eta
    elif kind == 1 and shape.q:      # a robot on an ellipse's edge
        o1, o2, A = layout["ellipse"].view(p)[rng.integers(shape.q), :3]
        x[i * rs:i * rs + 2] = (o1 + A * rng.uniform(0.5, 2.0), o2)
    elif kind == 2 and shape.z:      # a robot near a rod's middle
        a1, b1, a2, b2 = layout["rod"].view(p)[rng.integers(shape.z)]
        x[i * rs:i * rs + 2] = ((a1 + a2) / 2 + rng.uniform(-3, 3), (b1 + b2) / 2 + rng.uniform(-3, 3))
    elif kind == 3:     # speeds near their limits
        x[i * rs + shape.n + 3:(i + 1) * rs] = rng.uniform(-1.5, 1.5, shape.n + 2) * LIMITS["vmax"]
    elif kind == 4:     # joints near straight, folded or at +-pi/2
        x[i * rs + 2 + rng.integers(shape.n + 1)] = rng.choice([0.0, 1e-12, math.pi, math.pi / 2, 1.6])
    elif kind == 5:     # a target anywhere
        p[layout["target"].slice(i)] = rng.uniform(-0.1, 1.1, 2) * eta
    elif kind == 6:     # a weight that overflows L
        p[layout["gamma"].slice()] *= rng.choice([1.0, 1e300, 1e308])
    elif kind == 7:     # a value out of its range
        field = rng.choice(["vmax", "link_length", "delta", "limit_floor", "phi_max"])
        p[layout[field].slice()] = rng.choice([-1.0, 0.0, np.nan, 2.0])
    else:               # two targets close together
        j = (i + 1) % shape.N
        p[layout["target"].slice(j)] = p[layout["target"].slice(i)] + rng.uniform(-3, 3, 2)
    return type(scenario)(name="pushed", description="", shape=shape, parameters=p, initial_state=x,
                          target_radius=scenario.target_radius, settings=scenario.settings)


@pytest.mark.parametrize("shape_tuple", [(2, 2, 1, 1), (3, 2, 2, 2)])
def test_the_solver_check_gives_validates_verdict(shape_tuple, make_solver):
    shape = mmgen.Shape(*shape_tuple)
    solver = make_solver(*shape_tuple)
    rng = np.random.default_rng(2)
    verdicts = {True: 0, False: 0}
    for seed in range(40):
        base = random_scenario(shape, seed)
        for _ in range(10):
            scenario = _pushed(base, rng)
            expected = not validate(scenario)
            got = solver_feasible(scenario, solver)
            assert got == expected, (seed, validate(scenario))
            assert scenario.validated == expected
            verdicts[got] += 1
    assert min(verdicts.values()) > 50, verdicts      # both verdicts are exercised


def test_targets_clear_agrees_with_target_problems():
    shape = mmgen.Shape(4, 2, 5, 5)
    layout = parameter_layout(shape)
    rng = np.random.default_rng(3)
    verdicts = {True: 0, False: 0}
    for seed in range(20):
        base = random_scenario(shape, seed)
        eta = base.parameters[layout["eta"].slice()]
        for _ in range(15):
            p = np.array(base.parameters)
            for i in range(shape.N):
                if rng.uniform() < 0.5:
                    p[layout["target"].slice(i)] = rng.uniform(-0.05, 1.05, 2) * eta
            scenario = type(base)(name="t", description="", shape=shape, parameters=p,
                                  initial_state=base.initial_state, target_radius=base.target_radius)
            clear = targets_clear(scenario)
            assert clear == (not target_problems(scenario))
            verdicts[clear] += 1
    assert min(verdicts.values()) > 30, verdicts
