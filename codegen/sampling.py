"""Random problems and states inside the domain of L, for any shape.

Robots and obstacles get cells of a grid sized to the robots' reach, so a
feasible configuration always exists; every draw is checked with the model
(all avoidance functions > 0) and redrawn otherwise.  Seeded: the same seed
gives the same numbers.
"""
from __future__ import annotations

import math

import numpy as np

from . import model
from .layout import parameter_layout, parameter_padding
from .mathops import FloatOps
from .shape import Shape

GEOMETRY = {"l0": 0.8, "b0": 0.5, "link": 0.5, "e1": 0.05, "e2": 0.05, "e3": 0.05}


class SamplingError(RuntimeError):
    pass


def _cell_size(shape: Shape) -> float:
    reach = GEOMETRY["l0"] + shape.max_links * GEOMETRY["link"]
    return 2.0 * reach + 1.5


def _grid(shape: Shape):
    cells = shape.N + shape.q + shape.z
    columns = max(1, math.ceil(math.sqrt(cells)))
    rows = max(1, math.ceil(cells / columns))
    return columns, rows


def random_parameters(shape: Shape, rng: np.random.Generator, fleet: bool = False) -> np.ndarray:
    """A parameter vector with the robots and obstacles in separate grid cells.

    ``fleet``: every robot gets its own lengths, clearances and speed limits
    (otherwise all robots share GEOMETRY and the same limits).  Robots with different numbers
    of links: the fields padded to the largest robot (layout.py) are drawn as for it, then
    each robot's padding is set to 0 (no draw is added: a uniform shape's p is unchanged)."""
    layout = parameter_layout(shape)
    n = shape.max_links
    p = np.zeros(layout.size)

    def put(name, value):
        f = layout[name]
        value = np.asarray(value, dtype=float)
        # the full field as given, or one robot's value for every robot
        p[f.slice()] = value.ravel() if value.size == f.size else np.broadcast_to(value, f.extents).ravel()

    cell = _cell_size(shape)
    columns, rows = _grid(shape)
    put("eta", [columns * cell, rows * cell])
    put("link_length", [GEOMETRY["l0"]] + [GEOMETRY["link"]] * n)
    put("platform_width", GEOMETRY["b0"])
    put("clearance", [GEOMETRY["e1"], GEOMETRY["e2"], GEOMETRY["e3"]])
    put("vmax", 1.0)
    put("phi_max", 0.7)
    put("wmax", [1.0] * n)
    put("limit_floor", 0.0)
    centres = cell_centres(shape)
    obstacles = centres[shape.N:]
    targets = [c + rng.uniform(-0.25, 0.25, 2) * cell for c in centres[:shape.N]]
    put("target", targets)
    ellipses = []
    for l in range(shape.q):
        o = obstacles[l] + rng.uniform(-0.1, 0.1, 2) * cell
        ellipses.append([o[0], o[1], rng.uniform(0.1, 0.25) * cell, rng.uniform(0.1, 0.25) * cell,
                         rng.uniform(-math.pi, math.pi)])
    put("ellipse", ellipses)
    rods = []
    for k in range(shape.z):
        c = obstacles[shape.q + k]
        half = rng.uniform(0.1, 0.3) * cell
        angle = rng.uniform(-math.pi, math.pi)
        d = half * np.array([math.cos(angle), math.sin(angle)])
        rods.append([c[0] - d[0], c[1] - d[1], c[0] + d[0], c[1] + d[1]])
    put("rod", rods)
    B = n + 1
    put("alpha", rng.uniform(0.01, 0.1, (shape.N, 4 * B)))
    put("gamma", rng.uniform(0.0, 1.0, (shape.N, B, shape.q)))
    put("sigma", rng.uniform(0.0, 1.0, (shape.N, B, shape.z)))
    put("phi", rng.uniform(0.01, 0.1, (shape.N, shape.N, B, B)))
    put("beta", rng.uniform(0.01, 0.1, (shape.N, n + 2)))
    put("xi", rng.uniform(0.01, 0.1, (shape.N, 2 * n - 1)))
    put("delta", rng.uniform(1.0, 2.0, (shape.N, n + 2)))
    if fleet:
        # each robot its own geometry and limits (a general point of the per-robot fields),
        # drawn last so that the draws above stay those of a uniform fleet; lengths only
        # shrink from GEOMETRY, so every robot still fits its cell
        N = shape.N
        put("link_length", rng.uniform(0.8, 1.0, (N, B)) * ([GEOMETRY["l0"]] + [GEOMETRY["link"]] * n))
        put("platform_width", rng.uniform(0.8, 1.0, N) * GEOMETRY["b0"])
        put("clearance", rng.uniform(0.8, 1.0, (N, 3)) * [GEOMETRY["e1"], GEOMETRY["e2"], GEOMETRY["e3"]])
        put("vmax", rng.uniform(0.8, 1.2, N))
        put("phi_max", rng.uniform(0.6, 0.8, N))
        put("wmax", rng.uniform(0.8, 1.2, (N, n)))
    if not shape.uniform:
        _zero_padding(shape, p)
    return p


