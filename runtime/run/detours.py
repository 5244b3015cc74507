"""Detours round a rod or an ellipse: what a run does for a robot at rest away from its target.

Why: L's barrier for a rod depends only on the distance to the rod's closest
point, so a robot whose target lies behind a rod can come to rest against it,
attraction and barrier balanced, at a local minimum of L or at a rest point of
the nonholonomic closed loop.  No single weight setting removes every such rest
point of random layouts (README, "Tuning"): a weight moves where the robot
rests, not whether.  What frees it is a different target for a while.

With ``[run] detours = K`` (K >= 1; 0, the default, is the paper's closed loop
unchanged) the C integrator's run is watched between its chunks of steps:

- a robot *rests* when its end-effector is outside its target disk, each of
  v, w_0..w_n is below :data:`REST_SPEED` of its limit (vmax, vmax/rho_min,
  wmax_m), and over :data:`DETOUR_REST` time units of that it came no closer to
  its target than by STALL_FRACTION of the distance left (the stall rule's
  fraction); then, if the avoidance term pushing hardest on it (largest
  weight / value, the rule the stall message names) is a rod or an ellipse,
  its target moves to a *waypoint*: beyond an end of the rod, along it, by the
  robot's length (platform plus links); or beside the ellipse, across the line
  from its centre to the target, by its larger semi-axis plus the robot's
  length; of the two, the one on the shorter way from the end-effector to the
  target that lies inside the workspace by the robot's length and clear of
  every ellipse and rod by half of it;
- the integrator starts again from the current state and time with the
  waypoint as that robot's target; the detour ends, and the real target comes
  back (another start), when the end-effector comes within
  :data:`WAYPOINT_REACHED` robot lengths of the waypoint, when the robot rests
  again, or when every robot has arrived at the target in force;
- each robot takes at most K detours; a robot held by a wall or another robot,
  or with no admissible waypoint, gets none (the record says why).

Every stretch between two starts is a run of the paper's closed loop with fixed
targets: L (with the targets in force) does not rise along it and every step
stays inside the domain of L.  At a start the targets change, and with them L
and the controls, which jump; the samples and step rows hold both values at the
switch time.  The last stretch has the real targets, so an "arrived" run
arrives as the paper defines it, and the run's account (closest approaches,
peaks, arrival times) is taken over every stretch.
"""
from __future__ import annotations

import math

import numpy as np

from mmgen import model
from mmgen.mathops import FloatOps
from mmgen.layout import avoidance_layout, parameter_layout
from mmgen.shape import Shape

from mmgen.runtime.base.names import describe_avoidance
from mmgen.runtime.result.detour import DetourRecord
from mmgen.runtime.result.outcome import STALL_FRACTION
from mmgen.runtime.result.terms import pushing_hardest

# Time units a robot rests before it takes a detour: longer than a platform's
# turn on the spot, which also slows the end-effector, and short next to a run
# (the rest points seen in random layouts are reached 10-20 time units after
# the robot stops closing in and never left).
DETOUR_REST = 5.0
# Resting: every speed below this fraction of its limit.  Not arrival_speed: a
# robot held near others decays slowly (seen: |w| 1e-2 to 1e-3 over 100 time
# units, 14 from its target), and arrival_speed may be 0.
REST_SPEED = 0.01
# The detour ends when the end-effector is this many robot lengths from the
# waypoint: past the end of the rod, with its way to the target clear of it.
WAYPOINT_REACHED = 0.25


