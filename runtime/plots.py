"""Figures of a run like the paper's Section V (Figs. 2-9), and its animation.

``plot_run(result, directory)`` writes PNG files: the workspace with the
obstacles, the targets, the paths and the robots' bodies drawn at intervals
(Fig. 2); per robot the platform velocities (Figs. 3, 5), the link angular
velocities (Figs. 4, 6), the orientations (Fig. 7), the platform and link
controls (Figs. 8, 9); L(t) and the smallest value of each avoidance family.
``animate_run(result, path)`` writes a GIF of the robots moving.

Where a body is comes from :mod:`mmgen.model` alone (body centres, protective
radii, absolute angles, evaluated with FloatOps): this module only turns a
centre, an angle and a length into a rectangle or a segment to draw.

matplotlib is used without pyplot: every figure is a ``Figure`` on an Agg
canvas, so nothing here needs a display or changes the caller's backend.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Ellipse, Polygon, Rectangle

from mmgen import model
from mmgen.layout import AVOIDANCE_FAMILIES, robot_state_layout
from mmgen.mathops import FloatOps
from mmgen.shape import Shape

# Figure sizes in inches and the resolution: a PNG of kind k is
# FIGURE_SIZE[k] * DPI pixels (no tight bounding box, so sizes are fixed).
DPI = 110
FIGURE_SIZE = {
    "workspace": (8.0, 8.0),
    "series": (7.0, 4.2),
    "clearances": (11.0, 6.5),
}
ANIMATION_SIZE = (6.0, 6.0)
ANIMATION_DPI = 80
ANIMATION_FPS = 15
MAX_FRAMES = 150
SNAPSHOTS = 5            # robots drawn at this many evenly spaced times in the workspace figure

# The paper gives no units: lengths are "units", times "time units".
TIME_LABEL = "t (time units)"
LENGTH_UNIT = "units"

FAMILY_TITLES = {
    "wall": "walls: min $W_{is}$",
    "ellipse": "ellipses: min $EO_{iml}$",
    "rod": "rods: min $RO_{imk}$",
    "robot_pair": "other robots: min $MO_{muij}$",
    "speed": "speed limits: min $U_{ir}$",
    "joint": "joint limits: min $S_{ip}$",
}
FAMILY_UNITS = {
    "wall": "units",
    "ellipse": "dimensionless",
    "rod": "units$^2$",
    "robot_pair": "units$^2$",
    "speed": "(units or rad / time unit)$^2$",
    "joint": "rad or rad$^2$",
}


# ------------------------------------------------------------------ geometry

@dataclass(frozen=True)
class Workspace:
    """The static drawing data of a scenario, read through the parameter layout."""

    shape: Shape
    eta: tuple
    link_length: tuple
    platform_width: float
    radii: tuple
    targets: np.ndarray          # (N, 2)
    target_radius: np.ndarray    # (N,)
    ellipses: np.ndarray         # (q, 5): o1, o2, A, B, psi
    rods: np.ndarray             # (z, 4): a1, b1, a2, b2

    @classmethod
    def from_scenario(cls, scenario) -> "Workspace":
        shape = scenario.shape
        view = scenario.view()
        radii = model.protective_radii(FloatOps, view.link_length, view.platform_width, view.clearance)
        return cls(
            shape=shape,
            eta=tuple(view.eta),
            link_length=tuple(view.link_length),
            platform_width=float(view.platform_width),
            radii=tuple(radii),
            targets=np.array([view.target(i) for i in range(shape.N)], dtype=float).reshape(shape.N, 2),
            target_radius=np.asarray(scenario.target_radius, dtype=float).reshape(shape.N),
            ellipses=np.array([view.ellipse(l) for l in range(shape.q)], dtype=float).reshape(shape.q, 5),
            rods=np.array([view.rod(k) for k in range(shape.z)], dtype=float).reshape(shape.z, 4),
        )


@dataclass(frozen=True)
class RobotPose:
    """Where robot i's bodies are at one state (from the model)."""

    centres: np.ndarray          # (n+1, 2): platform centre, link centres
    angles: np.ndarray           # (n+1,): absolute angle S_k of body k
    end_effector: np.ndarray     # (2,)


def robot_pose(workspace: Workspace, state, i: int) -> RobotPose:
    x, y, theta, _v, _omega = model.split_robot_state(workspace.shape, [float(s) for s in state], i)
    centres = model.body_centres(FloatOps, x, y, workspace.link_length, theta)
    return RobotPose(np.array(centres, dtype=float), np.array(model.absolute_angles(theta), dtype=float),
                     np.array([x, y], dtype=float))


