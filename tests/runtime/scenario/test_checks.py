"""Every rule of mmgen.runtime.scenario.checks.validate and of RunSettings, each with its exact message.

The scenarios are built directly (the public Scenario dataclass), with p packed by
tests/oracle.py from the documented layout, so these tests do not go through the
TOML reader (tests/test_scenario.py covers that path) and reach the rules only a
program can break: sizes, types, every parameter field's range, non-finite
avoidance values, L overflowing, and the boundary (a value exactly 0 is outside).
Expected numbers are worked out by hand from the geometry below.

Base geometry (two 2-link robots): l = (1, 0.5, 0.5), b0 = 0.6, e = (0.1, 0.1, 0.1), so
r0 = hypot(1.2, 0.8)/2, r1 = 0.25, r2 = 0.35.  Robot 1 at (4, 3) with th = (0, 0, pi/2):
gripper centre (4, 2.75), link 1 (3.75, 2.5), platform (3, 2.5).  Robot 2 at (16, 9) with
th = (pi, 0, pi/2): gripper (16, 9.25), link 1 (16.25, 9.5), platform (17, 9.5).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import mmgen
import oracle
from mmgen.runtime.scenario import RunSettings, Scenario, ScenarioError, validate

R0 = 0.5 * math.hypot(1.2, 0.8)
SHAPE = mmgen.Shape(2, 2, 1, 1)
W0MAX = 5.0 * math.tan(0.7) / 1.0


def fmt(value):
    return f"{value:.6g}"


def base_problem(**changes):
    N, B = 2, 3
    P = oracle.Problem(
        N=N, n=2, eta=(20.0, 12.0), l=np.array([1.0, 0.5, 0.5]), b0=0.6, e=(0.1, 0.1, 0.1), vmax=5.0, phimax=0.7,
        wmax=np.array([5.0, 5.0]), eps=0.0, target=np.array([[16.0, 3.0], [4.0, 9.0]]),
        ellipses=np.array([[10.0, 6.0, 1.0, 0.5, 0.3]]), rods=np.array([[10.0, 1.0, 10.0, 2.5]]),
        alpha=np.full((N, B, 4), 0.05), gamma=np.full((N, B, 1), 0.5), sigma=np.full((N, B, 1), 0.7),
        phi=np.full((N, N, B, B), 0.1), beta=np.full((N, 4), 60.0), xi=np.full((N, 3), 0.05),
        delta=np.full((N, 4), 30.0))
    return P.with_(**changes)


def base_state():
    return np.array([4.0, 3.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0,
                     16.0, 9.0, math.pi, 0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0])


def scenario(P=None, x=None, radius=(0.2, 0.2), **fields):
    values = dict(name="rules", description="", shape=SHAPE, parameters=oracle.pack(P or base_problem()),
                  initial_state=base_state() if x is None else x, target_radius=np.array(radius, float))
    values.update(fields)
    return Scenario(**values)


def moved(robot, position=None, theta=None, speeds=None):
    x = base_state()
    s = 2 * 2 + 5
    if position is not None:
        x[robot * s:robot * s + 2] = position
    if theta is not None:
        x[robot * s + 2:robot * s + 5] = theta
    if speeds is not None:
        x[robot * s + 5:robot * s + 9] = speeds
    return x


def test_the_base_scenario_is_valid():
    assert validate(scenario()) == []


# ------------------------------------------------------------ 1. sizes, types and ranges

def with_slot(field_name, index, value):
    """p of the base problem with one slot of the named oracle field set."""
    P = base_problem()
    current = getattr(P, field_name)
    if field_name in oracle.ROBOT_FIELDS:      # geometry and limits: set robot `index[0]`'s own value
        current = np.array([getattr(P.robot(i), field_name) for i in range(P.N)], dtype=float)
    elif np.ndim(current) == 0:
        return P.with_(**{field_name: value})
    array = np.array(current, dtype=float)
    array[index] = value
    return P.with_(**{field_name: tuple(array) if isinstance(current, tuple) else array})


RANGE_CASES = [
    ("eta", 1, 0.0, "parameter eta must be > 0: eta[axis=1] = 0"),
    # geometry and limits are per robot: robot 2's (robot=1) value alone is named
    ("l", (1, 2), -0.5, "parameter link_length must be > 0: link_length[robot=1,body=2] = -0.5"),
    ("b0", 1, 0.0, "parameter platform_width must be > 0: platform_width[robot=1] = 0"),
    ("e", (0, 2), -0.1, "parameter clearance must be >= 0: clearance[robot=0,k=2] = -0.1"),
    ("vmax", 1, math.nan, "parameter vmax must be > 0: vmax[robot=1] = nan"),
    ("phimax", 0, 1.6, "parameter phi_max must be in (0, pi/2): phi_max[robot=0] = 1.6"),
    ("phimax", 1, 0.0, "parameter phi_max must be in (0, pi/2): phi_max[robot=1] = 0"),
    ("wmax", (1, 1), 0.0, "parameter wmax must be > 0: wmax[robot=1,link=1] = 0"),
    ("eps", 1, -1.0, "parameter limit_floor must be >= 0: limit_floor[robot=1] = -1"),
    ("target", (1, 0), math.inf, "parameter target must be finite: target[robot=1,axis=0] = inf"),
    ("ellipses", (0, 4), math.nan, "parameter ellipse must be finite: ellipse[ellipse=0,k=4] = nan"),
    ("rods", (0, 3), -math.inf, "parameter rod must be finite: rod[rod=0,k=3] = -inf"),
    ("alpha", (1, 2, 3), 0.0, "parameter alpha must be > 0: alpha[robot=1,s=11] = 0"),
    ("gamma", (0, 1, 0), -2.0, "parameter gamma must be > 0: gamma[robot=0,body=1,ellipse=0] = -2"),
    ("sigma", (1, 0, 0), 0.0, "parameter sigma must be > 0: sigma[robot=1,body=0,rod=0] = 0"),
    ("phi", (0, 1, 2, 0), 0.0, "parameter phi must be > 0: phi[robot=0,other=1,body=2,other_body=0] = 0"),
    ("beta", (1, 3), -60.0, "parameter beta must be > 0: beta[robot=1,r=3] = -60"),
    ("xi", (0, 2), 0.0, "parameter xi must be > 0: xi[robot=0,p=2] = 0"),
    ("delta", (1, 0), math.nan, "parameter delta must be > 0: delta[robot=1,h=0] = nan"),
]


@pytest.mark.parametrize("field_name,index,value,message", RANGE_CASES, ids=[c[3].split(":")[0] for c in RANGE_CASES])
def test_rule_every_parameter_field_in_its_range(field_name, index, value, message):
    assert validate(scenario(with_slot(field_name, index, value))) == [message]


def test_rule_phi_of_a_robot_against_itself_is_unused():
    P = base_problem()
    phi = P.phi.copy()
    phi[0, 0] = 0.0
    phi[1, 1] = -1.0
    assert validate(scenario(P.with_(phi=phi))) == []


def test_rule_more_than_three_bad_entries_are_counted():
    P = base_problem(gamma=-np.arange(1.0, 7.0).reshape(2, 3, 1))
    assert validate(scenario(P)) == ["parameter gamma must be > 0: gamma[robot=0,body=0,ellipse=0] = -1, "
                                     "gamma[robot=0,body=1,ellipse=0] = -2, gamma[robot=0,body=2,ellipse=0] = -3 "
                                     "and 3 more"]


def test_rule_one_bad_value_for_every_entry_is_said_once():
    """A campaign's [vary] vmax = -1 sets every robot's: one clause, not four slot names (hostile pass,
    session 4); one robot's bad value alone is still named by its slot."""
    P = base_problem(gamma=np.zeros((2, 3, 1)))
    assert validate(scenario(P)) == ["parameter gamma must be > 0, got 0 (every one of its 6 entries)"]
    assert validate(scenario(with_slot("vmax", 1, -1.0))) == ["parameter vmax must be > 0: vmax[robot=1] = -1"]


