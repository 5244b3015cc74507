"""Per-robot geometry and limits (issue 21, item 1): each robot reads its own slots of p.

The oracle (tests/oracle.py) packs every robot's own l, b0, e, vmax, phi_max,
wmax and eps; these tests check the compiled solver against it where a robot
reading another robot's (or robot 1's) geometry would show:

- closed forms by hand for two robots of different sizes and speeds (radii read
  back from the walls, the pair value with r_1m + r_2u, each robot's speed limits);
- a robot's geometry moves only the values that involve it (walls, obstacles,
  limits of that robot and its pairs), bit for bit;
- two robots with no coupling weight (phi = 0) give each exactly its own
  single-robot problem's xdot, L and gradient;
- the gradient against central differences of the solver's own L at a fleet
  whose robots all differ.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import oracle
from support import central_differences, relative

from test_oracle import split_families


def two_sizes():
    """Two 1-link robots, straight along +x (th = 0): a large one and a small one.

    Robot 1: end-effector (4, 5), l = (1.2, 0.8), b0 = 0.7, e = (0.1, 0.2, 0.05):
      link 1 centre (3.6, 5), platform centre (2.6, 5);
      r0 = sqrt((1.2 + 0.2)^2 + (0.7 + 0.4)^2) / 2, r1 = 0.4 + 0.05.
    Robot 2: end-effector (9, 3), l = (0.6, 0.3), b0 = 0.4, e = (0.02, 0.04, 0.01):
      link 1 centre (8.85, 3), platform centre (8.4, 3);
      r0 = sqrt((0.6 + 0.04)^2 + (0.4 + 0.08)^2) / 2, r1 = 0.15 + 0.01.
    """
    N, n, B = 2, 1, 2
    rng = np.random.default_rng(3)
    P = oracle.Problem(
        N=N, n=n, eta=(12.0, 9.0), l=np.array([[1.2, 0.8], [0.6, 0.3]]), b0=np.array([0.7, 0.4]),
        e=np.array([[0.1, 0.2, 0.05], [0.02, 0.04, 0.01]]), vmax=np.array([2.0, 0.5]),
        phimax=np.array([0.6, 0.3]), wmax=np.array([[1.5], [0.7]]), eps=np.array([0.3, 0.05]),
        target=np.array([[1.0, 1.0], [2.0, 7.0]]), ellipses=np.zeros((0, 5)), rods=np.zeros((0, 4)),
        alpha=rng.uniform(0.01, 0.2, (N, B, 4)), gamma=np.zeros((N, B, 0)), sigma=np.zeros((N, B, 0)),
        phi=rng.uniform(0.01, 0.2, (N, N, B, B)), beta=rng.uniform(0.5, 2, (N, n + 2)),
        xi=rng.uniform(0.01, 0.2, (N, 2 * n - 1)), delta=rng.uniform(0.5, 2, (N, n + 2)))
    speeds = [[1.1, -0.4, 0.3], [-0.2, 0.1, -0.5]]
    x = np.array([4.0, 5.0, 0.0, 0.0, *speeds[0], 9.0, 3.0, 0.0, 0.0, *speeds[1]])
    centres = [[(2.6, 5.0), (3.6, 5.0)], [(8.4, 3.0), (8.85, 3.0)]]
    r = [[math.sqrt(1.4 ** 2 + 1.1 ** 2) / 2, 0.45], [math.sqrt(0.64 ** 2 + 0.48 ** 2) / 2, 0.16]]
    return P, x, centres, r, speeds


@pytest.fixture(scope="module")
def sizes(make_solver):
    P, x, centres, r, speeds = two_sizes()
    solver = make_solver(*P.shape)
    return P, x, centres, r, speeds, solver, split_families(P, solver.avoidance(x, oracle.pack(P)))


def test_each_robot_has_its_own_radii_read_back_from_the_walls(sizes):
    P, x, centres, r, _, _, values = sizes
    eta1, eta2 = P.eta
    for i in range(2):
        for m in range(2):
            left, lower, right, upper = values["wall"][i, m]
            assert (left - right + eta1) / 2 == pytest.approx(centres[i][m][0], abs=1e-13), (i, m)
            assert (eta1 - left - right) / 2 == pytest.approx(r[i][m], abs=1e-13), (i, m)
            assert (eta2 - lower - upper) / 2 == pytest.approx(r[i][m], abs=1e-13), (i, m)


def test_the_pair_value_adds_the_two_robots_own_radii(sizes):
    _, _, centres, r, _, _, values = sizes
    MO = values["robot_pair"][0]
    for m in range(2):
        for u in range(2):
            d_sq = (centres[0][m][0] - centres[1][u][0]) ** 2 + (centres[0][m][1] - centres[1][u][1]) ** 2
            assert MO[m, u] == pytest.approx(0.5 * (d_sq - (r[0][m] + r[1][u]) ** 2), rel=1e-13), (m, u)


def test_each_robot_has_its_own_speed_limits(sizes):
    _, _, _, _, speeds, _, values = sizes
    limits = [[2.0, 2.0 * math.tan(0.6) / 1.2, 1.5], [0.5, 0.5 * math.tan(0.3) / 0.6, 0.7]]
    for i in range(2):
        expected = [0.5 * (lim - s) * (lim + s) for lim, s in zip(limits[i], speeds[i])]
        np.testing.assert_allclose(values["speed"][i], expected, rtol=1e-13)


def test_two_sizes_agree_with_the_oracle_everywhere(sizes):
    P, x, _, _, _, solver, _ = sizes
    out = solver.evaluate(x, oracle.pack(P))
    np.testing.assert_allclose(out["avoidance"], oracle.flat_avoidance(P, x), rtol=1e-12, atol=1e-13)
    assert out["lyapunov"][0] == pytest.approx(oracle.lyapunov(P, x), rel=1e-12)
    grad = oracle.gradient(P, x)
    assert relative(out["gradient"], grad) < 1e-11
    u, xdot = oracle.controls_and_xdot(P, x, grad)
    assert relative(out["controls"], u) < 1e-11
    assert relative(out["xdot"], xdot) < 1e-11


PER_ROBOT = {"l": "link_length", "b0": "platform_width", "e": "clearance", "vmax": "vmax",
             "phimax": "phi_max", "wmax": "wmax", "eps": "limit_floor"}


@pytest.mark.parametrize("key", list(PER_ROBOT))
def test_a_robots_geometry_moves_only_the_values_that_involve_it(make_solver, key):
    """Robot 2 of three gets another value of one field: robots 1 and 3 keep every own
    value bit for bit (walls, ellipses, rods, speed and joint limits, the pair 1-3)."""
    P, x = oracle.random_problem((3, 2, 1, 1), seed=4)
    solver = make_solver(*P.shape)
    changed = np.array(getattr(P, key), dtype=float, copy=True)
    changed[1] = changed[1] * 0.9
    Q = P.with_(**{key: changed})
    a = split_families(P, solver.avoidance(x, oracle.pack(P)))
    b = split_families(Q, solver.avoidance(x, oracle.pack(Q)))
    for family in ("wall", "ellipse", "rod", "speed", "joint"):
        for i in (0, 2):
            assert np.array_equal(a[family][i], b[family][i]), (family, i)
    assert np.array_equal(a["robot_pair"][1], b["robot_pair"][1])       # pairs (1,2), (1,3), (2,3)
    moved = {"l": ("wall", "robot_pair"), "b0": ("wall",), "e": ("wall",), "vmax": ("speed",),
             "phimax": ("speed",), "wmax": ("speed",)}.get(key, ())
    for family in moved:
        rows = (0, 2) if family == "robot_pair" else (1,)
        assert any(not np.array_equal(a[family][k], b[family][k]) for k in rows), (key, family)
    if key == "eps":        # the floor only weights robot 2's limit barriers: L changes
        assert solver.lyapunov(x, oracle.pack(P)) != solver.lyapunov(x, oracle.pack(Q))
    np.testing.assert_allclose(solver.avoidance(x, oracle.pack(Q)), oracle.flat_avoidance(Q, x),
                               rtol=1e-12, atol=1e-13)


def single_robot(P, i):
    """Robot i of P alone: its own geometry, limits, target and weights."""
    return P.with_(N=1, **{key: np.asarray(getattr(P, key))[i:i + 1] for key in PER_ROBOT},
                   target=P.target[i:i + 1], alpha=P.alpha[i:i + 1], gamma=P.gamma[i:i + 1],
                   sigma=P.sigma[i:i + 1], phi=np.zeros((1, 1, P.B, P.B)), beta=P.beta[i:i + 1],
                   xi=P.xi[i:i + 1], delta=P.delta[i:i + 1])


def test_two_uncoupled_robots_are_each_their_own_single_robot_problem(make_solver):
    """phi = 0: L is the sum of two single-robot L's, so robot i's share of xdot, the
    gradient and the controls is the single-robot solver's, to round-off."""
    P, x = oracle.random_problem((2, 2, 1, 1), seed=6)
    P = P.with_(phi=np.zeros_like(P.phi))
    pair_solver, one_solver = make_solver(2, 2, 1, 1), make_solver(1, 2, 1, 1)
    both = pair_solver.evaluate(x, oracle.pack(P))
    rs = P.robot_size
    total = 0.0
    for i in range(2):
        alone = single_robot(P, i)
        own = one_solver.evaluate(x[i * rs:(i + 1) * rs], oracle.pack(alone))
        for name in ("xdot", "gradient"):
            np.testing.assert_allclose(both[name][i * rs:(i + 1) * rs], own[name], rtol=1e-13, atol=1e-15,
                                       err_msg=f"{name} of robot {i}")
        np.testing.assert_allclose(both["controls"][i * (P.n + 2):(i + 1) * (P.n + 2)], own["controls"],
                                   rtol=1e-13, atol=1e-15)
        total += own["lyapunov"][0]
    assert both["lyapunov"][0] == pytest.approx(total, rel=1e-14)