def end_effector_path(shape, states, i: int):
    """(x(t), y(t)) of robot i's end-effector from the (K, state size) samples."""
    fields = robot_state_layout(shape)
    base = i * shape.robot_state_size
    states = np.asarray(states)
    return states[:, base + fields["x"].offset], states[:, base + fields["y"].offset]


def platform_outline(centre, angle: float, length: float, width: float) -> np.ndarray:
    """The 4 corners of the l_0 x b_0 platform rectangle, counter-clockwise."""
    along = np.array([math.cos(angle), math.sin(angle)])
    across = np.array([-math.sin(angle), math.cos(angle)])
    half_l, half_b = 0.5 * length * along, 0.5 * width * across
    c = np.asarray(centre, dtype=float)
    return np.array([c - half_l - half_b, c + half_l - half_b, c + half_l + half_b, c - half_l + half_b])


def link_polyline(pose: RobotPose, link_length) -> np.ndarray:
    """Joint points of the arm: the front axle, then the end of each link (n+1 points)."""
    points = []
    for k in range(1, len(link_length)):
        direction = np.array([math.cos(pose.angles[k]), math.sin(pose.angles[k])])
        half = 0.5 * link_length[k] * direction
        if k == 1:
            points.append(pose.centres[k] - half)
        points.append(pose.centres[k] + half)
    return np.array(points)


def robot_colour(i: int):
    return colormaps["tab10"](i % 10)


def robot_name(i: int) -> str:
    """A_1..A_N as in the paper (i is zero-based)."""
    return f"$A_{{{i + 1}}}$"


# ------------------------------------------------------------------ drawing

class RobotDrawing:
    """The artists of one robot: protective circles, platform rectangle, link segments.

    Created once and moved with :meth:`move`, so the animation changes
    positions instead of rebuilding patches every frame.
    """

    def __init__(self, ax, workspace: Workspace, i: int, state, alpha: float = 1.0, zorder: float = 3):
        self.workspace, self.i = workspace, i
        colour = robot_colour(i)
        self.circles = [Circle((0, 0), r, facecolor=colour, edgecolor=colour, alpha=0.12 * alpha + 0.03,
                               linewidth=0.8, zorder=zorder) for r in workspace.radii]
        self.platform = Polygon(np.zeros((4, 2)), closed=True, facecolor=colour, edgecolor="black",
                                alpha=0.35 + 0.55 * alpha, linewidth=0.8, zorder=zorder + 0.1)
        (self.links,) = ax.plot([], [], color=colour, linewidth=2.2, alpha=0.35 + 0.65 * alpha,
                                solid_capstyle="round", marker="o", markersize=2.5,
                                markerfacecolor="black", markeredgecolor="black", zorder=zorder + 0.2)
        for patch in self.circles + [self.platform]:
            ax.add_patch(patch)
        self.move(state)

    def move(self, state) -> RobotPose:
        pose = robot_pose(self.workspace, state, self.i)
        for circle, centre in zip(self.circles, pose.centres):
            circle.set_center(centre)
        self.platform.set_xy(platform_outline(pose.centres[0], pose.angles[0],
                                              self.workspace.link_length[0], self.workspace.platform_width))
        arm = link_polyline(pose, self.workspace.link_length)
        self.links.set_data(arm[:, 0], arm[:, 1])
        return pose


def draw_environment(ax, workspace: Workspace):
    """Walls, ellipses (rotated by psi), rods (thick segments), targets (disks of radius rt_i)."""
    eta1, eta2 = workspace.eta
    ax.add_patch(Rectangle((0, 0), eta1, eta2, fill=False, edgecolor="black", linewidth=1.6, zorder=1))
    for o1, o2, A, B, psi in workspace.ellipses:
        ax.add_patch(Ellipse((o1, o2), 2 * A, 2 * B, angle=math.degrees(psi), facecolor="0.55",
                             edgecolor="0.25", linewidth=0.8, zorder=2))
    for a1, b1, a2, b2 in workspace.rods:
        ax.plot([a1, a2], [b1, b2], color="0.2", linewidth=3.5, solid_capstyle="butt", zorder=2)
    for i, (centre, radius) in enumerate(zip(workspace.targets, workspace.target_radius)):
        colour = robot_colour(i)
        ax.add_patch(Circle(centre, radius, facecolor=colour, edgecolor=colour, alpha=0.3,
                            linewidth=1.0, zorder=1.5))
        # the outline above every body: a robot parked on its target must not hide it
        ax.add_patch(Circle(centre, radius, fill=False, edgecolor=colour, linewidth=1.2, linestyle="--",
                            zorder=30))
        ax.plot(*centre, marker="+", color="black", markersize=5, markeredgewidth=0.8, zorder=30)
    margin = 0.03 * max(eta1, eta2)
    ax.set_xlim(-margin, eta1 + margin)
    ax.set_ylim(-margin, eta2 + margin)
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({LENGTH_UNIT})")
    ax.set_ylabel(f"y ({LENGTH_UNIT})")