def test_rule_ellipse_semi_axes_and_rod_length():
    P = base_problem(ellipses=np.array([[10.0, 6.0, -1.0, 0.5, 0.3]]), rods=np.array([[10.0, 1.0, 10.0, 1.0]]))
    assert validate(scenario(P)) == ["ellipse 1: semi-axes must be > 0, got -1, 0.5",
                                     "rod 1: start and end are the same point; a rod needs length > 0"]


def test_rule_state_and_target_radius():
    x = base_state()
    x[5] = math.nan                        # robot 1 v
    x[9 + 3] = math.inf                    # robot 2 th_1
    assert validate(scenario(x=x, radius=(0.2, 0.0))) == [
        "initial_state[5] (robot 1 v) must be finite, got nan",
        "initial_state[12] (robot 2 th_1) must be finite, got inf",
        "robot 2 target_radius must be > 0, got 0"]


def test_rule_sizes_for_the_shape():
    size = oracle.pack(base_problem()).size
    assert validate(scenario(parameters=oracle.pack(base_problem())[:-1])) == [
        f"parameters: expected {size} values for mm_N2_n2_q1_z1, got shape ({size - 1},)"]
    assert validate(scenario(x=base_state()[:-1])) == [
        "initial_state: expected 18 values for mm_N2_n2_q1_z1, got shape (17,)"]
    assert validate(scenario(radius=(0.2, 0.2, 0.2))) == ["target_radius: expected 2 values, got shape (3,)"]


