"""A run's summary in words: outcome, per robot, per family, L; every number from the account."""
from __future__ import annotations

import math

import numpy as np

from mmgen import model
from mmgen.layout import avoidance_layout
from mmgen.runtime.base.names import AVOIDANCE_UNITS
from mmgen.runtime.result.account import LYAPUNOV_RTOL
from mmgen.runtime.result.status import STATUS_WORDS

FAMILY_NAMES = {
    "wall": "walls",
    "ellipse": "ellipses",
    "rod": "rods",
    "robot_pair": "other robots",
    "speed": "speed limits",
    "joint": "joint limits",
}


def _when(time: float) -> str:
    """"(t = 2.6)", padded after the parenthesis so the columns line up."""
    return f"{f'(t = {time:.5g})':<15}"


def _arrival(result, i: int) -> str:
    """Robot i's arrival time, or why there is none: inside its target but still moving, or not there."""
    time = result.account.arrival_time[i]
    if np.isfinite(time):
        return f"{time:.6f}"
    radius = np.broadcast_to(np.asarray(result.scenario.target_radius, float), (result.scenario.shape.N,))
    return "settling" if result.final_error[i] < radius[i] else "not arrived"


def limit_margin(shape, parameters, family: str, extremum) -> tuple[float, str]:
    """A speed or joint limit's extremum as the margin left in the unit a user reads: (margin, unit).

    The avoidance values are half differences of squares (U = (vmax^2 - v^2)/2); the model inverts
    them (model.speed_margin, model.joint_margin)."""
    field = avoidance_layout(shape)[family]
    robot, entry = np.unravel_index(extremum.index - field.offset, field.extents)
    if family == "joint":
        return model.joint_margin(shape.robot_links(int(robot)), int(entry), extremum.value), "rad"
    view = model.ParameterView(shape, [float(v) for v in np.asarray(parameters, float)])
    limits = view.robot(int(robot)).speed_limits(math)        # that robot's own limits
    unit = "units/time unit" if entry == 0 else "rad/time unit"          # v, or a turning rate
    return model.speed_margin(float(limits[entry]), extremum.value), unit


def summary_text(result) -> str:
    """A few lines for a terminal: outcome, per robot, per family, L; every number from the account."""
    sc = result.scenario
    shape = sc.shape
    stats = result.statistics
    account = result.account
    lines = [f"scenario {sc.name}: N={shape.N}, n={shape.links_label}, q={shape.q}, z={shape.z}; "
             f"method {result.method}; integration {result.wall_time:.3f} s"]
    if stats:
        rejected = stats.get("rejected_error")
        error = "error rejections not counted by this method" if rejected is None else f"{rejected} error"
        lines.append(f"  {stats.get('accepted', 0)} steps accepted, {stats.get('rejected', 0)} rejected "
                     f"({error}, {stats.get('rejected_domain', 0)} domain, "
                     f"{stats.get('rejected_lyapunov', 0)} L rising), "
                     f"{stats.get('evaluations', 0)} right-hand side evaluations, "
                     f"{stats.get('located_evaluations', 0)} more to locate extrema")
    lines.append(f"status: {STATUS_WORDS.get(result.status, result.status)}: {result.message}")
    if account is None:
        return "\n".join(lines)
    sampled = bool(stats.get("control_samples"))
    lines.append("  robot  arrival time  final error  peak control (when)         peak speed (when)"
                 + ("      int |u|^2  saturated" if sampled else ""))
    for i in range(shape.N):
        control, speed = account.peak_control(i), account.peak_speed(i)
        lines.append(f"  {i + 1:>5}  {_arrival(result, i):>12}  {result.final_error[i]:>11.4g}  "
                     f"{control.value:>8.4g} |u_{i + 1},{shape.robot_of_control(control.index)[1] + 1}| "
                     f"{_when(control.time)} {speed.value:>8.4g} "
                     f"{speed.text.split(' ', 2)[2]} (t = {speed.time:.5g})"
                     + (f"  {account.effort(i):>10.4g}  {account.saturated_time[i]:>9.4g}" if sampled else ""))
    if any(_arrival(result, i) == "settling" for i in range(shape.N)):
        lines.append(f"  (settling: inside its target disk, still faster than arrival_speed = "
                     f"{sc.settings.arrival_speed:g} at the end)")
    lines.append("closest approach over the whole run (> 0 is clear; to 4 digits): obstacles as the "
                 "smallest avoidance value, limits as the margin left")
    event = stats.get("event") or {}
    for family, e in account.family_minimum().items():
        if e.value <= 0 and e.index == event.get("index"):
            lines.append(f"  {e.text} reached 0 at t = {e.time:.9g}: the {event['status'].replace('_', ' ')} "
                         f"that ended the run")
        elif e.value <= 0:
            lines.append(f"  WARNING: {e.text} reached {e.value:.3g} at t = {e.time:.6g}: the solution's "
                         f"dense output left the domain of L between the points the integrator checked")
        if family in AVOIDANCE_UNITS:
            value, unit = e.value, AVOIDANCE_UNITS[family]
        else:
            value, unit = limit_margin(shape, sc.parameters, family, e)
            unit += " from the limit"
        lines.append(f"  {FAMILY_NAMES[family]:<13} {value:>10.4g} {unit:<28} at t = {e.time:<8.5g} ({e.text})")
    ratio = account.lyapunov_largest_rise / float(stats.get("lyapunov_rtol", LYAPUNOV_RTOL) or 1.0)
    if ratio <= 1.0:
        detail = ("it fell between every two compared points of every step" if ratio <= 0 else
                  f"largest rise {ratio:.2g} of the round-off allowance")
        verdict = f"yes, from {account.lyapunov_start:.6g} to {account.lyapunov_end:.6g} ({detail})"
    else:
        verdict = f"NO: it rose by {ratio:.3g} times the round-off allowance"
    stretches = int(stats.get("stretches", 1) or 1)
    if stats.get("control_samples"):     # Theorem 1 is about the continuous loop; held inputs may raise L
        end = ("; the run ended on the boundary of its domain, where L is not defined" if event
               else f" to {account.lyapunov_end:.6g}")
        braked = stats.get("braking_samples") or 0
        samples = f"{stats['control_samples']} control samples" + (f", {braked} braking" if braked else "")
        lines.append(f"L along the sampled run ({samples}; a held input may "
                     f"raise it, Theorem 1 is about the continuous loop): from {account.lyapunov_start:.6g}{end}")
    elif stretches > 1:       # the targets, and with them L, changed between stretches (detours)
        lines.append(f"L non-increasing along each of the {stretches} stretches between target changes "
                     f"(detours; L jumps where a target changes): {verdict}")
    else:
        lines.append(f"L non-increasing: {verdict}")
    return "\n".join(lines)
