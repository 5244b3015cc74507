"""A campaign's runs: RunSpec (one run, small and picklable), make_runs, and CampaignSpec.

A :class:`RunSpec` names its base (a Scenario, the paper's layout or a
random shape), its seed and what it changes; :meth:`RunSpec.scenario` builds
the exact scenario of the run (in the worker).  :func:`make_runs` makes runs
of given scenarios (the Python API); :class:`CampaignSpec`, a read and
checked campaign file (:func:`mmgen.runtime.campaign.spec_file.read_campaign`),
expands into its runs over the product of its axes
(:func:`mmgen.runtime.campaign.axes.cells`).
"""
from __future__ import annotations

import hashlib
import itertools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from mmgen.layout import parameter_layout
from mmgen.shape import Shape

from mmgen.runtime.scenario import INTEGER_SETTINGS, NEW_SCENARIO_DEFAULTS, Scenario, ScenarioDefaults
from mmgen.runtime.campaign.axes import cells


@dataclass(frozen=True, eq=False)
class RunSpec:
    """Everything one run needs, small and picklable: a worker builds the scenario from it.

    ``base`` is a :class:`Scenario`, ``("paper",)`` or ``("random", Shape, ScenarioDefaults)``
    (the limit floor and detours its layouts get: the campaign folder's record of them);
    ``seed`` the layout seed of a paper or random base.  ``parameters`` set
    fields to one number, ``scales`` multiply them, ``settings`` replace run
    settings (and ``target_radius``), ``implementation`` [implementation] fields; ``values`` are the
    varied values as
    (column, value) for the results row.
    """

    run_id: str
    base: object
    seed: int | None = None
    parameters: tuple = ()
    scales: tuple = ()
    settings: tuple = ()
    implementation: tuple = ()       # [implementation] fields (Scenario.with_implementation)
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
        return bool(self.parameters or self.scales or self.settings or self.implementation)

    def scenario(self, solver=None) -> Scenario:
        """The exact scenario of this run (what ``mmgen campaign show`` writes).

        ``solver``: the shape's loaded solver, which checks a random base's draw
        faster (the same scenario: :func:`mmgen.runtime.scenario.random.random_scenario`).
        """
        if isinstance(self.base, Scenario):
            scenario = self.base
        elif self.base[0] == "paper":
            from mmgen.runtime.scenario.paper import PAPER_SEED, paper_scenario

            scenario = paper_scenario(PAPER_SEED if self.seed is None else self.seed)
        else:
            from mmgen.runtime.scenario.random import random_scenario

            scenario = random_scenario(self.base[1], self.seed, defaults=self.base[2], solver=solver)
        if self.parameters:
            scenario = scenario.with_parameters(**dict(self.parameters))
        if self.scales:
            layout = parameter_layout(scenario.shape)
            p = np.array(scenario.parameters, dtype=float)
            for name, factor in self.scales:
                p[layout[name].slice()] *= factor
            scenario = replace(scenario, parameters=p)
        settings = dict(self.settings)
        radius = settings.pop("target_radius", None)
        if settings:
            scenario = scenario.with_settings(**settings)
        if radius is not None:
            scenario = replace(scenario, target_radius=np.full(scenario.shape.N, float(radius)))
        if self.implementation:
            scenario = scenario.with_implementation(**dict(self.implementation))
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


