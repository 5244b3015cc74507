"""Campaign files: a base scenario, what varies, run settings; expanded into runs.

A campaign file (TOML; ``mmgen campaign --example`` writes a commented one):

- ``name``, ``description``, ``seed`` (the campaign's entropy, default 0);
- ``[base]`` exactly one of ``scenario = "FILE.toml"`` (relative to the
  campaign file), ``paper = true`` or ``random = {robots, links, ellipses,
  rods}`` (``ellipses_per_robot`` / ``rods_per_robot`` instead of the counts
  scale the obstacles with N, hence with the workspace, which random layouts
  size to hold 2N + q + z cells);
- ``[vary]`` one key per varied quantity: ``seed`` (the layout seed of a
  random or paper base), ``robots``/``links``/``ellipses``/``rods`` (a random
  base's shape), a parameter field of the layout set to one number
  (``limit_floor``, ``vmax``, ``alpha``, ``delta`` ...), a run setting
  (``end_time``, ``rtol``, ``target_radius`` ...); ``[vary.scale]``
  multiplies parameter fields (``delta = [0.5, 1, 2]`` keeps each robot's own
  damping and scales it).  A value is a list or ``{range = [start, stop,
  step]}``, ``{linspace = [a, b, count]}``, ``{logspace = [a, b, count]}``
  (grid axes: every combination runs), or a distribution ``{uniform = [a,
  b]}``, ``{log_uniform = [a, b]}``, ``{integers = [low, high]}``,
  ``{choice = [...]}`` (drawn afresh for every run);
- ``[sampling] replicates`` (default 1): runs per grid cell, each with its
  own draws and, on a random base whose seed is not varied, its own layout;
- ``[run]`` RunSettings fields, ``target_radius`` and ``method`` ("c" or a
  scipy method name) for every run;
- ``[record] results = "none" | "failures" | "all"``: which runs also keep
  their whole result (samples) as DIR/results/RUN.npz.
- ``[tuning]``: what ``mmgen tune --campaign`` searches (the scenario file's
  ``[tuning]`` table: fix or bound weight families); ``mmgen campaign``
  ignores it.

Reading checks the file in two passes and reports every problem of a pass at
once (:class:`CampaignError`): the structure first, then, with the model, a
probe scenario of every shape with each varied value's extremes applied,
checked by the scenario validation itself (:func:`mmgen.runtime.scenario.validate`).

Run ``k`` (0-based, in grid order, replicates innermost) has id ``%06d`` and
draws from ``numpy.random.SeedSequence(seed, spawn_key=(k,))``: the rows of a
campaign do not depend on how many workers run it or in which order.
"""
from __future__ import annotations

import errno
import hashlib
import itertools
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from mmgen.exits import ENVIRONMENT, USAGE
from mmgen.layout import parameter_layout
from mmgen.shape import Shape

from mmgen.runtime.scenario.checks import validate
from mmgen.runtime.base.names import kind as _kind
from mmgen.runtime.scenario import (INTEGER_END, INTEGER_SETTINGS, SETTING_RULES, RunSettings, Scenario, ScenarioError,
                        setting_problem)
from mmgen.runtime.scenario.toml_format import decode_scenario, read_scenario_bytes, scenario_from_toml

TOP_KEYS = ("name", "description", "seed", "base", "vary", "sampling", "run", "record",
            "tuning")       # what mmgen tune --campaign searches; read and checked by mmgen.runtime.tuning
SHAPE_KEYS = ("robots", "links", "ellipses", "rods")
SETTING_KEYS = tuple(f.name for f in fields(RunSettings)) + ("target_radius",)
# Parameter fields that one number can set for every robot and body; positions
# (workspace, targets, obstacles) vary through the layout seed instead.
PARAMETER_KEYS = tuple(f.name for f in parameter_layout(Shape(1, 1, 1, 1))
                       if f.name not in ("eta", "target", "ellipse", "rod"))
GRID_FORMS = ("range", "linspace", "logspace")
DISTRIBUTIONS = ("uniform", "log_uniform", "integers", "choice")
RECORD_CHOICES = ("none", "failures", "all")


# a campaign file that is not there (or not a file) is bad input; one that is there but
# cannot be read (permission, I/O error) is the environment
_MISSING = (errno.ENOENT, errno.EISDIR, errno.ENOTDIR, errno.ENAMETOOLONG, errno.ELOOP)


