"""The printed terms (codegen/printed.py) against the paper's displays typed here a second time.

mmgen verify compares each printed term with the derivative of L; where a printed term already
differs (f_i(2m+3) is partly rebuilt, G_i(m+2) lacks chain-rule parts), a further slip in its
transcription leaves every verdict as it was.  So each printed formula is checked here as printed:
the displays of Section IV.B, Theorem 1 and the proof of Theorem 2, written out below from the
paper's text (../shared/paper/, read as NOTES.md and printed.py's comments say) and evaluated at
random numbers in every slot of a view; and the views themselves (what the printed terms read: F_i,
the body centres and radii, W, EO, RO and the rod's closest point, MO with both robots' weights, U,
S) against tests/oracle.py.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import oracle
from mmgen import printed
from mmgen.shape import Shape
from mmgen.mathops import FloatOps

RTOL = 1e-12


def close(a, b):
    return math.isclose(a, b, rel_tol=RTOL, abs_tol=1e-14)


# ------------------------------------------------------------ random views

def random_view(rng, n=3, q=2, z=2, partners=2):
    """A RobotView with distinct random numbers in every slot (no geometry: the displays are formulas)."""
    def u(low=0.2, high=1.5):
        return float(rng.uniform(low, high))

    def s():
        return float(rng.choice([-1, 1]) * rng.uniform(0.2, 1.5))

    bodies = []
    for _m in range(n + 1):
        ellipses = []
        for _l in range(q):
            psi = u(-3, 3)
            ellipses.append(printed.EllipseView(u(), u(), s(), s(), u(), u(), math.cos(psi), math.sin(psi)))
        rods = [printed.RodView(u(), u(), s(), s(), s(), s(), s(), s(), s(), s()) for _k in range(z)]
        others = [printed.PartnerView(u(), s(), s(), u(), u(), u()) for _j in range(partners)]
        bodies.append(printed.BodyView(s(), s(), u(), [u() for _ in range(4)], [u() for _ in range(4)],
                                       ellipses, rods, others))
    return printed.RobotView(
        x=s(), y=s(), theta=[s() for _ in range(n + 1)], v=s(), omega=[s() for _ in range(n + 1)],
        target=[s(), s()], F=u(), link_length=[u() for _ in range(n + 1)], bodies=bodies,
        beta=[u() for _ in range(n + 2)], U=[u() for _ in range(n + 2)], xi=[u() for _ in range(2 * n - 1)],
        S=[u() for _ in range(2 * n - 1)], delta=[u() for _ in range(n + 2)])


# ------------------------------------------------------------ the displays, typed from the paper

def paper_bracket(view):
    """1 + sum_s alpha_is/W_is + sum_m (sum_l gamma/EO + sum_k sigma/RO + sum_j sum_u phi/MO)
    + sum_p xi_ip/S_ip + sum_r beta_ir/U_ir  (displays 1 and 2)."""
    total = 1.0
    for body in view.bodies:
        total += sum(a / w for a, w in zip(body.alpha, body.W))
        total += sum(e.gamma / e.EO for e in body.ellipses)
        total += sum(r.sigma / r.RO for r in body.rods)
        total += sum(o.phi_muij / o.MO for o in body.partners)
    total += sum(x / s for x, s in zip(view.xi, view.S))
    total += sum(b / u for b, u in zip(view.beta, view.U))
    return total


def paper_f_x(F, body):
    """Display 5, f_i,2m+3 (its tail rebuilt by mirroring display 6, as printed.RECONSTRUCTED says)."""
    x, y, r = body.x, body.y, body.radius
    brace = body.alpha[0] / body.W[0] ** 2 - body.alpha[2] / body.W[2] ** 2
    for e in body.ellipses:
        brace += e.gamma / e.EO ** 2 * (((x - e.o1) * e.cos_psi + (y - e.o2) * e.sin_psi) / (e.A + r) ** 2) \
            * e.cos_psi
        brace -= e.gamma / e.EO ** 2 * (((y - e.o2) * e.cos_psi - (x - e.o1) * e.sin_psi) / (e.B + r) ** 2) \
            * e.sin_psi
    total = -F * brace
    for k in body.rods:
        total -= F * k.sigma / k.RO ** 2 * ((x - k.c) * (1 - (k.a2 - k.a1) * k.q1))
        total += F * k.sigma / k.RO ** 2 * ((y - k.d) * (1 - (k.b2 - k.b1) * k.q1))
    for o in body.partners:
        total += o.F_j * o.phi_umji / o.MO ** 2 * (o.x - x) - F * o.phi_muij / o.MO ** 2 * (x - o.x)
    return total


def paper_f_y(F, body):
    """Display 6, f_i,2m+4, as printed."""
    x, y, r = body.x, body.y, body.radius
    brace = body.alpha[1] / body.W[1] ** 2 - body.alpha[3] / body.W[3] ** 2
    for e in body.ellipses:
        brace += e.gamma / e.EO ** 2 * (((x - e.o1) * e.cos_psi + (y - e.o2) * e.sin_psi) / (e.A + r) ** 2) \
            * e.sin_psi
        brace -= e.gamma / e.EO ** 2 * (((y - e.o2) * e.cos_psi - (x - e.o1) * e.sin_psi) / (e.B + r) ** 2) \
            * e.cos_psi
    total = -F * brace
    for k in body.rods:
        total -= F * k.sigma / k.RO ** 2 * ((y - k.d) * (1 - (k.b2 - k.b1) * k.q2))
        total += F * k.sigma / k.RO ** 2 * ((x - k.c) * (1 - (k.a2 - k.a1) * k.q2))
    for o in body.partners:
        total += o.F_j * o.phi_umji / o.MO ** 2 * (o.y - y) - F * o.phi_muij / o.MO ** 2 * (y - o.y)
    return total


def paper_terms(view):
    """Every printed term of one robot: displays 1-9 and Theorem 1's controls, 1-based names in comments."""
    n = len(view.theta) - 1
    F = view.F
    f1 = paper_bracket(view) * (view.x - view.target[0])
    f2 = paper_bracket(view) * (view.y - view.target[1])
    f_x = [paper_f_x(F, body) for body in view.bodies]
    f_y = [paper_f_y(F, body) for body in view.bodies]
    xi = {p + 1: value for p, value in enumerate(view.xi)}          # xi_i1 .. xi_i,2n-1
    S = {p + 1: value for p, value in enumerate(view.S)}
    g = [0.0, xi[2 * n - 1] * F / S[2 * n - 1] * view.theta[1]]     # g_i0 = 0; display 3
    for m in range(2, n + 1):                                         # display 7
        g.append(-F * (xi[2 * m - 3] / S[2 * m - 3] ** 2 - xi[2 * m - 2] / S[2 * m - 2] ** 2)
                 * abs(view.theta[m]) / view.theta[m])
    g_v = 1 + view.beta[0] * F / view.U[0] ** 2                      # display 4
    g_w = [1 + view.beta[m + 1] * F / view.U[m + 1] ** 2 for m in range(n + 1)]
    G1 = (f1 + sum(f_x)) * math.cos(view.theta[0]) + (f2 + sum(f_y)) * math.sin(view.theta[0])  # display 8
    G = []
    for m in range(n + 1):                                            # display 9
        S_m = sum(view.theta[:m + 1])
        l_m = view.link_length[m]
        G.append(-l_m * (f1 + f_x[m] / 2) * math.sin(S_m) + l_m * (f2 + f_y[m] / 2) * math.cos(S_m)
                 - l_m * sum(f_x[m + 1:]) * math.sin(S_m) + l_m * sum(f_y[m + 1:]) * math.cos(S_m) + g[m])
    controls = [-(view.delta[0] * view.v + G1) / g_v]                  # Theorem 1
    controls += [-(view.delta[m + 1] * view.omega[m] + G[m]) / g_w[m] for m in range(n + 1)]
    return {"f_1": f1, "f_2": f2, "f_x": f_x, "f_y": f_y, "g_theta": g, "g_v": g_v, "g_omega": g_w,
            "G_1": G1, "G_omega": G, "controls": controls}


