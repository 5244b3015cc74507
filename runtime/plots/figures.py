"""The run's own figures: the workspace (Fig. 2), L(t), and the smallest value of each avoidance family.

The exact extrema of the run (``result.account``) are marked on the curves.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from mmgen.layout import AVOIDANCE_FAMILIES

from mmgen.runtime.result import across_changes, taken_detours
from mmgen.runtime.plots import canvas
from mmgen.runtime.plots.canvas import (FAMILY_TITLES, FAMILY_UNITS, FIGURE_SIZE, SNAPSHOTS, TIME_LABEL, new_figure,
                                        sample_indices, use_log_scale)
from mmgen.runtime.plots.scene import (RobotDrawing, Workspace, draw_environment, end_effector_path, separate_labels,
                                       environment_legend_handles, robot_colour, robot_name, robot_pose)
from mmgen.runtime.plots.timeline import status_line, timeline

def plot_workspace(result, path: Path, dpi: float | None = None) -> Path:
    """Fig. 2: obstacles, targets, end-effector paths, bodies at SNAPSHOTS times."""
    workspace = Workspace.from_scenario(result.scenario)
    line = timeline(result)
    states, t = line.states, line.t
    figure = new_figure(canvas.scene_size(FIGURE_SIZE["workspace"], workspace.eta, "workspace"))
    ax = figure.add_subplot()
    target_labels = draw_environment(ax, workspace)
    shape = workspace.shape
    snapshots = sample_indices(t, SNAPSHOTS)
    for rank, k in enumerate(snapshots):
        # later snapshots drawn stronger, so the direction of motion reads at a glance
        strength = (rank + 1) / len(snapshots)
        for i in range(shape.N):
            RobotDrawing(ax, workspace, i, states[k], alpha=strength, zorder=3 + rank)
    names = []
    for i in range(shape.N):
        ax.plot(*end_effector_path(shape, states, i), color=robot_colour(i, shape.N), linewidth=1.4, zorder=10)
        start = robot_pose(workspace, states[0], i)
        # the name sits above the starting platform, clear of its bodies
        names.append(ax.annotate(robot_name(i), start.centres[0] + [0.0, workspace.radii[i][0]], xytext=(0, 8),
                                 textcoords="offset points",
                                 ha="center", va="center", fontsize=10, fontweight="bold", zorder=20,
                                 bbox=dict(boxstyle="round,pad=0.15", facecolor="white",
                                           edgecolor=robot_colour(i, shape.N), alpha=0.8)))
    times = ", ".join(f"{t[k]:.3g}" for k in snapshots)
    ax.set_title(f"{result.scenario.name}: paths of the end-effectors ({status_line(result)})\n"
                 f"bodies drawn at t = {times}, faint to strong", fontsize="medium")
    handles = environment_legend_handles(workspace)
    waypoints = taken_detours(getattr(result, "statistics", None))
    for r in waypoints:
        colour = robot_colour(r.robot - 1, shape.N)
        ax.plot(*r.waypoint, marker="P", color=colour, markersize=8, markeredgecolor="black",
                markeredgewidth=0.6, linestyle="none", zorder=30)
        ax.annotate(f"W{r.robot}", r.waypoint, xytext=(6, 4), textcoords="offset points", fontsize=7,
                    color=colour, zorder=31)
    if waypoints:
        handles.append(Line2D([], [], marker="P", color="0.5", markeredgecolor="black", linestyle="none",
                              label="detour waypoint Wi"))
    event = (getattr(result, "statistics", None) or {}).get("event")
    if event:       # a sampled run that ended at the boundary of the domain: where, on the last state
        for robot, body in event.get("bodies", []):
            centre = robot_pose(workspace, states[-1], robot).centres[body]
            ax.plot(*centre, marker="*", color="red", markersize=16, markeredgecolor="black", markeredgewidth=0.8,
                    linestyle="none", zorder=40)
        handles.append(Line2D([], [], marker="*", color="red", markeredgecolor="black", linestyle="none",
                              label=f"{event['status'].replace('_', ' ')} at t = {event['time']:.6g}"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.08),
              ncol=len(handles) if len(handles) <= 7 else 4, fontsize="small", frameon=False)
    separate_labels(figure, names, target_labels)
    return canvas.save_figure(figure, path, dpi)


def plot_lyapunov(result, path: Path, dpi: float | None = None) -> Path:
    """L(t), log scale while positive, with any sample where L rose beyond round-off marked."""
    line = timeline(result)
    t, L = line.t, line.lyapunov
    figure = new_figure(FIGURE_SIZE["lyapunov"])
    ax = figure.add_subplot()
    ax.plot(t, L, color="tab:blue", linewidth=1.4, label="$L(\\mathbf{x}(t))$")
    use_log_scale(ax, L)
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
    ax.set_title(f"Lyapunov function: {verdict}\n({status_line(result)})", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return canvas.save_figure(figure, path, dpi)


# Characters per line of a clearance panel's minimum annotation: a third of the 11-inch figure in
# x-small type holds about 45; 34 leaves the margins.
ANNOTATION_CHARACTERS = 34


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
    # the text sits inside the panel, in the half away from the point, wrapped to the panel's width,
    # with an arrow to the point: next to the point a long pair name ran past the panel's edge
    text = "\n".join(textwrap.wrap(f"min {e.value:.4g} at t = {e.time:.4g}: {e.text}", ANNOTATION_CHARACTERS))
    ax.annotate(text, (e.time, e.value), xytext=(0.03 if right_half else 0.97, 0.96), textcoords="axes fraction",
                ha="left" if right_half else "right", va="top", fontsize="x-small", color=colour,
                arrowprops=dict(arrowstyle="-", color=colour, linewidth=0.6, shrinkB=3),
                bbox=dict(boxstyle="round,pad=0.2", facecolor="white", edgecolor="none", alpha=0.8))


def plot_clearances(result, path: Path, dpi: float | None = None) -> Path:
    """Write :func:`clearance_figure`."""
    return canvas.save_figure(clearance_figure(result), path, dpi)


def clearance_figure(result) -> Figure:
    """The smallest avoidance value of each family over time (each must stay > 0).

    Every panel on the same kind of scale: linear, from zero (drawn) or below
    it, so how close a family came to its limit reads the same in each.
    """
    line = timeline(result)
    t = line.t
    families = [f for f in AVOIDANCE_FAMILIES if f in line.clearance]
    figure = new_figure(FIGURE_SIZE["clearances"])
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
    figure.suptitle(f"Minimum clearances (every avoidance function must stay > 0; {status_line(result)})",
                    fontsize="medium")
    return figure
