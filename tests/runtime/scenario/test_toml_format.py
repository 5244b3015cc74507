"""Scenario files: the TOML format, every validation rule and its message, the command.

Expected numbers in the messages are computed here by hand from the
geometry (body centres, radii, limits), independently of the model code the
validation calls.
"""
from __future__ import annotations

import copy
import math
import re
from dataclasses import fields

import numpy as np
import pytest

import mmgen
import oracle
from mmgen.layout import parameter_layout
from mmgen.runtime.scenario.paper import paper_scenario
from mmgen.runtime.scenario import (RunSettings, Scenario, ScenarioError, load_scenario, random_scenario,
                                    scenario_from_toml, scenario_to_toml, validate)

from support import run_mmgen


# ------------------------------------------------------------ a small valid document

def base_document() -> dict:
    """Two 2-link robots, one ellipse, one rod; every value chosen so the start is valid.

    With theta = (th_0, 0, pi/2) and th_0 = 0 the body centres are easy by hand:
    gripper (x, y - 0.25), link 1 (x - 0.25, y - 0.5), platform (x - 1, y - 0.5).
    """
    half_pi = math.pi / 2
    return {
        "name": "small",
        "description": "test scenario",
        "workspace": {"size": [20.0, 12.0]},
        "geometry": {"platform_length": 1.0, "platform_width": 0.6, "links": [0.5, 0.5],
                     "clearance": [0.1, 0.1, 0.1]},
        "limits": {"vmax": 5.0, "phi_max": 0.7, "wmax": 5.0, "limit_floor": 0.0},
        "weights": {"alpha": 0.05, "beta": [62.5, 44.3, 62.5, 62.5], "xi": 0.05, "delta": 30.0,
                    "phi": 0.1, "gamma": 0.5, "sigma": [0.7]},
        "run": {"end_time": 50.0, "target_radius": 0.2},
        "robot": [
            {"position": [4.0, 3.0], "theta": [0.0, 0.0, half_pi], "target": [16.0, 9.0]},
            {"position": [16.0, 9.0], "theta": [math.pi, 0.0, half_pi], "target": [4.0, 3.0],
             "weights": {"delta": [20.0, 25.0, 30.0, 35.0]}},
        ],
        "ellipse": [{"centre": [10.0, 6.0], "semi_axes": [1.0, 0.5], "rotation": 0.3}],
        "rod": [{"start": [10.0, 1.0], "end": [10.0, 2.5]}],
    }