def flatten(terms):
    out = []
    for key in ("f_1", "f_2", "f_x", "f_y", "g_theta", "g_v", "g_omega", "G_1", "G_omega", "controls"):
        value = terms[key]
        out += [(key, k, float(v)) for k, v in enumerate(value)] if isinstance(value, list) \
            else [(key, 0, float(value))]
    return out


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("n", [2, 3])
def test_every_printed_term_is_the_display_as_printed(seed, n):
    view = random_view(np.random.default_rng(100 * n + seed), n=n)
    got, want = flatten(printed.robot_terms(FloatOps, view)), flatten(paper_terms(view))
    assert [(k, i) for k, i, _ in got] == [(k, i) for k, i, _ in want]
    wrong = [(k, i, a, b) for (k, i, a), (_, _, b) in zip(got, want) if not close(a, b)]
    assert wrong == []


def test_each_summand_of_f_x_and_f_y_on_its_own():
    """One ellipse, one rod, one partner at a time: a slip in one summand is not hidden by the others."""
    rng = np.random.default_rng(7)
    view = random_view(rng, n=1, q=1, z=1, partners=1)
    F = view.F
    for body in view.bodies:
        for keep in ("ellipses", "rods", "partners", "walls"):
            alone = printed.BodyView(body.x, body.y, body.radius,
                                     body.alpha if keep == "walls" else [0.0] * 4, body.W,
                                     body.ellipses if keep == "ellipses" else [],
                                     body.rods if keep == "rods" else [],
                                     body.partners if keep == "partners" else [])
            assert close(printed.f_i_2m3(F, alone), paper_f_x(F, alone)), keep
            assert close(printed.f_i_2m4(F, alone), paper_f_y(F, alone)), keep
            assert paper_f_x(F, alone) != 0 and paper_f_y(F, alone) != 0