def test_rule_types():
    assert validate(scenario(shape=(2, 2, 1, 1))) == ["shape: expected a mmgen.Shape, got tuple"]
    assert validate(scenario(parameters="many")) == ["parameters: expected an array of numbers, got str"]
    assert validate(scenario(settings={"end_time": 5})) == ["settings: expected a RunSettings, got dict"]


def test_values_are_checked_before_the_start():
    """A range problem hides the start's problems (they would repeat it in other words)."""
    P = base_problem(vmax=0.0)
    assert validate(scenario(P, x=moved(0, speeds=[9.0, 0, 0, 0]))) == [
        "parameter vmax must be > 0, got 0 (every one of its 2 entries)"]


@pytest.mark.parametrize("name,value,message", [
    ("end_time", 0.0, "settings end_time: expected a number > 0, got 0"),
    ("rtol", -1e-6, "settings rtol: expected a number > 0, got -1e-06"),
    ("atol", math.inf, "settings atol: expected a number > 0, got inf"),
    ("output_interval", "0.1", "settings output_interval: expected a number > 0, got the string '0.1'"),
    ("arrival_speed", -0.5, "settings arrival_speed: expected a number >= 0, got -0.5"),
    ("min_step", True, "settings min_step: expected a number > 0, got a boolean (true)"),
    ("max_steps", 0, "settings max_steps: expected an integer >= 1, got the number 0"),
    ("max_steps", 2.5, "settings max_steps: expected an integer >= 1, got the number 2.5"),
])
def test_rule_run_settings_are_checked_when_made(name, value, message):
    with pytest.raises(ScenarioError) as info:
        RunSettings(**{name: value})
    assert info.value.problems == [message]
    assert RunSettings(arrival_speed=0.0).arrival_speed == 0.0       # the boundary of ">= 0" is allowed


# ------------------------------------------------------------ 2. the start

