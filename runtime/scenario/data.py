"""Scenarios as data: one runnable problem and how it is integrated.

A :class:`Scenario` is the parameter vector p (laid out by
:func:`mmgen.layout.parameter_layout`), the initial state, each robot's
target radius and the :class:`RunSettings`.  The other modules of
:mod:`mmgen.runtime.scenario` build on this one (see the package's docstring).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, fields, replace

import numpy as np

from mmgen import model
from mmgen.layout import AVOIDANCE_FAMILIES, parameter_layout
from mmgen.shape import Shape

from mmgen.runtime.base.names import fmt, inside, interval, kind


class ScenarioError(ValueError):
    """A scenario that cannot run; ``problems`` holds one line per violation.

    ``exit_status`` is the mmgen.exits code a command should end with: bad
    input (2) unless the file could not be read at all for a reason of the
    machine (3: permission, I/O error).
    """

    def __init__(self, problems, source: str | None = None, exit_status: int | None = None):
        from mmgen.exits import USAGE

        self.problems = list(problems)
        self.source = source
        self.exit_status = USAGE if exit_status is None else exit_status
        prefix = f"{source}: " if source else ""
        super().__init__("\n".join(prefix + p for p in self.problems))


# ------------------------------------------------------------ run settings

POSITIVE = dict(low=0.0)
NONNEGATIVE = dict(low=0.0, low_open=False)

# field -> accepted values: an interval of finite reals, "count" (an integer >= 1) or
# "count0" (an integer >= 0)
SETTING_RULES = {
    "end_time": POSITIVE,
    "rtol": POSITIVE,
    "atol": POSITIVE,
    "output_interval": POSITIVE,
    "arrival_speed": NONNEGATIVE,
    "min_step": POSITIVE,
    "max_steps": "count",
    "detours": "count0",
}
# A TOML integer is 64-bit, and so are the C integrator's max_steps and a campaign's columns.
INTEGER_END = 2 ** 63
INTEGER_SETTINGS = tuple(name for name, rule in SETTING_RULES.items() if rule in ("count", "count0"))


def as_real(value) -> float | None:
    """``value`` as a float when it is a real number (not a bool) that fits a double, else None."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    try:
        return float(value)
    except OverflowError:
        return None


def setting_problem(name: str, value) -> str | None:
    """What is wrong with ``value`` for the setting ``name`` ("expected ..., got ..."), or None."""
    return rule_problem(SETTING_RULES[name], value)


def rule_problem(rule, value) -> str | None:
    """What is wrong with ``value`` under ``rule`` (a SETTING_RULES entry: an interval, "count" or "count0")."""
    if rule in ("count", "count0"):
        low = 1 if rule == "count" else 0
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or value < low:
            return f"expected an integer >= {low}, got {kind(value)}"
        if value >= INTEGER_END:
            return f"expected an integer >= {low} and < 2**63, got {kind(value)}"
        return None
    real = as_real(value)
    if real is None:
        return f"expected {interval(**rule)}, got {kind(value)}"
    if not inside(real, **rule):
        return f"expected {interval(**rule)}, got {real:.6g}"
    return None


@dataclass(frozen=True)
class RunSettings:
    """How a scenario is integrated (not part of the model).

    Checked once, when made: a RunSettings that exists is valid (the TOML
    reader, the command line and simulate rely on it and check nothing
    again).  :func:`setting_problem` is the rule, :meth:`problems` applies it.
    """

    end_time: float = 200.0
    rtol: float = 1e-6
    atol: float = 1e-9
    output_interval: float = 0.1      # sampling interval of the saved output
    arrival_speed: float = 1e-3       # arrived: inside the target and |v|, |w_m| below this
    min_step: float = 1e-10           # a step size below this ends the run with a report
    max_steps: int = 1_000_000        # step attempts before giving up
    detours: int = 0                  # detours round a rod per robot (mmgen.runtime.run.detours); 0: none

    def __post_init__(self):
        problems = self.problems()
        if problems:
            raise ScenarioError(problems)
        for f in fields(self):        # one type per field: 200 and 200.0 are the same settings
            value = getattr(self, f.name)
            object.__setattr__(self, f.name, int(value) if f.name in INTEGER_SETTINGS else float(value))

    def problems(self) -> list[str]:
        """One line per field outside its range ("settings end_time: expected ..., got ...")."""
        lines = []
        for f in fields(self):
            problem = setting_problem(f.name, getattr(self, f.name))
            if problem:
                lines.append(f"settings {f.name}: {problem}")
        return lines

    def replace(self, **changes) -> "RunSettings":
        """A copy with some fields changed (checked like a new one)."""
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise ScenarioError([f"unknown setting {name!r} (expected one of: "
                                 f"{', '.join(f.name for f in fields(self))})" for name in unknown])
        return replace(self, **changes)


