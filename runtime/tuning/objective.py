"""The tuning objective: one number per run, lower is better, in three tiers.

A run of a better tier beats every run of a worse one, so the search first
looks for weights under which every robot arrives, then for clearances no
smaller than a reference, then for speed:

- tier 0, arrived and clear: ``cost = T / end_time`` in [0, 1), T the time the
  last robot arrived;
- tier 1, arrived but some obstacle family came closer than its reference, or
  (``mmgen tune --accel-limit A``) some control peaked above A:
  ``cost = 1 + s / (1 + s)`` in [1, 2), s the shortfall in decades summed over
  the families, ``s = sum_f max(0, log10(reference_f / m_f))``, m_f the smallest
  avoidance value of family f over the run, plus the excess in decades
  ``max(0, log10(peak |u| / A))`` (the reference's ``accel_limit`` entry): weights
  under which every robot arrives with every |dv/dt|, |dw_m/dt| <= A rank first.
  (To tune the loop that saturates at A instead, give the scenario an
  [implementation] table with control_period and accel_limit: its runs are then
  sampled and clipped, docs/implementation.md);
- tier 2, did not arrive (stalled, end time, step-size collapse, left the
  domain): ``cost = 2 + mean_i g_i`` in [2, 3], ranked by how close the robots
  came: g_i = 0 for a robot that arrived, else its remaining fraction of the
  way, min(1, final distance / initial distance).  A run that could not start
  or raised costs 3.

The obstacle families are walls, ellipses, rods and other robots (the
avoidance values of L; the speed and joint limits are the controller's own
margins and count only through "nothing left the domain").  The reference of
each family is, by default, what the scenario's own weights reach when they
bring every robot home (tuning must not buy speed with closer passes), else
DEFAULT_CLEARANCE.

A fleet of scenarios (one weight setting for many layouts) costs
``failures + mean cost / 3``: the number of runs that did not arrive first,
the mean run cost breaking ties (it lies in [0, 1]).

CMA-ES ranks candidates and never looks at cost differences, so only this
order matters; the tiers' offsets make it explicit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

OBSTACLE_FAMILIES = ("wall", "ellipse", "rod", "robot_pair")
DEFAULT_CLEARANCE = 0.05      # avoidance value (half squared distance units) when no run sets one
ARRIVED, CLOSE, FAILED = 0, 1, 2
WORST = 3.0


@dataclass(frozen=True)
class RunOutcome:
    """What the objective reads from one run (a simulation result or a campaign row)."""

    status: str
    end_time: float
    arrival_time: tuple            # per robot; nan for a robot that did not arrive
    final_error: tuple             # per robot: end-effector distance to its target at the end
    initial_error: tuple           # per robot: the same at t = 0
    minima: dict = field(default_factory=dict)   # family -> smallest avoidance value over the run
    message: str = ""
    peak_control: float = math.nan                # the largest |u| of any robot and control over the run

    @property
    def arrived(self) -> bool:
        return self.status == "arrived"

    @property
    def arrival(self) -> float:
        """When the last robot arrived (nan unless every robot did)."""
        times = np.asarray(self.arrival_time, float)
        return float(times.max()) if self.arrived and times.size and np.isfinite(times).all() else math.nan

    def as_dict(self) -> dict:
        return {"status": self.status, "end_time": self.end_time,
                "arrival_time": [_json_float(v) for v in self.arrival_time],
                "final_error": [_json_float(v) for v in self.final_error],
                "initial_error": [_json_float(v) for v in self.initial_error],
                "minima": {k: _json_float(v) for k, v in self.minima.items()}, "message": self.message,
                "peak_control": _json_float(self.peak_control)}

    @classmethod
    def from_dict(cls, data: dict) -> "RunOutcome":
        return cls(status=data["status"], end_time=float(data["end_time"]),
                   arrival_time=tuple(_float(v) for v in data["arrival_time"]),
                   final_error=tuple(_float(v) for v in data["final_error"]),
                   initial_error=tuple(_float(v) for v in data["initial_error"]),
                   minima={k: _float(v) for k, v in data["minima"].items()}, message=data.get("message", ""),
                   peak_control=_float(data.get("peak_control")))

    @classmethod
    def failure(cls, message: str, n_robots: int, end_time: float = math.nan) -> "RunOutcome":
        """A run that raised or could not start."""
        nan = (math.nan,) * n_robots
        return cls(status="error", end_time=end_time, arrival_time=nan, final_error=nan,
                   initial_error=nan, minima={}, message=message)


def _json_float(value):
    value = float(value)
    return value if math.isfinite(value) else None if math.isnan(value) else ("inf" if value > 0 else "-inf")


def _float(value) -> float:
    if value is None:
        return math.nan
    return float(value)


def initial_errors(scenario) -> tuple:
    """Each robot's end-effector distance to its target at t = 0."""
    shape, view = scenario.shape, scenario.view()
    x0, starts = np.asarray(scenario.initial_state, float), shape.robot_state_starts
    return tuple(math.dist(x0[starts[i]:starts[i] + 2], view.target(i)) for i in range(shape.N))