def test_rule_walls_lower_right_upper():
    # robot 1 lowered to y = 0.9: platform (3, 0.4) crosses the lower wall
    assert validate(scenario(x=moved(0, position=[4.0, 0.9]))) == [
        f"robot 1 platform starts outside the workspace: its protective circle (radius {fmt(R0)}) at (3, 0.4) "
        f"crosses the lower wall: y_c - r = {fmt(0.4 - R0)} (must be > 0)"]
    # robot 2 at x = 19: platform (20, 9.5) crosses the right wall
    assert validate(scenario(x=moved(1, position=[19.0, 9.0]))) == [
        f"robot 2 platform starts outside the workspace: its protective circle (radius {fmt(R0)}) at (20, 9.5) "
        f"crosses the right wall: eta1 - (x_c + r) = {fmt(-R0)} (must be > 0)"]
    # robot 2 at y = 11.3: platform (17, 11.8) and link 1 (16.25, 11.8) cross the upper wall, the gripper does not
    assert validate(scenario(x=moved(1, position=[16.0, 11.3]))) == [
        f"robot 2 platform starts outside the workspace: its protective circle (radius {fmt(R0)}) at (17, 11.8) "
        f"crosses the upper wall: eta2 - (y_c + r) = {fmt(12 - 11.8 - R0)} (must be > 0)",
        f"robot 2 link 1 starts outside the workspace: its protective circle (radius 0.25) at (16.25, 11.8) "
        f"crosses the upper wall: eta2 - (y_c + r) = {fmt(12 - 11.8 - 0.25)} (must be > 0)"]


def test_rule_a_limit_reached_exactly_is_outside():
    """U = 0 and S = 0 exactly: the domain is open (every value must be > 0, not >= 0)."""
    x = moved(0, speeds=[5.0, 0.0, 0.0, -5.0])
    x[9 + 3] = -math.pi / 2                 # robot 2 th_1 on the link-1 limit
    assert validate(scenario(x=x)) == [
        "robot 1 v = 5: its size must be below vmax = 5",
        "robot 1 omega[2] (w_2) = -5: its size must be below wmax[1] = 5",
        f"robot 2 theta[1] (th_1) = {fmt(-math.pi / 2)}: link 1 must stay strictly within (-pi/2, pi/2) of the "
        f"platform"]


def test_rule_negative_angles_use_their_magnitude():
    x = moved(0, theta=[0.0, -0.4, -1.0])        # th_2 = -1 is as good as +1
    assert validate(scenario(x=x)) == []
    x = moved(0, theta=[0.0, 0.0, -math.pi])
    assert validate(scenario(x=x)) == [
        f"robot 1 theta[2] (th_2) = {fmt(-math.pi)}: link 2 is folded back (|th_m| = pi), a singularity; "
        f"links 2..n need 0 < |th_m| < pi"]


def test_rule_avoidance_values_must_be_finite():
    """Robot 1 at x = 1e200: (x - o)^2 overflows in every ellipse, rod and pair value it has."""
    problems = validate(scenario(x=moved(0, position=[1e200, 3.0])))
    bodies = ["platform", "link 1", "link 2 (gripper)"]
    tail = "is too large or too small)"
    expected = [f"robot 1 {b} against ellipse 1: its avoidance value at the start is inf (must be finite; a value "
                f"among its position and angles, the body radius or the ellipse's centre, semi_axes {tail}"
                for b in bodies]
    expected += [f"robot 1 {b} against rod 1: its avoidance value at the start is inf (must be finite; a value "
                 f"among its position and angles, the body radius or the rod's start and end {tail}" for b in bodies]
    expected += [f"robot 1 {a} against robot 2 {b}: its avoidance value at the start is inf (must be finite; a "
                 f"value among the two robots' positions and angles or the body radii {tail}"
                 for a in bodies for b in bodies]
    assert problems[:len(expected)] == expected
    # -inf is not "non-finite" but outside: the right wall value eta1 - (x_c + r) of every body
    outside = problems[len(expected):]
    assert len(outside) == 3 and all(line.startswith(f"robot 1 {b} starts outside the workspace")
                                     and "crosses the right wall: eta1 - (x_c + r) = -1e+200 (must be > 0)" in line
                                     for b, line in zip(bodies, outside)), outside