def test_gradient_of_a_fleet_of_different_robots_against_central_differences(make_solver):
    P, x = oracle.random_problem((3, 2, 2, 1), seed=8)
    assert len({tuple(np.asarray(P.l)[i]) for i in range(3)}) == 3
    solver = make_solver(*P.shape)
    p = oracle.pack(P)
    grad = solver.gradient(x, p)
    central = central_differences(lambda z: solver.lyapunov(z, p), x)
    assert relative(central, grad) < 1e-7


# ------------------------------------------------------------------ link counts per robot

def test_a_link_count_per_robot_that_is_the_same_is_the_uniform_shape():
    from mmgen.shape import Shape

    assert Shape(4, (3, 3, 3, 3), 7, 7) == Shape(4, 3, 7, 7)
    assert Shape(4, [3, 3, 3, 3]).links == 3


@pytest.mark.parametrize("links, message", [
    ((3, 3), "links (n): expected one count for every robot or 4 (one per robot), got 2"),
    ((3, 0, 3, 3), "links (n) of robot 2 must be an integer >= 1, got 0"),
])
def test_bad_link_counts_per_robot_are_refused_in_one_line(links, message):
    from mmgen.shape import Shape, ShapeError

    with pytest.raises(ShapeError) as info:
        Shape(4, links)
    assert str(info.value) == message


def test_the_command_generates_the_uniform_shape_from_a_list_of_equal_link_counts(tmp_path):
    """--links 3,3,3,3: the checked-in generated/ solver, byte for byte (mixed counts:
    tests/codegen/test_mixed_links.py)."""
    from support import REPO, run_mmgen

    proc = run_mmgen("--links", "3,3,3,3", "--robots", "4", "--no-compile", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    name = "mm_N4_n3_q7_z7"
    for path in sorted((REPO / "generated" / name).iterdir()):
        if path.suffix in (".c", ".h", ".py", ".json"):
            assert (tmp_path / "generated" / name / path.name).read_bytes() == path.read_bytes(), path.name
