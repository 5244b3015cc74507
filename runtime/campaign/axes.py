"""What a campaign varies: the axes of its [vary] table and their product.

Each key of ``[vary]`` (and of ``[vary.scale]``) is one :class:`Axis`: a
grid of values (a list, ``range``, ``linspace``, ``logspace``: every
combination runs) or a distribution drawn afresh for every run
(``uniform``, ``log_uniform``, ``integers``, ``choice``).  :func:`cells`
walks the product: run ``k`` (0-based, in grid order, replicates innermost)
draws from ``numpy.random.SeedSequence(seed, spawn_key=(k,))``.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from mmgen.layout import parameter_layout
from mmgen.shape import Shape

from mmgen.runtime.base.names import kind as _kind
from mmgen.runtime.scenario import INTEGER_END, INTEGER_SETTINGS, SETTING_RULES
from mmgen.runtime.scenario.data import IMPLEMENTATION_KEYS
from mmgen.runtime.scenario.toml_format import RUN_KEYS

SHAPE_KEYS = ("robots", "links", "ellipses", "rods")
SETTING_KEYS = RUN_KEYS
# Parameter fields that one number can set for every robot and body; positions
# (workspace, targets, obstacles) vary through the layout seed instead.
PARAMETER_KEYS = tuple(f.name for f in parameter_layout(Shape(1, 1, 1, 1))
                       if f.name not in ("eta", "target", "ellipse", "rod"))
GRID_FORMS = ("range", "linspace", "logspace")
DISTRIBUTIONS = ("uniform", "log_uniform", "integers", "choice")


def is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def is_integer(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class Axis:
    """One varied quantity: a grid of values or a distribution drawn per run.

    ``kind`` is seed, shape, parameter, scale, setting or implementation (an [implementation]
    field, accel_limit one number for every robot); ``column`` is its
    column in the results (``scale.delta`` for a scale, else the key).
    """

    kind: str
    key: str
    values: tuple | None = None           # a grid axis
    distribution: tuple | None = None     # (name, arguments)

    @property
    def column(self) -> str:
        return f"scale.{self.key}" if self.kind == "scale" else self.key

    @property
    def integer(self) -> bool:
        return self.kind in ("seed", "shape") or self.key in INTEGER_SETTINGS or self.key == "noise_seed"

    def draw(self, rng: np.random.Generator):
        name, args = self.distribution
        if name == "uniform":
            value = float(rng.uniform(args[0], args[1]))
        elif name == "log_uniform":
            value = float(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))))
        elif name == "integers":
            value = int(rng.integers(args[0], args[1]))
        else:
            value = args[int(rng.integers(len(args)))]
        return int(value) if self.integer else value

    def extremes(self) -> list:
        """The values a probe checks: a short grid whole, else its ends / the bounds."""
        if self.values is not None:
            ordered = sorted(set(self.values))
            return ordered if len(ordered) <= 8 else [ordered[0], ordered[-1]]
        name, args = self.distribution
        if name == "choice":
            return sorted(set(args))
        if name == "integers":
            return [args[0], args[1] - 1]
        return list(args)


def cells(axes, replicates: int, seed: int):
    """(run index, replicate, {column: value}, layout SeedSequence) of every run, in run order.

    The grid axes' product in file order, replicates innermost; run ``k``'s
    draws and layout come from ``SeedSequence(seed, spawn_key=(k,))``, so a
    run does not depend on how many workers run the campaign or in which order.
    """
    grid = [a for a in axes if a.values is not None]
    drawn = [a for a in axes if a.distribution is not None]
    index = 0
    for cell in itertools.product(*[a.values for a in grid]):
        for replicate in range(replicates):
            layout_sequence, draw_sequence = np.random.SeedSequence(seed, spawn_key=(index,)).spawn(2)
            rng = np.random.default_rng(draw_sequence)
            chosen = {a.column: v for a, v in zip(grid, cell)}
            for a in drawn:
                chosen[a.column] = a.draw(rng)
            yield index, replicate, chosen, layout_sequence
            index += 1


# ------------------------------------------------------------ reading [vary]

def read_vary(vary: dict, base_kind: str | None, problems: list) -> list[Axis]:
    """The axes of a [vary] table in file order (``[vary.scale]`` keys where the table stands)."""
    axes = []
    for key, value in vary.items():
        if key == "scale" and isinstance(value, dict) and not any(f in value for f in GRID_FORMS + DISTRIBUTIONS):
            for scale_key, factors in value.items():
                kind, problem = axis_kind(scale_key, base_kind, scale=True)
                if problem:
                    problems.append(problem)
                    continue
                axis = read_axis(kind, scale_key, factors, f"[vary.scale] {scale_key}", problems)
                if axis is not None:
                    axes.append(axis)
            continue
        if base_kind is None and key in ("seed", *SHAPE_KEYS):
            continue                     # reported with the base
        kind, problem = axis_kind(key, base_kind, scale=False)
        if problem:
            problems.append(problem)
            continue
        axis = read_axis(kind, key, value, f"[vary] {key}", problems)
        if axis is not None:
            axes.append(axis)
    return axes


def axis_kind(key: str, base_kind: str, scale: bool):
    """(kind, problem or None) of a [vary] key."""
    if scale:
        if key in PARAMETER_KEYS:
            return "scale", None
        return None, (f"[vary.scale] {key}: unknown parameter (expected one of: {', '.join(PARAMETER_KEYS)})")
    if key == "seed":
        if base_kind == "scenario":
            return None, ("[vary] seed: a scenario file has a fixed layout; seeds vary the layout of a "
                          "random or paper base")
        return "seed", None
    if key in SHAPE_KEYS:
        if base_kind != "random":
            return None, f"[vary] {key}: the shape varies only with a random base ([base] random = {{...}})"
        return "shape", None
    if key in PARAMETER_KEYS:
        return "parameter", None
    if key in SETTING_KEYS:
        return "setting", None
    if key in IMPLEMENTATION_KEYS:
        return "implementation", None
    known = ("seed", *SHAPE_KEYS, *PARAMETER_KEYS, *SETTING_KEYS, *IMPLEMENTATION_KEYS)
    return None, f"[vary] {key}: unknown key (expected one of: {', '.join(known)}; or [vary.scale] for factors)"


def read_axis(kind: str, key: str, value, where: str, problems: list) -> Axis | None:
    """The axis a [vary] value describes, or None after adding its problems to ``problems``."""
    integer = Axis(kind, key).integer
    minimum = {"seed": 0, "shape": 0 if key in ("ellipses", "rods") else 1, "implementation": 0}.get(
        kind, 0 if SETTING_RULES.get(key) == "count0" else 1)

    def check_value(v, label):
        if integer:
            if not is_integer(v) or v < minimum:
                problems.append(f"{label}: expected an integer >= {minimum}, got {_kind(v)}")
                return False
            if (key in INTEGER_SETTINGS or key == "noise_seed") and v >= INTEGER_END:
                problems.append(f"{label}: expected an integer >= {minimum} and < 2**63, got {_kind(v)}")
                return False
        elif not is_number(v):
            problems.append(f"{label}: expected a finite number, got {_kind(v)}")
            return False
        return True

    if isinstance(value, list):
        if not value:
            problems.append(f"{where}: expected at least one value, got an empty list")
            return None
        ok = [check_value(v, f"{where}[{k}]") for k, v in enumerate(value)]
        return Axis(kind, key, values=tuple(v if integer else float(v) for v in value)) if all(ok) else None
    if isinstance(value, dict):
        if len(value) != 1:
            forms = ", ".join(GRID_FORMS + DISTRIBUTIONS)
            problems.append(f"{where}: expected a list or a table with one of {forms}, got keys "
                            f"{', '.join(map(repr, value)) or 'none'}")
            return None
        (form, args), = value.items()
        if form not in GRID_FORMS + DISTRIBUTIONS:
            problems.append(f"{where}: unknown form {form!r} (expected one of: "
                            f"{', '.join(GRID_FORMS + DISTRIBUTIONS)})")
            return None
        if not isinstance(args, list) or not args:
            problems.append(f"{where} {form}: expected a list, got {_kind(args)}")
            return None
        if form == "choice":
            ok = [check_value(v, f"{where} choice[{k}]") for k, v in enumerate(args)]
            return (Axis(kind, key, distribution=("choice", tuple(v if integer else float(v) for v in args)))
                    if all(ok) else None)
        if form == "range":
            if len(args) not in (2, 3) or not all(is_integer(a) for a in args):
                problems.append(f"{where} range: expected [start, stop] or [start, stop, step] integers, got "
                                f"{args!r}")
                return None
            if len(args) == 3 and args[2] == 0:
                problems.append(f"{where} range: step must not be 0")
                return None
            values = tuple(v if integer else float(v) for v in range(*args))
            if not values:
                problems.append(f"{where} range: {args!r} holds no value")
                return None
            ok = [check_value(v, f"{where} range value") for v in (values[0], values[-1])]
            return Axis(kind, key, values=values) if all(ok) else None
        if form in ("linspace", "logspace"):
            if (len(args) != 3 or not all(is_number(a) for a in args[:2]) or not is_integer(args[2])
                    or args[2] < 1):
                problems.append(f"{where} {form}: expected [first, last, count >= 1], got {args!r}")
                return None
            if integer:
                problems.append(f"{where}: {key} takes integers (a list or a range), not {form}")
                return None
            if form == "logspace" and not (args[0] > 0 and args[1] > 0):
                problems.append(f"{where} logspace: first and last must be > 0, got {args[0]!r}, {args[1]!r}")
                return None
            grid = (np.linspace(args[0], args[1], args[2]) if form == "linspace"
                    else np.geomspace(args[0], args[1], args[2]))
            return Axis(kind, key, values=tuple(float(v) for v in grid))
        # uniform, log_uniform, integers
        if len(args) != 2 or not all(is_number(a) for a in args) or not args[0] < args[1]:
            problems.append(f"{where} {form}: expected [low, high] with low < high, got {args!r}")
            return None
        if form == "integers":
            if not all(is_integer(a) for a in args):
                problems.append(f"{where} integers: expected integer bounds [low, high), got {args!r}")
                return None
            if not check_value(args[0], f"{where} integers low"):
                return None
        elif integer:
            problems.append(f"{where}: {key} takes integers, not a {form} distribution (use integers)")
            return None
        if form == "log_uniform" and not args[0] > 0:
            problems.append(f"{where} log_uniform: low must be > 0, got {args[0]!r}")
            return None
        bounds = (args[0], args[1]) if form == "integers" else (float(args[0]), float(args[1]))
        return Axis(kind, key, distribution=(form, bounds))
    problems.append(f"{where}: expected a list of values or a table such as {{range = [0, 10]}} or "
                    f"{{log_uniform = [0.1, 10]}}, got {_kind(value)}")
    return None