# ------------------------------------------------------------ the implementation model

# The controller as a robot runs it: the [implementation] table of a scenario.  Off by default:
# Implementation() is the ideal continuous loop of the paper, and a scenario without the table runs
# exactly as it always has.  Each field is one part placed between controller and plant
# (docs/implementation.md):
# - control_period T: the controller is evaluated at t_k = k T on the measured state, its
#   accelerations held until its next output (zero-order hold);
# - accel_limit: |dv/dt| and each |dw_m/dt| clipped to it, per component (one for all robots or one each);
# - noise_position, noise_angle, noise_speed: standard deviations of the Gaussian measurement noise on
#   (x, y), th_0..th_n and v, w_0..w_n (mmgen.runtime.run.noise: a function of seed, sample, component);
# - delay: measurement to actuation: the input computed at t_k acts from t_k + delay;
# - arrival_dwell: arrived when the true state stays inside the target disk with every speed below
#   [run] arrival_speed for this long.
# Every effect needs a sampled loop (control_period > 0): the continuous loop is the ideal one.

# field -> (rule, what it is, for messages and the file's comments)
IMPLEMENTATION_RULES = {
    "control_period": (NONNEGATIVE, "controller period T; 0 = the continuous (ideal) loop"),
    "accel_limit": ("limit", "largest |dv/dt| and |dw_m/dt| (one number, or one per robot); inf = none"),
    "noise_position": (NONNEGATIVE, "standard deviation of the measured x, y"),
    "noise_angle": (NONNEGATIVE, "standard deviation of the measured th_0..th_n (rad)"),
    "noise_speed": (NONNEGATIVE, "standard deviation of the measured v, w_0..w_n"),
    "noise_seed": ("count0", "seed of the measurement noise (counter based: mmgen.runtime.run.noise)"),
    "delay": (NONNEGATIVE, "time from measurement to actuation"),
    "arrival_dwell": (NONNEGATIVE, "arrived: inside the target, speeds below arrival_speed, for this long"),
}
IMPLEMENTATION_KEYS = tuple(IMPLEMENTATION_RULES)


def _limit_problem(value, robots: int | None) -> str | None:
    """accel_limit: a number > 0 (inf allowed) or a list of one per robot."""
    expected = "a number > 0 (inf: no limit)" + (f" or a list of {robots}, one per robot" if robots else "")
    values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value]
    if isinstance(value, (list, tuple, np.ndarray)) and robots is not None and len(values) != robots:
        return f"expected {expected}, got a list of {len(values)}"
    for v in values:
        real = as_real(v)
        if real is None or math.isnan(real):
            return f"expected {expected}, got {kind(v)}"
        if not real > 0.0:
            return f"expected {expected}, got {fmt(real)}"
    return None


def implementation_problem(name: str, value, robots: int | None = None) -> str | None:
    """What is wrong with ``value`` for the [implementation] field ``name``, or None."""
    rule = IMPLEMENTATION_RULES[name][0]
    if rule == "limit":
        return _limit_problem(value, robots)
    if rule == "count0" and isinstance(value, numbers.Integral) and not isinstance(value, bool) \
            and value >= INTEGER_END:
        return f"expected an integer >= 0 and < 2**63, got {kind(value)}"
    return rule_problem(rule, value)


