"""Random feasible scenarios of any shape, built with the paper scenario's rules.

``mmgen scenario --random`` and the tests use them; campaigns draw many.  They get
the limit floor and detours of new scenarios (:mod:`.defaults`, chosen by
measurement); ``defaults=PAPER_L`` builds the same layout with the paper's L.
A draw is kept cheap (it was 9% of a (4,3,7,7) campaign run, benchmarks/
campaign_throughput.py): the random numbers come from ``rng.random()`` and
``rng.integers`` (a scalar ``rng.uniform`` or ``rng.choice`` took 20 and 30
times as long, in argument handling, for the same numbers), and with the
compiled solver at hand the feasibility check is
:func:`mmgen.runtime.scenario.checks.solver_feasible` (every avoidance value
in one C call, the targets in one numpy expression) instead of the model in
Python.  Either way a seed gives the same scenario.
"""
from __future__ import annotations

import math

import numpy as np

from mmgen import model
from mmgen.mathops import FloatOps
from mmgen.shape import Shape

from mmgen.runtime.scenario.checks import solver_feasible, validate
from mmgen.runtime.scenario.data import Scenario, ScenarioError
from mmgen.runtime.scenario.paper import GEOMETRY, LIMITS, SETTINGS, assemble
from mmgen.runtime.scenario.defaults import NEW_SCENARIO_DEFAULTS, ScenarioDefaults

# [low, high) of each value of one ellipse (centre jitter x, y and semi-axes in cells, angle) and of one
# rod (centre jitter x, y and half length in cells, angle), drawn in this order
_ELLIPSE_LOW, _ELLIPSE_HIGH = np.array([-0.1, -0.1, 0.08, 0.08, -math.pi]), np.array([0.1, 0.1, 0.25, 0.25, math.pi])
_ROD_LOW, _ROD_HIGH = np.array([-0.1, -0.1, 0.1, -math.pi]), np.array([0.1, 0.1, 0.3, math.pi])
_SIGNS = (-1.0, 1.0)


def random_scenario(shape: Shape, seed: int = 0, attempts: int = 100,
                    defaults: ScenarioDefaults = NEW_SCENARIO_DEFAULTS, *, solver=None) -> Scenario:
    """A random feasible scenario of any shape, built with the paper scenario's rules.

    The workspace is a grid of square cells, 2N + q + z of them, each wide
    enough for a whole robot; the cells are shuffled and hold the N starts,
    the N targets and the obstacles (one per cell, jittered).  Robots start
    at rest with random headings and bent arms; the draw is repeated until
    :func:`validate` accepts it.  Feasible means valid (inside the domain of
    L, targets reachable): convergence is likely with these weights but is
    not guaranteed for every seed.  ``defaults``: the limit floor and the
    detours setting (the layout does not depend on them).

    ``solver``: the shape's compiled solver (a campaign worker has it loaded):
    the check is then :func:`solver_feasible`, the same verdict in a fraction
    of the time; without it the model runs in Python (no compiler needed).
    """
    rng = np.random.default_rng(seed)
    n = shape.max_links                      # the cells hold the largest robot
    reach = GEOMETRY["platform_length"] + n * GEOMETRY["link"]
    cell = 2.0 * reach + 2.0
    cells = 2 * shape.N + shape.q + shape.z
    columns = max(2, math.ceil(math.sqrt(cells)))
    rows = max(1, math.ceil(cells / columns))
    size = (columns * cell, rows * cell)
    name = f"random-{shape.name}-seed{seed}"
    description = (f"Random feasible scenario of shape N={shape.N}, n={shape.links_label}, q={shape.q}, z={shape.z}, "
                   f"seed {seed}\n(mmgen scenario --random), weights by the paper scenario's rules.")
    scenario = None
    for _ in range(attempts):
        scenario = _draw(shape, rng, cell, columns, rows, size, name, description, defaults)
        if solver is None:
            last = validate(scenario)
            if not last:
                return scenario
        elif solver_feasible(scenario, solver):
            return scenario
    last = validate(scenario) if scenario is not None else ["attempts must be >= 1"]
    if not last:        # the solver refused what the model accepts: a value within rounding of a boundary
        last = ["the compiled solver finds the start outside the domain of L"]
    raise ScenarioError([f"no feasible random scenario of {shape.name} with seed {seed} after "
                         f"{attempts} draws; last problem: {last[0]}"])


