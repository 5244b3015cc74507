"""The compiled solver against tests/oracle.py, a second model written from the paper.

Every other reference in the suite (the unrolled CasADi graph, the float model,
the validator, the plots) evaluates codegen/model.py; a geometry function that
is consistently wrong passes all of them.  Here:

- closed forms computed by hand (body centres and radii with e1 != e2 != e3
  and unequal link lengths, read back from the wall values; a rotated ellipse
  with the body off-centre and off-axis; rods with an interior and both
  saturated closest points; robot pairs; speed and joint limits), checked in
  the compiled solver and in the oracle;
- at random feasible states with obstacles placed close to bodies, distinct
  random weights in every slot, limit_floor > 0 and = 0: every avoidance
  value, L, the gradient (oracle: complex step, cross-checked by central
  differences), the gradient contribution of each family on its own, the
  named terms f, g, G, the controls and xdot.

p is packed by the oracle from the documented header layout, so a layout
offset that moved in codegen/layout.py fails here too.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import oracle
from support import relative

SQ3 = math.sqrt(3.0)
RANDOM_SHAPES = [(2, 2, 2, 2), (3, 3, 2, 3), (1, 1, 1, 1), (2, 1, 1, 2)]
WEIGHT_FAMILIES = {"wall": "alpha", "ellipse": "gamma", "rod": "sigma", "robot_pair": "phi",
                   "speed": "beta", "joint": "xi"}


def solver_for(make_solver, P):
    solver = make_solver(*P.shape)
    assert solver.param_size == oracle.pack(P).size, "documented parameter layout and the solver differ in size"
    return solver


# ------------------------------------------------------------------ closed forms by hand

def hand_problem():
    """Two 3-link robots; every hand value below follows from these numbers.

    Robot 1: end-effector (5, 4), th = (pi/2, -pi/3, pi/3, pi/2), so S = (pi/2, pi/6, pi/2, pi):
      link 3 points along -x from (5.7, 4) to the tip: centre (5.35, 4);
      link 2 along +y from (5.7, 3.5): centre (5.7, 3.75);
      link 1 along (sqrt3/2, 1/2) from (5.7 - 0.15 sqrt3, 3.35): centre (5.7 - 0.075 sqrt3, 3.425);
      platform along +y, its front at (5.7 - 0.15 sqrt3, 3.35): centre (5.7 - 0.15 sqrt3, 2.9).
    Robot 2: end-effector (9, 6), th = (pi, -pi/3, pi/3, pi/2), S = (pi, 2pi/3, pi, 3pi/2):
      link 3 along -y: centre (9, 6.35); link 2 along -x from (9.5, 6.7): centre (9.25, 6.7);
      link 1 along (-1/2, sqrt3/2) from (9.65, 6.7 - 0.15 sqrt3): centre (9.575, 6.7 - 0.075 sqrt3);
      platform along -x, front (9.65, 6.7 - 0.15 sqrt3): centre (10.1, 6.7 - 0.15 sqrt3).
    l = (0.9, 0.3, 0.5, 0.7), b0 = 0.5, e = (0.05, 0.1, 0.02):
      r0 = sqrt(1.0^2 + 0.7^2)/2, r1 = 0.15, r2 = 0.25, r3 = 0.35 + 0.02.
    """
    centres = [
        [(5.7 - 0.15 * SQ3, 2.9), (5.7 - 0.075 * SQ3, 3.425), (5.7, 3.75), (5.35, 4.0)],
        [(10.1, 6.7 - 0.15 * SQ3), (9.575, 6.7 - 0.075 * SQ3), (9.25, 6.7), (9.0, 6.35)],
    ]
    r = [0.5 * math.sqrt(1.49), 0.15, 0.25, 0.37]
    ellipses, expected_ellipse = [], {}
    # ellipse 1 around robot 1's link 2, the body off-centre and off-axis: local (1.9, -0.8)
    psi, A, B, a, b = 0.7, 1.3, 0.4, 1.9, -0.8
    u, v = np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])
    o = np.array(centres[0][2]) - a * u - b * v
    ellipses.append([o[0], o[1], A, B, psi])
    expected_ellipse[(0, 2, 0)] = 0.5 * (a ** 2 / (A + r[2]) ** 2 + b ** 2 / (B + r[2]) ** 2 - 1)
    # ellipse 2: robot 2's platform exactly on the ellipse grown by r0 (EO = 0), psi = -2.2
    psi, A, B, t = -2.2, 0.6, 1.1, 0.9
    u, v = np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])
    o = np.array(centres[1][0]) - (A + r[0]) * math.cos(t) * u - (B + r[0]) * math.sin(t) * v
    ellipses.append([o[0], o[1], A, B, psi])
    expected_ellipse[(1, 0, 1)] = 0.0
    rods, expected_rod = [], {}
    # (robot, body, rod): body centre = start + s (end - start) + t * unit normal, length L
    for k, (i, m, s, t, angle, length) in enumerate([(0, 3, 0.35, 0.9, 2.1, 1.6),     # interior
                                                      (0, 0, -0.4, 0.3, -0.6, 1.2),   # before the start
                                                      (1, 1, 1.3, -0.5, 0.4, 0.9)]):  # past the end
        d = np.array([math.cos(angle), math.sin(angle)])
        normal = np.array([-d[1], d[0]])
        start = np.array(centres[i][m]) - s * length * d - t * normal
        rods.append([*start, *(start + length * d)])
        if 0 <= s <= 1:
            distance_sq = t ** 2
        elif s < 0:
            distance_sq = (s * length) ** 2 + t ** 2
        else:
            distance_sq = ((s - 1) * length) ** 2 + t ** 2
        expected_rod[(i, m, k)] = 0.5 * (distance_sq - r[m] ** 2)
    rng = np.random.default_rng(0)
    N, n, Bn = 2, 3, 4
    P = oracle.Problem(
        N=N, n=n, eta=(12.0, 9.0), l=np.array([0.9, 0.3, 0.5, 0.7]), b0=0.5, e=(0.05, 0.1, 0.02),
        vmax=2.0, phimax=0.6, wmax=np.array([1.5, 1.2, 0.9]), eps=0.3, target=np.array([[1.0, 1.0], [2.0, 7.0]]),
        ellipses=np.array(ellipses), rods=np.array(rods),
        alpha=rng.uniform(0.01, 0.2, (N, Bn, 4)), gamma=rng.uniform(0.1, 1, (N, Bn, 2)),
        sigma=rng.uniform(0.1, 1, (N, Bn, 3)), phi=rng.uniform(0.01, 0.2, (N, N, Bn, Bn)),
        beta=rng.uniform(0.5, 2, (N, n + 2)), xi=rng.uniform(0.01, 0.2, (N, 2 * n - 1)),
        delta=rng.uniform(0.5, 2, (N, n + 2)))
    speeds = [[1.1, -0.4, 0.3, -0.7, 0.5], [-1.5, 0.2, -1.0, 0.6, -0.8]]
    x = np.array([5.0, 4.0, math.pi / 2, -math.pi / 3, math.pi / 3, math.pi / 2, *speeds[0],
                  9.0, 6.0, math.pi, -math.pi / 3, math.pi / 3, math.pi / 2, *speeds[1]])
    return P, x, centres, r, expected_ellipse, expected_rod, speeds


def split_families(P, values):
    s = oracle.family_slices(P)
    return {
        "wall": values[s["wall"]].reshape(P.N, P.B, 4),
        "ellipse": values[s["ellipse"]].reshape(P.N, P.B, P.q),
        "rod": values[s["rod"]].reshape(P.N, P.B, P.z),
        "robot_pair": values[s["robot_pair"]].reshape(-1, P.B, P.B),
        "speed": values[s["speed"]].reshape(P.N, P.n + 2),
        "joint": values[s["joint"]].reshape(P.N, 2 * P.n - 1),
    }


@pytest.fixture(scope="module")
def hand(make_solver):
    P, x, centres, r, ellipse, rod, speeds = hand_problem()
    solver = solver_for(make_solver, P)
    computed = {"solver": split_families(P, solver.avoidance(x, oracle.pack(P))),
                "oracle": split_families(P, oracle.flat_avoidance(P, x))}
    return P, x, centres, r, ellipse, rod, speeds, computed


@pytest.mark.parametrize("source", ["solver", "oracle"])
def test_body_centres_and_radii_by_hand_read_from_the_walls(hand, source):
    P, x, centres, r, _, _, _, computed = hand
    W = computed[source]["wall"]
    eta1, eta2 = P.eta
    for i in range(2):
        for m in range(4):
            left, lower, right, upper = W[i, m]
            # W1 = x - r, W3 = eta1 - r - x: the centre and the radius are both recoverable
            assert (left - right + eta1) / 2 == pytest.approx(centres[i][m][0], abs=1e-13), (i, m)
            assert (lower - upper + eta2) / 2 == pytest.approx(centres[i][m][1], abs=1e-13), (i, m)
            assert (eta1 - left - right) / 2 == pytest.approx(r[m], abs=1e-13), (i, m)
            assert (eta2 - lower - upper) / 2 == pytest.approx(r[m], abs=1e-13), (i, m)
            np.testing.assert_allclose(W[i, m], [centres[i][m][0] - r[m], centres[i][m][1] - r[m],
                                                 eta1 - r[m] - centres[i][m][0], eta2 - r[m] - centres[i][m][1]],
                                       rtol=0, atol=1e-13)


@pytest.mark.parametrize("source", ["solver", "oracle"])
def test_rotated_ellipse_off_centre_and_on_the_grown_boundary(hand, source):
    _, _, _, _, expected, _, _, computed = hand
    for (i, m, l), value in expected.items():
        assert computed[source]["ellipse"][i, m, l] == pytest.approx(value, rel=1e-13, abs=1e-14), (i, m, l)


@pytest.mark.parametrize("source", ["solver", "oracle"])
def test_rod_interior_and_both_saturated_closest_points(hand, source):
    _, _, _, _, _, expected, _, computed = hand
    for (i, m, k), value in expected.items():
        assert computed[source]["rod"][i, m, k] == pytest.approx(value, rel=1e-13, abs=1e-14), (i, m, k)


@pytest.mark.parametrize("source", ["solver", "oracle"])
def test_robot_pairs_speed_and_joint_limits_by_hand(hand, source):
    P, x, centres, r, _, _, speeds, computed = hand
    MO = computed[source]["robot_pair"][0]
    for m in range(4):
        for u in range(4):
            d_sq = (centres[0][m][0] - centres[1][u][0]) ** 2 + (centres[0][m][1] - centres[1][u][1]) ** 2
            assert MO[m, u] == pytest.approx(0.5 * (d_sq - (r[m] + r[u]) ** 2), rel=1e-13), (m, u)
    w0max = 2.0 * math.tan(0.6) / 0.9                  # vmax / rho_min, rho_min = l0 / tan(phi_max)
    for i in range(2):
        limits = [2.0, w0max, 1.5, 1.2, 0.9]
        expected = [0.5 * (lim - s) * (lim + s) for lim, s in zip(limits, speeds[i])]
        np.testing.assert_allclose(computed[source]["speed"][i], expected, rtol=1e-13)
    # th_2 = pi/3, th_3 = pi/2, th_1 = -pi/3 for both robots
    joints = [math.pi / 3, 2 * math.pi / 3, math.pi / 2, math.pi / 2,
              0.5 * (math.pi / 2 + math.pi / 3) * (math.pi / 2 - math.pi / 3)]
    for i in range(2):
        np.testing.assert_allclose(computed[source]["joint"][i], joints, rtol=1e-13)


def test_hand_problem_everything_else_agrees_with_the_oracle(hand):
    P, x, _, _, _, _, _, computed = hand
    for family in oracle.FAMILIES:
        np.testing.assert_allclose(computed["solver"][family], computed["oracle"][family], rtol=1e-12,
                                   atol=1e-13, err_msg=family)


def test_joint_limits_use_the_magnitude_of_negative_angles(make_solver):
    """th_m < 0 (m >= 2): S = |th_m| and pi - |th_m|, not th_m and pi - th_m."""
    P, x, *_ = hand_problem()
    x = x.copy()
    x[4], x[5] = -1.0, -2.5                             # robot 1: th_2, th_3 negative
    solver = solver_for(make_solver, P)
    joint = split_families(P, solver.avoidance(x, oracle.pack(P)))["joint"][0]
    np.testing.assert_allclose(joint[:4], [1.0, math.pi - 1.0, 2.5, math.pi - 2.5], rtol=1e-14)


# ------------------------------------------------------------------ random feasible states

def random_cases():
    cases = []
    for shape in RANDOM_SHAPES:
        for seed, eps in ((1, None), (2, 0.0)):
            cases.append(pytest.param(shape, seed, eps, id=f"{shape}-seed{seed}-eps{'0' if eps == 0 else '>0'}"))
    return cases


@pytest.fixture(scope="module")
def evaluated(make_solver):
    cache = {}

    def get(shape, seed, eps):
        key = (shape, seed, eps)
        if key not in cache:
            P, x = oracle.random_problem(shape, seed=seed, eps=eps)
            solver = solver_for(make_solver, P)
            out = solver.evaluate(x, oracle.pack(P))
            cache[key] = (P, x, solver, out, oracle.gradient(P, x))
        return cache[key]

    return get


@pytest.mark.parametrize("shape,seed,eps", random_cases())
def test_avoidance_lyapunov_and_gradient_match_the_oracle(evaluated, shape, seed, eps):
    P, x, _, out, grad = evaluated(shape, seed, eps)
    assert bool(np.all(np.asarray(P.eps) > 0)) == (eps is None)
    assert out["outside"] == 0
    np.testing.assert_allclose(out["avoidance"], oracle.flat_avoidance(P, x), rtol=1e-12, atol=1e-13)
    assert out["lyapunov"][0] == pytest.approx(oracle.lyapunov(P, x), rel=1e-12)
    assert relative(out["gradient"], grad) < 1e-11


@pytest.mark.parametrize("shape,seed,eps", random_cases()[:4])
def test_complex_step_gradient_agrees_with_central_differences(evaluated, shape, seed, eps):
    """The oracle's own gradient checked: an O(h^2) + O(eps L / h) difference quotient."""
    P, x, _, _, grad = evaluated(shape, seed, eps)
    assert relative(oracle.central_gradient(P, x), grad) < 1e-7


