"""Random feasible scenarios of any shape, built with the paper scenario's rules.

``mmgen scenario --random`` and the tests use them; campaigns draw many.  They get
the limit floor and detours of new scenarios (:mod:`.defaults`, chosen by
measurement); ``defaults=PAPER_L`` builds the same layout with the paper's L.
"""
from __future__ import annotations

import math

import numpy as np

from mmgen import model
from mmgen.mathops import FloatOps
from mmgen.shape import Shape

from mmgen.runtime.scenario.checks import validate
from mmgen.runtime.scenario.data import Scenario, ScenarioError
from mmgen.runtime.scenario.paper import GEOMETRY, LIMITS, SETTINGS, assemble
from mmgen.runtime.scenario.defaults import NEW_SCENARIO_DEFAULTS, ScenarioDefaults


def random_scenario(shape: Shape, seed: int = 0, attempts: int = 100,
                    defaults: ScenarioDefaults = NEW_SCENARIO_DEFAULTS) -> Scenario:
    """A random feasible scenario of any shape, built with the paper scenario's rules.

    The workspace is a grid of square cells, 2N + q + z of them, each wide
    enough for a whole robot; the cells are shuffled and hold the N starts,
    the N targets and the obstacles (one per cell, jittered).  Robots start
    at rest with random headings and bent arms; the draw is repeated until
    :func:`validate` accepts it.  Feasible means valid (inside the domain of
    L, targets reachable): convergence is likely with these weights but is
    not guaranteed for every seed.  ``defaults``: the limit floor and the
    detours setting (the layout does not depend on them).
    """
    rng = np.random.default_rng(seed)
    n = shape.n
    reach = GEOMETRY["platform_length"] + n * GEOMETRY["link"]
    cell = 2.0 * reach + 2.0
    cells = 2 * shape.N + shape.q + shape.z
    columns = max(2, math.ceil(math.sqrt(cells)))
    rows = max(1, math.ceil(cells / columns))
    size = (columns * cell, rows * cell)
    last = None
    for _ in range(attempts):
        order = rng.permutation(columns * rows)[:cells]
        centres = [np.array([(k % columns + 0.5) * cell, (k // columns + 0.5) * cell]) for k in order]
        starts = []
        for i in range(shape.N):
            heading = rng.uniform(-math.pi, math.pi)
            arm = [rng.uniform(-0.6, 0.6)] + [rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 1.3)
                                              for _ in range(2, n + 1)]
            starts.append(_robot_in_cell(centres[i], heading, arm, cell, rng))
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
        scenario = assemble(shape, name=f"random-{shape.name}-seed{seed}",
                            description=(f"Random feasible scenario of shape N={shape.N}, n={n}, "
                                         f"q={shape.q}, z={shape.z}, seed {seed}\n(mmgen scenario "
                                         "--random), weights by the paper scenario's rules."),
                            size=size, geometry=GEOMETRY, limits=LIMITS, starts=starts, targets=targets,
                            ellipses=ellipses, rods=rods,
                            gamma=rng.uniform(low, 1.0, (shape.N, shape.bodies, shape.q)),
                            sigma=rng.uniform(low, 1.0, (shape.N, shape.bodies, shape.z)),
                            limit_floor=defaults.limit_floor,
                            settings=SETTINGS.replace(detours=defaults.detours))
        last = validate(scenario)
        if not last:
            return scenario
    raise ScenarioError([f"no feasible random scenario of {shape.name} with seed {seed} after "
                         f"{attempts} draws; last problem: {last[0]}"])


def _robot_in_cell(centre, heading, arm, cell, rng):
    """(x, y, th_0..th_n) with the robot's bodies centred in its cell (end-effector placed to match)."""
    theta = [heading] + list(arm)
    links = [GEOMETRY["platform_length"]] + [GEOMETRY["link"]] * len(arm)
    centres = model.body_centres(FloatOps, 0.0, 0.0, links, theta)
    mean = np.mean(np.array(centres), axis=0)
    xy = centre + rng.uniform(-0.05, 0.05, 2) * cell - mean
    return (float(xy[0]), float(xy[1]), *theta)