def _zero_padding(shape: Shape, p: np.ndarray) -> None:
    """Every slot of p past robot i's own n_i links (the padding of a mixed fleet) set to 0."""
    p[list(parameter_padding(shape))] = 0.0


def cell_centres(shape: Shape) -> list:
    cell = _cell_size(shape)
    columns, _ = _grid(shape)
    total = shape.N + shape.q + shape.z
    return [np.array([(c % columns + 0.5) * cell, (c // columns + 0.5) * cell]) for c in range(total)]


def random_robot_state(shape: Shape, p: np.ndarray, i: int, rng: np.random.Generator) -> np.ndarray:
    """Robot i somewhere in its own cell, angles away from the singularities."""
    n = shape.robot_links(i)
    sc = model.ParameterView(shape, p)
    theta = [rng.uniform(-math.pi, math.pi), rng.uniform(-1.2, 1.2)]
    for _ in range(2, n + 1):
        theta.append(rng.choice([-1.0, 1.0]) * rng.uniform(0.3, math.pi - 0.3))
    robot = sc.robot(i)
    centres = model.body_centres(FloatOps, 0.0, 0.0, robot.link_length, theta)
    mean = np.mean(np.array(centres), axis=0)
    cell = cell_centres(shape)[i]
    jitter = rng.uniform(-0.1, 0.1, 2) * _cell_size(shape)
    xy = cell + jitter - mean
    vmax = robot.vmax
    w0max = vmax * math.tan(robot.phi_max) / robot.link_length[0]
    nu = [rng.uniform(-0.6, 0.6) * vmax, rng.uniform(-0.6, 0.6) * w0max]
    nu += [rng.uniform(-0.6, 0.6) * w for w in robot.wmax]
    return np.array([xy[0], xy[1], *theta, *nu])


def inside_domain(shape: Shape, x, p) -> bool:
    values = model.avoidance_values(FloatOps, shape, list(x), list(p))
    return min(values) > 0.0 if values else True


def random_state(shape: Shape, p: np.ndarray, rng: np.random.Generator, attempts: int = 200):
    for _ in range(attempts):
        x = np.concatenate([random_robot_state(shape, p, i, rng) for i in range(shape.N)])
        if inside_domain(shape, x, p):
            return x
    raise SamplingError(f"no state inside the domain of L after {attempts} draws")


def random_problem(shape: Shape, seed: int = 0, states: int = 1, fleet: bool = False):
    """(p, [x, ...]): a parameter vector and feasible states for it (``fleet``: robots of different sizes)."""
    rng = np.random.default_rng(seed)
    p = random_parameters(shape, rng, fleet)
    return p, [random_state(shape, p, rng) for _ in range(states)]
