"""Figures of a run: the bodies are drawn where the model puts them, every PNG and the GIF are written."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

import mmgen
from support import run_mmgen
from mmgen.layout import parameter_layout
from mmgen.runtime import plots
from mmgen.runtime.scenario import Scenario, random_scenario, scenario_to_toml
from mmgen.runtime.result import load_result
from mmgen.runtime.solvers import load_solver
from mmgen.runtime.result import SimulationResult
from mmgen.runtime.run.simulate import simulate

SHAPE = (2, 2, 1, 1)
PER_ROBOT = ["platform_velocities", "link_velocities", "orientations", "platform_controls", "link_controls"]


@pytest.fixture(scope="module")
def run(solver_dir):
    """A real run: a random feasible scenario (its robots arrive by t ~ 18) through the C integrator."""
    result = simulate(random_scenario(mmgen.Shape(*SHAPE), seed=0), method="c", solver_output=solver_dir)
    assert result.status == "arrived"
    assert result.t.size > plots.MAX_FRAMES, "the run should be longer than the animation's frame cap"
    return result


def one_robot_scenario():
    """One 2-link robot, l_0 = 0.8, b_0 = 0.5, l_1 = l_2 = 0.5, e = (0.05, 0.05, 0.1)."""
    shape = mmgen.Shape(1, 2, 0, 0)
    layout = parameter_layout(shape)
    p = np.zeros(layout.size)
    for name, value in {"eta": [10, 8], "link_length": [0.8, 0.5, 0.5], "platform_width": 0.5,
                        "clearance": [0.05, 0.05, 0.1], "vmax": 1, "phi_max": 0.7, "wmax": [1, 1],
                        "target": [7, 6]}.items():
        field = layout[name]
        p[field.offset:field.offset + field.size] = value
    return Scenario(name="one robot", description="", shape=shape, parameters=p,
                    initial_state=np.zeros(shape.state_size), target_radius=np.array([0.4]))


def test_bodies_are_drawn_where_the_kinematics_put_them():
    # End-effector at (3, 2), th = (0, pi/2, -pi/2): platform heading +x, link 1 up, link 2 along +x.
    # By hand: link 2 spans (2.5, 2)-(3, 2), link 1 (2.5, 1.5)-(2.5, 2), the front axle is at (2.5, 1.5)
    # and the platform centre 0.4 behind it at (2.1, 1.5).
    scenario = one_robot_scenario()
    state = [3.0, 2.0, 0.0, math.pi / 2, -math.pi / 2, 0.0, 0.0, 0.0, 0.0]
    workspace = plots.Workspace.from_scenario(scenario)
    figure = Figure()
    FigureCanvasAgg(figure)
    drawing = plots.RobotDrawing(figure.add_subplot(), workspace, 0, state)

    centres = [tuple(c.center) for c in drawing.circles]
    np.testing.assert_allclose(centres, [(2.1, 1.5), (2.5, 1.75), (2.75, 2.0)], atol=1e-12)
    radii = [c.radius for c in drawing.circles]
    np.testing.assert_allclose(radii, [0.5 * math.hypot(0.9, 0.6), 0.25, 0.35], atol=1e-12)
    corners = np.asarray(drawing.platform.get_xy())[:4]
    np.testing.assert_allclose(sorted(map(tuple, corners.round(12))),
                               [(1.7, 1.25), (1.7, 1.75), (2.5, 1.25), (2.5, 1.75)], atol=1e-12)
    arm = np.column_stack(drawing.links.get_data())
    np.testing.assert_allclose(arm, [(2.5, 1.5), (2.5, 2.0), (3.0, 2.0)], atol=1e-12)


def test_platform_rectangle_turns_with_the_heading():
    # heading 90 degrees: the 0.8 x 0.5 rectangle stands upright around its centre
    corners = plots.platform_outline((1.0, 1.0), math.pi / 2, 0.8, 0.5)
    np.testing.assert_allclose(corners, [(1.25, 0.6), (1.25, 1.4), (0.75, 1.4), (0.75, 0.6)], atol=1e-12)


def test_snapshot_times_are_evenly_spread_and_keep_both_ends():
    t = np.linspace(0.0, 10.0, 201)
    idx = plots.sample_indices(t, 5)
    np.testing.assert_allclose(t[idx], [0.0, 2.5, 5.0, 7.5, 10.0])
    short = np.array([0.0, 1.0, 2.0])
    assert list(plots.sample_indices(short, 5)) == [0, 1, 2]


def test_robot_figures_plot_the_columns_the_state_layout_names():
    # Every state column j holds the constant j + 1, every control column c holds 100 + c, so a
    # curve's value tells which column it came from. Robot 2 of (2 robots, 2 links) owns state
    # columns 9..17 = (x, y, th_0, th_1, th_2, v, w_0, w_1, w_2) and controls 4..7 = (u_1 .. u_4).
    shape = mmgen.Shape(*SHAPE)
    K = 3
    result = SimulationResult(
        t=np.arange(K, dtype=float), states=np.tile(np.arange(1.0, shape.state_size + 1), (K, 1)),
        controls=np.tile(100.0 + np.arange(shape.N * (shape.n + 2)), (K, 1)), lyapunov=np.ones(K),
        clearance={}, status="end_time", message="", arrival_time=np.full(shape.N, np.nan),
        final_error=np.zeros(shape.N), scenario=random_scenario(shape, seed=0), method="test", wall_time=0.0)
    expected = {
        "robot2_platform_velocities.png": [15, 16],          # v_2, w_20
        "robot2_link_velocities.png": [17, 18],              # w_21, w_22
        "robot2_orientations.png": [12, 13, 14],             # th_20, th_21, th_22
        "robot2_platform_controls.png": [104, 105],          # u_21, u_22
        "robot2_link_controls.png": [106, 107],              # u_23, u_24
    }
    figures = {f"{name}.png": figure for name, figure in plots.robot_figures(result, 1)}
    assert list(figures) == list(expected)
    for name, values in expected.items():
        curves = [line for line in figures[name].axes[0].get_lines()
                  if not line.get_label().startswith(("_", "limit"))]
        assert [float(line.get_ydata()[0]) for line in curves] == values, name
    x, y = plots.end_effector_path(shape, result.states, 1)
    assert (x[0], y[0]) == (10.0, 11.0)


def expected_pixels(kind, dpi=plots.DPI):
    width, height = plots.FIGURE_SIZE[kind] if kind in plots.FIGURE_SIZE else kind
    return round(width * dpi), round(height * dpi)


def figure_kind(name, shape, eta=None):
    if name == "overview.png":
        columns = min(plots.OVERVIEW_COLUMNS, shape.N)
        return plots.OVERVIEW_TILE[0] * columns, plots.OVERVIEW_TILE[1] * -(-shape.N // columns)
    if name == "workspace.png" and eta is not None:
        return plots.scene_size(plots.FIGURE_SIZE["workspace"], eta, "workspace")
    return {"workspace.png": "workspace", "clearances.png": "clearances", "lyapunov.png": "lyapunov"}.get(
        name, "lyapunov" if name.endswith("orientations.png") else "series")


def test_plot_run_writes_every_figure(run, solver_dir, tmp_path):
    groups = []
    paths = plots.plot_run(run, tmp_path / "figures",
                           progress=lambda group, written: groups.append((group, len(written))))
    names = [p.name for p in paths]
    assert names == ["workspace.png", "lyapunov.png", "clearances.png", "overview.png"] + [
        f"robot{r}_{kind}.png" for r in (1, 2) for kind in PER_ROBOT]
    assert groups == [("workspace", 1), ("lyapunov", 1), ("clearances", 1), ("overview", 1), ("robots", 10)]
    for path in paths:
        with Image.open(path) as image:
            assert image.format == "PNG"
            assert image.size == expected_pixels(figure_kind(path.name, run.scenario.shape,
                                                             run.scenario.view().eta)), path.name


@pytest.fixture
def drawn_figures(monkeypatch):
    """Every Figure the plots module saves, by file name (the saving itself still happens)."""
    figures = {}
    save = plots.canvas.save_figure

    def capture(figure, path, *args, **kwargs):
        figures[Path(path).name] = figure
        return save(figure, path, *args, **kwargs)

    monkeypatch.setattr(plots.canvas, "save_figure", capture)
    return figures


def curves(figure):
    return [line for ax in figure.axes for line in ax.get_lines() if not line.get_label().startswith("_")]


def test_workspace_png_has_each_robots_path_where_the_saved_trajectory_says(run, tmp_path, drawn_figures):
    """Map the saved end-effector positions through the axes into pixels; the robot's colour must be there."""
    path = plots.plot_workspace(run, tmp_path / "workspace.png")
    ax = drawn_figures["workspace.png"].axes[0]
    pixels = np.asarray(Image.open(path).convert("RGB")).astype(int)
    height = pixels.shape[0]
    shape = run.scenario.shape
    for i in range(shape.N):
        colour = np.round(np.array(plots.robot_colour(i)[:3]) * 255).astype(int)
        x, y = plots.end_effector_path(shape, run.states, i)
        np.testing.assert_array_equal(x, run.states[:, i * shape.robot_state_size])
        # skip the name label at the start and the target disk (drawn over the path's end)
        target = run.scenario.view().target(i)
        away = np.hypot(x - target[0], y - target[1]) > 2 * run.scenario.target_radius[i]
        points = ax.transData.transform(np.column_stack([x, y])[away][5::5])
        assert len(points) >= 5
        hits = 0
        for px, py in points:
            col, row = int(round(px)), int(round(height - py))
            patch = pixels[row - 2:row + 3, col - 2:col + 3].reshape(-1, 3)
            hits += bool(np.any(np.all(np.abs(patch - colour) <= 12, axis=1)))
        assert hits >= 0.9 * len(points), f"robot {i + 1}: its colour at {hits} of {len(points)} path points"
        # and not where robot i never went: the path mirrored through the workspace centre
        eta1, eta2 = run.scenario.view().eta
        mirrored = ax.transData.transform(np.column_stack([eta1 - x, eta2 - y])[away][5::5])
        misses = sum(bool(np.any(np.all(np.abs(pixels[int(round(height - py)) - 2:int(round(height - py)) + 3,
                                                      int(round(px)) - 2:int(round(px)) + 3].reshape(-1, 3)
                                                 - colour) <= 12, axis=1))) for px, py in mirrored)
        assert misses < 0.5 * len(mirrored)


