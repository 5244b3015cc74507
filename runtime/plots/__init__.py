"""Figures of a run like the paper's Section V (Figs. 2-9), and its animation.

``plot_run(result, directory)`` writes the figures (PNG by default, or any
format matplotlib writes): the workspace with the obstacles (numbered as the
summary names them), the targets, the paths and the robots' bodies drawn at
intervals (Fig. 2); per robot the platform velocities (Figs. 3, 5), the link
angular velocities (Figs. 4, 6), the orientations (Fig. 7), the platform and
link controls (Figs. 8, 9), each velocity and control figure with a
log-magnitude panel below (the tail after arrival is most of the time axis);
L(t); the smallest value of each avoidance family; and an overview page with
every robot's controls and clearances.  ``animate_run(result, path)`` writes
a GIF of the robots moving.

Curves are drawn from the solution, not from the output samples alone: the
grid samples, every accepted step's end and the located extremum points
(``result.steps``), merged in time, so a control spike or a clearance dip
shows at its true height; the exact extrema of the run (``result.account``)
are marked on the curves.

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

from mmgen.fileio import atomic_path
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Ellipse, Polygon, Rectangle

from mmgen import model
from mmgen.layout import AVOIDANCE_FAMILIES, avoidance_layout, robot_state_layout
from mmgen.mathops import FloatOps
from mmgen.shape import Shape

from mmgen.runtime.result import across_changes, avoidance_robots, taken_detours

# Figure sizes in inches and the resolution: a PNG of kind k is
# FIGURE_SIZE[k] * DPI pixels (no tight bounding box, so sizes are fixed).
DPI = 110
FORMAT = "png"
FIGURE_SIZE = {
    "workspace": (8.0, 8.0),
    "series": (7.0, 6.0),
    "clearances": (11.0, 6.5),
    "lyapunov": (7.0, 4.2),
}
OVERVIEW_COLUMNS = 4
OVERVIEW_TILE = (3.4, 3.6)   # inches per robot: controls above, clearances below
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


def robot_colour(i: int, count: int | None = None):
    """Robot i's colour: tab10 up to 10 robots, tab20 up to 20, then hues spread by the golden ratio."""
    if count is None or count <= 10:
        return colormaps["tab10"](i % 10)
    if count <= 20:
        return colormaps["tab20"](i % 20)
    hue = (i * 0.6180339887498949) % 1.0
    return colormaps["hsv"](hue * 0.9) if i % 2 == 0 else tuple(0.65 * c for c in colormaps["hsv"](hue * 0.9)[:3]) + (1.0,)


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
        colour = robot_colour(i, workspace.shape.N)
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
    label = dict(fontsize=7, ha="center", va="center", zorder=31, color="black",
                 bbox=dict(boxstyle="round,pad=0.1", facecolor="white", edgecolor="none", alpha=0.7))
    for l, (o1, o2, *_rest) in enumerate(workspace.ellipses):
        ax.text(o1, o2, f"E{l + 1}", **label)         # "ellipse l + 1" in the summary
    for k, (a1, b1, a2, b2) in enumerate(workspace.rods):
        ax.plot([a1, a2], [b1, b2], color="0.2", linewidth=3.5, solid_capstyle="butt", zorder=2)
        ax.text(0.5 * (a1 + a2), 0.5 * (b1 + b2), f"R{k + 1}", **label)   # "rod k + 1"
    count = workspace.shape.N
    for i, (centre, radius) in enumerate(zip(workspace.targets, workspace.target_radius)):
        colour = robot_colour(i, count)
        ax.add_patch(Circle(centre, radius, facecolor=colour, edgecolor=colour, alpha=0.3,
                            linewidth=1.0, zorder=1.5))
        # the outline and a marker above every body: a robot parked on its target must not hide it,
        # and a target radius far smaller than the workspace must still show
        ax.add_patch(Circle(centre, radius, fill=False, edgecolor=colour, linewidth=1.2, linestyle="--",
                            zorder=30))
        ax.plot(*centre, marker="X", color=colour, markersize=9, markeredgecolor="black", markeredgewidth=0.8,
                zorder=30)
        ax.annotate(f"T{i + 1}", centre, xytext=(6, -6), textcoords="offset points", fontsize=7,
                    fontweight="bold", color=colour, zorder=31)
    margin = 0.03 * max(eta1, eta2)
    ax.set_xlim(-margin, eta1 + margin)
    ax.set_ylim(-margin, eta2 + margin)
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({LENGTH_UNIT})")
    ax.set_ylabel(f"y ({LENGTH_UNIT})")