@dataclass(frozen=True)
class Implementation:
    """How the controller is implemented (sampled, limited, noisy, late); the defaults are the ideal loop.

    Checked once, when made, against the field rules; :meth:`robot_problems` checks what needs the
    number of robots (a per-robot accel_limit).
    """

    control_period: float = 0.0
    accel_limit: float | tuple = math.inf
    noise_position: float = 0.0
    noise_angle: float = 0.0
    noise_speed: float = 0.0
    noise_seed: int = 0
    delay: float = 0.0
    arrival_dwell: float = 0.0

    def __post_init__(self):
        problems = self.problems()
        if problems:
            raise ScenarioError(problems)
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "accel_limit":
                value = (tuple(float(v) for v in value) if isinstance(value, (list, tuple, np.ndarray))
                         else float(value))
            else:
                value = int(value) if f.name == "noise_seed" else float(value)
            object.__setattr__(self, f.name, value)

    def problems(self, robots: int | None = None) -> list[str]:
        """One line per field outside its range, then what the fields ask for together."""
        lines = [f"[implementation] {f.name}: {problem}" for f in fields(self)
                 if (problem := implementation_problem(f.name, getattr(self, f.name), robots))]
        if lines:
            return lines
        if self.control_period == 0.0:
            asked = [name for name in ("accel_limit", "noise_position", "noise_angle", "noise_speed", "delay",
                                       "arrival_dwell") if self._effect(name)]
            lines += [f"[implementation] {name}: needs control_period > 0 (a sampled loop); control_period = 0 "
                      f"is the continuous loop, which is the ideal one (exact state, no delay, no limits)"
                      for name in asked]
        return lines

    def _effect(self, name: str) -> bool:
        value = getattr(self, name)
        if name == "accel_limit":
            return any(math.isfinite(v) for v in np.atleast_1d(value))
        return value != 0.0

    @property
    def sampled(self) -> bool:
        """Is this a sampled loop (anything but the ideal continuous one)?"""
        return self.control_period > 0.0

    def limits(self, robots: int) -> np.ndarray:
        """accel_limit per robot (inf: none)."""
        return np.broadcast_to(np.asarray(self.accel_limit, float), (robots,)).copy()

    def noise_scale(self, shape) -> np.ndarray:
        """Per state component, the standard deviation of its measurement noise."""
        return np.concatenate([[self.noise_position] * 2 + [self.noise_angle] * (n + 1) + [self.noise_speed] * (n + 2)
                               for n in shape.link_counts])

    def replace(self, **changes) -> "Implementation":
        unknown = sorted(set(changes) - set(IMPLEMENTATION_KEYS))
        if unknown:
            raise ScenarioError([f"unknown [implementation] field {name!r} (expected one of: "
                                 f"{', '.join(IMPLEMENTATION_KEYS)})" for name in unknown])
        return replace(self, **changes)

    @property
    def ideal(self) -> bool:
        """The paper's continuous loop, no effect on (what a scenario without [implementation] runs)."""
        return self == Implementation()



# ------------------------------------------------------------ what a run keeps

# The grid samples a run keeps (one row every output_interval up to end_time) are held in memory
# until the run ends, then concatenated (twice their size for a moment) and saved.  A fixed bound,
# not a share of this machine's memory: a scenario file valid here is valid everywhere (a campaign's
# workers, another machine), and `mmgen scenario --check` gives the same answer on each.  1 GiB keeps
# the peak near 2-3 GiB, which a laptop holds even with a few campaign workers at once, and is far
# above any scenario's need: the paper's 200 / 0.1 is 2,001 rows (1.6 MB), the science campaigns'
# few hundred / 0.05 some 10^4 rows (30 MB at N = 16).
MAX_SAMPLE_BYTES = 2 ** 30


def sample_row_bytes(shape: Shape) -> int:
    """Bytes of one saved grid sample: t, the state, the controls, L and its scale, the clearance of
    each avoidance family, overall and per robot (mmgen.runtime.result)."""
    families = len(AVOIDANCE_FAMILIES)
    return 8 * (3 + shape.state_size + shape.control_size + families * (1 + shape.N))


def sample_rows(settings: "RunSettings") -> float:
    """The grid samples of a run that goes to end_time: floor(end_time / output_interval) + 1."""
    return math.floor(settings.end_time / settings.output_interval) + 1.0


def samples_problem(shape: Shape, settings: "RunSettings") -> str | None:
    """The line refusing run settings whose grid samples would not fit in :data:`MAX_SAMPLE_BYTES`."""
    row = sample_row_bytes(shape)
    rows = sample_rows(settings)
    if rows * row <= MAX_SAMPLE_BYTES:
        return None
    most = MAX_SAMPLE_BYTES // row
    return (f"settings output_interval: {settings.output_interval:.6g} with end_time {settings.end_time:.6g} "
            f"asks for {rows:.3g} saved samples of {row} bytes ({rows * row / 2 ** 30:.3g} GiB); at most "
            f"{MAX_SAMPLE_BYTES // 2 ** 30} GiB of samples ({most} rows for {shape.name}) are kept: "
            f"output_interval must be at least {settings.end_time / (most - 1):.3g} for this end_time")


def sampled_run_problems(settings: "RunSettings", implementation: "Implementation") -> list[str]:
    """What a sampled loop cannot do with these run settings, one line each (checked wherever either
    changes: the file, with_settings, with_implementation)."""
    if implementation is None or not implementation.sampled:
        return []
    problems = []
    period, end = implementation.control_period, settings.end_time
    # each held interval takes at least one step: more samples than max_steps cannot reach end_time,
    # and would only fill memory with step rows before giving up
    if end / period > settings.max_steps:
        problems.append(f"[implementation] control_period: {period:.6g} with end_time {end:.6g} asks for "
                        f"{end / period:.3g} samples, more than [run] max_steps = {settings.max_steps} (each held "
                        f"interval takes at least one step): control_period must be at least "
                        f"{end / settings.max_steps:.3g} for this end_time, or raise max_steps")
    if implementation.delay >= end:
        problems.append(f"[implementation] delay: {implementation.delay:.6g} is not less than end_time {end:.6g}: "
                        f"no measured input would act before the run ends")
    return problems