class CampaignError(ValueError):
    """A campaign file that cannot run; ``problems`` holds one line per violation.

    ``exit_status`` (mmgen.exits): USAGE for a file that is wrong or missing,
    ENVIRONMENT when a file is there but cannot be read (permission, I/O error).
    """

    def __init__(self, problems, source: str | None = None, exit_status: int = USAGE):
        self.problems = list(dict.fromkeys(problems))      # same line once, order kept
        self.source = source
        self.exit_status = exit_status
        prefix = f"{source}: " if source else ""
        super().__init__("\n".join(prefix + p for p in self.problems))


def _methods():
    from mmgen.runtime.run.scipy_stretch import SCIPY_METHODS

    return ("c",) + tuple(SCIPY_METHODS)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_integer(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


# ------------------------------------------------------------ what varies

@dataclass(frozen=True)
class Axis:
    """One varied quantity: a grid of values or a distribution drawn per run.

    ``kind`` is seed, shape, parameter, scale or setting; ``column`` is its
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
        return self.kind in ("seed", "shape") or self.key in INTEGER_SETTINGS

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


def _axis_kind(key: str, base_kind: str, scale: bool):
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
    known = ("seed", *SHAPE_KEYS, *PARAMETER_KEYS, *SETTING_KEYS)
    return None, f"[vary] {key}: unknown key (expected one of: {', '.join(known)}; or [vary.scale] for factors)"


def _read_axis(kind: str, key: str, value, where: str, problems: list) -> Axis | None:
    integer = kind in ("seed", "shape") or key in INTEGER_SETTINGS
    minimum = {"seed": 0, "shape": 0 if key in ("ellipses", "rods") else 1}.get(
        kind, 0 if SETTING_RULES.get(key) == "count0" else 1)

    def check_value(v, label):
        if integer:
            if not _is_integer(v) or v < minimum:
                problems.append(f"{label}: expected an integer >= {minimum}, got {_kind(v)}")
                return False
            if key in INTEGER_SETTINGS and v >= INTEGER_END:
                problems.append(f"{label}: expected an integer >= {minimum} and < 2**63, got {_kind(v)}")
                return False
        elif not _is_number(v):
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
            if len(args) not in (2, 3) or not all(_is_integer(a) for a in args):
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
            if (len(args) != 3 or not all(_is_number(a) for a in args[:2]) or not _is_integer(args[2])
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
        if len(args) != 2 or not all(_is_number(a) for a in args) or not args[0] < args[1]:
            problems.append(f"{where} {form}: expected [low, high] with low < high, got {args!r}")
            return None
        if form == "integers":
            if not all(_is_integer(a) for a in args):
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


# ------------------------------------------------------------ one run

@dataclass(frozen=True, eq=False)
class RunSpec:
    """Everything one run needs, small and picklable: a worker builds the scenario from it.

    ``base`` is a :class:`Scenario`, ``("paper",)`` or ``("random", Shape)``;
    ``seed`` the layout seed of a paper or random base.  ``parameters`` set
    fields to one number, ``scales`` multiply them, ``settings`` replace run
    settings (and ``target_radius``); ``values`` are the varied values as
    (column, value) for the results row.
    """

    run_id: str
    base: object
    seed: int | None = None
    parameters: tuple = ()
    scales: tuple = ()
    settings: tuple = ()
    method: str = "c"
    values: tuple = ()
    campaign: str = "run"
    index: int = 0
    replicate: int = 0
    record: str = "none"            # keep the whole result: none, failures, all

    @property
    def shape(self) -> Shape:
        if isinstance(self.base, Scenario):
            return self.base.shape
        if self.base[0] == "paper":
            from mmgen.runtime.scenario.paper import PAPER_SHAPE

            return PAPER_SHAPE
        return self.base[1]

    @property
    def changes_base(self) -> bool:
        return bool(self.parameters or self.scales or self.settings)

    def scenario(self) -> Scenario:
        """The exact scenario of this run (what ``mmgen campaign show`` writes)."""
        if isinstance(self.base, Scenario):
            scenario = self.base
        elif self.base[0] == "paper":
            from mmgen.runtime.scenario.paper import PAPER_SEED, paper_scenario

            scenario = paper_scenario(PAPER_SEED if self.seed is None else self.seed)
        else:
            from mmgen.runtime.scenario.random import random_scenario

            scenario = random_scenario(self.base[1], self.seed)
        if self.parameters:
            scenario = scenario.with_parameters(**dict(self.parameters))
        if self.scales:
            layout = parameter_layout(scenario.shape)
            p = np.array(scenario.parameters, dtype=float)
            for name, factor in self.scales:
                f = layout[name]
                p[f.offset:f.offset + f.size] *= factor
            scenario = replace(scenario, parameters=p)
        settings = dict(self.settings)
        radius = settings.pop("target_radius", None)
        if settings:
            scenario = scenario.with_settings(**settings)
        if radius is not None:
            scenario = replace(scenario, target_radius=np.full(scenario.shape.N, float(radius)))
        description = scenario.description
        note = f"Run {self.run_id} of campaign {self.campaign!r}"
        if self.values:
            note += ": " + ", ".join(f"{k} = {v!r}" for k, v in self.values)
        return replace(scenario, name=f"{self.campaign}-{self.run_id}",
                       description=f"{note}.\n{description}" if description else note + ".")

    @property
    def simulate_options(self) -> dict:
        """Keyword arguments of :func:`mmgen.runtime.run.simulate.simulate` for this run's method."""
        return {"method": "c"} if self.method == "c" else {"method": "scipy", "scipy_method": self.method}

    @property
    def simulate_flags(self) -> str:
        """The same on the ``mmgen simulate`` command line."""
        return "" if self.method == "c" else f" --method scipy --scipy-method {self.method}"


def make_runs(scenarios, *, parameters=None, scales=None, settings=None, method: str = "c",
              campaign: str = "run", ids=None, id_prefix: str = "", record: str = "none") -> list[RunSpec]:
    """Runs of given scenarios with the same overrides (the Python API, e.g. for tuning).

    ``parameters``/``scales``/``settings``: dicts applied to every scenario
    (see :class:`RunSpec`; a parameter may be an array that broadcasts to its
    field, e.g. one robot's gamma block for every robot); ``ids`` default to
    ``<id_prefix>000000``, ``<id_prefix>000001``, ...
    Scenarios are used as given: validate them first when they come from outside.
    """
    scenarios = list(scenarios)
    ids = list(ids) if ids is not None else [f"{id_prefix}{k:06d}" for k in range(len(scenarios))]
    if len(ids) != len(scenarios) or len(set(ids)) != len(ids):
        raise ValueError("ids: expected one distinct id per scenario")
    # one type per column (1 and 1.0 are the same value); arrays (per-robot weights) are not columns
    def number(value):
        return float(value) if np.ndim(value) == 0 else np.asarray(value, float)

    parameters = {k: number(v) for k, v in (parameters or {}).items()}
    scales = {k: number(v) for k, v in (scales or {}).items()}
    settings = {k: (v if k in INTEGER_SETTINGS else float(v)) for k, v in (settings or {}).items()}
    values = tuple((k, v) for k, v in sorted(parameters.items()) if np.ndim(v) == 0) + tuple(
        (f"scale.{k}", v) for k, v in sorted(scales.items()) if np.ndim(v) == 0) + tuple(sorted(settings.items()))
    return [RunSpec(run_id=str(run_id), base=scenario, parameters=tuple(sorted(parameters.items())),
                    scales=tuple(sorted(scales.items())), settings=tuple(sorted(settings.items())),
                    method=method, values=values, campaign=campaign, index=k, record=record)
            for k, (run_id, scenario) in enumerate(zip(ids, scenarios))]


# ------------------------------------------------------------ the campaign

@dataclass(eq=False)
class CampaignSpec:
    """A read, checked campaign file; :meth:`runs` expands it."""

    name: str
    description: str
    seed: int
    base_kind: str                    # scenario, paper, random
    base_scenario: Scenario | None    # the scenario file's, for base_kind "scenario"
    base_shape: dict                  # random base: robots, links and ellipses/rods or *_per_robot
    axes: list
    replicates: int
    settings: dict                    # [run] without method
    method: str
    record: str
    tuning: dict | None = None        # the [tuning] table, as read (mmgen tune --campaign checks it)
    text: str = ""                    # the campaign file as read
    base_text: str = ""               # the scenario file as read (scenario base)
    source: str = "campaign"
    _runs: list | None = field(default=None, repr=False)

    @property
    def digest(self) -> str:
        """Identifies what the campaign computes: its file and its base scenario file."""
        return hashlib.sha256((self.text + "\0" + self.base_text).encode()).hexdigest()[:16]

    @property
    def columns(self) -> list:
        """(column, integer?) of every varied value, in file order."""
        return [(a.column, a.integer) for a in self.axes]

    def shape_for(self, values: dict) -> Shape:
        b = self.base_shape
        N = values.get("robots", b.get("robots"))
        n = values.get("links", b.get("links"))
        q = values.get("ellipses", b.get("ellipses"))
        z = values.get("rods", b.get("rods"))
        if "ellipses" not in values and "ellipses_per_robot" in b:
            q = math.ceil(b["ellipses_per_robot"] * N - 1e-9)
        if "rods" not in values and "rods_per_robot" in b:
            z = math.ceil(b["rods_per_robot"] * N - 1e-9)
        return Shape(N, n, q, z)

    def runs(self) -> list[RunSpec]:
        if self._runs is None:
            self._runs = list(self._expand())
        return self._runs

    def run(self, run_id: str) -> RunSpec:
        """The run with this id (``123`` and ``000123`` name the same run)."""
        key = run_id.strip()
        if key.isdigit():
            key = f"{int(key):06d}"
        for spec in self.runs():
            if spec.run_id == key:
                return spec
        raise KeyError(run_id)

    def _expand(self):
        grid = [a for a in self.axes if a.values is not None]
        drawn = [a for a in self.axes if a.distribution is not None]
        seed_axis = any(a.kind == "seed" for a in self.axes)
        index = 0
        for cell in itertools.product(*[a.values for a in grid]):
            for replicate in range(self.replicates):
                layout_sequence, draw_sequence = np.random.SeedSequence(self.seed, spawn_key=(index,)).spawn(2)
                rng = np.random.default_rng(draw_sequence)
                chosen = {a.column: v for a, v in zip(grid, cell)}
                for a in drawn:
                    chosen[a.column] = a.draw(rng)
                yield self._spec(index, replicate, chosen, seed_axis, layout_sequence)
                index += 1

    def _spec(self, index, replicate, chosen, seed_axis, layout_sequence) -> RunSpec:
        by_kind = {kind: [(a.key, chosen[a.column]) for a in self.axes if a.kind == kind]
                   for kind in ("seed", "shape", "parameter", "scale", "setting")}
        seed = None
        if self.base_kind == "scenario":
            base = self.base_scenario
        else:
            if seed_axis:
                seed = int(by_kind["seed"][0][1])
            elif self.base_kind == "random":
                seed = int(layout_sequence.generate_state(1, np.uint32)[0])
            if self.base_kind == "paper":
                base = ("paper",)
            else:
                base = ("random", self.shape_for(dict(by_kind["shape"])))
        settings = dict(self.settings)
        settings.update(by_kind["setting"])
        return RunSpec(run_id=f"{index:06d}", base=base, seed=seed, parameters=tuple(by_kind["parameter"]),
                       scales=tuple(by_kind["scale"]), settings=tuple(sorted(settings.items())),
                       method=self.method, values=tuple(chosen.items()), campaign=self.name, index=index,
                       replicate=replicate, record=self.record)

    def probes(self):
        """(label, scenario) pairs that :func:`read_campaign` checks with the scenario validation."""
        shapes = [{}]
        if self.base_kind == "random":
            shape_axes = [a for a in self.axes if a.kind == "shape"]
            shapes = [dict(zip([a.key for a in shape_axes], combo))
                      for combo in itertools.product(*[a.extremes() for a in shape_axes])]
        seeds = [a for a in self.axes if a.kind == "seed"]
        seed = seeds[0].extremes()[0] if seeds else None
        for values in shapes:
            label = ", ".join(f"{k} = {v}" for k, v in values.items())
            if self.base_kind == "scenario":
                base = self.base_scenario
            elif self.base_kind == "paper":
                base = ("paper",)
            else:
                try:
                    base = ("random", self.shape_for(values))
                except ValueError as exc:
                    yield f"[base] random{' with ' + label if label else ''}", exc
                    continue
            settings = tuple(sorted(self.settings.items()))
            probe = RunSpec("probe", base, seed=seed if seed is not None else (0 if self.base_kind == "random"
                                                                                else None),
                            settings=settings, campaign=self.name)
            yield (f"[base]{' with ' + label if label else ''}", probe)
            for a in self.axes:
                if a.kind not in ("parameter", "scale", "setting"):
                    continue
                for value in a.extremes():
                    change = {"parameter": "parameters", "scale": "scales", "setting": "settings"}[a.kind]
                    if a.kind == "setting":
                        merged = dict(self.settings)
                        merged[a.key] = value
                        varied = replace(probe, settings=tuple(sorted(merged.items())))
                    else:
                        varied = replace(probe, **{change: ((a.key, value),)})
                    where = "[vary.scale]" if a.kind == "scale" else "[vary]"
                    yield (f"{where} {a.key} = {value!r}{' with ' + label if label else ''}", varied)


# ------------------------------------------------------------ reading

def read_campaign(path) -> CampaignSpec:
    """Read and check a campaign file; raises CampaignError listing every problem found."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CampaignError([f"cannot read the campaign file: {exc.strerror}"], str(path),
                            USAGE if exc.errno in _MISSING else ENVIRONMENT) from None
    except UnicodeDecodeError as exc:
        raise CampaignError([f"is not UTF-8 text ({exc.reason} at byte {exc.start})"], str(path)) from None
    return campaign_from_toml(text, str(path), base_dir=path.parent)


def campaign_from_toml(text: str, source: str = "<string>", base_dir=None, base_text: str | None = None
                       ) -> CampaignSpec:
    """A CampaignSpec from the file's text.

    ``base_text``: the base scenario file's text, when it is not to be read
    from disk (a campaign folder keeps both, so ``show`` needs neither file).
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError([f"not valid TOML: {exc}"], source) from None
    problems: list[str] = []
    for key in data:
        if key not in TOP_KEYS:
            problems.append(f"top level: unknown key {key!r} (expected one of: {', '.join(TOP_KEYS)})")
    name = data.get("name", Path(source).stem if source and not source.startswith("<") else "campaign")
    if not isinstance(name, str) or not name.strip() or any(c in name for c in "/\\\n"):
        problems.append(f"name: expected a non-empty string without slashes, got {_kind(name)}")
        name = "campaign"
    description = data.get("description", "")
    if not isinstance(description, str):
        problems.append(f"description: expected a string, got {_kind(description)}")
        description = ""
    seed = data.get("seed", 0)
    if not _is_integer(seed) or seed < 0:
        problems.append(f"seed: expected an integer >= 0, got {_kind(seed)}")
        seed = 0

    def table(key):
        value = data.get(key, {})
        if not isinstance(value, dict):
            problems.append(f"{key}: expected a table [{key}], got {_kind(value)}")
            return {}
        return value

    base, vary, sampling, run, record = (table(k) for k in ("base", "vary", "sampling", "run", "record"))
    tuning = table("tuning") if "tuning" in data else None

    # the base
    base_kind, base_scenario, base_shape, scenario_problems = None, None, {}, []
    base_status = USAGE
    given = [k for k in ("scenario", "paper", "random") if k in base]
    for key in base:
        if key not in ("scenario", "paper", "random"):
            problems.append(f"[base]: unknown key {key!r} (expected one of: scenario, paper, random)")
    if len(given) != 1:
        problems.append("[base]: expected exactly one of scenario = \"FILE.toml\", paper = true, random = "
                        "{robots = N, links = n, ellipses = q, rods = z}" +
                        (f"; got {', '.join(given)}" if given else ""))
    elif given[0] == "scenario":
        base_kind = "scenario"
        file = base["scenario"]
        if not isinstance(file, str) or not file:
            problems.append(f"[base] scenario: expected a file name, got {_kind(file)}")
        else:
            where = Path(base_dir or ".") / file
            try:
                if base_text is None:     # read as `mmgen simulate` reads it: the same checks and lines
                    base_text = decode_scenario(read_scenario_bytes(where), str(where))
                base_scenario = scenario_from_toml(base_text, str(where))
            except ScenarioError as exc:
                scenario_problems = [f"[base] scenario {file}: {p}" for p in exc.problems]
                base_status = exc.exit_status
    elif given[0] == "paper":
        base_kind = "paper"
        if base["paper"] is not True:
            problems.append(f"[base] paper: expected true, got {_kind(base['paper'])}")
    else:
        base_kind = "random"
        base_shape = _read_random_base(base["random"], problems)

    # what varies
    axes = []
    for key, value in vary.items():
        if key == "scale" and isinstance(value, dict) and not any(f in value for f in GRID_FORMS + DISTRIBUTIONS):
            for scale_key, factors in value.items():
                kind, problem = _axis_kind(scale_key, base_kind, scale=True)
                if problem:
                    problems.append(problem)
                    continue
                axis = _read_axis(kind, scale_key, factors, f"[vary.scale] {scale_key}", problems)
                if axis is not None:
                    axes.append(axis)
            continue
        if base_kind is None and key in ("seed", *SHAPE_KEYS):
            continue                     # reported with the base
        kind, problem = _axis_kind(key, base_kind, scale=False)
        if problem:
            problems.append(problem)
            continue
        axis = _read_axis(kind, key, value, f"[vary] {key}", problems)
        if axis is not None:
            axes.append(axis)
    if base_kind == "random":
        varied = {a.key for a in axes if a.kind == "shape"}
        written = base["random"] if isinstance(base["random"], dict) else {}
        for key in ("robots", "links"):
            if key not in written and key not in varied:
                problems.append(f"[base] random: missing {key!r} (an integer >= 1, or vary it in [vary])")
        for key in ("ellipses", "rods"):
            if key in varied and f"{key}_per_robot" in base_shape:
                problems.append(f"[base] random {key}_per_robot: {key} is varied in [vary]; give one of the two")

    # sampling, run, record
    for key in sampling:
        if key != "replicates":
            problems.append(f"[sampling]: unknown key {key!r} (expected: replicates)")
    replicates = sampling.get("replicates", 1)
    if not _is_integer(replicates) or replicates < 1:
        problems.append(f"[sampling] replicates: expected an integer >= 1, got {_kind(replicates)}")
        replicates = 1
    settings, method = {}, "c"
    for key, value in run.items():
        if key == "method":
            if value not in _methods():
                problems.append(f"[run] method: expected one of {', '.join(_methods())}, got {_kind(value)}")
            else:
                method = value
        elif key not in SETTING_KEYS:
            problems.append(f"[run]: unknown key {key!r} (expected one of: method, {', '.join(SETTING_KEYS)})")
        else:
            problem = (setting_problem(key, value) if key != "target_radius" else
                       None if _is_number(value) and value > 0 else f"expected a number > 0, got {_kind(value)}")
            if problem:
                problems.append(f"[run] {key}: {problem}")
            else:
                settings[key] = value if key in INTEGER_SETTINGS else float(value)
    for key in record:
        if key != "results":
            problems.append(f"[record]: unknown key {key!r} (expected: results)")
    results = record.get("results", "none")
    if results not in RECORD_CHOICES:
        problems.append(f"[record] results: expected one of {', '.join(map(repr, RECORD_CHOICES))}, "
                        f"got {_kind(results)}")
        results = "none"
    # an unreadable base file is the environment's fault only when nothing else is wrong
    status = base_status if not problems else USAGE
    problems += scenario_problems
    if problems:
        raise CampaignError(problems, source, status)

    spec = CampaignSpec(name=name, description=description, seed=seed, base_kind=base_kind,
                        base_scenario=base_scenario, base_shape=base_shape, axes=axes, replicates=replicates,
                        settings=settings, method=method, record=results, tuning=tuning, text=text,
                        base_text=base_text or "", source=source)
    problems = _model_problems(spec)
    if problems:
        raise CampaignError(problems, source)
    return spec


def _read_random_base(value, problems) -> dict:
    if not isinstance(value, dict):
        problems.append(f"[base] random: expected a table {{robots = N, links = n, ellipses = q, rods = z}}, "
                        f"got {_kind(value)}")
        return {}
    allowed = SHAPE_KEYS + ("ellipses_per_robot", "rods_per_robot")
    out = {}
    for key, v in value.items():
        if key not in allowed:
            problems.append(f"[base] random: unknown key {key!r} (expected one of: {', '.join(allowed)})")
        elif key.endswith("_per_robot"):
            if not _is_number(v) or v < 0:
                problems.append(f"[base] random {key}: expected a number >= 0, got {_kind(v)}")
            else:
                out[key] = float(v)
        else:
            low = 1 if key in ("robots", "links") else 0
            if not _is_integer(v) or v < low:
                problems.append(f"[base] random {key}: expected an integer >= {low}, got {_kind(v)}")
            else:
                out[key] = v
    for key in ("ellipses", "rods"):
        if key in out and f"{key}_per_robot" in out:
            problems.append(f"[base] random: give {key} or {key}_per_robot, not both")
        elif key not in out and f"{key}_per_robot" not in out:
            out[key] = 0
    return out


def _model_problems(spec: CampaignSpec) -> list[str]:
    """Every probe scenario checked by the scenario validation itself, problems labelled."""
    problems = []
    for label, probe in spec.probes():
        if isinstance(probe, Exception):
            problems.append(f"{label}: {probe}")
            continue
        try:
            scenario = probe.scenario()
        except (ScenarioError, ValueError) as exc:
            lines = exc.problems if isinstance(exc, ScenarioError) else [str(exc)]
            problems += [f"{label}: {line}" for line in lines]
            continue
        problems += [f"{label}: {line}" for line in validate(scenario)]
    return problems
