"""The overview page: a tile per robot with its controls and its clearances, read from the result."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps

from mmgen.layout import AVOIDANCE_FAMILIES, avoidance_layout

from mmgen.runtime.result.summary import FAMILY_NAMES
from mmgen.runtime.result.terms import robot_family_groups
from mmgen.runtime.plots import canvas
from mmgen.runtime.plots.canvas import OVERVIEW_COLUMNS, OVERVIEW_TILE, TIME_LABEL, new_figure, subscript
from mmgen.runtime.plots.scene import robot_colour, robot_name
from mmgen.runtime.plots.timeline import mark_arrival, status_line, timeline

# In place of a robot's clearances when the result does not carry them.
NO_CLEARANCES = "per-robot clearances not in this result\n(saved before file format 2: simulate it again)"


def plot_overview(result, path: Path, dpi: float | None = None) -> Path:
    """One page, a tile per robot: its controls |u_i,r| above and its smallest avoidance value per family
    below, both on log scales (values <= 0, outside the domain, as red marks at the bottom), so every
    robot's effort and margins read side by side.  The per-robot clearances are the result's
    (``robot_clearance`` and the step rows'); a run saved without them (file format 1) gets its
    controls drawn and, in place of its clearances, a note that the file lacks them."""
    shape = result.scenario.shape
    line = timeline(result)
    t = line.t
    clearances = line.robot_clearance                 # (rows, N, families) or None
    groups = robot_family_groups(shape)               # per (robot, family): the values it is taken over
    layout = avoidance_layout(shape)
    if clearances is not None:
        positive = clearances[(clearances > 0) & np.isfinite(clearances)]
        positive_floor = float(positive.min()) if positive.size else 1.0
    columns = min(OVERVIEW_COLUMNS, shape.N)
    rows = -(-shape.N // columns)
    figure = new_figure((OVERVIEW_TILE[0] * columns, OVERVIEW_TILE[1] * rows))
    grid = figure.add_gridspec(2 * rows, columns, height_ratios=[1, 1] * rows)
    colours = colormaps["tab10"]
    for i in range(shape.N):
        row, column = divmod(i, columns)
        top = figure.add_subplot(grid[2 * row, column])
        low = figure.add_subplot(grid[2 * row + 1, column], sharex=top)
        for r in range(shape.robot_control_sizes[i]):
            values = np.abs(line.controls[:, shape.robot_control_starts[i] + r])
            top.plot(t, np.where(values > 0, values, np.nan), linewidth=0.9, label=f"$u_{{{subscript(i + 1, r + 1)}}}$")
        top.set_yscale("log")
        top.set_title(f"{robot_name(i)}: |u| (log) and clearances", fontsize="small",
                      color=robot_colour(i, shape.N))
        top.tick_params(labelsize="x-small")
        if clearances is None:
            low.text(0.5, 0.5, NO_CLEARANCES, ha="center", va="center", transform=low.transAxes,
                     fontsize="x-small", color="0.4", wrap=True)
            low.set_yticks([])
        else:
            for c, f in enumerate(layout):
                if groups[i * len(AVOIDANCE_FAMILIES) + c].size:
                    values = clearances[:, i, c]
                    low.plot(t, np.where(values > 0, values, np.nan), linewidth=0.9, color=colours(c),
                             label=FAMILY_NAMES[f.name])
                    outside = values <= 0
                    if outside.any():
                        low.plot(t[outside], np.full(outside.sum(), positive_floor), "|", color="tab:red")
            low.set_yscale("log")
        low.tick_params(labelsize="x-small")
        top.set_ylabel("|u| (log)", fontsize="x-small")
        low.set_ylabel("smallest avoidance\nvalue (log)", fontsize="x-small")
        if row == rows - 1 or i + columns >= shape.N:          # the lowest tile of its column
            low.set_xlabel(TIME_LABEL, fontsize="x-small")
        mark_arrival(top, result, i)
        if i == 0:
            top.legend(fontsize="xx-small", ncol=2, loc="best")
            if clearances is not None:
                low.legend(fontsize="xx-small", ncol=2, loc="best")
    figure.suptitle(f"{result.scenario.name}: every robot's controls and clearances ({status_line(result)})",
                    fontsize="medium")
    return canvas.save_figure(figure, path, dpi)