def test_rule_lyapunov_term_that_overflows_is_named():
    # robot 1 at x = 1.8: platform centre x = 0.8, left wall W = 0.8 - r0; alpha = 1e308 overflows it
    alpha = np.full((2, 3, 4), 0.05)
    alpha[0, 0, 0] = 1e308
    problems = validate(scenario(base_problem(alpha=alpha), x=moved(0, position=[1.8, 3.0])))
    W = 0.8 - R0
    assert problems == [f"L(x(0)) is not finite: robot 1 platform against the left wall: alpha / W = 1e+308 / "
                        f"{fmt(W)} = inf (a weight too large or a value too close to 0)"]


def test_rule_more_than_five_overflowing_terms_are_counted():
    # every speed within 0.05 of its limit (U < 0.25) under beta = 1e308: 4 terms per robot overflow
    speeds = [4.95, W0MAX - 0.05, 4.95, 4.95]
    x = base_state()
    x[5:9], x[14:18] = speeds, speeds
    problems = validate(scenario(base_problem(beta=np.full((2, 4), 1e308)), x=x))
    assert len(problems) == 6
    assert problems[0].startswith("L(x(0)) is not finite: robot 1 speed limit on v (platform speed): beta / U = "
                                  "1e+308 / ")
    assert problems[4].startswith("L(x(0)) is not finite: robot 2 speed limit on v (platform speed): beta / U")
    assert problems[5] == "... and 3 more terms of L that overflow"


def test_rule_exactly_five_overflowing_terms_are_all_listed_without_a_count():
    speeds = [4.95, W0MAX - 0.05, 4.95, 4.95]
    x = base_state()
    x[5:9] = speeds
    x[14] = 4.95                                   # robot 2: only v near its limit
    problems = validate(scenario(base_problem(beta=np.full((2, 4), 1e308)), x=x))
    assert len(problems) == 5 and not any(p.startswith("...") for p in problems)
    assert problems[4].startswith("L(x(0)) is not finite: robot 2 speed limit on v (platform speed)")


def test_rule_speed_limit_values_must_be_finite():
    """vmax = 1e200 passes its range rule, but vmax^2 / 2 overflows: U_1 and U_2 are inf for both robots."""
    words = ("is inf (must be finite; a value among its v, omega or the limits vmax, phi_max, wmax, "
             "platform_length is too large or too small)")
    assert validate(scenario(base_problem(vmax=1e200))) == [
        f"robot {i} speed limit on {what}: its avoidance value at the start {words}"
        for i in (1, 2) for what in ("v (platform speed)", "w_0 (platform turning rate)")]


def test_rule_lyapunov_overflow_in_F_and_in_F_times_the_barriers():
    target = np.array([[1e200, 3.0], [4.0, 9.0]])
    assert validate(scenario(base_problem(target=target))) == [
        "L(x(0)) is not finite: robot 1 F_i = |end-effector - target|^2 / 2 = inf (end-effector (4, 3), "
        "target (1e+200, 3))",
        "robot 1 target (1e+200, 3) is outside the workspace [0, 20] x [0, 12]"]
    # robot 1's target (16, 3) is 12 away: F = 72; alpha = 1e308 on a wall 3 - r0 away: R ~ 1e308 / 2.28
    alpha = np.full((2, 3, 4), 0.05)
    alpha[0, 0, 0] = 1e308
    problems = validate(scenario(base_problem(alpha=alpha)))
    assert problems == [f"L(x(0)) is not finite: robot 1 F_i R_i (attraction times the obstacle barriers) = inf "
                        f"(F_i = 72, R_i = {fmt(1e308 / (3.0 - R0))}; its largest term: robot 1 platform against "
                        f"the left wall: alpha / W = 1e+308 / {fmt(3.0 - R0)})"]


def test_rule_lyapunov_whose_finite_terms_sum_to_infinity():
    # each robot's own L ~ 1.43e308 (F = 1, one wall term 4e307 / 0.2789), the sum overflows
    alpha = np.full((2, 3, 4), 0.05)
    alpha[0, 0, 1] = alpha[1, 0, 3] = 4e307
    P = base_problem(alpha=alpha, target=np.array([[5.0, 2.5], [15.0, 9.5]]))
    x = base_state()
    x[0:2], x[9:11] = [4.0, 1.5], [16.0, 10.5]
    assert validate(scenario(P, x=x)) == ["L(x(0)) = inf: the sum of its finite terms overflows"]