class DetourPlanner:
    """Decides, between chunks of a C run, when a robot's target moves to a waypoint and back.

    ``p`` (the run's parameter array, handed to the integrator on every call) is
    changed in place; a method that returns True asks for a new start at the
    current state and time.  ``records``: one :class:`DetourRecord` per detour (taken or refused).
    """

    def __init__(self, shape: Shape, scenario, solver, limit: int):
        self.shape, self.solver, self.limit = shape, solver, int(limit)
        self.real_p = np.array(scenario.parameters, dtype=float)
        view = model.ParameterView(shape, [float(v) for v in self.real_p])
        self.targets = np.array([view.target(i) for i in range(shape.N)], float)
        self.radius = np.asarray(scenario.target_radius, float)
        robots = view.robots()        # each robot's own length and speed limits
        self.lengths = [float(np.sum(robot.link_length)) for robot in robots]
        self.eta = np.array(view.eta, float)
        params = parameter_layout(shape)
        self.target = params["target"]
        self.rods = params["rod"].view(self.real_p).reshape(-1, 4)
        self.ellipses = params["ellipse"].view(self.real_p).reshape(-1, 5)
        self.speed_limits = [REST_SPEED * np.array(robot.speed_limits(math), float) for robot in robots]
        self.resting_since = [None] * shape.N
        self.rest_distance = [math.inf] * shape.N
        self.refused_at = [None] * shape.N          # rest start of an episode already refused
        self.active = {}                             # robot -> index into records
        self.taken = [0] * shape.N
        self.records: list[DetourRecord] = []

    def on_waypoint(self) -> np.ndarray:
        """Per robot: on a detour now, its target in force a waypoint rather than its own."""
        return np.array([i in self.active for i in range(self.shape.N)], bool)

    # ---------------------------------------------------------- between chunks

    def after_chunk(self, t: float, x, p) -> bool:
        """Watch the state at time t; True: p changed, start again from (t, x)."""
        x = np.asarray(x, float)
        changed = False
        for i in range(self.shape.N):
            robot, n = x[self.shape.robot_state_slice(i)], self.shape.robot_links(i)
            target = self.targets[i] if i not in self.active else self.records[self.active[i]].waypoint
            distance = math.hypot(robot[0] - target[0], robot[1] - target[1])
            if i in self.active and distance <= WAYPOINT_REACHED * self.lengths[i]:
                changed |= self._end(i, t, p, "reached the waypoint")
                continue
            slow = bool(np.all(np.abs(robot[n + 3:]) < self.speed_limits[i]))
            if not slow or (i not in self.active and distance < self.radius[i]):
                self.resting_since[i] = None
                continue
            if self.resting_since[i] is None:
                self.resting_since[i], self.rest_distance[i] = t, distance
                continue
            if t - self.resting_since[i] < DETOUR_REST:
                continue
            if self.rest_distance[i] - distance > STALL_FRACTION * max(distance - self.radius[i], 0.0):
                # slow but still closing in: a new rest window starts here
                self.resting_since[i], self.rest_distance[i] = t, distance
                continue
            if i in self.active:
                changed |= self._end(i, t, p, "rested on the way")
            elif self.taken[i] < self.limit and self.refused_at[i] != self.resting_since[i]:
                changed |= self._begin(i, t, x, p)
        return changed

    def after_segment(self, t: float, p, outcome: str) -> bool:
        """The integrator stopped at t with ``outcome``: True when a start with the real targets
        should follow (every robot arrived, one of them at its waypoint)."""
        if not self.active:
            return False
        if outcome != "arrived":
            # no start follows: the robots stay on their detours (no target change at t)
            for i in list(self.active):
                k = self.active.pop(i)
                self.records[k] = self.records[k].with_end(f"still on it when the run ended ({outcome})")
            return False
        for i in list(self.active):
            self._end(i, t, p, "arrived at the waypoint")
        return True

    # ---------------------------------------------------------- the decisions

    def _begin(self, i: int, t: float, x, p) -> bool:
        out = self.solver.evaluate(x, p)
        k = pushing_hardest(self.shape, out["avoidance"], p, i)
        what = describe_avoidance(self.shape, k) if k >= 0 else {"family": "none", "text": "nothing"}
        start = self.shape.robot_state_starts[i]
        position = np.asarray(x[start:start + 2], float)
        obstacle = waypoint = None
        if what["family"] in ("rod", "ellipse"):
            family = avoidance_layout(self.shape)[what["family"]]
            which = int(np.unravel_index(k - family.offset, family.extents)[2])
            obstacle = f"{what['family']} {which + 1}"
            length = self.lengths[i]
            options = (self._rod_waypoints(which, length) if what["family"] == "rod"
                       else self._ellipse_waypoints(which, self.targets[i], length))
            waypoint = self._shortest_admissible(options, position, self.targets[i], length)
            how = None if waypoint is not None else f"no detour: no admissible waypoint round {obstacle}"
        else:
            how = f"no detour: held by {what['text']}, not by a rod or an ellipse"
        self.records.append(DetourRecord(robot=i + 1, time=float(t), held_by=what["text"], obstacle=obstacle,
                                         waypoint=None if waypoint is None else tuple(float(v) for v in waypoint),
                                         how=how))
        if waypoint is None:
            self.refused_at[i] = self.resting_since[i]
            return False
        self.taken[i] += 1
        self.active[i] = len(self.records) - 1
        self.resting_since[i] = None
        p[self.target.slice(i)] = waypoint
        return True

    def _end(self, i: int, t: float, p, how: str) -> bool:
        k = self.active.pop(i)
        self.records[k] = self.records[k].with_end(how, ended=float(t))
        self.resting_since[i] = None
        p[self.target.slice(i)] = self.targets[i]
        return True

    def _rod_waypoints(self, rod: int, length: float) -> list:
        """Beyond each end of the rod, along it, by the robot's length."""
        a, b = self.rods[rod, :2], self.rods[rod, 2:]
        along = (b - a) / np.linalg.norm(b - a)
        return [a - length * along, b + length * along]

    def _ellipse_waypoints(self, ellipse: int, target, length: float) -> list:
        """Beside the ellipse on either side of the line from its centre to the target, by its
        larger semi-axis plus the robot's length."""
        o1, o2, A, B, _ = self.ellipses[ellipse]
        centre = np.array([o1, o2])
        towards = target - centre
        norm = np.linalg.norm(towards)
        if norm == 0.0:
            return []
        across = np.array([-towards[1], towards[0]]) / norm
        reach = max(A, B) + length
        return [centre + reach * across, centre - reach * across]

    def _shortest_admissible(self, options, position, target, length: float):
        """The admissible waypoint on the shortest way from the end-effector to the target, or None."""
        ways = sorted(options, key=lambda w: np.linalg.norm(position - w) + np.linalg.norm(w - target))
        return next((w for w in ways if self._admissible(w, length)), None)

    def _admissible(self, w, length: float) -> bool:
        """Inside the workspace by the robot's length, clear of every rod and ellipse by half of it:
        the avoidance values of L (mmgen.model) of a disk of that radius at the waypoint, all > 0."""
        x, y = float(w[0]), float(w[1])
        half = 0.5 * length
        values = model.wall_avoidance(x, y, length, *self.eta)
        values += [model.rod_avoidance(FloatOps, x, y, half, *rod) for rod in self.rods]
        values += [model.ellipse_avoidance(x, y, half, o1, o2, A, B, *model.ellipse_frame(FloatOps, psi))
                   for o1, o2, A, B, psi in self.ellipses]
        return all(v > 0 for v in values)