def test_lyapunov_and_clearance_figures_plot_the_saved_series(run, tmp_path, drawn_figures):
    """The curves pass through every saved sample (and, between them, through the step rows)."""
    plots.plot_lyapunov(run, tmp_path / "lyapunov.png")
    plots.plot_clearances(run, tmp_path / "clearances.png")

    def through_samples(line, series):
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        at = np.searchsorted(x, run.t)
        return at.max() < len(x) and np.array_equal(x[at], run.t) and np.array_equal(y[at], series)

    assert any(through_samples(c, run.lyapunov) for c in curves(drawn_figures["lyapunov.png"]))
    figure = drawn_figures["clearances.png"]
    plotted = [c for ax in figure.axes for c in ax.get_lines() if len(c.get_xdata()) > 2]
    for family, series in run.clearance.items():
        assert any(through_samples(c, np.asarray(series, float)) for c in plotted), family


def test_workspace_figure_shows_each_robot_in_its_colour(run, tmp_path):
    path = plots.plot_workspace(run, tmp_path / "workspace.png")
    pixels = np.asarray(Image.open(path).convert("RGB")).reshape(-1, 3).astype(int)
    for i in range(run.scenario.shape.N):
        colour = np.round(np.array(plots.robot_colour(i, run.scenario.shape.N)[:3]) * 255).astype(int)
        matches = np.sum(np.all(np.abs(pixels - colour) <= 2, axis=1))
        assert matches > 200, f"robot {i + 1}'s colour covers only {matches} pixels"