def _draw(shape: Shape, rng, cell, columns, rows, size, name, description, defaults) -> Scenario:
    """One draw of the layout: the random numbers in the builder's fixed order.

    :func:`_uniform` makes Generator.uniform's numbers, ``_SIGNS[rng.integers(2)]``
    is how choice picks; the arrays of bounds draw their values in row-major
    order, as one call per obstacle would.
    """
    N = shape.N
    cells = 2 * N + shape.q + shape.z
    order = rng.permutation(columns * rows)[:cells]
    centres = np.empty((cells, 2))
    centres[:, 0] = (order % columns + 0.5) * cell
    centres[:, 1] = (order // columns + 0.5) * cell
    starts = []
    for i in range(N):
        heading = _uniform(rng, -math.pi, math.pi)
        arm = [_uniform(rng, -0.6, 0.6)]
        for _ in range(2, shape.robot_links(i) + 1):
            sign = _SIGNS[rng.integers(2)]
            arm.append(sign * _uniform(rng, 0.5, 1.3))
        starts.append(_robot_in_cell(centres[i], heading, arm, cell, rng))
    targets = centres[N:2 * N] + _uniform(rng, -0.2, 0.2, (N, 2)) * cell
    ellipses = _uniform(rng, _ELLIPSE_LOW, _ELLIPSE_HIGH, (shape.q, 5))
    ellipses[:, :2] = centres[2 * N:2 * N + shape.q] + ellipses[:, :2] * cell
    ellipses[:, 2:4] *= cell
    rods = np.empty((shape.z, 4))
    if shape.z:
        drawn = _uniform(rng, _ROD_LOW, _ROD_HIGH, (shape.z, 4))
        middle = centres[2 * N + shape.q:] + drawn[:, :2] * cell
        half = drawn[:, 2] * cell
        # math.cos as before, not np.cos: numpy's vector cos is not promised to round as libm's
        d = half[:, None] * np.array([(math.cos(a), math.sin(a)) for a in drawn[:, 3].tolist()])
        rods[:, :2], rods[:, 2:] = middle - d, middle + d
    low = np.nextafter(0.0, 1.0)
    return assemble(shape, name=name, description=description, size=size, geometry=GEOMETRY, limits=LIMITS,
                    starts=starts, targets=targets, ellipses=ellipses, rods=rods,
                    gamma=_uniform(rng, low, 1.0, (N, shape.max_links + 1, shape.q)),
                    sigma=_uniform(rng, low, 1.0, (N, shape.max_links + 1, shape.z)),
                    limit_floor=defaults.limit_floor, settings=SETTINGS.replace(detours=defaults.detours))


def _uniform(rng, low, high, size=None):
    """rng.uniform(low, high, size) from rng.random: Generator.uniform computes low + (high - low) * u
    from the same doubles, in the same order (row-major for a size), with far less argument handling."""
    return low + (high - low) * (rng.random() if size is None else rng.random(size))


def _robot_in_cell(centre, heading, arm, cell, rng):
    """(x, y, th_0..th_n) with the robot's bodies centred in its cell (end-effector placed to match)."""
    theta = [heading] + list(arm)
    links = [GEOMETRY["platform_length"]] + [GEOMETRY["link"]] * len(arm)
    centres = model.body_centres(FloatOps, 0.0, 0.0, links, theta)
    # the mean as np.mean(centres, axis=0) adds it up (body by body, then / count), in floats
    mean_x = sum(c[0] for c in centres) / len(centres)
    mean_y = sum(c[1] for c in centres) / len(centres)
    jitter_x, jitter_y = _uniform(rng, -0.05, 0.05, 2).tolist()
    return (float(centre[0]) + jitter_x * cell - mean_x, float(centre[1]) + jitter_y * cell - mean_y, *theta)
