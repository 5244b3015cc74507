"""The scene: where each body is (from :mod:`mmgen.model` alone) and how the workspace and robots are drawn.

Where a body is comes from :mod:`mmgen.model` (body centres, protective
radii, absolute angles, evaluated with FloatOps): this module only turns a
centre, an angle and a length into a rectangle or a segment to draw.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib import colormaps
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Ellipse, Polygon, Rectangle

from mmgen import model
from mmgen.layout import robot_state_layout
from mmgen.mathops import FloatOps
from mmgen.shape import Shape

from mmgen.runtime.plots.canvas import LENGTH_UNIT

@dataclass(frozen=True)
class Workspace:
    """The static drawing data of a scenario, read through the parameter layout."""

    shape: Shape
    eta: tuple
    link_length: tuple           # per robot: (l_0, l_1..l_n) of robot i
    platform_width: tuple        # per robot: b_0 of robot i
    radii: tuple                 # per robot: (r_0..r_n) of robot i
    targets: np.ndarray          # (N, 2)
    target_radius: np.ndarray    # (N,)
    ellipses: np.ndarray         # (q, 5): o1, o2, A, B, psi
    rods: np.ndarray             # (z, 4): a1, b1, a2, b2

    @classmethod
    def from_scenario(cls, scenario) -> "Workspace":
        shape = scenario.shape
        view = scenario.view()
        robots = view.robots()         # each robot drawn with its own bodies
        return cls(
            shape=shape,
            eta=tuple(view.eta),
            link_length=tuple(tuple(float(v) for v in robot.link_length) for robot in robots),
            platform_width=tuple(float(robot.platform_width) for robot in robots),
            radii=tuple(tuple(float(r) for r in robot.radii(FloatOps)) for robot in robots),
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
    centres = model.body_centres(FloatOps, x, y, workspace.link_length[i], theta)
    return RobotPose(np.array(centres, dtype=float), np.array(model.absolute_angles(theta), dtype=float),
                     np.array([x, y], dtype=float))


def end_effector_path(shape, states, i: int):
    """(x(t), y(t)) of robot i's end-effector from the (K, state size) samples."""
    fields = robot_state_layout(shape, i)
    base = shape.robot_state_starts[i]
    states = np.asarray(states)
    return states[:, base + fields["x"].index()], states[:, base + fields["y"].index()]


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


class RobotDrawing:
    """The artists of one robot: protective circles, platform rectangle, link segments.

    Created once and moved with :meth:`move`, so the animation changes
    positions instead of rebuilding patches every frame.
    """

    def __init__(self, ax, workspace: Workspace, i: int, state, alpha: float = 1.0, zorder: float = 3):
        self.workspace, self.i = workspace, i
        colour = robot_colour(i, workspace.shape.N)
        self.circles = [Circle((0, 0), r, facecolor=colour, edgecolor=colour, alpha=0.12 * alpha + 0.03,
                               linewidth=0.8, zorder=zorder) for r in workspace.radii[i]]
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
        length, width = self.workspace.link_length[self.i], self.workspace.platform_width[self.i]
        self.platform.set_xy(platform_outline(pose.centres[0], pose.angles[0], length[0], width))
        arm = link_polyline(pose, length)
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
    target_labels = []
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
        target_labels.append(ax.annotate(f"T{i + 1}", centre, xytext=LABEL_OFFSETS[0], textcoords="offset points",
                                         fontsize=7, fontweight="bold", color=colour, zorder=31))
    margin = 0.03 * max(eta1, eta2)
    ax.set_xlim(-margin, eta1 + margin)
    ax.set_ylim(-margin, eta2 + margin)
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({LENGTH_UNIT})")
    ax.set_ylabel(f"y ({LENGTH_UNIT})")
    return target_labels


# Where a target's label may sit around its marker (points), tried in this order until it overlaps
# no other label: a robot that starts on another's target put its name right over that target's.
LABEL_OFFSETS = ((6, -6), (6, 6), (-6, 6), (-6, -6), (12, -14), (-12, 14), (0, -18), (0, 18))


def separate_labels(figure, fixed, movable) -> None:
    """Move each annotation of ``movable`` to the first of LABEL_OFFSETS where its box overlaps none
    of ``fixed`` and of the movable ones placed before it (drawn once to know the boxes)."""
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    taken = [label.get_window_extent(renderer) for label in fixed]
    for label in movable:
        for offset in LABEL_OFFSETS:
            label.xyann = offset
            box = label.get_window_extent(renderer)
            if not any(box.overlaps(other) for other in taken):
                break
        taken.append(label.get_window_extent(renderer))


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