def test_animation_is_a_small_gif_of_moving_robots(run, tmp_path):
    path = plots.animate_run(run, tmp_path / "anim" / "run.gif", max_frames=24)
    with Image.open(path) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == 24
        size = plots.scene_size(plots.ANIMATION_SIZE, run.scenario.view().eta, "animation")
        assert gif.size == tuple(round(s * plots.ANIMATION_DPI) for s in size)
        gif.seek(0)
        first = np.asarray(gif.convert("RGB")).copy()
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"))
    # below the title (which carries the clock): only the scene can differ there
    scene = slice(first.shape[0] // 10, None)
    changed = np.mean(np.any(first[scene] != last[scene], axis=2))
    assert changed > 0.001, "the robots did not move between the first and the last frame"


def test_animation_never_exceeds_the_frame_cap(run, tmp_path):
    path = plots.animate_run(run, tmp_path / "run.gif")
    with Image.open(path) as gif:
        assert gif.n_frames == plots.MAX_FRAMES


def test_simulate_command_writes_the_figures_and_the_animation(solver_dir, tmp_path):
    scenario_file = tmp_path / "small.toml"
    scenario_file.write_text(scenario_to_toml(random_scenario(mmgen.Shape(*SHAPE), seed=1)))
    figures = tmp_path / "figures"
    done = run_mmgen("simulate", scenario_file, "--plots", figures, "--animate", "--quiet",
                     "--solver-dir", solver_dir, "--output", tmp_path / "run.npz", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    written = sorted(p.name for p in figures.iterdir())
    assert written == sorted(["animation.gif", "workspace.png", "lyapunov.png", "clearances.png", "overview.png"] + [
        f"robot{r}_{kind}.png" for r in (1, 2) for kind in PER_ROBOT])
    for path in figures.iterdir():
        with Image.open(path) as image:
            assert image.format == ("GIF" if path.suffix == ".gif" else "PNG")
    # the files show the saved run: redrawn from run.npz they are the same bytes
    saved = load_result(tmp_path / "run.npz")
    for name, draw in (("workspace.png", plots.plot_workspace), ("lyapunov.png", plots.plot_lyapunov)):
        assert draw(saved, tmp_path / name).read_bytes() == (figures / name).read_bytes(), name


def test_same_run_gives_byte_identical_files(run, tmp_path):
    first = [plots.plot_workspace(run, tmp_path / "a.png"), plots.animate_run(run, tmp_path / "a.gif", 12)]
    second = [plots.plot_workspace(run, tmp_path / "b.png"), plots.animate_run(run, tmp_path / "b.gif", 12)]
    for a, b in zip(first, second):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_control_figures_show_the_peak_at_its_true_height(run):
    """The curves come from the solution (grid samples, every step, located extrema): the highest |u| a
    control figure draws is the run's exact peak, which the 0.1 samples alone miss."""
    shape = run.scenario.shape
    for i in range(shape.N):
        figures = dict(plots.robot_figures(run, i))
        drawn = []
        for name in (f"robot{i + 1}_platform_controls", f"robot{i + 1}_link_controls"):
            ax = figures[name].axes[0]
            drawn += [np.abs(line.get_ydata()).max() for line in ax.get_lines()
                      if not line.get_label().startswith("_") and "arrives" not in line.get_label()]
        peak = run.account.peak_control(i).value
        assert max(drawn) == pytest.approx(peak, rel=1e-9)
        ns = shape.n + 2
        assert np.abs(run.controls[:, i * ns:(i + 1) * ns]).max() < peak


def test_clearance_panels_share_one_scale_with_the_zero_line(run):
    figure = plots.clearance_figure(run)
    line = plots.timeline(run)
    drawn = [ax for ax in figure.axes if ax.get_lines()]
    assert len(drawn) == len(line.clearance)
    for ax in drawn:
        assert ax.get_yscale() == "linear" and ax.get_ylim()[0] <= 0.0
        assert any(np.all(np.asarray(l.get_ydata()) == 0.0) for l in ax.get_lines())   # the zero line
    for family, values in line.clearance.items():
        e = run.account.family_minimum()[family]
        # the curve (solution rows) reaches the exact minimum and never dips below it
        assert values.min() == pytest.approx(e.value, rel=1e-9)


def test_workspace_numbers_obstacles_and_marks_targets():
    scenario = random_scenario(mmgen.Shape(3, 2, 2, 2), seed=0)
    workspace = plots.Workspace.from_scenario(scenario)
    figure = Figure()
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    plots.draw_environment(ax, workspace)
    texts = sorted(t.get_text() for t in ax.texts)
    assert texts == sorted(["E1", "E2", "R1", "R2", "T1", "T2", "T3"])
    # the "ellipse 2" / "rod 1" the summary names sit where the model puts them
    label = {t.get_text(): t.get_position() for t in ax.texts}
    np.testing.assert_allclose(label["E2"], workspace.ellipses[1][:2])
    a1, b1, a2, b2 = workspace.rods[0]
    np.testing.assert_allclose(label["R1"], ((a1 + a2) / 2, (b1 + b2) / 2))
    markers = [line for line in ax.get_lines() if line.get_marker() == "X"]
    assert len(markers) == 3 and all(line.get_markersize() >= 8 for line in markers)


def test_robot_colours_stay_distinct_beyond_ten_robots():
    for count in (4, 12, 25, 40):
        colours = np.array([plots.robot_colour(i, count)[:3] for i in range(count)])
        gaps = np.linalg.norm(colours[:, None, :] - colours[None, :, :], axis=2)[np.triu_indices(count, 1)]
        assert gaps.min() > 0.02, (count, gaps.min())


def test_command_figure_format_and_resolution(solver_dir, tmp_path):
    scenario_file = tmp_path / "small.toml"
    scenario_file.write_text(scenario_to_toml(random_scenario(mmgen.Shape(*SHAPE), seed=1)))
    done = run_mmgen("simulate", scenario_file, "--plots", tmp_path / "svg", "--format", "svg", "--output-interval",
                     "0.5", "--solver-dir", solver_dir, "--output", tmp_path / "run.npz", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(p.suffix for p in (tmp_path / "svg").iterdir()) == [".svg"] * 14
    assert "figures: robots (10 files)" in done.stderr
    result = load_result(tmp_path / "run.npz")
    np.testing.assert_allclose(np.diff(result.t[:-1]), 0.5)
    path = plots.plot_lyapunov(result, tmp_path / "l.png", dpi=50)
    with Image.open(path) as image:
        assert image.size == expected_pixels("lyapunov", dpi=50)


def _independent_clearances(shape, avoidance):
    """(N, families) at one state, from describe_avoidance's words alone (not the layout groups the run uses)."""
    from mmgen.layout import AVOIDANCE_FAMILIES
    from mmgen.runtime.base.names import describe_avoidance

    out = np.full((shape.N, len(AVOIDANCE_FAMILIES)), np.inf)
    for k, value in enumerate(avoidance):
        what = describe_avoidance(shape, k)
        for robot in set(what["robots"]):
            c = AVOIDANCE_FAMILIES.index(what["family"])
            out[robot, c] = min(out[robot, c], value)
    return out


def test_each_robots_clearances_are_the_solvers_values_at_every_row(run, solver_dir):
    """result.robot_clearance (grid) and steps["robot_clearance"] are, at each row, robot i's smallest
    avoidance value of each family that concerns it, as the compiled solver's evaluate gives it there."""
    shape = run.scenario.shape
    solver = load_solver(shape, solver_dir)
    p = np.asarray(run.scenario.parameters, float)
    assert run.robot_clearance.shape == (run.t.size, shape.N, 6)
    assert run.steps["robot_clearance"].shape == (run.steps["t"].size, shape.N, 6)
    rows = [(run.states, run.robot_clearance), (run.steps["x"], run.steps["robot_clearance"])]
    for states, clearances in rows:
        for k in sorted({0, 1, len(states) // 2, len(states) - 1}):
            avoidance = solver.evaluate(states[k], p)["avoidance"]
            assert np.array_equal(clearances[k], _independent_clearances(shape, avoidance)), k
    # and the families' minima over the robots are the run's family clearances
    from mmgen.layout import AVOIDANCE_FAMILIES

    for family, values in run.clearance.items():
        assert np.array_equal(run.robot_clearance[:, :, AVOIDANCE_FAMILIES.index(family)].min(axis=1), values)


def test_the_overview_draws_the_results_clearances(run, tmp_path, drawn_figures):
    from mmgen.layout import AVOIDANCE_FAMILIES

    plots.plot_overview(run, tmp_path / "overview.png")
    figure = drawn_figures["overview.png"]
    line = plots.timeline(run)
    shape = run.scenario.shape
    for i in range(shape.N):
        low = figure.axes[2 * i + 1]
        drawn = {l.get_label(): np.asarray(l.get_ydata()) for l in low.get_lines() if not l.get_label().startswith("_")}
        families = [f for f in AVOIDANCE_FAMILIES if f != "robot_pair" or shape.N > 1]
        names = {plots_family_name(f): f for f in families}          # labelled in words, not code names
        assert list(drawn) == list(names)
        drawn = {names[label]: values for label, values in drawn.items()}
        for family, values in drawn.items():
            expected = line.robot_clearance[:, i, AVOIDANCE_FAMILIES.index(family)]
            assert np.array_equal(values, np.where(expected > 0, expected, np.nan), equal_nan=True)


def test_the_overview_of_a_run_saved_without_robot_clearances_says_so(run, tmp_path, drawn_figures):
    """A file of format 1 has no per-robot clearances: the controls are drawn, the clearances' panels say why
    they are empty (the figure never computes them: plots do not call the solver)."""
    import dataclasses

    old = dataclasses.replace(run, robot_clearance=None,
                              steps={k: v for k, v in run.steps.items() if k != "robot_clearance"})
    assert plots.timeline(old).robot_clearance is None
    path = plots.plot_overview(old, tmp_path / "overview.png")
    figure = drawn_figures["overview.png"]
    for i in range(run.scenario.shape.N):
        top, low = figure.axes[2 * i], figure.axes[2 * i + 1]
        assert len(top.get_lines()) >= run.scenario.shape.n + 2
        assert not low.get_lines()
        assert [t.get_text() for t in low.texts] == [plots.NO_CLEARANCES]
    with Image.open(path) as image:
        assert image.size == expected_pixels(figure_kind("overview.png", run.scenario.shape))


def plots_family_name(family: str) -> str:
    from mmgen.runtime.result import FAMILY_NAMES

    return FAMILY_NAMES[family]


# ------------------------------------------------ what a reader needs on each figure (issue 23, item 8)

def test_velocity_figures_draw_each_speed_limit_at_plus_and_minus(run):
    """The limits from the scenario, computed here: vmax, vmax tan(phi_max) / l_0 for w_0, wmax_m per link."""
    view = run.scenario.view().robot(0)                      # robot 1's own limits
    expected = {"platform_velocities": [view.vmax, view.vmax * math.tan(view.phi_max) / view.link_length[0]],
                "link_velocities": list(view.wmax)}
    figures = dict(plots.robot_figures(run, 0))
    for kind, bounds in expected.items():
        ax = figures[f"robot1_{kind}"].axes[0]
        levels = sorted(float(line.get_ydata()[0]) for line in ax.get_lines() if line.get_linestyle() == "--")
        assert np.allclose(levels, sorted([*bounds, *(-b for b in bounds)]), rtol=1e-12), kind   # one pair each
        labels = [line.get_label() for line in ax.get_lines() if line.get_label().startswith("limit")]
        assert len(labels) == len(bounds) and all(f"{b:.3g}" in label for b, label in zip(bounds, labels))
        assert ax.get_ylim()[1] >= max(bounds) and ax.get_ylim()[0] <= -max(bounds)   # the limits are in view


def test_the_overview_labels_its_axes_in_words(run, tmp_path, drawn_figures):
    plots.plot_overview(run, tmp_path / "overview.png")
    figure = drawn_figures["overview.png"]
    shape = run.scenario.shape
    for i in range(shape.N):
        top, low = figure.axes[2 * i], figure.axes[2 * i + 1]
        assert top.get_ylabel() == "|u| (log)" and "avoidance" in low.get_ylabel()
        assert low.get_xlabel() == plots.TIME_LABEL
    texts = [text.get_text() for text in figure.axes[1].get_legend().get_texts()]    # robot 1's clearances
    assert "robot_pair" not in " ".join(texts) and "other robots" in texts


def test_the_gif_plays_at_the_frame_delay_it_states_and_draws_only_the_path_so_far(run, tmp_path):
    from mmgen.runtime.plots.animation import _AnimationFrames
    from mmgen.runtime.plots.scene import Workspace

    path = plots.animate_run(run, tmp_path / "run.gif", max_frames=12)
    with Image.open(path) as gif:
        delays = []
        for k in range(gif.n_frames):
            gif.seek(k)
            delays.append(gif.info["duration"])
    assert delays[:-1] == [70] * (len(delays) - 1) and delays[-1] == 1500
    assert plots.ANIMATION_FPS == pytest.approx(1000 / 70)
    scene = _AnimationFrames(run, Workspace.from_scenario(run.scenario))
    for k in (0, 5, len(run.t) // 2):
        scene.render(k)
        for i, line in enumerate(scene.paths):
            x, y = plots.end_effector_path(run.scenario.shape, run.states[:k + 1], i)
            assert np.array_equal(line.get_xdata(), x) and len(line.get_xdata()) == k + 1


def test_campaign_figures_title_their_rates_and_label_their_counts(monkeypatch, tmp_path):
    """A grid's two levels are two points with their intervals, not a line through values never run."""
    from mmgen.runtime.campaign import report

    drawn = {}
    monkeypatch.setattr(report, "_save", lambda figure, path: drawn.setdefault(Path(path).name, figure))
    rows = [{"limit_floor": value, "success": ok, "status": "arrived" if ok else "stalled", "last_arrival": 5.0,
             "min_clearance": 0.1, "steps": 100, "wall_time": 0.01}
            for value, ok in [(0.0, True), (0.0, True), (0.0, False), (1.0, False), (1.0, False)]]
    report.success_figure(rows, "limit_floor", tmp_path / "success_vs_limit_floor.png", drawn=False)
    ax = drawn["success_vs_limit_floor.png"].axes[0]
    assert ax.get_title() == "success rate against limit_floor (5 runs)"
    data = [line for line in ax.get_lines() if len(line.get_xdata()) == 2]
    assert data and data[0].get_linestyle() == "None"                  # points, no joining line
    assert list(data[0].get_ydata()) == [2 / 3, 0.0]
    report.histograms(rows, tmp_path / "histograms.png")
    assert [a.get_ylabel() for a in drawn["histograms.png"].axes] == ["runs"] * 4


def test_clearance_annotations_stay_inside_their_panels(run):
    """Each panel's exact-minimum note, drawn, lies within its panel's box (it ran past the edge)."""
    figure = plots.clearance_figure(run)
    FigureCanvasAgg(figure).draw()
    renderer = figure.canvas.get_renderer()
    notes = 0
    for ax in figure.axes:
        box = ax.get_window_extent(renderer)
        for text in ax.texts:
            if not text.get_text().startswith("min "):
                continue
            notes += 1
            extent = text.get_window_extent(renderer)
            assert box.x0 <= extent.x0 and extent.x1 <= box.x1 and box.y0 <= extent.y0 and extent.y1 <= box.y1, \
                (text.get_text(), extent, box)
    assert notes == len(run.account.family_minimum())


@pytest.mark.parametrize("eta", [(18.0, 12.0), (24.0, 24.0), (12.0, 20.0)])
def test_a_workspace_is_drawn_to_scale_without_blank_bands(run, eta):
    """The scene fills its figure whatever the workspace's shape (18 x 12 on the square canvas left
    a third of the height blank): the figure is as tall as the scene needs at its width."""
    width, height = plots.scene_size(plots.FIGURE_SIZE["workspace"], eta, "workspace")
    assert width == plots.FIGURE_SIZE["workspace"][0]
    assert abs(height - ((width - 1.0) * eta[1] / eta[0] + 2.2)) <= 0.25 and (2 * height).is_integer()


def test_the_workspace_figure_of_a_wide_workspace_has_its_scene_fill_the_figure(run, tmp_path, drawn_figures):
    assert tuple(run.scenario.view().eta) == (18.0, 12.0)         # wider than tall
    plots.plot_workspace(run, tmp_path / "workspace.png")
    figure = drawn_figures["workspace.png"]
    renderer = figure.canvas.get_renderer()
    scene = figure.axes[0].get_window_extent(renderer)
    page = figure.bbox
    # measured: 0.73 of the height (0.93 of the width) at 8 x 7 in; the square 8 x 8 canvas gave 0.64
    assert scene.height / page.height > 0.7 and scene.width / page.width > 0.9, (scene, page)


def test_start_and_target_labels_do_not_cover_each_other(solver_dir, tmp_path, drawn_figures):
    """Each robot of the paper's scenario starts in the corner where another one's target is: the
    robot names and the target labels T1..T4 are drawn apart (A1 sat under T3)."""
    from dataclasses import replace

    from mmgen.runtime.scenario.paper import paper_scenario

    scenario = paper_scenario()
    scenario = replace(scenario, settings=replace(scenario.settings, end_time=0.5))
    result = simulate(scenario, method="c", solver_output=solver_dir)
    plots.plot_workspace(result, tmp_path / "workspace.png")
    figure = drawn_figures["workspace.png"]
    FigureCanvasAgg(figure).draw()
    renderer = figure.canvas.get_renderer()
    labels = [text for text in figure.axes[0].texts
              if text.get_text().startswith(("T", "$A_")) and len(text.get_text()) < 10]
    assert len(labels) == 2 * scenario.shape.N
    boxes = [(text.get_text(), text.get_window_extent(renderer)) for text in labels]
    overlapping = [(a, b) for k, (a, box) in enumerate(boxes) for b, other in boxes[k + 1:] if box.overlaps(other)]
    assert overlapping == []


def test_figure_titles_say_how_the_run_ended_in_the_summarys_words(solver_dir):
    """A run cut at t = 3 is "time limit" in its figure titles, as in its summary, not the code "end_time"."""
    from dataclasses import replace

    from mmgen.runtime.plots.timeline import status_line

    scenario = random_scenario(mmgen.Shape(*SHAPE), seed=0)
    cut = simulate(replace(scenario, settings=replace(scenario.settings, end_time=3.0)), method="c",
                   solver_output=solver_dir)
    assert cut.status == "end_time" and "status: time limit" in cut.summary()
    assert status_line(cut) == "time limit, t = 0 .. 3"
    assert status_line(cut) in plots.clearance_figure(cut)._suptitle.get_text()