def test_printed_ldot_and_theorem2_rate():
    """Proof of Theorem 2: sum of f xdot + g thdot + f_2m+3 xdot_im + f_2m+4 ydot_im + g_n+1 v vdot
    + sum g_n+m+2 w wdot, and the claimed -(delta_1 v^2 + sum delta_m+2 w^2)."""
    rng = np.random.default_rng(11)
    n = 3
    r = [float(v) for v in rng.uniform(-2, 2, 64)]
    f1, f2, g_n1, v, vdot = r[:5]
    g = r[5:5 + n + 1]
    f_x, f_y = r[10:10 + n + 1], r[15:15 + n + 1]
    g_nm2, omega, omegadot = r[20:24], r[24:28], r[28:32]
    rates = r[32:32 + n + 3]
    centre_rates = [(r[40 + 2 * m], r[41 + 2 * m]) for m in range(n + 1)]
    want = f1 * rates[0] + f2 * rates[1] + sum(g[m] * rates[2 + m] for m in range(1, n + 1))
    want += sum(f_x[m] * centre_rates[m][0] + f_y[m] * centre_rates[m][1] for m in range(n + 1))
    want += g_n1 * v * vdot + sum(g_nm2[m] * omega[m] * omegadot[m] for m in range(n + 1))
    got = printed.ldot_robot(f1, f2, g, f_x, f_y, g_n1, g_nm2, rates, centre_rates, v, vdot, omega, omegadot)
    assert close(got, want)
    delta = r[50:50 + n + 2]
    claimed = -(delta[0] * v ** 2 + sum(delta[m + 1] * omega[m] ** 2 for m in range(n + 1)))
    assert close(printed.theorem2_rate(delta, v, omega), claimed)


# ------------------------------------------------------------ what the views read, against the oracle

