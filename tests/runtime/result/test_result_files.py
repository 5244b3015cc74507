"""A run's files: the .npz read back field by field, the CSV tables, the summary text."""
from __future__ import annotations

import re

import numpy as np

from mmgen.runtime.result import FAMILY_NAMES, RunAccount, load_result

RunAccountArrays = RunAccount.ARRAYS


def test_npz_round_trip_and_csv(small, tmp_path):
    scenario, result = small
    loaded = load_result(result.save_npz(tmp_path / "deep" / "run.npz"))
    for name in ("t", "states", "controls", "lyapunov", "arrival_time", "final_error"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(result, name))
    assert loaded.clearance.keys() == result.clearance.keys()
    assert (loaded.status, loaded.message, loaded.method) == (result.status, result.message, result.method)
    np.testing.assert_array_equal(loaded.scenario.parameters, scenario.parameters)
    assert loaded.scenario.shape == scenario.shape and loaded.scenario.settings == scenario.settings
    assert loaded.summary() == result.summary()
    trajectory, robots = result.save_csv(tmp_path / "csv")
    header = trajectory.read_text().splitlines()[0].split(",")
    table = np.loadtxt(trajectory, delimiter=",", skiprows=1)
    assert header[:3] == ["t", "robot1.x", "robot1.y"] and header[-1] == "clearance.joint"
    assert table.shape == (len(result.t), len(header))
    np.testing.assert_array_equal(table[:, 0], result.t)
    np.testing.assert_array_equal(table[:, header.index("L")], result.lyapunov)
    np.testing.assert_array_equal(table[:, header.index("robot2.v")],
                                  result.states[:, scenario.shape.robot_state_size + scenario.shape.n + 3])
    lines = robots.read_text().splitlines()
    assert lines[0].startswith("robot,arrived,arrival_time,final_error,peak_control")
    assert len(lines) == 1 + scenario.shape.N
    for name in RunAccountArrays:
        np.testing.assert_array_equal(getattr(loaded.account, name), getattr(result.account, name))
    assert loaded.account.row() == result.account.row()
    np.testing.assert_array_equal(loaded.steps["x"], result.steps["x"])
    # the saved solution is the run's solution, bit for bit
    times = np.linspace(result.t[0], result.t[-1], 997)
    np.testing.assert_array_equal(loaded.solution()(times), result.solution()(times))


def test_summary_names_arrivals_families_and_lyapunov(small):
    scenario, result = small
    text = result.summary()
    assert "status: arrived" in text
    for i in range(scenario.shape.N):
        assert f"{result.arrival_time[i]:.6f}" in text
        assert f"{result.account.peak_control(i).value:.4g}" in text
    for family, e in result.account.family_minimum().items():
        if family in ("speed", "joint"):
            continue                                  # as margins: the next test
        assert re.search(rf"{FAMILY_NAMES[family]} +{re.escape(f'{e.value:.4g}')} (units|dimensionless|units\^2) +"
                         rf"at t = {re.escape(f'{e.time:.5g}')} +\({re.escape(e.text)}\)", text), family
    assert "L non-increasing: yes" in text
    assert "(t = " in text and not re.search(r"\(t = [^)]* \)", text)     # no padding inside parentheses


def test_speed_and_joint_limits_are_reported_as_the_margin_left_in_their_units(small):
    """Issue 23, item 6: the summary's limit lines read the margin off the solution itself: the
    speed's limit (vmax, vmax tan(phi_max) / l_0, or wmax) less |speed|, the joint's angle to its
    limit, at the reported time, computed here from the state and the scenario, not from U or S."""
    scenario, result = small
    shape = scenario.shape
    text = result.summary()
    rs, n = shape.robot_state_size, shape.n
    view = scenario.view()
    minima = result.account.family_minimum()
    x = result.solution()(np.array([minima["speed"].time, minima["joint"].time]))
    speed, joint = minima["speed"], minima["joint"]
    robot, slot = divmod(speed.index - _layout(shape)["speed"].offset, n + 2)
    own = view.robot(int(robot))                              # that robot's own limits
    limits = [own.vmax, own.vmax * np.tan(own.phi_max) / own.link_length[0], *own.wmax]
    margin = limits[slot] - abs(x[0][robot * rs + n + 3 + slot])
    unit = "units/time unit" if slot == 0 else "rad/time unit"
    line = next(line for line in text.splitlines() if line.lstrip().startswith("speed limits"))
    assert f"{margin:.4g} {unit} from the limit" in line, (line, margin)
    robot, entry = divmod(joint.index - _layout(shape)["joint"].offset, 2 * n - 1)
    th = x[1][robot * rs + 2:robot * rs + 3 + n]                 # th_0..th_n
    if entry == 2 * n - 2:
        angle = np.pi / 2 - abs(th[1])
    else:
        m = 2 + entry // 2
        angle = abs(th[m]) if entry % 2 == 0 else np.pi - abs(th[m])
    line = next(line for line in text.splitlines() if line.lstrip().startswith("joint limits"))
    assert f"{angle:.4g} rad from the limit" in line, (line, angle)


def _layout(shape):
    from mmgen.layout import avoidance_layout

    return avoidance_layout(shape)


def test_a_run_without_robot_clearances_is_the_same_run_and_saves_and_loads(small, tmp_path, solver_dir):
    """What a campaign row needs does not depend on the robots' clearances, which only the overview
    figure reads: a run without them (a campaign run that saves no result) is the same run, field for
    field, and its file says they are not there."""
    from mmgen.runtime.run.simulate import simulate

    scenario, result = small
    bare = simulate(scenario, solver_output=solver_dir, robot_clearance=False)
    assert bare.robot_clearance is None and "robot_clearance" not in bare.steps
    assert result.robot_clearance is not None and result.robot_clearance.shape == (len(result.t), 2, 6)
    for name in ("t", "states", "controls", "lyapunov", "arrival_time", "final_error"):
        np.testing.assert_array_equal(getattr(bare, name), getattr(result, name))
    for name in RunAccountArrays:
        np.testing.assert_array_equal(getattr(bare.account, name), getattr(result.account, name))
    untimed = lambda r: re.sub(r"integration [0-9.]+ s", "integration T s", r.summary())  # noqa: E731
    assert untimed(bare) == untimed(result)          # the wall time of the run is its own
    loaded = load_result(bare.save_npz(tmp_path / "bare.npz"))
    assert loaded.robot_clearance is None and "robot_clearance" not in loaded.steps