def dump(value) -> str:
    """A TOML value (independent of the writer under test)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace('"', '\\"') + '"'
    return "[" + ", ".join(dump(v) for v in value) + "]"


def to_toml(doc: dict) -> str:
    lines = []
    for key, value in doc.items():
        if not isinstance(value, (dict, list)) or (isinstance(value, list) and value
                                                    and not isinstance(value[0], dict)):
            lines.append(f"{key} = {dump(value)}")
    for key, value in doc.items():
        if isinstance(value, dict):
            lines.append(f"[{key}]")
            lines += [f"{k} = {dump(v)}" for k, v in value.items()]
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            for item in value:
                lines.append(f"[[{key}]]")
                lines += [f"{k} = {dump(v)}" for k, v in item.items() if not isinstance(v, dict)]
                for k, v in item.items():
                    if isinstance(v, dict):
                        lines.append(f"[{key}.{k}]")
                        lines += [f"{kk} = {dump(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def problems_of(doc: dict) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        scenario_from_toml(to_toml(doc), "test.toml")
    return info.value.problems


def edited(**changes):
    """The base document with dotted-path edits, e.g. edited(**{"robot.0.v": 6.0})."""
    doc = copy.deepcopy(base_document())
    for path, value in changes.items():
        keys = path.split(".")
        target = doc
        for key in keys[:-1]:
            target = target[int(key)] if isinstance(target, list) else target[key]
        last = keys[-1]
        if value is DELETE:
            if isinstance(target, list):
                del target[int(last)]
            else:
                del target[last]
        elif isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value
    return doc


DELETE = object()

R0 = 0.5 * math.hypot(1.0 + 0.2, 0.6 + 0.2)        # platform radius of the base geometry
R_GRIPPER = 0.25 + 0.1                               # l_2 / 2 + e3


# ------------------------------------------------------------ the format

def test_base_document_loads_with_the_values_written():
    scenario = scenario_from_toml(to_toml(base_document()))
    assert scenario.shape == mmgen.Shape(2, 2, 1, 1)
    view = scenario.view()
    assert view.eta == [20.0, 12.0]
    assert [robot.link_length for robot in view.robots()] == [[1.0, 0.5, 0.5]] * 2     # one value: every robot
    assert [robot.wmax for robot in view.robots()] == [[5.0, 5.0]] * 2
    assert view.ellipse(0) == [10.0, 6.0, 1.0, 0.5, 0.3]
    assert view.rod(0) == [10.0, 1.0, 10.0, 2.5]
    # "all robots at once" and the per-robot override
    assert view.delta(0) == [30.0] * 4 and view.delta(1) == [20.0, 25.0, 30.0, 35.0]
    assert view.alpha(1, 2) == [0.05] * 4
    assert all(view.gamma(i, m, 0) == 0.5 for i in range(2) for m in range(3))
    assert all(view.sigma(i, m, 0) == 0.7 for i in range(2) for m in range(3))
    assert all(view.phi(i, j, m, u) == 0.1 for i in range(2) for j in range(2) for m in range(3)
               for u in range(3))
    np.testing.assert_array_equal(scenario.initial_state[:9], [4.0, 3.0, 0.0, 0.0, math.pi / 2, 0, 0, 0, 0])
    np.testing.assert_array_equal(scenario.target_radius, [0.2, 0.2])
    assert scenario.settings == RunSettings(end_time=50.0)


def documented_run_defaults() -> dict:
    """The table of [run] keys in docs/scenarios.md: key -> default (None where it says none)."""
    from support import REPO

    lines = (REPO / "docs" / "scenarios.md").read_text(encoding="utf-8").splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("| `[run]` key | default |"))
    table = {}
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        key, default = (cell.strip() for cell in line.strip("|").split("|")[:2])
        table[key.strip("`")] = None if default == "none" else float(default)
    return table


def test_the_run_defaults_are_the_documented_ones():
    """A scenario that leaves a [run] key out runs with the documented default for it (docs/scenarios.md is the
    reference: a changed default in RunSettings must change the documentation too)."""
    documented = documented_run_defaults()
    assert set(documented) == {f.name for f in fields(RunSettings)} | {"target_radius"}
    scenario = scenario_from_toml(to_toml(edited(**{"run.end_time": DELETE})))   # only target_radius given
    assert "target_radius" in base_document()["run"] and len(base_document()["run"]) == 2
    for name, value in documented.items():
        if name != "target_radius":
            assert getattr(scenario.settings, name) == value, name
            assert getattr(RunSettings(), name) == value, name
    # "none": a file without any target radius is refused (the rule's own test has the message)
    with pytest.raises(ScenarioError):
        scenario_from_toml(to_toml(edited(**{"run.target_radius": DELETE})))


@pytest.mark.parametrize("make", [paper_scenario, lambda: random_scenario(mmgen.Shape(3, 2, 2, 4), 7),
                                  lambda: scenario_from_toml(to_toml(base_document()))],
                         ids=["paper", "random", "small"])
def test_written_toml_reads_back_exactly(make):
    scenario = make()
    again = scenario_from_toml(scenario_to_toml(scenario))
    assert again.shape == scenario.shape and again.name == scenario.name
    assert again.description == scenario.description
    np.testing.assert_array_equal(again.parameters, scenario.parameters)
    np.testing.assert_array_equal(again.initial_state, scenario.initial_state)
    np.testing.assert_array_equal(again.target_radius, scenario.target_radius)
    assert again.settings == scenario.settings


def test_weights_that_differ_per_robot_and_body_round_trip():
    scenario = scenario_from_toml(to_toml(base_document()))
    rng = np.random.default_rng(1)
    layout = parameter_layout(scenario.shape)
    p = scenario.parameters.copy()
    for name in ("alpha", "gamma", "phi", "xi"):
        f = layout[name]
        p[f.offset:f.offset + f.size] = rng.uniform(0.1, 1.0, f.size)
    varied = Scenario(scenario.name, scenario.description, scenario.shape, p, scenario.initial_state,
                      np.array([0.2, 0.3]), scenario.settings)
    text = scenario_to_toml(varied)
    assert "[robot.weights]" in text and "target_radius = 0.3" in text
    np.testing.assert_array_equal(scenario_from_toml(text).parameters, p)


def test_a_file_on_disk_loads_and_a_missing_one_is_one_line(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(to_toml(base_document()))
    assert load_scenario(path).name == "small"
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "absent.toml")
    assert info.value.problems == ["the scenario file does not exist"]


# ------------------------------------------------------------ structure rules, one test each

def test_rule_toml_syntax():
    with pytest.raises(ScenarioError) as info:
        scenario_from_toml("name = 'x'\n[workspace\nsize = [1, 2]\n", "bad.toml")
    assert len(info.value.problems) == 1
    assert info.value.problems[0].startswith("not valid TOML:") and "line 2" in info.value.problems[0]
    assert str(info.value).startswith("bad.toml: not valid TOML")


def test_rule_unknown_key_names_the_typo_and_the_choices():
    doc = edited(**{"weights.gama": 0.5})
    problems = problems_of(doc)
    assert any(p.startswith("[weights]: unknown key 'gama' (did you mean 'gamma'? expected one of: alpha, beta, "
                            "delta, gamma,") for p in problems), problems
    assert not any("gamma" in p and "missing" in p for p in problems), problems    # not its knock-on line


def test_rule_missing_table():
    assert "missing table [workspace]" in problems_of(edited(workspace=DELETE))


def test_rule_missing_key():
    assert "robot 2: missing 'target' ([x, y] of the target centre)" in problems_of(edited(**{"robot.1.target": DELETE}))


def test_rule_wrong_type():
    problems = problems_of(edited(**{"limits.vmax": "fast"}))
    assert problems == ["[limits] vmax: expected a number > 0, got the string 'fast'"]


def test_rule_wrong_count():
    problems = problems_of(edited(**{"robot.0.theta": [0.0, 0.3]}))
    assert problems == ["robot 1 theta: expected a list of 3 numbers (th_0 heading, th_1..th_2 relative, rad), "
                        "got 2 numbers"]


def test_rule_positive_lengths():
    problems = problems_of(edited(**{"geometry.links": [0.5, 0.0]}))
    assert problems == ["[geometry] links[1]: expected a number > 0, got 0"]


def test_rule_steering_limit_range():
    problems = problems_of(edited(**{"limits.phi_max": 1.6}))
    assert problems == ["[limits] phi_max: expected a steering angle in (0, pi/2) rad, got 1.6"]


def test_rule_weight_shape_lists_the_accepted_forms():
    problems = problems_of(edited(**{"weights.gamma": [0.5, 0.5]}))
    assert problems == ["[weights] gamma: expected one number (every entry); or 1 numbers (one per ellipse, "
                        "every body); or 3 rows of 1 (body x ellipse); got an array of shape 2"]


def test_rule_weights_positive():
    problems = problems_of(edited(**{"robot.1.weights": {"alpha": [0.05, -0.1, 0.05, 0.05]}}))
    assert problems == ["robot 2 [robot.weights] alpha[1]: expected a number > 0, got -0.1"]


def test_rule_missing_weight():
    problems = problems_of(edited(**{"weights.beta": DELETE}))
    assert problems == ["[weights] beta: missing (give it in [weights] for every robot, or in each robot's "
                        "[robot.weights])"]


def test_rule_no_robot():
    assert problems_of(edited(robot=DELETE)) == ["no [[robot]] table: expected one per robot (N >= 1)"]


def test_rule_rod_needs_length():
    problems = problems_of(edited(**{"rod.0.end": [10.0, 1.0]}))
    assert problems == ["rod 1: start and end are the same point (10, 1); a rod needs length > 0"]


def test_rule_run_settings():
    problems = problems_of(edited(**{"run.max_steps": 2.5, "run.rtol": 0.0}))
    assert problems == ["[run] rtol: expected a number > 0, got 0",
                        "[run] max_steps: expected an integer >= 1, got the number 2.5"]


def test_rule_target_radius_required_somewhere():
    problems = problems_of(edited(**{"run.target_radius": DELETE}))
    assert problems == [f"robot {i}: missing 'target_radius' (a number > 0; or give one for every robot as "
                        f"[run] target_radius)" for i in (1, 2)]


def test_rule_values_must_be_finite():
    problems = problems_of(edited(**{"ellipse.0.rotation": math.inf}))
    assert problems == ["ellipse 1 rotation: expected a finite number, got inf"]


# ------------------------------------------------------------ physics rules, one test each

def test_rule_body_inside_the_workspace():
    # platform centre x = 1.5 - 1 = 0.5, so the left wall value is 0.5 - r_0
    problems = problems_of(edited(**{"robot.0.position": [1.5, 3.0]}))
    assert problems == [f"robot 1 platform starts outside the workspace: its protective circle (radius "
                        f"{R0:.6g}) at (0.5, 2.5) crosses the left wall: x_c - r = {0.5 - R0:.6g} (must be > 0)"]


def test_rule_body_outside_every_ellipse():
    # the gripper centre (x, y - 0.25) on the ellipse centre: EO = (0 - 1) / 2
    problems = problems_of(edited(**{"robot.0.position": [10.0, 6.25], "robot.0.target": [16.0, 3.0]}))
    assert f"robot 1 link 2 (gripper) starts inside ellipse 1 (grown by the body radius {R_GRIPPER:.6g}): " \
           f"EO = -0.5 (must be > 0)" in problems


def test_rule_body_off_every_rod():
    # platform centre (10, 1.5) on the rod x = 10, 1 <= y <= 2.5: RO = -r_0^2 / 2
    problems = problems_of(edited(**{"robot.0.position": [11.0, 2.0]}))
    assert f"robot 1 platform starts on rod 1: its centre (10, 1.5) is closer to the rod than its radius " \
           f"{R0:.6g} (RO = {-R0 ** 2 / 2:.6g}, must be > 0)" in problems


def test_rule_robots_apart():
    # robot 2 placed where robot 1 is, heading the same way: every body on its twin
    problems = problems_of(edited(**{"robot.1.position": [4.0, 3.0], "robot.1.theta": [0.0, 0.0, math.pi / 2]}))
    assert f"robot 1 platform overlaps robot 2 platform: centres 0 apart, radii sum {2 * R0:.6g} " \
           f"(MO = {-0.5 * (2 * R0) ** 2:.6g}, must be > 0)" in problems
    # the farthest pair, platform (3, 2.5) and gripper (4, 2.75), is 1.03 apart with radii sum 1.07:
    # all 3 x 3 body pairs overlap, each reported
    assert sum("overlaps" in p for p in problems) == 9


def test_rule_platform_speed_below_vmax():
    problems = problems_of(edited(**{"robot.0.v": -6.0}))
    assert problems == ["robot 1 v = -6: its size must be below vmax = 5"]


def test_rule_turning_rate_below_the_steering_limit():
    # l_0 = 1.25, not the base's 1: a limit or message that leaves out l_0 is then wrong by a quarter
    limit = 5.0 * math.tan(0.7) / 1.25
    problems = problems_of(edited(**{"geometry.platform_length": 1.25, "robot.0.omega": [limit * 1.01, 0.0, 0.0]}))
    assert problems == [f"robot 1 omega[0] (w_0) = {limit * 1.01:.6g}: its size must be below "
                        f"vmax tan(phi_max) / l_0 = {limit:.6g}"]


def test_rule_link_speed_below_wmax():
    problems = problems_of(edited(**{"robot.1.omega": [0.0, 0.0, 5.5]}))
    assert problems == ["robot 2 omega[2] (w_2) = 5.5: its size must be below wmax[1] = 5"]


def test_rule_links_not_straight():
    problems = problems_of(edited(**{"robot.0.theta": [0.0, 0.0, 0.0]}))
    assert "robot 1 theta[2] (th_2) = 0: link 2 is straight (th_m = 0), a singularity; links 2..n need " \
           "0 < |th_m| < pi" in problems


def test_rule_links_not_folded():
    problems = problems_of(edited(**{"robot.0.theta": [0.0, 0.0, -math.pi]}))
    assert any(p.startswith(f"robot 1 theta[2] (th_2) = {-math.pi:.6g}: link 2 is folded back (|th_m| = pi)")
               for p in problems), problems


def test_rule_first_link_within_a_right_angle_of_the_platform():
    problems = problems_of(edited(**{"robot.1.theta": [math.pi, 1.6, math.pi / 2]}))
    assert "robot 2 theta[1] (th_1) = 1.6: link 1 must stay strictly within (-pi/2, pi/2) of the platform" \
        in problems


def test_rule_target_inside_the_workspace():
    problems = problems_of(edited(**{"robot.0.target": [21.0, 9.0]}))
    assert problems == ["robot 1 target (21, 9) is outside the workspace [0, 20] x [0, 12]"]


def test_rule_target_clear_of_the_walls():
    need = 0.2 + 0.5 + 0.1
    problems = problems_of(edited(**{"robot.0.target": [16.0, 11.5]}))
    assert problems == [f"robot 1 target (16, 11.5) is too close to a wall: the gripper anywhere in the target "
                        f"disk needs rt + l_n + e3 = {need:.6g} from every wall, it has 0.5"]


def test_rule_target_not_in_an_ellipse():
    problems = problems_of(edited(**{"robot.0.target": [10.0, 6.0]}))
    assert problems == ["robot 1 target (10, 6) is inside ellipse 1: the gripper anywhere in the target disk "
                        "needs clearance rt + l_n + e3 = 0.8"]


def test_rule_target_clear_of_rods():
    problems = problems_of(edited(**{"robot.0.target": [10.5, 2.0]}))
    assert problems == ["robot 1 target (10.5, 2) is too close to rod 1: 0.5 from it, the gripper anywhere in "
                        "the target disk needs rt + l_n + e3 = 0.8"]


def test_rule_targets_apart():
    problems = problems_of(edited(**{"robot.1.target": [15.0, 9.0]}))
    assert problems == ["robots 1 and 2 have targets 1 apart: both grippers fit only if they are more than "
                        "1.6 apart"]


def test_every_violation_is_reported_at_once():
    doc = edited(**{"robot.0.v": 9.0, "robot.1.theta": [math.pi, 0.0, 0.0], "robot.1.target": [30.0, 3.0]})
    problems = problems_of(doc)
    assert len(problems) == 3
    assert problems[0].startswith("robot 1 v = 9") and problems[1].startswith("robot 2 theta[2]")
    assert problems[2].startswith("robot 2 target (30, 3) is outside")
    with pytest.raises(ScenarioError) as info:
        scenario_from_toml(to_toml(doc), "x.toml")
    assert str(info.value).splitlines() == [f"x.toml: {p}" for p in problems]


def test_validate_checks_programmatic_scenarios_too():
    scenario = scenario_from_toml(to_toml(base_document()))
    assert validate(scenario) == []
    layout = parameter_layout(scenario.shape)
    p = scenario.parameters.copy()
    p[layout["gamma"].index(1, 2, 0)] = 0.0
    p[layout["delta"].index(0, 3)] = -1.0
    problems = validate(Scenario("p", "", scenario.shape, p, scenario.initial_state, scenario.target_radius))
    assert problems == ["parameter gamma must be > 0: gamma[robot=1,body=2,ellipse=0] = 0",
                        "parameter delta must be > 0: delta[robot=0,h=3] = -1"]
    short = Scenario("p", "", scenario.shape, scenario.parameters, scenario.initial_state[:-1],
                     scenario.target_radius)
    assert validate(short) == ["initial_state: expected 18 values for mm_N2_n2_q1_z1, got shape (17,)"]


# ------------------------------------------------------------ random scenarios

@pytest.mark.parametrize("shape_tuple", [(1, 1, 0, 0), (2, 3, 1, 0), (3, 2, 4, 2), (4, 3, 7, 7), (5, 4, 0, 6)])
def test_random_scenarios_are_feasible_and_seeded(shape_tuple):
    shape = mmgen.Shape(*shape_tuple)
    for seed in (0, 1, 2):
        scenario = random_scenario(shape, seed)
        assert scenario.shape == shape and validate(scenario) == []
        # each robot starts at rest and has somewhere to go
        rs, view = shape.robot_state_size, scenario.view()
        for i in range(shape.N):
            state = scenario.initial_state[i * rs:(i + 1) * rs]
            assert np.all(state[shape.n + 3:] == 0)
            assert math.dist(state[:2], view.target(i)) > 2.0
    np.testing.assert_array_equal(random_scenario(shape, 5).parameters, random_scenario(shape, 5).parameters)
    assert not np.array_equal(random_scenario(shape, 5).initial_state, random_scenario(shape, 6).initial_state)


# ------------------------------------------------------------ the command

def test_command_writes_the_paper_scenario(tmp_path):
    proc = run_mmgen("scenario", "-o", tmp_path / "paper.toml", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stdout and "mmgen simulate" in proc.stdout
    loaded = load_scenario(tmp_path / "paper.toml")
    np.testing.assert_array_equal(loaded.parameters, paper_scenario().parameters)
    np.testing.assert_array_equal(loaded.initial_state, paper_scenario().initial_state)


def test_command_writes_a_random_scenario_of_the_shape(tmp_path):
    proc = run_mmgen("scenario", "--random", "--robots", 2, "--links", 4, "--ellipses", 3, "--rods", 0,
                     "--seed", 11, "-o", tmp_path / "r.toml", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    loaded = load_scenario(tmp_path / "r.toml")
    assert loaded.shape == mmgen.Shape(2, 4, 3, 0)
    np.testing.assert_array_equal(loaded.parameters, random_scenario(mmgen.Shape(2, 4, 3, 0), 11).parameters)


def test_command_without_output_prints_the_toml(tmp_path):
    proc = run_mmgen("scenario", cwd=tmp_path)
    assert proc.returncode == 0
    assert scenario_from_toml(proc.stdout).name == "paper"


def test_command_check_lists_every_problem_and_exits_2(tmp_path, solver_dir):
    bad = tmp_path / "bad.toml"
    bad.write_text(to_toml(edited(**{"robot.0.v": 9.0, "robot.1.target": [30.0, 3.0]})))
    proc = run_mmgen("scenario", "--check", bad, "--solver-dir", solver_dir, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines == [f"{bad}: robot 1 v = 9: its size must be below vmax = 5",
                     f"{bad}: robot 2 target (30, 3) is outside the workspace [0, 20] x [0, 12]",
                     f"{bad}: 2 problems"]
    good = tmp_path / "good.toml"
    good.write_text(to_toml(base_document()))
    proc = run_mmgen("scenario", "--check", good, "--solver-dir", solver_dir, cwd=tmp_path)
    assert proc.returncode == 0 and "ok" in proc.stdout, proc.stderr


@pytest.mark.parametrize("args, message", [
    (["--paper", "--robots", "3"], "the paper's scenario has the fixed shape N=4, n=3, q=7, z=7"),
    (["--seed", "2"], "--seed goes with --random"),
    (["--random", "--links", "0"], "argument --links/-n: expected an integer >= 1, got 0"),
    (["--check", "nowhere.toml"], "nowhere.toml: the scenario file does not exist"),
])
def test_command_bad_input_is_one_line_exit_2(tmp_path, args, message):
    proc = run_mmgen("scenario", *args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and (lines[0].startswith(f"mmgen scenario: error: {message}")
                                or lines[0] == message), proc.stderr


def test_command_replaces_an_existing_output_like_every_command(tmp_path):
    target = tmp_path / "s.toml"
    target.write_text("an older file")
    proc = run_mmgen("scenario", "-o", target, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert load_scenario(target).name == "paper"
    # --force is still accepted (scripts written for the old refusal keep working) and changes nothing
    assert run_mmgen("scenario", "--example", "-o", target, "--force", cwd=tmp_path).returncode == 0
    assert load_scenario(target).name == "two robots"
    assert [p.name for p in tmp_path.iterdir()] == ["s.toml"]      # no temporary left beside it


def test_the_shipped_example_is_valid_and_converges(tmp_path, solver_dir):
    from mmgen.runtime.run import simulate as sim
    from mmgen.runtime.commands.scenario import example_text

    proc = run_mmgen("scenario", "--example", "-o", tmp_path / "two.toml", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "two.toml").read_text() == example_text()
    scenario = load_scenario(tmp_path / "two.toml")
    assert scenario.shape == mmgen.Shape(2, 2, 1, 1)
    assert [scenario.view().gamma(1, m, 0) for m in range(3)] == [0.3, 0.6, 0.9]   # the per-robot override
    result = sim.simulate(scenario, "c", solver_output=solver_dir)
    assert result.status == "arrived", result.message                   # measured t = 25.2
    assert all(values.min() > 0 for values in result.clearance.values())


def test_a_large_weight_table_is_written_one_row_per_line():
    """sigma of a robot with 3 bodies x 4 rods (12 > 8 values): one body per line, so the file reads and diffs
    by row; the 3 x 2 gamma table stays on one line."""
    scenario = random_scenario(mmgen.Shape(3, 2, 2, 4), 7)
    text = scenario_to_toml(scenario)
    block = text[text.index("sigma = [\n"):]
    rows = block.split("\n")[1:4]
    sigma = oracle.unpack(scenario.shape.as_tuple(), scenario.parameters).sigma[0]     # robot 1's table
    for m, row in enumerate(rows):
        assert row == "    [" + ", ".join(repr(float(v)) for v in sigma[m]) + "],"
    assert block.split("\n")[4] == "]"
    assert re.search(r"^gamma = \[\[[^\n]*\]\]$", text, re.M)
