"""Scenario files of a fleet whose robots differ in size and limits (issue 21, item 1).

One value in [geometry] or [limits] means every robot (the files of before read
as before); a list of N gives each robot its own.  Expected values are written
here by hand from the document.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import oracle
from mmgen.runtime.scenario import scenario_from_toml, scenario_to_toml

from test_toml_format import base_document, edited, problems_of, to_toml


def fleet_document() -> dict:
    """The base document's two robots, robot 2 smaller and slower in every geometry and limit field."""
    return edited(**{"geometry.platform_length": [1.0, 0.7], "geometry.platform_width": [0.6, 0.4],
                     "geometry.links": [[0.5, 0.5], [0.3, 0.4]],
                     "geometry.clearance": [[0.1, 0.1, 0.1], [0.05, 0.06, 0.07]],
                     "limits.vmax": [5.0, 2.0], "limits.phi_max": [0.7, 0.5],
                     "limits.wmax": [[5.0, 5.0], [3.0, 2.5]], "limits.limit_floor": [0.0, 0.2]})


def test_each_robot_reads_its_own_geometry_and_limits():
    view = scenario_from_toml(to_toml(fleet_document())).view()
    one, two = view.robot(0), view.robot(1)
    assert (one.link_length, one.platform_width, one.clearance) == ([1.0, 0.5, 0.5], 0.6, [0.1, 0.1, 0.1])
    assert (two.link_length, two.platform_width, two.clearance) == ([0.7, 0.3, 0.4], 0.4, [0.05, 0.06, 0.07])
    assert (one.vmax, one.phi_max, one.wmax, one.limit_floor) == (5.0, 0.7, [5.0, 5.0], 0.0)
    assert (two.vmax, two.phi_max, two.wmax, two.limit_floor) == (2.0, 0.5, [3.0, 2.5], 0.2)


def test_the_radii_of_each_robot_follow_its_own_geometry():
    """r_0 = sqrt((l_0 + 2 e1)^2 + (b_0 + 2 e2)^2) / 2, r_1 = l_1 / 2, r_2 = l_2 / 2 + e3, by hand."""
    scenario = scenario_from_toml(to_toml(fleet_document()))
    P = oracle.unpack(scenario.shape.as_tuple(), scenario.parameters)
    assert oracle.radii(P.robot(0)) == pytest.approx([0.5 * math.hypot(1.2, 0.8), 0.25, 0.35], rel=1e-15)
    assert oracle.radii(P.robot(1)) == pytest.approx([0.5 * math.hypot(0.8, 0.52), 0.15, 0.27], rel=1e-15)


def test_one_value_means_every_robot_as_before():
    uniform = scenario_from_toml(to_toml(base_document()))
    spelled_out = scenario_from_toml(to_toml(edited(**{
        "geometry.platform_length": [1.0, 1.0], "geometry.links": [[0.5, 0.5], [0.5, 0.5]],
        "limits.vmax": [5.0, 5.0], "limits.wmax": [[5.0, 5.0], [5.0, 5.0]]})))
    assert np.array_equal(uniform.parameters, spelled_out.parameters)
    # and the writer gives back the one-value form of before for a uniform fleet
    text = scenario_to_toml(spelled_out)
    assert "platform_length = 1.0  # l_0" in text and "links = [0.5, 0.5]  # l_1..l_2" in text
    assert text == scenario_to_toml(uniform)


def test_a_fleet_file_round_trips_exactly():
    scenario = scenario_from_toml(to_toml(fleet_document()))
    text = scenario_to_toml(scenario)
    assert "vmax = [\n    5.0,\n    2.0,\n]" in text
    again = scenario_from_toml(text)
    assert np.array_equal(again.parameters, scenario.parameters)
    assert scenario_to_toml(again) == text


