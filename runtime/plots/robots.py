"""Figs. 3-9 of each robot: platform and link velocities, orientations, controls, with log-magnitude panels."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from mmgen import model
from mmgen.layout import robot_state_layout

from mmgen.runtime.plots import canvas
from mmgen.runtime.plots.canvas import FIGURE_SIZE, FORMAT, TIME_LABEL, new_figure, subscript
from mmgen.runtime.plots.scene import robot_name
from mmgen.runtime.plots.timeline import mark_arrival, timeline

def _series(result, i: int, title: str, ylabel: str, curves, t=None, magnitude: bool = False,
            peaks=(), limits=()) -> Figure:
    """One time-series figure: a line per (label, values), the zero line, robot i's arrival.

    ``magnitude``: a second panel below with |value| on a log scale (what the
    tail after arrival does); ``peaks``: (time, value, label) points marked;
    ``limits``: per curve its bound (+-, dashed in the curve's colour, on both panels), or None.
    """
    figure = new_figure(FIGURE_SIZE["series"] if magnitude else FIGURE_SIZE["lyapunov"])
    axes = figure.subplots(2, 1, sharex=True, height_ratios=(3, 2)) if magnitude else [figure.add_subplot()]
    ax = axes[0]
    t = np.asarray(result.t if t is None else t)
    lines = [ax.plot(t, values, linewidth=1.3, label=label)[0] for label, values in curves]
    ax.axhline(0.0, color="black", linewidth=0.6)
    for line, bound in zip(lines, limits):
        if bound is not None:
            for sign in (1.0, -1.0):
                ax.axhline(sign * bound, color=line.get_color(), linestyle="--", linewidth=0.9,
                           label=f"limit $\\pm${bound:.3g} ({line.get_label().split(' ')[0]})" if sign > 0 else None)
    for when, value, label in peaks:
        ax.plot(when, value, "v" if value < 0 else "^", color="black", markersize=5, zorder=5)
        ax.annotate(label, (when, value), xytext=(4, 0), textcoords="offset points", fontsize="x-small",
                    va="center")
    mark_arrival(ax, result, i)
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
        for line, bound in zip(lines, limits):
            if bound is not None:
                low.axhline(bound, color=line.get_color(), linestyle="--", linewidth=0.9)
        low.set_yscale("log")
        low.set_ylabel("|value| (log)")
        low.grid(True, alpha=0.3, which="both")
        mark_arrival(low, result, i)
    axes[-1].set_xlabel(TIME_LABEL)
    return figure


def _control_peaks(result, i: int, components) -> list:
    """(time, value, label) of robot i's exact peak |u| among ``components`` (0-based r), from the account."""
    account = getattr(result, "account", None)
    if account is None:
        return []
    start = result.scenario.shape.robot_control_starts[i]
    k = start + max(components, key=lambda r: account.control_peak[start + r])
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
    n = shape.robot_links(i)
    fields = robot_state_layout(shape, i)
    line = timeline(result)
    block = line.states[:, shape.robot_state_slice(i)]
    theta = block[:, fields["theta"].slice()]
    v = block[:, fields["v"].index()]
    omega = block[:, fields["omega"].slice()]
    # controls per robot: (u_i1, u_i2, u_i3..u_i,n+2) = d/dt (v, w_0, w_1..w_n)
    u = line.controls[:, shape.robot_control_slice(i)]
    name, r, t = robot_name(i), i + 1, line.t
    # the bounds the speed barriers U keep |v|, |w_0|, |w_m| under (the model's one definition)
    view = model.ParameterView(shape, [float(value) for value in np.asarray(result.scenario.parameters, float)])
    bounds = [float(b) for b in view.robot(i).speed_limits(math)]       # robot i's own limits
    return [
        (f"robot{r}_platform_velocities",
         _series(result, i, f"Velocities of the wheeled platform of {name}",
                 "velocity (units / time unit, rad / time unit)",
                 [(f"$v_{{{r}}}$ (units / time unit)", v),
                  (f"$\\omega_{{{subscript(r, 0)}}}$ (rad / time unit)", omega[:, 0])], t, magnitude=True,
                 limits=bounds[:2])),
        (f"robot{r}_link_velocities",
         _series(result, i, f"Rotational velocities of the {n} links of {name}",
                 "angular velocity (rad / time unit)",
                 [(f"$\\omega_{{{subscript(r, m)}}}$", omega[:, m]) for m in range(1, n + 1)], t, magnitude=True,
                 limits=bounds[2:])),
        (f"robot{r}_orientations",
         _series(result, i, f"Orientations of the articulated bodies of {name}", "angle (rad)",
                 [(f"$\\theta_{{{subscript(r, 0)}}}$ (platform heading)", theta[:, 0])]
                 + [(f"$\\theta_{{{subscript(r, m)}}}$ (link {m} relative to body {m - 1})", theta[:, m])
                    for m in range(1, n + 1)], t)),
        (f"robot{r}_platform_controls",
         _series(result, i, f"Controllers of the wheeled platform of {name}",
                 "control (units / time unit², rad / time unit²)",
                 [(f"$u_{{{subscript(r, 1)}}}$ = d$v_{{{r}}}$/dt", u[:, 0]),
                  (f"$u_{{{subscript(r, 2)}}}$ = d$\\omega_{{{subscript(r, 0)}}}$/dt", u[:, 1])], t, magnitude=True,
                 peaks=_control_peaks(result, i, [0, 1]))),
        (f"robot{r}_link_controls",
         _series(result, i, f"Controllers of the {n} links of {name}", "control (rad / time unit²)",
                 [(f"$u_{{{subscript(r, m + 2)}}}$ = d$\\omega_{{{subscript(r, m)}}}$/dt", u[:, m + 1])
                  for m in range(1, n + 1)], t, magnitude=True,
                 peaks=_control_peaks(result, i, list(range(2, n + 2))))),
    ]


def plot_robot(result, i: int, directory: Path, fmt: str = FORMAT, dpi: float | None = None) -> list[Path]:
    """Write robot i's figures (see :func:`robot_figures`) into `directory` (created)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return [canvas.save_figure(figure, directory / f"{name}.{fmt}", dpi) for name, figure in robot_figures(result, i)]