def environment_legend_handles(workspace: Workspace):
    handles = [Line2D([], [], color=robot_colour(i, workspace.shape.N), linewidth=2, label=robot_name(i) + " path")
               for i in range(workspace.shape.N)]
    if workspace.shape.q:
        handles.append(Ellipse((0, 0), 1, 1, facecolor="0.55", edgecolor="0.25", label="ellipse El"))
    if workspace.shape.z:
        handles.append(Line2D([], [], color="0.2", linewidth=3.5, label="rod Rk"))
    handles.append(Line2D([], [], marker="X", color="0.5", markeredgecolor="black", linestyle="none",
                          label="target Ti"))
    return handles


# ------------------------------------------------------------------ helpers

def _new_figure(size) -> Figure:
    figure = Figure(figsize=size, dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _save(figure: Figure, path: Path, dpi: float | None = None) -> Path:
    """Writes the figure atomically in the format its suffix names (.png, .pdf, .svg, ...).

    Fixed size (no tight bbox) so the pixel size is FIGURE_SIZE * dpi; no
    software/version metadata, so the same run gives the same bytes.
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or FORMAT
    metadata = {"Software": None} if fmt == "png" else ({"Creator": None} if fmt in ("svg", "pdf") else None)
    if fmt == "pdf":
        metadata["CreationDate"] = None
    if fmt == "svg":
        metadata["Date"] = None
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=dpi or DPI, format=fmt, metadata=metadata)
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


@dataclass(frozen=True)
class Timeline:
    """What the curves are drawn from: grid samples and step rows, merged in time."""

    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    lyapunov: np.ndarray
    clearance: dict            # family -> values (families the rows carry)


def timeline(result) -> Timeline:
    """The grid samples plus every step row (accepted step ends, located extrema), sorted by time."""
    t = np.asarray(result.t, float)
    states, controls = np.asarray(result.states, float), np.asarray(result.controls, float)
    lyapunov = np.asarray(result.lyapunov, float)
    clearance = {f: np.asarray(v, float) for f, v in result.clearance.items() if np.size(v) == t.size}
    steps = getattr(result, "steps", None)
    if steps and len(steps.get("t", ())):
        columns = [AVOIDANCE_FAMILIES.index(f) for f in clearance]
        t = np.concatenate([t, steps["t"]])
        states = np.vstack([states, steps["x"]])
        controls = np.vstack([controls, steps["controls"]])
        lyapunov = np.concatenate([lyapunov, steps["lyapunov"]])
        clearance = {f: np.concatenate([v, np.asarray(steps["clearance"])[:, c]])
                     for (f, v), c in zip(clearance.items(), columns)}
        order = np.argsort(t, kind="stable")
        later = np.diff(t[order]) > 0
        # one row per time, but two at a target change (detours): the end of one stretch, the start
        # of the next (the first and the last row of that time; L and the controls jump there)
        changes = result.target_changes() if hasattr(result, "target_changes") else np.zeros(0)
        keep = order[np.concatenate([[True], later])
                     | (np.concatenate([later, [True]]) & np.isin(t[order], changes))]
        t, states, controls, lyapunov = t[keep], states[keep], controls[keep], lyapunov[keep]
        clearance = {f: v[keep] for f, v in clearance.items()}
    return Timeline(t, states, controls, lyapunov, clearance)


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


def _series(result, i: int, title: str, ylabel: str, curves, t=None, magnitude: bool = False,
            peaks=()) -> Figure:
    """One time-series figure: a line per (label, values), the zero line, robot i's arrival.

    ``magnitude``: a second panel below with |value| on a log scale (what the
    tail after arrival does); ``peaks``: (time, value, label) points marked.
    """
    figure = _new_figure(FIGURE_SIZE["series"] if magnitude else FIGURE_SIZE["lyapunov"])
    axes = figure.subplots(2, 1, sharex=True, height_ratios=(3, 2)) if magnitude else [figure.add_subplot()]
    ax = axes[0]
    t = np.asarray(result.t if t is None else t)
    lines = [ax.plot(t, values, linewidth=1.3, label=label)[0] for label, values in curves]
    ax.axhline(0.0, color="black", linewidth=0.6)
    for when, value, label in peaks:
        ax.plot(when, value, "v" if value < 0 else "^", color="black", markersize=5, zorder=5)
        ax.annotate(label, (when, value), xytext=(4, 0), textcoords="offset points", fontsize="x-small",
                    va="center")
    _mark_arrival(ax, result, i)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    if magnitude:
        low = axes[1]
        for line, (_label, values) in zip(lines, curves):
            magnitude_values = np.abs(np.asarray(values, float))
            low.plot(t, np.where(magnitude_values > 0, magnitude_values, np.nan), linewidth=1.0,
                     color=line.get_color())
        low.set_yscale("log")
        low.set_ylabel("|value| (log)")
        low.grid(True, alpha=0.3, which="both")
        _mark_arrival(low, result, i)
    axes[-1].set_xlabel(TIME_LABEL)
    return figure


# ------------------------------------------------------------------ figures

def plot_workspace(result, path: Path, dpi: float | None = None) -> Path:
    """Fig. 2: obstacles, targets, end-effector paths, bodies at SNAPSHOTS times."""
    workspace = Workspace.from_scenario(result.scenario)
    line = timeline(result)
    states, t = line.states, line.t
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
        ax.plot(*end_effector_path(shape, states, i), color=robot_colour(i, shape.N), linewidth=1.4, zorder=10)
        start = robot_pose(workspace, states[0], i)
        # the name sits above the starting platform, clear of its bodies
        ax.annotate(robot_name(i), start.centres[0] + [0.0, workspace.radii[0]], xytext=(0, 8),
                    textcoords="offset points",
                    ha="center", va="center", fontsize=10, fontweight="bold", zorder=20,
                    bbox=dict(boxstyle="round,pad=0.15", facecolor="white",
                              edgecolor=robot_colour(i, shape.N), alpha=0.8))
    times = ", ".join(f"{t[k]:.3g}" for k in snapshots)
    ax.set_title(f"{result.scenario.name}: paths of the end-effectors ({_status_line(result)})\n"
                 f"bodies drawn at t = {times}, faint to strong", fontsize="medium")
    handles = environment_legend_handles(workspace)
    waypoints = taken_detours(getattr(result, "statistics", None))
    for r in waypoints:
        colour = robot_colour(r["robot"] - 1, shape.N)
        ax.plot(*r["waypoint"], marker="P", color=colour, markersize=8, markeredgecolor="black",
                markeredgewidth=0.6, linestyle="none", zorder=30)
        ax.annotate(f"W{r['robot']}", r["waypoint"], xytext=(6, 4), textcoords="offset points", fontsize=7,
                    color=colour, zorder=31)
    if waypoints:
        handles.append(Line2D([], [], marker="P", color="0.5", markeredgecolor="black", linestyle="none",
                              label="detour waypoint Wi"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.08),
              ncol=len(handles) if len(handles) <= 8 else 6, fontsize="small", frameon=False)
    return _save(figure, path, dpi)


def _sub(robot: int, index: int) -> str:
    """The paper's double subscript (omega_10 = robot 1, body 0); a comma once robots reach 10."""
    return f"{robot}{index}" if robot < 10 else f"{robot},{index}"


def _control_peaks(result, i: int, components) -> list:
    """(time, value, label) of robot i's exact peak |u| among ``components`` (0-based r), from the account."""
    account = getattr(result, "account", None)
    if account is None:
        return []
    ns = result.scenario.shape.n + 2
    k = i * ns + max(components, key=lambda r: account.control_peak[i * ns + r])
    when = float(account.control_peak_time[k])
    line = timeline(result)
    sign = np.sign(np.interp(when, line.t, line.controls[:, k])) or 1.0
    return [(when, sign * float(account.control_peak[k]),
             f"peak |u| = {account.control_peak[k]:.4g} at t = {when:.4g}")]


def robot_figures(result, i: int) -> list[tuple[str, Figure]]:
    """Figs. 3-9 for robot i as (file name, figure): platform and link velocities, orientations, controls.

    Velocities and controls have a log-magnitude panel below; the controls
    mark the run's exact peak |u| of the figure's components.
    """
    shape = result.scenario.shape
    n = shape.n
    fields = robot_state_layout(shape)
    line = timeline(result)
    block = line.states[:, i * shape.robot_state_size:(i + 1) * shape.robot_state_size]
    theta = block[:, fields["theta"].offset:fields["theta"].offset + n + 1]
    v = block[:, fields["v"].offset]
    omega = block[:, fields["omega"].offset:fields["omega"].offset + n + 1]
    # controls per robot: (u_i1, u_i2, u_i3..u_i,n+2) = d/dt (v, w_0, w_1..w_n)
    u = line.controls[:, i * (n + 2):(i + 1) * (n + 2)]
    name, r, t = robot_name(i), i + 1, line.t
    return [
        (f"robot{r}_platform_velocities",
         _series(result, i, f"Velocities of the wheeled platform of {name}",
                 "velocity (units / time unit, rad / time unit)",
                 [(f"$v_{{{r}}}$ (units / time unit)", v),
                  (f"$\\omega_{{{_sub(r, 0)}}}$ (rad / time unit)", omega[:, 0])], t, magnitude=True)),
        (f"robot{r}_link_velocities",
         _series(result, i, f"Rotational velocities of the {n} links of {name}",
                 "angular velocity (rad / time unit)",
                 [(f"$\\omega_{{{_sub(r, m)}}}$", omega[:, m]) for m in range(1, n + 1)], t, magnitude=True)),
        (f"robot{r}_orientations",
         _series(result, i, f"Orientations of the articulated bodies of {name}", "angle (rad)",
                 [(f"$\\theta_{{{_sub(r, 0)}}}$ (platform heading)", theta[:, 0])]
                 + [(f"$\\theta_{{{_sub(r, m)}}}$ (link {m} relative to body {m - 1})", theta[:, m])
                    for m in range(1, n + 1)], t)),
        (f"robot{r}_platform_controls",
         _series(result, i, f"Controllers of the wheeled platform of {name}",
                 "control (units / time unit², rad / time unit²)",
                 [(f"$u_{{{_sub(r, 1)}}}$ = d$v_{{{r}}}$/dt", u[:, 0]),
                  (f"$u_{{{_sub(r, 2)}}}$ = d$\\omega_{{{_sub(r, 0)}}}$/dt", u[:, 1])], t, magnitude=True,
                 peaks=_control_peaks(result, i, [0, 1]))),
        (f"robot{r}_link_controls",
         _series(result, i, f"Controllers of the {n} links of {name}", "control (rad / time unit²)",
                 [(f"$u_{{{_sub(r, m + 2)}}}$ = d$\\omega_{{{_sub(r, m)}}}$/dt", u[:, m + 1])
                  for m in range(1, n + 1)], t, magnitude=True,
                 peaks=_control_peaks(result, i, list(range(2, n + 2))))),
    ]


def plot_robot(result, i: int, directory: Path, fmt: str = FORMAT, dpi: float | None = None) -> list[Path]:
    """Write robot i's figures (see :func:`robot_figures`) into `directory` (created)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return [_save(figure, directory / f"{name}.{fmt}", dpi) for name, figure in robot_figures(result, i)]


def plot_lyapunov(result, path: Path, dpi: float | None = None) -> Path:
    """L(t), log scale while positive, with any sample where L rose beyond round-off marked."""
    line = timeline(result)
    t, L = line.t, line.lyapunov
    figure = _new_figure(FIGURE_SIZE["lyapunov"])
    ax = figure.add_subplot()
    ax.plot(t, L, color="tab:blue", linewidth=1.4, label="$L(\\mathbf{x}(t))$")
    _use_log_scale(ax, L)
    changes = result.target_changes() if hasattr(result, "target_changes") else np.zeros(0)
    for k, when in enumerate(changes):
        ax.axvline(when, color="0.5", linestyle=":", linewidth=1.0,
                   label="a target changes (detour): L is another function after it" if k == 0 else None)
    if L.size > 1:
        rise = np.diff(L)
        # relative round-off of a sum of ~1e3 terms in double precision
        rising = (rise > 1e-9 * np.maximum(np.abs(L[:-1]), 1e-300)) & ~across_changes(t, changes)
        rose = np.flatnonzero(rising) + 1
        if rose.size:
            ax.plot(t[rose], L[rose], "o", color="tab:red", markersize=3,
                    label=f"L rose ({rose.size} samples, max +{rise[rose - 1].max():.3g})")
            verdict = "L rose at some samples"
        elif changes.size:
            verdict = f"L non-increasing along each of the {changes.size + 1} stretches between target changes"
        else:
            verdict = "L non-increasing over all samples"
    else:
        verdict = "one sample"
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("L")
    ax.set_title(f"Lyapunov function: {verdict}\n({_status_line(result)})", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return _save(figure, path, dpi)


def _exact_minimum(ax, result, family: str):
    """Mark the run's exact minimum of the family (from the account), red when not positive."""
    account = getattr(result, "account", None)
    if account is None:
        return
    e = account.family_minimum().get(family)
    if e is None:
        return
    colour = "tab:red" if e.value <= 0 else "black"
    t = np.asarray(result.t)
    right_half = t.size and e.time > 0.5 * (t[0] + t[-1])
    ax.plot(e.time, e.value, "o", color=colour, markersize=4, zorder=5)
    ax.annotate(f"min {e.value:.4g} at t = {e.time:.4g}\n{e.text}", (e.time, e.value),
                xytext=(-6 if right_half else 6, 8), textcoords="offset points",
                ha="right" if right_half else "left", fontsize="x-small", color=colour)


def plot_clearances(result, path: Path, dpi: float | None = None) -> Path:
    """Write :func:`clearance_figure`."""
    return _save(clearance_figure(result), path, dpi)


def clearance_figure(result) -> Figure:
    """The smallest avoidance value of each family over time (each must stay > 0).

    Every panel on the same kind of scale: linear, from zero (drawn) or below
    it, so how close a family came to its limit reads the same in each.
    """
    line = timeline(result)
    t = line.t
    families = [f for f in AVOIDANCE_FAMILIES if f in line.clearance]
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
        values = line.clearance[family]
        ax.plot(t, values, color="tab:green", linewidth=1.3)
        ax.axhline(0.0, color="tab:red", linestyle="--", linewidth=1.0)
        _exact_minimum(ax, result, family)
        finite = values[np.isfinite(values)]
        top = float(finite.max()) if finite.size else 1.0
        bottom = min(0.0, float(finite.min())) if finite.size else 0.0
        ax.set_ylim(bottom - 0.05 * (top - bottom), top + 0.08 * (top - bottom))
        ax.set_ylabel(FAMILY_UNITS[family])
        ax.grid(True, alpha=0.3)
    figure.suptitle(f"Minimum clearances (every avoidance function must stay > 0; {_status_line(result)})",
                    fontsize="medium")
    return figure


def plot_overview(result, path: Path, dpi: float | None = None, solver_dir=None) -> Path:
    """One page, a tile per robot: its controls |u_i,r| above and its smallest avoidance value per family
    below, both on log scales (values <= 0, outside the domain, as red marks at the bottom), so every
    robot's effort and margins read side by side.  The per-robot clearances come from the compiled
    solver of the shape (``solver_dir``: its folder, as for simulate)."""
    from mmgen.runtime.solvers import load_solver

    shape = result.scenario.shape
    line = timeline(result)
    t, ns = line.t, shape.n + 2
    solver = load_solver(shape, solver_dir)
    p = np.asarray(result.scenario.parameters, float)
    layout = avoidance_layout(shape)
    robots = avoidance_robots(shape)
    avoidance = np.array([solver.evaluate(x, p)["avoidance"] for x in line.states])
    positive = avoidance[avoidance > 0]
    positive_floor = float(positive.min()) if positive.size else 1.0
    columns = min(OVERVIEW_COLUMNS, shape.N)
    rows = -(-shape.N // columns)
    figure = _new_figure((OVERVIEW_TILE[0] * columns, OVERVIEW_TILE[1] * rows))
    grid = figure.add_gridspec(2 * rows, columns, height_ratios=[1, 1] * rows)
    colours = colormaps["tab10"]
    for i in range(shape.N):
        row, column = divmod(i, columns)
        top = figure.add_subplot(grid[2 * row, column])
        low = figure.add_subplot(grid[2 * row + 1, column], sharex=top)
        for r in range(ns):
            values = np.abs(line.controls[:, i * ns + r])
            top.plot(t, np.where(values > 0, values, np.nan), linewidth=0.9, label=f"$u_{{{_sub(i + 1, r + 1)}}}$")
        top.set_yscale("log")
        top.set_title(f"{robot_name(i)}: |u| (log) and clearances", fontsize="small",
                      color=robot_colour(i, shape.N))
        top.tick_params(labelsize="x-small")
        for c, f in enumerate(layout):
            mine = np.flatnonzero(((robots[:, 0] == i) | (robots[:, 1] == i))
                                  & (np.arange(layout.size) >= f.offset) & (np.arange(layout.size) < f.offset + f.size))
            if mine.size:
                values = avoidance[:, mine].min(axis=1)
                low.plot(t, np.where(values > 0, values, np.nan), linewidth=0.9, color=colours(c), label=f.name)
                outside = values <= 0
                if outside.any():
                    low.plot(t[outside], np.full(outside.sum(), positive_floor), "|", color="tab:red")
        low.set_yscale("log")
        low.tick_params(labelsize="x-small")
        _mark_arrival(top, result, i)
        if i == 0:
            top.legend(fontsize="xx-small", ncol=2, loc="best")
            low.legend(fontsize="xx-small", ncol=2, loc="best")
    figure.suptitle(f"{result.scenario.name}: every robot's controls and clearances ({_status_line(result)})",
                    fontsize="medium")
    return _save(figure, path, dpi)


FIGURE_GROUPS = ("workspace", "lyapunov", "clearances", "overview", "robots")


def plot_run(result, directory, fmt: str = FORMAT, dpi: float | None = None, progress=None,
             solver_dir=None) -> list[Path]:
    """Write every figure of a run into `directory` (created); return the paths in order.

    workspace (Fig. 2), lyapunov, clearances, overview, then per robot r = 1..N
    robot<r>_platform_velocities (Figs. 3, 5), robot<r>_link_velocities
    (Figs. 4, 6), robot<r>_orientations (Fig. 7), robot<r>_platform_controls
    (Fig. 8), robot<r>_link_controls (Fig. 9); each ``.<fmt>`` (png, pdf,
    svg, ...) at ``dpi``.  ``progress(group, paths)`` is called after each
    group of FIGURE_GROUPS is written; ``solver_dir``: see :func:`plot_overview`.
    """
    _check_run(result)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    writers = {"workspace": lambda: [plot_workspace(result, directory / f"workspace.{fmt}", dpi)],
               "lyapunov": lambda: [plot_lyapunov(result, directory / f"lyapunov.{fmt}", dpi)],
               "clearances": lambda: [plot_clearances(result, directory / f"clearances.{fmt}", dpi)],
               "overview": lambda: [plot_overview(result, directory / f"overview.{fmt}", dpi, solver_dir)],
               "robots": lambda: [path for i in range(result.scenario.shape.N)
                                  for path in plot_robot(result, i, directory, fmt, dpi)]}
    for group in FIGURE_GROUPS:
        written = writers[group]()
        paths.extend(written)
        if progress is not None:
            progress(group, written)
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
        self.paths = [ax.plot([], [], color=robot_colour(i, shape.N), linewidth=1.2)[0] for i in range(shape.N)]
        self.labels = [ax.text(0, 0, robot_name(i), fontsize=10, fontweight="bold", ha="center",
                               va="bottom", color=robot_colour(i, shape.N)) for i in range(shape.N)]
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
    with atomic_path(path) as temporary:
        images[0].save(temporary, format="GIF", save_all=True, append_images=images[1:], duration=durations,
                       loop=0)
    return path
