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
radii, absolute angles, evaluated with FloatOps): :mod:`.scene` only turns a
centre, an angle and a length into a rectangle or a segment to draw.

matplotlib is used without pyplot: every figure is a ``Figure`` on an Agg
canvas, so nothing here needs a display or changes the caller's backend.

Every figure is drawn from the result alone (the overview's per-robot
clearances too: the run computes them), never by calling the run or the
solver.  One module per job: :mod:`.canvas` (sizes, labels, writing a
figure), :mod:`.scene` (bodies and workspace), :mod:`.timeline` (what curves
are drawn from), :mod:`.figures` (workspace, L, clearances), :mod:`.robots`
(Figs. 3-9), :mod:`.overview`, :mod:`.all_figures` (:func:`plot_run`),
:mod:`.animation`.
"""
from __future__ import annotations

from mmgen.runtime.plots.all_figures import FIGURE_GROUPS, plot_run
from mmgen.runtime.plots.animation import animate_run
from mmgen.runtime.plots.canvas import (ANIMATION_DPI, ANIMATION_FPS, ANIMATION_SIZE, DPI, FAMILY_TITLES, FAMILY_UNITS,
                                        FIGURE_SIZE, FORMAT, LENGTH_UNIT, MAX_FRAMES, OVERVIEW_COLUMNS, OVERVIEW_TILE,
                                        SNAPSHOTS, TIME_LABEL, sample_indices, scene_size)
from mmgen.runtime.plots.figures import clearance_figure, plot_clearances, plot_lyapunov, plot_workspace
from mmgen.runtime.plots.overview import NO_CLEARANCES, plot_overview
from mmgen.runtime.plots.robots import plot_robot, robot_figures
from mmgen.runtime.plots.scene import (RobotDrawing, RobotPose, Workspace, draw_environment, end_effector_path,
                                       environment_legend_handles, link_polyline, platform_outline, robot_colour,
                                       robot_name, robot_pose)
from mmgen.runtime.plots.timeline import Timeline, timeline

__all__ = ["plot_run", "FIGURE_GROUPS", "animate_run", "plot_workspace", "plot_lyapunov", "plot_clearances",
           "clearance_figure", "plot_overview", "NO_CLEARANCES", "plot_robot", "robot_figures", "Workspace",
           "RobotPose", "RobotDrawing", "robot_pose", "end_effector_path", "platform_outline", "link_polyline",
           "robot_colour", "robot_name", "draw_environment", "environment_legend_handles", "Timeline", "timeline",
           "sample_indices", "scene_size", "DPI", "FORMAT", "FIGURE_SIZE", "OVERVIEW_COLUMNS", "OVERVIEW_TILE", "ANIMATION_SIZE",
           "ANIMATION_DPI", "ANIMATION_FPS", "MAX_FRAMES", "SNAPSHOTS", "TIME_LABEL", "LENGTH_UNIT", "FAMILY_TITLES",
           "FAMILY_UNITS"]