@pytest.mark.parametrize("shape, seed", [((3, 3, 2, 2), 3), ((2, 2, 1, 1), 8)])
def test_the_views_read_the_oracles_quantities(shape, seed):
    P, x = oracle.random_problem(shape, seed=seed)
    values, centres = oracle.avoidance(P, x)
    radii = [oracle.radii(P.robot(i)) for i in range(P.N)]
    views = printed.robot_views(FloatOps, Shape(*P.shape), [float(v) for v in x], [float(v) for v in oracle.pack(P)])
    pairs = oracle.robot_pairs(P.N)
    assert len(views) == P.N
    for i, view in enumerate(views):
        xi_, yi_, theta, v, omega = oracle.robot_state(P, x, i)
        assert [view.x, view.y, view.v] == [xi_, yi_, v]
        assert list(view.theta) == list(theta) and list(view.omega) == list(omega)
        assert list(view.target) == list(P.target[i])
        assert close(view.F, 0.5 * ((xi_ - P.target[i][0]) ** 2 + (yi_ - P.target[i][1]) ** 2))
        assert list(view.link_length) == list(P.robot(i).l)
        assert list(view.beta) == list(P.beta[i]) and list(view.xi) == list(P.xi[i])
        assert list(view.delta) == list(P.delta[i])
        assert all(close(a, b) for a, b in zip(view.U, values["speed"][i], strict=True))
        assert all(close(a, b) for a, b in zip(view.S, values["joint"][i], strict=True))
        assert len(view.bodies) == P.B
        for m, body in enumerate(view.bodies):
            assert close(body.x, centres[i][m][0]) and close(body.y, centres[i][m][1])
            assert close(body.radius, radii[i][m])
            assert list(body.alpha) == list(P.alpha[i, m])
            assert all(close(a, b) for a, b in zip(body.W, values["wall"][i][m], strict=True))
            assert len(body.ellipses) == P.q and len(body.rods) == P.z
            for l, e in enumerate(body.ellipses):
                o1, o2, A, B, psi = P.ellipses[l]
                assert [e.gamma, e.o1, e.o2, e.A, e.B] == [P.gamma[i, m, l], o1, o2, A, B]
                assert close(e.cos_psi, math.cos(psi)) and close(e.sin_psi, math.sin(psi))
                assert close(e.EO, values["ellipse"][i][m][l])
            for k, rod in enumerate(body.rods):
                a1, b1, a2, b2 = P.rods[k]
                length_sq = (a2 - a1) ** 2 + (b2 - b1) ** 2
                q1, q2 = (a2 - a1) / length_sq, (b2 - b1) / length_sq
                lam = min(1.0, max(0.0, (body.x - a1) * q1 + (body.y - b1) * q2))
                assert [rod.sigma, rod.a1, rod.b1, rod.a2, rod.b2] == [P.sigma[i, m, k], a1, b1, a2, b2]
                assert close(rod.q1, q1) and close(rod.q2, q2)
                assert close(rod.c, a1 + lam * (a2 - a1)) and close(rod.d, b1 + lam * (b2 - b1))
                assert close(rod.RO, values["rod"][i][m][k])
            # body u of every other robot j: its centre, F_j, phi_muij (robot i's weight), phi_umji, MO
            expected = []
            for j in range(P.N):
                if j == i:
                    continue
                pair = pairs.index((min(i, j), max(i, j)))
                xj, yj = oracle.robot_state(P, x, j)[:2]
                F_j = 0.5 * ((xj - P.target[j][0]) ** 2 + (yj - P.target[j][1]) ** 2)
                for u in range(P.B):
                    MO = values["robot_pair"][pair][m][u] if i < j else values["robot_pair"][pair][u][m]
                    expected.append((centres[j][u][0], centres[j][u][1], F_j, P.phi[i, j, m, u],
                                     P.phi[j, i, u, m], MO))
            got = [(o.x, o.y, o.F_j, o.phi_muij, o.phi_umji, o.MO) for o in body.partners]
            assert len(got) == len(expected)
            for a, b in zip(sorted(got), sorted(expected)):
                assert all(close(float(s), float(t)) for s, t in zip(a, b)), (i, m, a, b)