@pytest.mark.parametrize("shape,seed,eps", [random_cases()[i] for i in (0, 2, 3)])
def test_gradient_of_each_family_alone_matches(evaluated, shape, seed, eps):
    """Each family's share of grad L (its weights on, the others off), so small terms are not masked."""
    P, x, solver, _, _ = evaluated(shape, seed, eps)
    off = P.with_(**{w: np.zeros_like(getattr(P, w)) for w in WEIGHT_FAMILIES.values()})
    base_solver = solver.gradient(x, oracle.pack(off))
    base_oracle = oracle.gradient(off, x)
    for family, weight in WEIGHT_FAMILIES.items():
        if getattr(P, weight).size == 0:
            continue
        alone = off.with_(**{weight: getattr(P, weight)})
        share_oracle = oracle.gradient(alone, x) - base_oracle
        share_solver = solver.gradient(x, oracle.pack(alone)) - base_solver
        assert np.linalg.norm(share_oracle) > 0, family
        assert relative(share_solver, share_oracle) < 1e-9, family


@pytest.mark.parametrize("shape,seed,eps", random_cases())
def test_controls_and_xdot_match_theorem_1_from_the_oracle(evaluated, shape, seed, eps):
    P, x, _, out, grad = evaluated(shape, seed, eps)
    u, xdot = oracle.controls_and_xdot(P, x, grad)
    assert relative(out["controls"], u) < 1e-11
    assert relative(out["xdot"], xdot) < 1e-11
    # Theorem 2's identity from the oracle's side: grad L . xdot = -sum delta nu^2
    nu = np.concatenate([x[i * P.robot_size + P.n + 3:(i + 1) * P.robot_size] for i in range(P.N)])
    assert grad @ xdot == pytest.approx(-np.sum(P.delta.ravel() * nu ** 2), rel=1e-8)


