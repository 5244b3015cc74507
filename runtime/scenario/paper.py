"""The paper's Section V scenario, reconstructed, and the rules that build it.

Section V of the paper runs four 3-link mobile manipulators (N = 4, n = 3)
among q = 7 ellipses with random positions and sizes and z = 7 rods with
random end points, with gamma_iml and sigma_imk drawn at random in (0, 1).
Its Tables II and III (initial and final states, every other value) are lost,
so everything else here is a reconstruction, chosen so that the run converges
(every end-effector settles in its target, speeds and controls go to zero,
no body ever touches an obstacle, a wall, another robot or a limit):

- the robots start in the four corners of a 24 x 24 workspace, facing the
  centre, and each goes to the opposite corner: their paths cross in the
  middle, among the obstacles;
- the obstacles are drawn (seed ``PAPER_SEED``) uniformly in the workspace,
  their edges kept 3 units from every start and target and 2 units from
  each other, so that a robot fits between any two of them;
- the weights follow two rules that come from the structure of L.

Why those two rules.  Robot i's part of L is, up to the kinetic terms,
F_i (1 + R_i) with F_i = |x_i - p_i|^2 / 2 and R_i the sum of all its
barrier terms: every repulsion is multiplied by F_i, which is about 300 at
the start (d = 25.5).  Relative to the attraction (1 + R_i) grad F_i an
obstacle at distance D pushes like F_i grad R_i ~ (d / 2) gamma / D^3: with
gamma in (0, 1) and d = 25 that stalls the robots far from their targets.

1. Heavy speed-barrier weights: beta_ir = BARRIER_LEVEL * limit_r^2, so each
   speed barrier beta_ir / U_ir is 2 * BARRIER_LEVEL = 5 at rest.  These are
   the only terms of R_i without a gradient in space; their sum
   C = 5 (n + 2) = 25 multiplies the attraction (1 + C + ...) grad F_i and
   so divides the relative strength of every obstacle by about 26, without
   touching gamma and sigma.
2. Overdamping: the controls drive v_i towards -G_i1 / delta_i1, and
   G_i1 ~ (1 + C) d_i.  With delta_ih = (1 + C) d_i(0) / vmax the robots
   would reach at most about vmax at the start and move slower as they come
   closer: they never lean on their speed barriers, which is what makes the
   paper's exact L (limit_floor = 0) integrate cleanly to the end.  With an
   underdamped delta (1 to 2) the robots press against their speed limits
   and, as F_i -> 0 at the target, the steps run across them (measured with
   delta = 1.5: a step-size collapse at a speed limit of the first robot to
   arrive, 0.016 from its target at t = 17.2).

limit_floor stays 0: eps = 1 arrives too, but at t = 190 instead of 45,
because eps xi / S_ip keeps pushing the arms at the target and the robots
creep (with xi -> 0 the eps = 1 run arrives at t = 46 again).
"""
from __future__ import annotations

import math

import numpy as np

from mmgen.layout import parameter_layout, parameter_padding
from mmgen.shape import Shape

from mmgen.runtime.scenario.checks import validate
from mmgen.runtime.scenario.data import RunSettings, Scenario, ScenarioError
from mmgen.runtime.scenario.defaults import NEW_SCENARIO_DEFAULTS

PAPER_SHAPE = Shape(4, 3, 7, 7)
# Of the obstacle seeds 0..59, 50 give runs that arrive (the others leave a robot in a
# local minimum); seed 4 was picked among those for its close passes (ellipses, rods
# and robots within 0.07..0.15 of contact in avoidance value) and its short run.
PAPER_SEED = 4

WORKSPACE = (24.0, 24.0)
CORNER = 3.0                       # end-effector distance from both walls at the start and target
GEOMETRY = {"platform_length": 1.0, "platform_width": 0.6, "link": 0.5, "clearance": (0.1, 0.1, 0.1)}
LIMITS = {"vmax": 5.0, "phi_max": 0.7, "wmax": 5.0}
START_ARM = (0.3, 0.9, 0.9)        # th_1..th_3 at the start (rad): a bent arm, away from every limit

ALPHA = 0.05                       # walls
PHI = 0.1                          # other robots
XI = 0.05                          # joint limits
BARRIER_LEVEL = 2.5                # beta_ir = BARRIER_LEVEL * limit_r^2 (rule 1)

OBSTACLES = {"ellipse_axes": (0.4, 1.4), "rod_half_length": (0.5, 1.5), "margin": 3.0,
             "keep_out": 3.0, "gap": 2.0}