def environment_legend_handles(workspace: Workspace):
    handles = [Line2D([], [], color=robot_colour(i), linewidth=2, label=robot_name(i) + " path")
               for i in range(workspace.shape.N)]
    if workspace.shape.q:
        handles.append(Ellipse((0, 0), 1, 1, facecolor="0.55", edgecolor="0.25", label="ellipse"))
    if workspace.shape.z:
        handles.append(Line2D([], [], color="0.2", linewidth=3.5, label="rod"))
    handles.append(Circle((0, 0), 1, facecolor="0.7", edgecolor="0.4", linestyle="--", label="target"))
    return handles


# ------------------------------------------------------------------ helpers

def _new_figure(size) -> Figure:
    figure = Figure(figsize=size, dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _save(figure: Figure, path: Path) -> Path:
    # Fixed size (no tight bbox) so the pixel size is FIGURE_SIZE * DPI; no
    # software/version metadata, so the same run gives the same bytes.
    figure.savefig(path, dpi=DPI, format="png", metadata={"Software": None})
    return path


def _sample_indices(t: np.ndarray, count: int) -> np.ndarray:
    """Indices of the samples closest to `count` evenly spaced times over the run."""
    if t.size <= count:
        return np.arange(t.size)
    wanted = np.linspace(t[0], t[-1], count)
    idx = np.clip(np.searchsorted(t, wanted), 0, t.size - 1)
    previous = np.clip(idx - 1, 0, t.size - 1)
    closer = np.abs(t[previous] - wanted) < np.abs(t[idx] - wanted)
    return np.unique(np.where(closer, previous, idx))


def _use_log_scale(ax, values) -> bool:
    """Log scale when every value is positive and they span more than a decade."""
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    if finite.size and finite.min() > 0 and finite.max() > 10 * finite.min():
        ax.set_yscale("log")
        return True
    return False


def _annotate_minimum(ax, t, values):
    """Mark and label the smallest value; red when it is not positive."""
    finite = np.isfinite(values)
    if not finite.any():
        return
    k = int(np.nanargmin(np.where(finite, values, np.nan)))
    colour = "tab:red" if values[k] <= 0 else "black"
    right_half = t[k] > 0.5 * (t[0] + t[-1])
    ax.plot(t[k], values[k], "o", color=colour, markersize=4)
    ax.annotate(f"min {values[k]:.3g}\nat t = {t[k]:.3g}", (t[k], values[k]),
                xytext=(-6 if right_half else 6, 6), textcoords="offset points",
                ha="right" if right_half else "left", fontsize="small", color=colour)


def _check_run(result) -> None:
    """A run to draw has samples, and states and controls of its scenario's shape."""
    shape = result.scenario.shape
    t = np.asarray(result.t)
    if t.ndim != 1 or t.size == 0:
        raise ValueError("the run has no samples to draw (result.t is empty)")
    expected = {"states": shape.state_size, "controls": shape.N * (shape.n + 2)}
    for name, width in expected.items():
        got = np.shape(getattr(result, name))
        if got != (t.size, width):
            raise ValueError(f"result.{name} has shape {got}, expected ({t.size}, {width}) for {shape.name}")


def _status_line(result) -> str:
    status = getattr(result, "status", "")
    t = np.asarray(result.t)
    return f"{status}, t = {t[0]:g} .. {t[-1]:.4g}" if t.size else str(status)


def _mark_arrival(ax, result, i: int):
    arrival = getattr(result, "arrival_time", None)
    if arrival is not None and i < len(arrival) and np.isfinite(arrival[i]):
        ax.axvline(arrival[i], color="0.4", linestyle=":", linewidth=1.0,
                   label=f"{robot_name(i)} arrives (t = {arrival[i]:.3g})")


def _series(result, i: int, title: str, ylabel: str, curves) -> Figure:
    """One time-series figure: a line per (label, values), the zero line, robot i's arrival."""
    figure = _new_figure(FIGURE_SIZE["series"])
    ax = figure.add_subplot()
    t = np.asarray(result.t)
    for label, values in curves:
        ax.plot(t, values, linewidth=1.3, label=label)
    ax.axhline(0.0, color="black", linewidth=0.6)
    _mark_arrival(ax, result, i)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return figure


# ------------------------------------------------------------------ figures

def plot_workspace(result, path: Path) -> Path:
    """Fig. 2: obstacles, targets, end-effector paths, bodies at SNAPSHOTS times."""
    workspace = Workspace.from_scenario(result.scenario)
    states = np.asarray(result.states)
    t = np.asarray(result.t)
    figure = _new_figure(FIGURE_SIZE["workspace"])
    ax = figure.add_subplot()
    draw_environment(ax, workspace)
    shape = workspace.shape
    snapshots = _sample_indices(t, SNAPSHOTS)
    for rank, k in enumerate(snapshots):
        # later snapshots drawn stronger, so the direction of motion reads at a glance
        strength = (rank + 1) / len(snapshots)
        for i in range(shape.N):
            RobotDrawing(ax, workspace, i, states[k], alpha=strength, zorder=3 + rank)
    for i in range(shape.N):
        ax.plot(*end_effector_path(shape, states, i), color=robot_colour(i), linewidth=1.4, zorder=10)
        start = robot_pose(workspace, states[0], i)
        # the name sits above the starting platform, clear of its bodies
        ax.annotate(robot_name(i), start.centres[0] + [0.0, workspace.radii[0]], xytext=(0, 8),
                    textcoords="offset points",
                    ha="center", va="center", fontsize=10, fontweight="bold", zorder=20,
                    bbox=dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor=robot_colour(i),
                              alpha=0.8))
    times = ", ".join(f"{t[k]:.3g}" for k in snapshots)
    ax.set_title(f"{result.scenario.name}: paths of the end-effectors ({_status_line(result)})\n"
                 f"bodies drawn at t = {times}, faint to strong", fontsize="medium")
    handles = environment_legend_handles(workspace)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.08),
              ncol=len(handles) if len(handles) <= 8 else 6, fontsize="small", frameon=False)
    return _save(figure, path)


