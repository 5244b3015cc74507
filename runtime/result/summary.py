"""A run's summary in words: outcome, per robot, per family, L; every number from the account."""
from __future__ import annotations

import numpy as np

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


def summary_text(result) -> str:
    """A few lines for a terminal: outcome, per robot, per family, L; every number from the account."""
    sc = result.scenario
    shape = sc.shape
    stats = result.statistics
    account = result.account
    lines = [f"scenario {sc.name}: N={shape.N}, n={shape.n}, q={shape.q}, z={shape.z}; "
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
        arrival = "-" if not np.isfinite(account.arrival_time[i]) else f"{account.arrival_time[i]:.6f}"
        control, speed = account.peak_control(i), account.peak_speed(i)
        lines.append(f"  {i + 1:>5}  {arrival:>12}  {result.final_error[i]:>11.4g}  "
                     f"{control.value:>8.4g} |u_{i + 1},{control.index % (shape.n + 2) + 1}| "
                     f"(t = {control.time:<8.5g}) {speed.value:>8.4g} "
                     f"{speed.text.split(' ', 2)[2]} (t = {speed.time:.5g})"
                     + (f"  {account.effort(i):>10.4g}  {account.saturated_time[i]:>9.4g}" if sampled else ""))
    lines.append("closest approach over the whole run (smallest avoidance value; > 0 is clear; "
                 "to 4 digits):")
    event = stats.get("event") or {}
    for family, e in account.family_minimum().items():
        if e.value <= 0 and e.index == event.get("index"):
            lines.append(f"  {e.text} reached 0 at t = {e.time:.9g}: the {event['status'].replace('_', ' ')} "
                         f"that ended the run")
        elif e.value <= 0:
            lines.append(f"  WARNING: {e.text} reached {e.value:.3g} at t = {e.time:.6g}: the solution's "
                         f"dense output left the domain of L between the points the integrator checked")
        lines.append(f"  {FAMILY_NAMES[family]:<13} {e.value:>10.4g} at t = {e.time:<8.5g} ({e.text})")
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
        lines.append(f"L along the sampled run ({stats['control_samples']} control samples; a held input may "
                     f"raise it, Theorem 1 is about the continuous loop): from {account.lyapunov_start:.6g}{end}")
    elif stretches > 1:       # the targets, and with them L, changed between stretches (detours)
        lines.append(f"L non-increasing along each of the {stretches} stretches between target changes "
                     f"(detours; L jumps where a target changes): {verdict}")
    else:
        lines.append(f"L non-increasing: {verdict}")
    return "\n".join(lines)