SETTINGS = RunSettings(end_time=200.0, rtol=1e-6, atol=1e-9, output_interval=0.1, arrival_speed=1e-3,
                       min_step=1e-10, max_steps=1_000_000)
TARGET_RADIUS = 0.2


# ------------------------------------------------------------ the weight rules

def speed_limits(vmax: float, phi_max: float, platform_length: float, wmax) -> list[float]:
    """(vmax, vmax tan(phi_max) / l_0, wmax_1..wmax_n): the bounds of U_i1..U_i,n+2."""
    return [vmax, vmax * math.tan(phi_max) / platform_length] + list(wmax)


def speed_barrier_weights(limits, level: float = BARRIER_LEVEL) -> list[float]:
    """beta_ir = level * limit_r^2: each barrier beta / U is 2 level at rest (rule 1)."""
    return [level * lim ** 2 for lim in limits]


def overdamped_delta(distance: float, vmax: float, n: int, level: float = BARRIER_LEVEL) -> float:
    """delta = (1 + C) d(0) / vmax with C = 2 level (n + 2) (rule 2)."""
    return (1.0 + 2.0 * level * (n + 2)) * distance / vmax


# ------------------------------------------------------------ obstacles

def place_obstacles(rng: np.random.Generator, size, q: int, z: int, keep_out_points, *,
                    ellipse_axes, rod_half_length, margin, keep_out, gap, attempts: int = 200_000):
    """q ellipses and z rods, uniformly placed, apart from the given points and each other.

    Returns (ellipses [(o1, o2, A, B, psi)], rods [(a1, b1, a2, b2)]).
    """
    keep = [np.asarray(k, float) for k in keep_out_points]
    low, high = np.array([margin, margin]), np.array(size, float) - margin
    placed, ellipses, rods = [], [], []

    def fits(centre, extent):
        return (all(np.linalg.norm(centre - k) > extent + keep_out for k in keep)
                and all(np.linalg.norm(centre - c) > extent + e + gap for c, e in placed))

    for _ in range(attempts):
        if len(ellipses) == q and len(rods) == z:
            return ellipses, rods
        centre = rng.uniform(low, high)
        if len(ellipses) < q:
            A, B = rng.uniform(*ellipse_axes, 2)
            psi = rng.uniform(-math.pi, math.pi)
            if fits(centre, max(A, B)):
                ellipses.append((centre[0], centre[1], A, B, psi))
                placed.append((centre, max(A, B)))
        else:
            half = rng.uniform(*rod_half_length)
            angle = rng.uniform(-math.pi, math.pi)
            if fits(centre, half):
                d = half * np.array([math.cos(angle), math.sin(angle)])
                rods.append((centre[0] - d[0], centre[1] - d[1], centre[0] + d[0], centre[1] + d[1]))
                placed.append((centre, half))
    raise ScenarioError([f"could not place {q} ellipses and {z} rods in a {size[0]:g} x {size[1]:g} "
                         f"workspace with the required gaps after {attempts} draws"])


# ------------------------------------------------------------ assembling p