# ------------------------------------------------------------ 3. the targets

def test_rule_target_close_to_an_ellipse_but_not_inside():
    # 1.3 from the centre along the major axis: outside the ellipse (A = 1), inside it grown by 0.8
    t = (10.0 + 1.3 * math.cos(0.3), 6.0 + 1.3 * math.sin(0.3))
    target = np.array([t, [4.0, 9.0]])
    assert validate(scenario(base_problem(target=target))) == [
        f"robot 1 target ({fmt(t[0])}, {fmt(t[1])}) is too close to ellipse 1: the gripper anywhere in the target "
        f"disk needs clearance rt + l_n + e3 = 0.8"]


def test_rule_target_needs_the_radius_of_its_own_disk():
    """The clearance is rt_i + l_n + e3 with each robot's own rt_i: 0.85 from the lower wall passes at rt = 0.2."""
    target = np.array([[16.0, 0.85], [4.0, 9.0]])
    assert validate(scenario(base_problem(target=target))) == []
    assert validate(scenario(base_problem(target=target), radius=(0.3, 0.2))) == [
        "robot 1 target (16, 0.85) is too close to a wall: the gripper anywhere in the target disk needs "
        "rt + l_n + e3 = 0.9 from every wall, it has 0.85"]


def test_start_and_target_problems_are_reported_together():
    x = moved(0, speeds=[6.0, 0.0, 0.0, 0.0])
    target = np.array([[16.0, 3.0], [25.0, 9.0]])
    assert validate(scenario(base_problem(target=target), x=x)) == [
        "robot 1 v = 6: its size must be below vmax = 5",
        "robot 2 target (25, 9) is outside the workspace [0, 20] x [0, 12]"]


def test_rule_joint_messages_name_the_right_link_of_three():
    """n = 3: S values are (|th_2|, pi - |th_2|, |th_3|, pi - |th_3|, link 1); each names its own link and way."""
    N, B = 1, 4
    P = oracle.Problem(
        N=N, n=3, eta=(20.0, 12.0), l=np.array([1.0, 0.5, 0.5, 0.5]), b0=0.6, e=(0.1, 0.1, 0.1), vmax=5.0,
        phimax=0.7, wmax=np.array([5.0, 5.0, 5.0]), eps=0.0, target=np.array([[16.0, 3.0]]),
        ellipses=np.zeros((0, 5)), rods=np.zeros((0, 4)), alpha=np.full((N, B, 4), 0.05),
        gamma=np.zeros((N, B, 0)), sigma=np.zeros((N, B, 0)), phi=np.full((N, N, B, B), 0.1),
        beta=np.full((N, 5), 60.0), xi=np.full((N, 5), 0.05), delta=np.full((N, 5), 30.0))

    def problems(theta):
        x = np.array([8.0, 6.0, *theta, 0.0, 0.0, 0.0, 0.0, 0.0])
        return validate(Scenario(name="three", description="", shape=mmgen.Shape(1, 3, 0, 0),
                                 parameters=oracle.pack(P), initial_state=x, target_radius=np.array([0.2])))

    assert problems([0.0, 0.2, 1.0, 1.0]) == []
    assert problems([0.0, 0.2, 1.0, 0.0]) == [
        "robot 1 theta[3] (th_3) = 0: link 3 is straight (th_m = 0), a singularity; links 2..n need 0 < |th_m| < pi"]
    assert problems([0.0, 0.2, 1.0, math.pi]) == [
        f"robot 1 theta[3] (th_3) = {fmt(math.pi)}: link 3 is folded back (|th_m| = pi), a singularity; "
        f"links 2..n need 0 < |th_m| < pi"]
    assert problems([0.0, 0.2, -math.pi, 1.0]) == [
        f"robot 1 theta[2] (th_2) = {fmt(-math.pi)}: link 2 is folded back (|th_m| = pi), a singularity; "
        f"links 2..n need 0 < |th_m| < pi"]
    assert problems([0.0, -2.0, 1.0, 1.0]) == [
        "robot 1 theta[1] (th_1) = -2: link 1 must stay strictly within (-pi/2, pi/2) of the platform"]