def oracle_terms(P, x, grad):
    """The named terms per robot in the header's order (f_1, f_2, f_body, g_theta, g_v, g_omega, G_1, G_omega)."""
    _, centres = oracle.avoidance(P, x)
    flat_centres = [c for robot in centres for body in robot for c in body]
    s, n, B = P.robot_size, P.n, P.B

    def L_of(state, cs):
        nested = [[(cs[2 * (i * B + m)], cs[2 * (i * B + m) + 1]) for m in range(B)] for i in range(P.N)]
        return oracle.lyapunov(P, state, centres=nested)

    d_centres = oracle.complex_step(lambda cs: L_of([complex(v) for v in x], cs), [complex(c) for c in flat_centres])
    d_state = oracle.complex_step(lambda st: L_of(st, [complex(c) for c in flat_centres]), list(map(float, x)))
    g = oracle.g_terms(P, x)
    rows = []
    for i in range(P.N):
        _, _, theta, _, _ = oracle.robot_state(P, x, i)
        G = oracle.velocity_map(P.robot(i), theta).T @ grad[i * s:i * s + n + 3]
        rows.append(np.concatenate([d_state[i * s:i * s + 2], d_centres[2 * i * B:2 * (i + 1) * B],
                                    d_state[i * s + 2:i * s + n + 3], g[i], G]))
    return np.concatenate(rows)


@pytest.mark.parametrize("shape,seed,eps", [random_cases()[i] for i in (0, 3, 6)])
def test_named_terms_match_the_oracle(evaluated, shape, seed, eps):
    """f_1, f_2 (centres held fixed), f_body = dL/d(x_im, y_im), g_theta (direct), g = dL/de, G = J^T grad_q L."""
    P, x, _, out, grad = evaluated(shape, seed, eps)
    expected = oracle_terms(P, x, grad)
    assert out["terms"].shape == expected.shape
    per_robot = expected.size // P.N
    for i in range(P.N):
        row, want = out["terms"][i * per_robot:(i + 1) * per_robot], expected[i * per_robot:(i + 1) * per_robot]
        np.testing.assert_allclose(row, want, rtol=1e-10, atol=1e-12 * np.abs(want).max(), err_msg=f"robot {i}")