def assemble(shape: Shape, *, name: str, description: str, size, geometry: dict, limits: dict,
             starts, targets, ellipses, rods, gamma, sigma, alpha=ALPHA, phi=PHI, xi=XI,
             level: float = BARRIER_LEVEL, delta=None, limit_floor: float = 0.0,
             target_radius: float = TARGET_RADIUS, settings: RunSettings = SETTINGS) -> Scenario:
    """A Scenario from the design values; ``starts`` are (x, y, th_0, th_1..th_n) per robot.

    ``delta`` defaults to :func:`overdamped_delta` of each robot's initial distance.  Robots with
    different numbers of links each get the design values with their own n_i (one link length
    and one wmax for every link), their own beta and delta; p's padding (codegen/layout.py) is 0.
    """
    N, counts, B = shape.N, shape.link_counts, shape.max_links + 1
    layout = parameter_layout(shape)
    p = np.zeros(layout.size)

    def put(field, value):      # numpy's broadcasting into the field's block, seen in its extents
        layout[field].view(p)[...] = value

    def padded(values, size):
        return list(values) + [0.0] * (size - len(values))

    def per_link(value, n):
        return [value] * n if np.ndim(value) == 0 else list(value)

    if not shape.uniform and (np.ndim(geometry["link"]) or np.ndim(limits["wmax"])):
        raise ValueError("a mixed fleet's design values give one link length and one wmax for every link")
    links = [per_link(geometry["link"], n) for n in counts]
    wmax = [per_link(limits["wmax"], n) for n in counts]
    put("eta", size)
    put("link_length", [padded([geometry["platform_length"]] + arm, B) for arm in links])
    put("platform_width", geometry["platform_width"])
    put("clearance", geometry["clearance"])
    put("vmax", limits["vmax"])
    put("phi_max", limits["phi_max"])
    put("wmax", [padded(w, B - 1) for w in wmax])
    put("limit_floor", limit_floor)
    put("target", np.asarray(targets, float).reshape(N, 2))
    put("ellipse", np.asarray(ellipses, float).reshape(shape.q, 5))
    put("rod", np.asarray(rods, float).reshape(shape.z, 4))
    put("alpha", alpha)
    put("gamma", gamma)
    put("sigma", sigma)
    put("phi", phi)
    put("beta", [padded(speed_barrier_weights(speed_limits(limits["vmax"], limits["phi_max"],
                                                           geometry["platform_length"], w), level), B + 1)
                 for w in wmax])
    put("xi", xi)
    if delta is None:
        distance = [math.dist(s[:2], t) for s, t in zip(starts, targets)]
        delta = [[overdamped_delta(d, limits["vmax"], n, level)] * (n + 2) for d, n in zip(distance, counts)]
    put("delta", delta if shape.uniform else [padded(row, B + 1) for row in delta])
    p[list(parameter_padding(shape))] = 0.0        # none when uniform
    x0 = []
    for start, n in zip(starts, counts):
        x0 += list(start) + [0.0] * (n + 2)
    return Scenario(name=name, description=description, shape=shape, parameters=p,
                    initial_state=np.array(x0, float), target_radius=np.full(N, float(target_radius)),
                    settings=settings)


# ------------------------------------------------------------ the paper's scenario

PAPER_DESCRIPTION = f"""\
Reconstruction of Section V of Singh, Sharma, Vanualailai and Prasad,
'Autonomous Control of Multiple Mobile Manipulators': four 3-link mobile
manipulators among 7 ellipses and 7 rods with seeded random positions and
sizes, gamma and sigma drawn uniformly in (0, 1). The paper's Tables II and
III are lost; every other value is chosen here (see mmgen.runtime.scenario.paper and
the README): the robots cross the workspace corner to corner, heavy
speed-barrier weights beta and overdamping delta keep the F-weighted
obstacle terms from stalling them, and L is the paper's exact form
(limit_floor = 0) with the paper's closed loop (no detours), unlike the
defaults of new scenarios (limit_floor {NEW_SCENARIO_DEFAULTS.limit_floor:g}, \
detours {NEW_SCENARIO_DEFAULTS.detours}: docs/analysis.md)."""


def paper_corners(size=WORKSPACE, corner: float = CORNER):
    """Starts (x, y, heading) in the four corners facing the centre, and the opposite corners."""
    W, H = size
    starts = [(corner, corner, math.pi / 4), (W - corner, corner, 3 * math.pi / 4),
              (W - corner, H - corner, -3 * math.pi / 4), (corner, H - corner, -math.pi / 4)]
    targets = [(W - corner, H - corner), (corner, H - corner), (corner, corner), (W - corner, corner)]
    return starts, targets


def paper_scenario(seed: int = PAPER_SEED) -> Scenario:
    """The built-in default scenario: N = 4, n = 3, q = 7, z = 7 (see the module docstring)."""
    shape = PAPER_SHAPE
    rng = np.random.default_rng(seed)
    starts, targets = paper_corners()
    ellipses, rods = place_obstacles(rng, WORKSPACE, shape.q, shape.z,
                                     [s[:2] for s in starts] + list(targets), **OBSTACLES)
    # drawn in the open interval (0, 1): the weights must be > 0
    low = np.nextafter(0.0, 1.0)
    gamma = rng.uniform(low, 1.0, (shape.N, shape.bodies, shape.q))
    sigma = rng.uniform(low, 1.0, (shape.N, shape.bodies, shape.z))
    scenario = assemble(shape, name="paper" if seed == PAPER_SEED else f"paper-seed{seed}",
                        description=PAPER_DESCRIPTION, size=WORKSPACE, geometry=GEOMETRY, limits=LIMITS,
                        starts=[(x, y, h, *START_ARM) for x, y, h in starts], targets=targets,
                        ellipses=ellipses, rods=rods, gamma=gamma, sigma=sigma)
    problems = validate(scenario)
    if problems:                    # a bug in the constants above, not a user error
        raise ScenarioError(problems, "paper scenario")
    return scenario
