"""What the tuner searches: one number per family of tuning parameters, in log space.

The families are the weights alpha (walls), gamma (ellipses), sigma (rods),
phi (other robots), beta (speed limits), xi (joint limits), the damping
delta and the limit floor.  A weight family is searched as one factor on
the scenario's own values of it, every robot and entry scaled together, so
the structure a scenario gives its weights (gamma drawn per body and
ellipse, beta growing with the square of each speed limit, delta with each
robot's distance) survives tuning.  limit_floor is searched as its value
(the scenario's is often 0, which no factor moves).  Each is searched
log-uniformly between its bounds; the optimizer sees every searched family
as one coordinate in [0, 1].

A ``[tuning]`` table in the scenario file fixes some families and bounds
others::

    [tuning]
    alpha = "fixed"            # keep the file's alpha
    xi = 0.5                   # fix xi at 0.5 times the file's
    beta = [0.1, 100.0]        # search a factor on the file's beta in [0.1, 100]
    limit_floor = [1e-3, 1.0]  # search limit_floor itself in [1e-3, 1]

Families the file does not name are searched within DEFAULT_BOUNDS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mmgen.layout import parameter_layout
from mmgen.runtime.base.toml_read import unknown_key

FAMILIES = ("alpha", "gamma", "sigma", "phi", "beta", "xi", "delta", "limit_floor")
WEIGHT_FAMILIES = FAMILIES[:-1]
DEFAULT_BOUNDS = {name: (1e-2, 1e2) for name in WEIGHT_FAMILIES} | {"limit_floor": (1e-4, 1.0)}
MEANING = {"alpha": "walls", "gamma": "ellipses", "sigma": "rods", "phi": "other robots",
           "beta": "speed limits", "xi": "joint limits", "delta": "damping", "limit_floor": "limit floor eps"}


class TuningError(ValueError):
    """Bad tuning input; ``problems`` holds one line per violation."""

    def __init__(self, problems, source: str | None = None):
        self.problems = list(problems)
        prefix = f"{source}: " if source else ""
        super().__init__("\n".join(prefix + p for p in self.problems))


# A best coordinate within this fraction of a range's (log) width from its end is "at the bound"
# (5% of the default 4 decades is a factor 1.6): the tuner then warns that the optimum may lie beyond.
BOUND_MARGIN = 0.05


@dataclass(frozen=True)
class Dimension:
    """One searched family: log-uniform between low and high."""

    name: str
    low: float
    high: float

    def value(self, u: float) -> float:
        """The factor (or limit_floor value) at coordinate u in [0, 1]."""
        u = min(max(float(u), 0.0), 1.0)
        return float(10.0 ** (math.log10(self.low) + u * (math.log10(self.high) - math.log10(self.low))))

    def coordinate(self, value: float) -> float:
        """The coordinate of ``value``, clipped into [0, 1]."""
        if self.high == self.low:
            return 0.5
        value = min(max(value, self.low), self.high)
        return (math.log10(value) - math.log10(self.low)) / (math.log10(self.high) - math.log10(self.low))


@dataclass(frozen=True)
class SearchSpace:
    """The searched dimensions and the fixed families (factor, or limit_floor value; None: the file's)."""

    dimensions: tuple
    fixed: tuple = ()                  # ((name, value or None), ...)

    @property
    def names(self) -> tuple:
        return tuple(d.name for d in self.dimensions)

    def __len__(self) -> int:
        return len(self.dimensions)

    def settings(self, u) -> dict:
        """family -> factor (limit_floor: value) for coordinates ``u``; fixed families included.

        ``u = None`` is the given setting: the searched families keep the
        scenario's own values (whatever the bounds), the fixed ones are set.
        """
        out = {} if u is None else {d.name: d.value(v) for d, v in zip(self.dimensions, u)}
        out.update({name: value for name, value in self.fixed if value is not None})
        return out

    def apply(self, scenario, u):
        """``scenario`` with the families set from coordinates ``u``."""
        return apply_settings(scenario, self.settings(u))

    def start(self, scenario) -> list[float]:
        """The coordinates of the scenario's own setting (factor 1, its limit_floor), clipped to the bounds."""
        own = {name: 1.0 for name in WEIGHT_FAMILIES}
        # the search sets one floor for every robot; a fleet's own floors start it at their largest
        own["limit_floor"] = max(robot.limit_floor for robot in scenario.view().robots())
        return [d.coordinate(own[d.name]) if own[d.name] > 0 else 0.0 for d in self.dimensions]

    def describe(self) -> list[str]:
        lines = [f"{d.name} ({MEANING[d.name]}): {'value' if d.name == 'limit_floor' else 'factor'} in "
                 f"[{d.low:g}, {d.high:g}], log-uniform" for d in self.dimensions]
        lines += [f"{name} ({MEANING[name]}): fixed at "
                  + ("the file's" if value is None else f"{'' if name == 'limit_floor' else 'factor '}{value:g}")
                  for name, value in self.fixed]
        return lines

    def at_bounds(self, u) -> list[str]:
        """One line per searched family whose coordinate in ``u`` lies within BOUND_MARGIN of an end of
        its range: the best may lie beyond the box, and a search that ends there says so."""
        if u is None:
            return []
        lines = []
        for d, v in zip(self.dimensions, u):
            v = min(max(float(v), 0.0), 1.0)
            if d.high == d.low or BOUND_MARGIN < v < 1.0 - BOUND_MARGIN:
                continue
            side, bound, wider = (("lower", d.low, [d.low / 10.0, d.high]) if v <= BOUND_MARGIN else
                                  ("upper", d.high, [d.low, d.high * 10.0]))
            what = "value" if d.name == "limit_floor" else "factor"
            lines.append(f"{d.name} {what} {d.value(v):.3g} sits at the {side} bound {bound:g} of its search "
                         f"range [{d.low:g}, {d.high:g}]: the best setting may lie beyond it; widen the range "
                         f"in the scenario's [tuning] table ({d.name} = [{wider[0]:g}, {wider[1]:g}]) and search "
                         f"again")
        return lines

    def identity(self) -> list:
        """A JSON-able description (a resumed search must have the same space)."""
        return [[d.name, d.low, d.high] for d in self.dimensions] + [[name, value] for name, value in self.fixed]


def apply_settings(scenario, settings: dict):
    """``scenario`` with each weight family scaled by its factor and limit_floor set to its value."""
    layout = parameter_layout(scenario.shape)
    p = np.asarray(scenario.parameters, float)
    values = {}
    for name, value in settings.items():
        if name == "limit_floor":
            values[name] = float(value)
        else:
            f = layout[name]
            if f.size:
                values[name] = f.view(p) * float(value)
    return scenario.with_parameters(**values)


def active_families(shape) -> tuple:
    """The families with terms in L for ``shape`` (no gamma without ellipses, ...)."""
    layout = parameter_layout(shape)
    present = []
    for name in FAMILIES:
        if name == "gamma" and shape.q == 0 or name == "sigma" and shape.z == 0 or name == "phi" and shape.N == 1:
            continue
        if layout[name].size:
            present.append(name)
    return tuple(present)


def _bound_problem(name: str, value) -> str | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"[tuning] {name}: expected a number > 0, got {value!r}"
    if not (math.isfinite(value) and value > 0):
        return f"[tuning] {name}: expected a number > 0, got {value!r}"
    return None


def parse_space(table, shape) -> SearchSpace:
    """The search space from a ``[tuning]`` table (None: every family searched within DEFAULT_BOUNDS)."""
    table = {} if table is None else table
    problems = []
    if not isinstance(table, dict):
        raise TuningError([f"[tuning]: expected a table, got {type(table).__name__}"])
    for key in table:
        if key not in FAMILIES:
            problems.append(unknown_key(key, FAMILIES, "[tuning]"))
    present = active_families(shape)
    dimensions, fixed = [], []
    for name in FAMILIES:
        if name not in table:
            if name in present:
                dimensions.append(Dimension(name, *DEFAULT_BOUNDS[name]))
            continue
        value = table[name]
        if value == "fixed":
            fixed.append((name, None))
        elif isinstance(value, list):
            if len(value) != 2:
                problems.append(f"[tuning] {name}: expected [low, high], got a list of {len(value)}")
                continue
            bad = [p for p in (_bound_problem(name, v) for v in value) if p]
            if bad:
                problems.append(bad[0].replace("a number", "[low, high] of numbers"))
            elif value[0] > value[1]:
                problems.append(f"[tuning] {name}: expected low <= high, got [{value[0]:g}, {value[1]:g}]")
            elif name in present:
                dimensions.append(Dimension(name, float(value[0]), float(value[1])))
        elif isinstance(value, str):
            problems.append(f"[tuning] {name}: expected \"fixed\", a number > 0 or [low, high], got {value!r}")
        else:
            problem = _bound_problem(name, value)
            if problem:
                problems.append(problem.replace("a number > 0", "\"fixed\", a number > 0 or [low, high]"))
            else:
                fixed.append((name, float(value)))
    if problems:
        raise TuningError(problems)
    if not dimensions:
        raise TuningError(["[tuning]: every family is fixed; nothing to search"])
    return SearchSpace(tuple(dimensions), tuple(fixed))