@pytest.mark.parametrize("path, value, message", [
    ("limits.vmax", [5.0, 2.0, 1.0],
     "[limits] vmax: expected one value for every robot or a list of 2 (one per robot), got a list of 3"),
    ("limits.vmax", [5.0, -2.0], "[limits] vmax robot 2: expected a number > 0, got -2"),
    ("limits.phi_max", [0.7, 2.0], "[limits] phi_max robot 2: expected a steering angle in (0, pi/2) rad, got 2"),
    ("geometry.platform_width", [0.6, 0.0], "[geometry] platform_width robot 2: expected a number > 0, got 0"),
    ("geometry.clearance", [[0.1, 0.1, 0.1], [0.1, 0.1]],
     "[geometry] clearance robot 2: expected a list of 3 numbers (e1, e2, e3), got 2 numbers"),
    ("limits.wmax", [[5.0, 5.0], [5.0, "fast"]], "[limits] wmax robot 2[1]: expected a number > 0, got the string 'fast'"),
    ("limits.limit_floor", [0.0, -1.0], "[limits] limit_floor robot 2: expected a number >= 0, got -1"),
    ("geometry.links", [[0.5, 0.5], [0.5, -0.5]], "[geometry] links robot 2[1]: expected a number > 0, got -0.5"),
    ("geometry.links", [[0.5, 0.5], [0.5, 0.5], [0.5, 0.5]],
     "[geometry] links: expected a flat list l_1..l_n (every robot) or 2 lists (one per robot), got 3 lists"),
    # the hostile pass of session 4: these named no robot, or said the wrong thing
    ("limits.vmax", [[5.0], 2.0], "[limits] vmax robot 1: expected a number > 0, got a list of 1"),
    ("limits.phi_max", [0.7, [0.5, 0.5]],
     "[limits] phi_max robot 2: expected a steering angle in (0, pi/2) rad, got a list of 2"),
    ("limits.wmax", [[5.0, 5.0], 3.0],
     "[limits] wmax robot 2: expected a list of 2 numbers (w_1..w_n limits), got the number 3.0"),
    ("geometry.links", [[0.5, 0.5], []],
     "[geometry] links robot 2: expected a list of n >= 1 link lengths l_1..l_n, got a list of 0"),
    ("geometry.clearance", [0.1, 0.05],
     "[geometry] clearance: expected a list of 3 numbers (e1, e2, e3) for every robot, got 2 numbers; one list "
     "per robot is a list of 2 lists"),
    ("geometry.links", [[], []],
     "[geometry] links robot 1: expected a list of n >= 1 link lengths l_1..l_n, got a list of 0"),
])
def test_a_bad_per_robot_value_names_the_robot_and_the_field(path, value, message):
    assert message in problems_of(edited(**{path: value}))