def reference_clearances(outcome: RunOutcome | None, accel_limit: float | None = None) -> dict:
    """Per obstacle family, the clearance a tuned run should keep (see the module docstring), and with
    ``accel_limit`` the largest |u| it may ask for (the entry ``accel_limit``)."""
    if outcome is not None and outcome.arrived:
        reference = {f: outcome.minima[f] for f in OBSTACLE_FAMILIES if f in outcome.minima}
    else:
        reference = {f: DEFAULT_CLEARANCE for f in OBSTACLE_FAMILIES}
    if accel_limit is not None:
        reference["accel_limit"] = float(accel_limit)
    return reference


def limit_excess(outcome: RunOutcome, reference: dict) -> float:
    """Decades by which the run's peak |u| exceeds the reference's accel_limit (0 without one)."""
    limit = reference.get("accel_limit")
    if limit is None or not math.isfinite(outcome.peak_control):
        return 0.0 if limit is None or not math.isnan(outcome.peak_control) else math.inf
    return max(0.0, math.log10(outcome.peak_control / limit))


def clearance_shortfall(outcome: RunOutcome, reference: dict) -> float:
    """Decades by which the run's closest approaches fall below the reference, summed over families,
    plus the decades of :func:`limit_excess`."""
    total = limit_excess(outcome, reference)
    for family, ref in reference.items():
        if family == "accel_limit":
            continue
        m = outcome.minima.get(family)
        if m is None or not math.isfinite(m) or not ref > 0:
            continue
        total += max(0.0, math.log10(ref / m)) if m > 0 else math.inf
    return total


def progress_shortfall(outcome: RunOutcome) -> float:
    """Mean over robots of the remaining fraction of the way (0 for a robot that arrived)."""
    gaps = []
    for arrival, final, initial in zip(outcome.arrival_time, outcome.final_error, outcome.initial_error):
        if math.isfinite(arrival):
            gaps.append(0.0)
        elif math.isfinite(final) and initial > 0:
            gaps.append(min(1.0, final / initial))
        else:
            gaps.append(1.0)
    return float(np.mean(gaps)) if gaps else 1.0


def run_tier(outcome: RunOutcome, reference: dict) -> int:
    if not outcome.arrived:
        return FAILED
    return CLOSE if clearance_shortfall(outcome, reference) > 0 else ARRIVED


def run_cost(outcome: RunOutcome, reference: dict) -> float:
    """The cost of one run (module docstring); ``reference`` from :func:`reference_clearances`."""
    if outcome.status == "error":
        return WORST
    if not outcome.arrived:
        return FAILED + progress_shortfall(outcome)
    shortfall = clearance_shortfall(outcome, reference)
    if shortfall > 0:
        return CLOSE + (1.0 if math.isinf(shortfall) else shortfall / (1.0 + shortfall))
    return min(outcome.arrival / outcome.end_time, math.nextafter(1.0, 0.0))


def fleet_cost(outcomes, reference: dict) -> float:
    """failures + mean run cost / 3 over the runs of one weight setting."""
    outcomes = list(outcomes)
    if not outcomes:
        return math.inf
    failures = sum(not o.arrived for o in outcomes)
    return failures + float(np.mean([run_cost(o, reference) for o in outcomes])) / WORST