# ------------------------------------------------------------ the scenario

@dataclass(frozen=True)
class Scenario:
    """One runnable problem: p, x(0), target radii and run settings.

    Made by the TOML reader (:mod:`mmgen.runtime.scenario.toml_format`), the builders
    (:mod:`mmgen.runtime.scenario`) or directly; :func:`mmgen.runtime.scenario.checks.validate`
    says whether it can run, and marks a scenario it accepts as validated, so that the run
    does not check it a second time (a copy with other parameters is checked again; one with
    other run settings, which check themselves, stays validated).  Frozen: no field can be
    replaced by one of another size after the check.
    """

    name: str
    description: str
    shape: Shape
    parameters: np.ndarray            # parameter_layout(shape) order
    initial_state: np.ndarray         # (x_1, ..., x_N), 2n+5 values per robot
    target_radius: np.ndarray         # (N,) arrival disk radius rt_i
    settings: RunSettings = field(default_factory=RunSettings)
    implementation: Implementation = field(default_factory=Implementation)
    # set by checks.validate on a scenario with no problem; a copy made by dataclasses.replace starts unset
    validated: bool = field(default=False, init=False, repr=False, compare=False)

    def view(self) -> model.ParameterView:
        """Typed access to the parameters (targets, ellipses, weights ...)."""
        return model.ParameterView(self.shape, [float(v) for v in np.asarray(self.parameters)])

    def with_parameters(self, **values) -> "Scenario":
        """A copy with some parameter fields replaced, e.g. ``limit_floor=1.0``, ``gamma=g``.

        Each value broadcasts to its field's extents (numpy rules): one number
        sets every entry; for the weights a robot's block (``gamma`` of shape
        (n + 1, q)) sets every robot's, and the full array sets each.  Names are
        the fields of :func:`mmgen.layout.parameter_layout`.  The copy is not
        validated: call :func:`mmgen.runtime.scenario.checks.validate`.
        """
        layout = parameter_layout(self.shape)
        p = np.array(self.parameters, dtype=float)
        problems = []
        for name, value in values.items():
            if name not in layout:
                problems.append(f"unknown parameter {name!r} (expected one of: "
                                f"{', '.join(f.name for f in layout)})")
                continue
            f = layout[name]
            extents = " x ".join(map(str, f.extents)) or "one number"
            try:
                array = np.asarray(value, float)
            except (ValueError, TypeError):
                # not numbers at all ('a', a ragged list): say what it is, not a shape it has by accident
                problems.append(f"parameter {name}: expected a number or an array of numbers that broadcasts "
                                f"to {extents}, got {kind(value)}")
                continue
            try:
                block = np.broadcast_to(array, f.extents if f.dims else ())
            except ValueError:
                problems.append(f"parameter {name}: expected a number or an array that broadcasts to "
                                f"{extents}, got shape {np.shape(value)}")
                continue
            p[f.slice()] = block.ravel()
        if problems:
            raise ScenarioError(problems, self.name)
        return replace(self, parameters=p)

    def with_settings(self, **changes) -> "Scenario":
        """A copy with some run settings changed (``end_time=50``), checked like the file's."""
        copy = replace(self, settings=self.settings.replace(**changes))
        problem = samples_problem(self.shape, copy.settings) if isinstance(self.shape, Shape) else None
        problems = ([problem] if problem else []) + sampled_run_problems(copy.settings, self.implementation)
        if problems:
            raise ScenarioError(problems, self.name)
        if self.validated:      # the settings checked themselves; nothing validate reads has changed
            object.__setattr__(copy, "validated", True)
        return copy

    def with_implementation(self, **changes) -> "Scenario":
        """A copy with some [implementation] fields changed (``control_period=0.01``), checked like the file's."""
        implementation = self.implementation.replace(**changes)
        problems = implementation.problems(self.shape.N if isinstance(self.shape, Shape) else None)
        problems = problems or sampled_run_problems(self.settings, implementation)
        if problems:
            raise ScenarioError(problems, self.name)
        copy = replace(self, implementation=implementation)
        if self.validated:
            object.__setattr__(copy, "validated", True)
        return copy


__all__ = ["Scenario", "RunSettings", "Implementation", "IMPLEMENTATION_KEYS", "IMPLEMENTATION_RULES", "implementation_problem", "ScenarioError", "SETTING_RULES", "INTEGER_SETTINGS", "INTEGER_END",
           "setting_problem", "samples_problem", "sampled_run_problems", "sample_rows", "sample_row_bytes", "MAX_SAMPLE_BYTES"]