def test_rule_phi_max_is_an_open_range_up_to_pi_over_2():
    """(0, pi/2) means just below pi/2 is in and pi/2 itself is out (a bound of pi/3 or pi would differ)."""
    for inside in (1.2, math.pi / 2 - 1e-9):
        assert validate(scenario(with_slot("phimax", 1, inside))) == [], inside
    assert validate(scenario(with_slot("phimax", 1, math.pi / 2))) == [
        f"parameter phi_max must be in (0, pi/2): phi_max[robot=1] = {fmt(math.pi / 2)}"]


def test_rule_a_wall_reached_exactly_is_outside():
    """Robot 2 at y = 11.25: link 1's circle (radius 0.25 at y = 11.75) touches the upper wall, W = 0 exactly."""
    assert validate(scenario(x=moved(1, position=[16.0, 11.25]))) == [
        f"robot 2 platform starts outside the workspace: its protective circle (radius {fmt(R0)}) at (17, 11.75) "
        f"crosses the upper wall: eta2 - (y_c + r) = {fmt(12 - 11.75 - R0)} (must be > 0)",
        "robot 2 link 1 starts outside the workspace: its protective circle (radius 0.25) at (16.25, 11.75) "
        "crosses the upper wall: eta2 - (y_c + r) = 0 (must be > 0)"]


def test_rule_lyapunov_overflow_in_the_kinetic_energy():
    """Each speed below its limit (every U finite), but v^2 + w_1^2 + w_2^2 overflows: 3 x 1.69e308."""
    P = base_problem(vmax=1.33e154, phimax=1e-10, wmax=np.array([1.33e154, 1.33e154]))
    x = moved(0, speeds=[1.3e154, 0.0, 1.3e154, 1.3e154])
    assert validate(scenario(P, x=x)) == [
        "L(x(0)) is not finite: robot 1 the kinetic energy (v^2 + |w|^2) / 2 = inf (v and omega too large)"]


def test_rule_target_clearance_uses_the_gripper_link():
    """Links 0.5 and 0.8: the target disk needs rt + l_2 + e3 = 0.2 + 0.8 + 0.1 = 1.1 from a wall (not l_1's 0.8)."""
    links = np.array([1.0, 0.5, 0.8])
    near = base_problem(l=links, target=np.array([[19.0, 3.0], [4.0, 9.0]]))
    assert validate(scenario(near)) == [
        "robot 1 target (19, 3) is too close to a wall: the gripper anywhere in the target disk needs "
        "rt + l_n + e3 = 1.1 from every wall, it has 1"]
    assert validate(scenario(base_problem(l=links, target=np.array([[18.8, 3.0], [4.0, 9.0]])))) == []


def test_rule_target_disk_touching_a_grown_ellipse_is_too_close():
    """rt + l_n + e3 = 0.25 + 0.5 + 0.25 = 1 and A + 1 = 2 (exact in binary): the target (12, 6) on the grown
    ellipse's boundary gives EO = 0 exactly, which is outside the open domain; a hair smaller disk is clear."""
    P = base_problem(e=(0.1, 0.1, 0.25), ellipses=np.array([[10.0, 6.0, 1.0, 0.5, 0.0]]),
                     target=np.array([[12.0, 6.0], [4.0, 9.0]]))
    assert validate(scenario(P, radius=(0.25, 0.25))) == [
        "robot 1 target (12, 6) is too close to ellipse 1: the gripper anywhere in the target disk needs "
        "clearance rt + l_n + e3 = 1"]
    assert validate(scenario(P, radius=(0.2499, 0.25))) == []