def test_scenario_check_names_the_robot_of_a_list_where_a_number_belongs(tmp_path):
    from support import run_mmgen

    (tmp_path / "fleet.toml").write_text(to_toml(edited(**{"limits.vmax": [5.0, [2.0]]})))
    proc = run_mmgen("scenario", "--check", "fleet.toml", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip() == "fleet.toml: [limits] vmax robot 2: expected a number > 0, got a list of 1"


def test_robots_with_different_numbers_of_links_need_their_own_weights_and_limits():
    """A 2-link and a 1-link robot: the base document's shared beta (4 numbers), a flat wmax list and
    robot 2's delta (4) fit robot 1 only; each problem names the link count or the robot."""
    problems = problems_of(edited(**{"geometry.links": [[0.5, 0.5], [0.5]], "limits.wmax": [5.0, 5.0],
                                     "robot.1.theta": [math.pi, 0.0]}))
    assert "[limits] wmax: the robots have different numbers of links (2,1): expected one number for every " \
           "link of every robot, or one list per robot" in problems
    assert any(p.startswith("[weights] (robots of 1 link) beta: expected one number (every entry); or 3 numbers")
               for p in problems), problems
    assert any(p.startswith("robot 2 [robot.weights] delta: expected one number (every entry); or 3 numbers")
               for p in problems), problems
    assert not any(p.startswith("[weights] (robots of 2 links)") for p in problems), problems


def mixed_document() -> dict:
    """The base document with robot 2 a 1-link robot: its own links, wmax, theta, beta and delta."""
    return edited(**{**_mixed_edits(),
                     "robot.1.weights": {"delta": [20.0, 25.0, 30.0], "beta": [50.0, 40.0, 30.0]}})


def test_a_file_of_robots_with_different_numbers_of_links_reads_each_robot_as_written():
    from mmgen.layout import parameter_layout, parameter_padding

    scenario = scenario_from_toml(to_toml(mixed_document()))
    shape, view = scenario.shape, scenario.view()
    assert (shape.N, shape.links, shape.q, shape.z) == (2, (2, 1), 1, 1)
    one, two = view.robot(0), view.robot(1)
    assert (one.link_length, one.wmax) == ([1.0, 0.5, 0.5], [5.0, 4.0])
    assert (two.link_length, two.wmax) == ([1.0, 0.4], [3.0])
    layout, p = parameter_layout(shape), np.asarray(scenario.parameters)
    # p is padded to the 2-link robot: robot 2's third body, second link, fourth speed ... are 0
    assert layout["link_length"].view(p).tolist() == [[1.0, 0.5, 0.5], [1.0, 0.4, 0.0]]
    assert layout["beta"].view(p).tolist() == [[60.0] * 4, [50.0, 40.0, 30.0, 0.0]]
    assert layout["delta"].view(p).tolist() == [[30.0] * 4, [20.0, 25.0, 30.0, 0.0]]
    assert layout["gamma"].view(p)[1].tolist() == [[0.5], [0.5], [0.0]]
    assert np.all(p[list(parameter_padding(shape))] == 0.0) and len(parameter_padding(shape)) > 0
    # the state is ragged: (x, y, th_0..th_2, v, w_0..w_2) then (x, y, th_0, th_1, v, w_0, w_1)
    assert shape.robot_state_starts == (0, 9) and scenario.initial_state.size == 16
    assert scenario.initial_state[9:].tolist() == [16.0, 9.0, math.pi, 0.0, 0.0, 0.0, 0.0]


def test_a_mixed_fleet_is_written_back_exactly():
    scenario = scenario_from_toml(to_toml(mixed_document()))
    again = scenario_from_toml(scenario_to_toml(scenario))
    assert again.shape == scenario.shape
    assert np.array_equal(again.parameters, scenario.parameters)
    assert np.array_equal(again.initial_state, scenario.initial_state)


def test_the_start_check_uses_each_robots_own_limits():
    """v = 3 is allowed for robot 1 (vmax 5) and refused for robot 2 (vmax 2), with robot 2's limit."""
    doc = fleet_document()
    doc["robot"][0]["v"] = 3.0
    doc["robot"][1]["v"] = 3.0
    problems = problems_of(doc)
    assert problems == ["robot 2 v = 3: its size must be below vmax = 2"]


def test_each_robot_is_drawn_with_its_own_bodies():
    """Robot 2 of the fleet (l = (0.7, 0.3, 0.4), b0 = 0.4) at its start: heading pi, th = (pi, 0, pi/2),
    end-effector (16, 9). By hand: link 2 along -y from (16, 9.4), link 1 along -x from (16.3, 9.4),
    platform centre 0.35 beyond the front axle (16.3, 9.4): (16.65, 9.4)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from mmgen.runtime import plots

    scenario = scenario_from_toml(to_toml(fleet_document()))
    workspace = plots.Workspace.from_scenario(scenario)
    figure = Figure()
    FigureCanvasAgg(figure)
    drawing = plots.RobotDrawing(figure.add_subplot(), workspace, 1, scenario.initial_state)
    np.testing.assert_allclose([tuple(c.center) for c in drawing.circles],
                               [(16.65, 9.4), (16.15, 9.4), (16.0, 9.2)], atol=1e-12)
    np.testing.assert_allclose([c.radius for c in drawing.circles],
                               [0.5 * math.hypot(0.8, 0.52), 0.15, 0.27], atol=1e-12)
    corners = np.asarray(drawing.platform.get_xy())[:4]
    np.testing.assert_allclose(sorted(map(tuple, corners.round(12))),
                               [(16.3, 9.2), (16.3, 9.6), (17.0, 9.2), (17.0, 9.6)], atol=1e-12)


def test_the_mixed_fleet_example_of_the_docs_arrives(tmp_path, solver_dir):
    """examples/mixed_fleet.toml (docs/mixed_fleets.md): four robots of three sizes among the paper's
    obstacles, run as a user runs it; every robot arrives and no avoidance value reaches 0."""
    from mmgen.runtime.result import load_result
    from support import REPO, run_mmgen

    example = REPO / "examples" / "mixed_fleet.toml"
    proc = run_mmgen("simulate", example, "-o", tmp_path / "fleet.npz", "--solver-dir", solver_dir, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = load_result(tmp_path / "fleet.npz")
    assert result.status == "arrived", result.message              # measured: t = 67.26
    assert all(values.min() > 0 for values in result.clearance.values())
    view = result.scenario.view()
    assert len({tuple(robot.link_length) for robot in view.robots()}) == 3     # three sizes of robot
    assert [robot.vmax for robot in view.robots()] == [5.0, 5.0, 4.0, 3.0]


def test_detours_use_each_robots_own_length_and_rest_speeds(solver_dir):
    """A detour's waypoints lie a robot's length beyond a rod's end, and a robot rests below
    REST_SPEED of its limits: robot 2's own (length 0.7 + 0.3 + 0.4, vmax 2, ...), not robot 1's."""
    from mmgen.runtime.run.detours import REST_SPEED, DetourPlanner
    from mmgen.runtime.solvers import load_solver

    scenario = scenario_from_toml(to_toml(fleet_document()))
    planner = DetourPlanner(scenario.shape, scenario, load_solver(scenario.shape, solver_dir), 1)
    assert planner.lengths == pytest.approx([2.0, 1.4], rel=1e-15)
    np.testing.assert_allclose(planner.speed_limits[1], REST_SPEED * np.array([2.0, 2.0 * math.tan(0.5) / 0.7,
                                                                               3.0, 2.5]), rtol=1e-15)


def test_a_mixed_fleets_phi_blocks_of_the_wrong_shape_are_refused_in_words():
    """Robot 2 (1 link, 2 bodies) against robot 1 (3 bodies): a block of 2 rows of 3, not 3 x 3."""
    problems = problems_of(edited(**{**_mixed_edits(), "robot.1.weights": {
        "delta": [20.0, 25.0, 30.0], "beta": [50.0, 40.0, 30.0],
        "phi": [[[0.1] * 3] * 3, 0.1]}}))
    assert problems == ["robot 2 [robot.weights] phi[0]: expected one number; or 2 rows of 3 (this robot's body x "
                        "robot 1's body); got an array of shape 3 x 3"]


def test_a_mixed_fleet_with_phi_blocks_of_their_own_values_is_written_back_exactly():
    blocks = [[[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]], [[0.7, 0.8], [0.9, 1.0]]]     # robot 2 x robot 1, x itself
    scenario = scenario_from_toml(to_toml(edited(**{**_mixed_edits(), "robot.1.weights": {
        "delta": [20.0, 25.0, 30.0], "beta": [50.0, 40.0, 30.0], "phi": blocks}})))
    from mmgen.layout import parameter_layout

    phi = parameter_layout(scenario.shape)["phi"].view(np.asarray(scenario.parameters))
    assert phi[1, 0, :2, :3].tolist() == blocks[0] and phi[1, 0, 2].tolist() == [0.0, 0.0, 0.0]
    again = scenario_from_toml(scenario_to_toml(scenario))
    assert np.array_equal(again.parameters, scenario.parameters)


def test_a_bad_links_list_is_said_once_the_rest_checked_against_each_robots_theta():
    """links of robot 2 empty: the other fields are read against the counts the thetas were written
    with (2 and 1), so only the links line is said."""
    doc = mixed_document()
    doc["geometry"]["links"] = [[0.5, 0.5], []]
    assert problems_of(doc) == ["[geometry] links robot 2: expected a list of n >= 1 link lengths l_1..l_n, "
                                "got a list of 0"]


def _mixed_edits() -> dict:
    return {"geometry.links": [[0.5, 0.5], [0.4]], "limits.wmax": [[5.0, 4.0], [3.0]], "weights.beta": 60.0,
            "robot.1.theta": [math.pi, 0.0]}


def test_a_shorter_robots_target_needs_room_for_its_own_last_link():
    """Robot 2 of the mixed document: one link of 0.4, e3 = 0.1, target radius 0.2: its target needs
    0.2 + 0.4 + 0.1 = 0.7 from every wall (by hand), not 0.3 (the padded slot past its arm is 0)."""
    from mmgen.runtime.scenario import target_clearance_radius

    doc = mixed_document()
    scenario = scenario_from_toml(to_toml(doc))
    assert target_clearance_radius(scenario).tolist() == pytest.approx([0.2 + 0.5 + 0.1, 0.2 + 0.4 + 0.1])
    doc["robot"][1]["target"] = [0.65, 9.0]
    assert any("robot 2" in p and "0.7" in p for p in problems_of(doc)), problems_of(doc)


def test_a_mixed_fleets_shared_phi_is_one_number():
    """A list in [weights] phi would read as one block per other robot for every robot, where every
    other list of N in a file is one value per robot: it is refused."""
    doc = mixed_document()
    doc["weights"]["phi"] = [0.1, 0.2]
    problems = problems_of(doc)
    assert problems and all(p.startswith("[weights] (robots of") and " phi: expected one number" in p
                            for p in problems), problems