def _sub(robot: int, index: int) -> str:
    """The paper's double subscript (omega_10 = robot 1, body 0); a comma once robots reach 10."""
    return f"{robot}{index}" if robot < 10 else f"{robot},{index}"


def robot_figures(result, i: int) -> list[tuple[str, Figure]]:
    """Figs. 3-9 for robot i as (file name, figure): platform and link velocities, orientations, controls."""
    shape = result.scenario.shape
    n = shape.n
    fields = robot_state_layout(shape)
    block = np.asarray(result.states)[:, i * shape.robot_state_size:(i + 1) * shape.robot_state_size]
    theta = block[:, fields["theta"].offset:fields["theta"].offset + n + 1]
    v = block[:, fields["v"].offset]
    omega = block[:, fields["omega"].offset:fields["omega"].offset + n + 1]
    # controls per robot: (u_i1, u_i2, u_i3..u_i,n+2) = d/dt (v, w_0, w_1..w_n)
    u = np.asarray(result.controls)[:, i * (n + 2):(i + 1) * (n + 2)]
    name, r = robot_name(i), i + 1
    return [
        (f"robot{r}_platform_velocities.png",
         _series(result, i, f"Velocities of the wheeled platform of {name}",
                 "velocity (units / time unit, rad / time unit)",
                 [(f"$v_{{{r}}}$ (units / time unit)", v),
                  (f"$\\omega_{{{_sub(r, 0)}}}$ (rad / time unit)", omega[:, 0])])),
        (f"robot{r}_link_velocities.png",
         _series(result, i, f"Rotational velocities of the {n} links of {name}",
                 "angular velocity (rad / time unit)",
                 [(f"$\\omega_{{{_sub(r, m)}}}$", omega[:, m]) for m in range(1, n + 1)])),
        (f"robot{r}_orientations.png",
         _series(result, i, f"Orientations of the articulated bodies of {name}", "angle (rad)",
                 [(f"$\\theta_{{{_sub(r, 0)}}}$ (platform heading)", theta[:, 0])]
                 + [(f"$\\theta_{{{_sub(r, m)}}}$ (link {m} relative to body {m - 1})", theta[:, m])
                    for m in range(1, n + 1)])),
        (f"robot{r}_platform_controls.png",
         _series(result, i, f"Controllers of the wheeled platform of {name}",
                 "control (units / time unit², rad / time unit²)",
                 [(f"$u_{{{_sub(r, 1)}}}$ = d$v_{{{r}}}$/dt", u[:, 0]),
                  (f"$u_{{{_sub(r, 2)}}}$ = d$\\omega_{{{_sub(r, 0)}}}$/dt", u[:, 1])])),
        (f"robot{r}_link_controls.png",
         _series(result, i, f"Controllers of the {n} links of {name}", "control (rad / time unit²)",
                 [(f"$u_{{{_sub(r, m + 2)}}}$ = d$\\omega_{{{_sub(r, m)}}}$/dt", u[:, m + 1])
                  for m in range(1, n + 1)])),
    ]