def noisy(implementation: dict, base: Scenario | None) -> bool:
    """Does a run with these [implementation] fields (over the base scenario's) measure with noise?"""
    own = base.implementation if base is not None else None
    return any(float(implementation.get(name, getattr(own, name, 0.0))) > 0.0
               for name in ("noise_position", "noise_angle", "noise_speed"))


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
    implementation: dict = field(default_factory=dict)   # the [implementation] table: every run's
    text: str = ""                    # the campaign file as read
    base_text: str = ""               # the scenario file as read (scenario base)
    source: str = "campaign"
    # what a random base's layouts get (limit floor, detours): the file's, else those of new
    # scenarios when the campaign folder was begun (the folder records them: store.py)
    random_defaults: ScenarioDefaults = NEW_SCENARIO_DEFAULTS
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

    def with_random_defaults(self, defaults: ScenarioDefaults) -> "CampaignSpec":
        """The same campaign, its random layouts built with ``defaults`` (a folder's record)."""
        return self if defaults == self.random_defaults else replace(self, random_defaults=defaults, _runs=None)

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
        seed_axis = any(a.kind == "seed" for a in self.axes)
        for index, replicate, chosen, layout_sequence in cells(self.axes, self.replicates, self.seed):
            yield self._spec(index, replicate, chosen, seed_axis, layout_sequence)

    def _spec(self, index, replicate, chosen, seed_axis, layout_sequence) -> RunSpec:
        by_kind = {kind: [(a.key, chosen[a.column]) for a in self.axes if a.kind == kind]
                   for kind in ("seed", "shape", "parameter", "scale", "setting", "implementation")}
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
                base = ("random", self.shape_for(dict(by_kind["shape"])), self.random_defaults)
        settings = dict(self.settings)
        settings.update(by_kind["setting"])
        implementation = dict(self.implementation)
        implementation.update(by_kind["implementation"])
        if noisy(implementation, self.base_scenario) and "noise_seed" not in implementation:
            # run k's own noise, from its SeedSequence: the same whatever the workers or their order
            implementation["noise_seed"] = int(layout_sequence.generate_state(2, np.uint32)[1])
        return RunSpec(run_id=f"{index:06d}", base=base, seed=seed, parameters=tuple(by_kind["parameter"]),
                       scales=tuple(by_kind["scale"]), settings=tuple(sorted(settings.items())),
                       implementation=tuple(sorted(implementation.items())),
                       method=self.method, values=tuple(chosen.items()), campaign=self.name, index=index,
                       replicate=replicate, record=self.record)

    def probes(self):
        """(label, probe, changed) triples that :func:`read_campaign` checks with the scenario validation:
        ``changed`` is the (key, value) a [vary] probe changes from its shape's base probe (None for the
        base probe itself, which takes every varied implementation field's first extreme)."""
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
                    base = ("random", self.shape_for(values), self.random_defaults)
                except ValueError as exc:
                    yield f"[base] random{' with ' + label if label else ''}", exc, None
                    continue
            settings = tuple(sorted(self.settings.items()))
            # the implementation fields go together (a noise needs a period): the base probe takes each
            # varied one's first extreme, the probes of an axis change that one
            implementation = {**self.implementation, **{a.key: a.extremes()[0] for a in self.axes
                                                        if a.kind == "implementation"}}
            probe = RunSpec("probe", base, seed=seed if seed is not None else (0 if self.base_kind == "random"
                                                                                else None),
                            settings=settings, implementation=tuple(sorted(implementation.items())),
                            campaign=self.name)
            yield (f"[base]{' with ' + label if label else ''}", probe, None)
            for a in self.axes:
                if a.kind not in ("parameter", "scale", "setting", "implementation"):
                    continue
                for value in a.extremes():
                    change = {"parameter": "parameters", "scale": "scales", "setting": "settings",
                              "implementation": "implementation"}[a.kind]
                    if a.kind == "setting":
                        merged = dict(self.settings)
                        merged[a.key] = value
                        varied = replace(probe, settings=tuple(sorted(merged.items())))
                    elif a.kind == "implementation":
                        merged = dict(implementation)
                        merged[a.key] = value
                        varied = replace(probe, implementation=tuple(sorted(merged.items())))
                    else:
                        varied = replace(probe, **{change: ((a.key, value),)})
                    where = "[vary.scale]" if a.kind == "scale" else "[vary]"
                    yield (f"{where} {a.key} = {value!r}{' with ' + label if label else ''}", varied,
                           (a.key, value))