def plot_robot(result, i: int, directory: Path) -> list[Path]:
    """Write robot i's figures (see :func:`robot_figures`) into `directory` (created)."""
    Path(directory).mkdir(parents=True, exist_ok=True)
    return [_save(figure, Path(directory) / name) for name, figure in robot_figures(result, i)]


def plot_lyapunov(result, path: Path) -> Path:
    """L(t), log scale while positive, with any sample where L rose beyond round-off marked."""
    t = np.asarray(result.t)
    L = np.asarray(result.lyapunov, dtype=float)
    figure = _new_figure(FIGURE_SIZE["series"])
    ax = figure.add_subplot()
    ax.plot(t, L, color="tab:blue", linewidth=1.4, label="$L(\\mathbf{x}(t))$")
    _use_log_scale(ax, L)
    if L.size > 1:
        rise = np.diff(L)
        # relative round-off of a sum of ~1e3 terms in double precision
        rose = np.flatnonzero(rise > 1e-9 * np.maximum(np.abs(L[:-1]), 1e-300)) + 1
        if rose.size:
            ax.plot(t[rose], L[rose], "o", color="tab:red", markersize=3,
                    label=f"L rose ({rose.size} samples, max +{rise[rose - 1].max():.3g})")
            verdict = "L rose at some samples"
        else:
            verdict = "L non-increasing over all samples"
    else:
        verdict = "one sample"
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("L")
    ax.set_title(f"Lyapunov function: {verdict}\n({_status_line(result)})", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return _save(figure, path)


def plot_clearances(result, path: Path) -> Path:
    """The smallest avoidance value of each family over time (each must stay > 0)."""
    t = np.asarray(result.t)
    families = [f for f in AVOIDANCE_FAMILIES if f in result.clearance
                and np.asarray(result.clearance[f]).size == t.size]
    figure = _new_figure(FIGURE_SIZE["clearances"])
    axes = figure.subplots(2, 3, squeeze=False).ravel()
    for ax, family in zip(axes, AVOIDANCE_FAMILIES):
        ax.set_title(FAMILY_TITLES[family], fontsize="medium")
        ax.set_xlabel(TIME_LABEL)
        if family not in families:
            ax.text(0.5, 0.5, "none in this scenario", ha="center", va="center", transform=ax.transAxes,
                    color="0.4")
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        values = np.asarray(result.clearance[family], dtype=float)
        ax.plot(t, values, color="tab:green", linewidth=1.3)
        _annotate_minimum(ax, t, values)
        finite = values[np.isfinite(values)]
        if not _use_log_scale(ax, values) and finite.size and finite.min() <= 0:
            ax.axhline(0.0, color="tab:red", linestyle="--", linewidth=1.0)
        ax.set_ylabel(FAMILY_UNITS[family])
        ax.grid(True, alpha=0.3)
    figure.suptitle(f"Minimum clearances (every avoidance function must stay > 0; {_status_line(result)})",
                    fontsize="medium")
    return _save(figure, path)


def plot_run(result, directory) -> list[Path]:
    """Write every figure of a run into `directory` (created); return the PNG paths in order.

    workspace.png (Fig. 2), lyapunov.png, clearances.png, then per robot r = 1..N
    robot<r>_platform_velocities.png (Figs. 3, 5), robot<r>_link_velocities.png
    (Figs. 4, 6), robot<r>_orientations.png (Fig. 7), robot<r>_platform_controls.png
    (Fig. 8), robot<r>_link_controls.png (Fig. 9).
    """
    _check_run(result)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = [
        plot_workspace(result, directory / "workspace.png"),
        plot_lyapunov(result, directory / "lyapunov.png"),
        plot_clearances(result, directory / "clearances.png"),
    ]
    for i in range(result.scenario.shape.N):
        paths.extend(plot_robot(result, i, directory))
    return paths


# ------------------------------------------------------------------ animation

class _AnimationFrames:
    """The animation's figure: static scene rendered once, moving artists blitted per frame.

    Redrawing the whole figure per frame (what matplotlib's PillowWriter does
    through savefig) costs ~0.2 s a frame with constrained layout; restoring
    the rendered background and drawing only the robots, paths and clock is
    ~100x cheaper, which keeps a 150-frame GIF of the paper's run in seconds.
    """

    def __init__(self, result, workspace: Workspace):
        self.workspace = workspace
        self.states = np.asarray(result.states)
        self.t = np.asarray(result.t)
        shape = workspace.shape
        self.figure = Figure(figsize=ANIMATION_SIZE, dpi=ANIMATION_DPI, layout="constrained")
        self.canvas = FigureCanvasAgg(self.figure)
        ax = self.figure.add_subplot()
        draw_environment(ax, workspace)
        self.name = result.scenario.name
        # the clock lives in the title, clear of the scene; laid out with the longest text
        self.clock = ax.set_title(self._clock_text(len(self.t) - 1), fontsize="medium")
        self.robots = [RobotDrawing(ax, workspace, i, self.states[0]) for i in range(shape.N)]
        self.paths = [ax.plot([], [], color=robot_colour(i), linewidth=1.2)[0] for i in range(shape.N)]
        self.labels = [ax.text(0, 0, robot_name(i), fontsize=10, fontweight="bold", ha="center",
                               va="bottom", color=robot_colour(i)) for i in range(shape.N)]
        # drawing order of the moving parts (draw_artist ignores zorder)
        self.moving = (self.paths + [c for r in self.robots for c in r.circles]
                       + [r.platform for r in self.robots] + [r.links for r in self.robots]
                       + self.labels + [self.clock])
        for artist in self.moving:
            artist.set_animated(True)
        self.ax = ax
        self.canvas.draw()
        # freeze the layout found for the static scene: blitted frames must not move the axes
        self.figure.set_layout_engine("none")
        self.background = self.canvas.copy_from_bbox(self.figure.bbox)

    def _clock_text(self, k: int) -> str:
        return f"{self.name}:  t = {self.t[k]:.2f}" if self.t.size else self.name

    def render(self, k: int):
        """The RGB image of sample k."""
        self.canvas.restore_region(self.background)
        for i, drawing in enumerate(self.robots):
            pose = drawing.move(self.states[k])
            self.paths[i].set_data(*end_effector_path(self.workspace.shape, self.states[:k + 1], i))
            # the name floats above the platform's protective circle
            self.labels[i].set_position(pose.centres[0] + [0.0, 1.1 * self.workspace.radii[0]])
        self.clock.set_text(self._clock_text(k))
        for artist in self.moving:
            self.ax.draw_artist(artist)
        rgba = np.asarray(self.canvas.buffer_rgba())
        return Image.fromarray(rgba[..., :3].copy(), mode="RGB")


def animate_run(result, path, max_frames: int = MAX_FRAMES) -> Path:
    """A GIF of the run: at most `max_frames` frames evenly spaced in time, ANIMATION_FPS per second.

    Frames share one palette (taken from the first, middle and last frame), so
    static parts do not flicker; the last frame is held for a moment.
    """
    _check_run(result)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    scene = _AnimationFrames(result, Workspace.from_scenario(result.scenario))
    frames = _sample_indices(scene.t, max(1, max_frames))
    keys = [scene.render(k) for k in (frames[0], frames[len(frames) // 2], frames[-1])]
    montage = Image.new("RGB", (keys[0].width, keys[0].height * len(keys)))
    for row, image in enumerate(keys):
        montage.paste(image, (0, row * image.height))
    palette = montage.quantize(colors=128, method=Image.Quantize.FASTOCTREE)
    images = [scene.render(k).quantize(palette=palette, dither=Image.Dither.NONE) for k in frames]
    durations = [int(round(1000 / ANIMATION_FPS))] * len(images)
    durations[-1] = 1500
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=durations,
                   loop=0)
    return path
