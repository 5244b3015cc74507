"""Campaign files: a base scenario, what varies, run settings; expanded into runs.

A campaign file (TOML; ``mmgen campaign --example`` writes a commented one):

- ``name``, ``description``, ``seed`` (the campaign's entropy, default 0);
- ``[base]`` exactly one of ``scenario = "FILE.toml"`` (relative to the
  campaign file), ``paper = true`` or ``random = {robots, links, ellipses,
  rods}`` (``links`` one integer, or a list of one per robot: a mixed fleet, whose
  rows' ``n`` column holds the largest; ``ellipses_per_robot`` / ``rods_per_robot`` instead of the counts
  scale the obstacles with N, hence with the workspace, which random layouts
  size to hold 2N + q + z cells; ``limit_floor`` and ``detours`` in the table
  set what the layouts get instead of the defaults of new scenarios, which a
  campaign folder records when it is begun, so that it replays as it was made);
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
- ``[implementation]`` the scenario file's [implementation] fields (control_period, accel_limit,
  noise_*, delay, arrival_dwell: docs/implementation.md) for every run, over the base scenario's;
  each may be varied in ``[vary]`` too.  A run with noise whose noise_seed is neither given nor
  varied measures with its own seed drawn from its SeedSequence (below);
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

import math
from pathlib import Path

from mmgen.exits import USAGE

from mmgen.runtime.base import toml_read
from mmgen.runtime.base.names import kind as _kind
from mmgen.runtime.scenario import INTEGER_SETTINGS, NEW_SCENARIO_DEFAULTS, ScenarioDefaults, ScenarioError
from mmgen.runtime.scenario.checks import validate
from mmgen.runtime.scenario.data import IMPLEMENTATION_KEYS, implementation_problem
from mmgen.runtime.scenario.toml_format import (decode_scenario, read_scenario_bytes, run_value_problem,
                                                scenario_from_toml)
from mmgen.runtime.campaign.axes import SHAPE_KEYS, SETTING_KEYS, is_integer, is_number, read_vary
from mmgen.runtime.campaign.runs import CampaignSpec

TOP_KEYS = ("name", "description", "seed", "base", "vary", "sampling", "run", "implementation", "record",
            "tuning")       # what mmgen tune --campaign searches; read and checked by mmgen.runtime.tuning
RECORD_CHOICES = ("none", "failures", "all")
# how deep the deepest value of a campaign file is, for the nesting message (the document is 1)
_DEEPEST = "a campaign needs 6: [vary.scale] key = {form = [...]}"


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


# ------------------------------------------------------------ reading

def read_campaign(path) -> CampaignSpec:
    """Read and check a campaign file; raises CampaignError listing every problem found."""
    path = Path(path)
    data = toml_read.read_bytes(path, "campaign", CampaignError)
    return campaign_from_toml(toml_read.decode(data, str(path), "campaign", CampaignError), str(path),
                              base_dir=path.parent)


def campaign_from_toml(text: str | bytes, source: str = "<string>", base_dir=None, base_text: str | None = None
                       ) -> CampaignSpec:
    """A CampaignSpec from the file's text (or its bytes, decoded as :func:`read_campaign` decodes a file).

    ``base_text``: the base scenario file's text, when it is not to be read
    from disk (a campaign folder keeps both, so ``show`` needs neither file).
    """
    if isinstance(text, (bytes, bytearray)):
        text = toml_read.decode(bytes(text), source, "campaign", CampaignError)
    data = toml_read.document(text, source, "campaign", CampaignError, _DEEPEST)
    problems = toml_read.unknown_keys(data, TOP_KEYS, "top level")
    name = toml_read.name_value(data, source, "campaign", problems, folder=True)
    description = toml_read.description_value(data, problems)
    seed = data.get("seed", 0)
    if not is_integer(seed) or seed < 0:
        problems.append(f"seed: expected an integer >= 0, got {_kind(seed)}")
        seed = 0
    base, vary, sampling, run, record = (toml_read.table(data, k, problems) or {}
                                         for k in ("base", "vary", "sampling", "run", "record"))
    tuning = toml_read.table(data, "tuning", problems)
    implementation = _read_implementation(toml_read.table(data, "implementation", problems) or {}, problems)

    # the base
    base_kind, base_scenario, base_shape, scenario_problems = None, None, {}, []
    base_status = USAGE
    given = [k for k in ("scenario", "paper", "random") if k in base]
    problems += toml_read.unknown_keys(base, ("scenario", "paper", "random"), "[base]")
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
    axes = read_vary(vary, base_kind, problems)
    if base_kind == "random":
        varied = {a.key for a in axes if a.kind == "shape"}
        written = base["random"] if isinstance(base["random"], dict) else {}
        for key in ("robots", "links"):
            if key not in written and key not in varied and not (key == "robots" and isinstance(
                    written.get("links"), list)):              # a links list says robots is missing itself
                problems.append(f"[base] random: missing {key!r} (an integer >= 1, or vary it in [vary])")
        if isinstance(written.get("links"), list) and varied & {"robots", "links"}:
            problems.append(f"[vary] {' and '.join(sorted(varied & {'robots', 'links'}))}: [base] random links "
                            "is a mix (one link count per robot); a campaign does not vary a mix yet: give "
                            "links one integer to vary robots or links")
        for key in ("ellipses", "rods"):
            if key in varied and f"{key}_per_robot" in base_shape:
                problems.append(f"[base] random {key}_per_robot: {key} is varied in [vary]; give one of the two")

    # sampling, run, record
    problems += toml_read.unknown_keys(sampling, ("replicates",), "[sampling]")
    replicates = sampling.get("replicates", 1)
    if not is_integer(replicates) or replicates < 1:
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
            problems.append(toml_read.unknown_key(key, ("method", *SETTING_KEYS), "[run]"))
        else:
            problem = run_value_problem(key, value)
            if problem:
                problems.append(f"[run] {key}: {problem}")
            else:
                settings[key] = value if key in INTEGER_SETTINGS else float(value)
    problems += toml_read.unknown_keys(record, ("results",), "[record]")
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

    # the random builder's limit floor and detours: the file's, else those of new scenarios
    random_defaults = ScenarioDefaults(limit_floor=base_shape.pop("limit_floor", NEW_SCENARIO_DEFAULTS.limit_floor),
                                       detours=base_shape.pop("detours", NEW_SCENARIO_DEFAULTS.detours))
    spec = CampaignSpec(name=name, description=description, seed=seed, base_kind=base_kind,
                        base_scenario=base_scenario, base_shape=base_shape, axes=axes, replicates=replicates,
                        settings=settings, method=method, record=results, tuning=tuning, text=text,
                        implementation=implementation, base_text=base_text or "", source=source,
                        random_defaults=random_defaults)
    problems = _model_problems(spec)
    if problems:
        raise CampaignError(problems, source)
    return spec


def _read_random_base(value, problems) -> dict:
    if not isinstance(value, dict):
        problems.append(f"[base] random: expected a table {{robots = N, links = n, ellipses = q, rods = z}}, "
                        f"got {_kind(value)}")
        return {}
    allowed = SHAPE_KEYS + ("ellipses_per_robot", "rods_per_robot", "limit_floor", "detours")
    out = {}
    for key, v in value.items():
        if key not in allowed:
            problems.append(toml_read.unknown_key(key, allowed, "[base] random"))
        elif key == "limit_floor":
            if not is_number(v) or not math.isfinite(v) or v < 0:
                problems.append(f"[base] random limit_floor: expected a finite number >= 0, got {_kind(v)}")
            else:
                out[key] = float(v)
        elif key == "detours":
            if not is_integer(v) or v < 0:
                problems.append(f"[base] random detours: expected an integer >= 0, got {_kind(v)}")
            else:
                out[key] = v
        elif key.endswith("_per_robot"):
            if not is_number(v) or v < 0:
                problems.append(f"[base] random {key}: expected a number >= 0, got {_kind(v)}")
            else:
                out[key] = float(v)
        elif key == "links" and isinstance(v, list):      # a mixed fleet: one link count per robot
            if not v or not all(is_integer(n) and n >= 1 for n in v):
                problems.append(f"[base] random links: expected an integer >= 1 or a list of them (one per "
                                f"robot), got {_kind(v)}" + ("" if not v else f" {v}"))
            elif "robots" not in value:
                problems.append(f"[base] random links: a list of {len(v)} link counts (one per robot) needs "
                                f"robots = {len(v)} in the table")
            elif not is_integer(value["robots"]) or len(v) != value["robots"]:
                problems.append(f"[base] random links: a list of {len(v)} link counts (one per robot) needs "
                                f"robots = {len(v)}, got {_kind(value['robots'])}")
            else:
                out[key] = tuple(v)
        else:
            low = 1 if key in ("robots", "links") else 0
            if not is_integer(v) or v < low:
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
    """Every probe scenario checked by the scenario validation itself, each problem once, labelled.

    A shape's base probe takes every varied implementation field's first extreme (a noise needs its
    period), so a bad first extreme shows in the base probe and in the probe of every other axis: it is
    said once, under the value that caused it (the one probe of its axis that has it)."""
    groups = []                                     # per shape: [(label, problems, changed), ...], base first
    for label, probe, changed in spec.probes():
        if changed is None:
            groups.append([])
        groups[-1].append((label, _probe_problems(spec, probe), changed))
    problems = []
    for (base_label, base_lines, _), *varied in groups:
        for line in base_lines:
            problems.append(f"{_cause(line, varied) or base_label}: {line}")
        said = set(base_lines)
        for label, lines, _ in varied:
            for line in lines:
                if line not in said:
                    said.add(line)
                    problems.append(f"{label}: {line}")
    return problems


def _cause(line: str, varied) -> str | None:
    """The label of the one [vary] value whose probe has this problem while the other values of its axis
    do not (the base probe took that value), or None."""
    for label, lines, (key, _) in varied:
        others = [other for _, other, (k, _) in varied if k == key and other is not lines]
        if line in lines and others and all(line not in other for other in others):
            return label
    return None


def _probe_problems(spec: CampaignSpec, probe) -> list[str]:
    if isinstance(probe, Exception):
        return [str(probe)]
    try:
        scenario = probe.scenario()
    except (ScenarioError, ValueError) as exc:
        return list(exc.problems) if isinstance(exc, ScenarioError) else [str(exc)]
    lines = list(validate(scenario))
    varied = any(a.key == "detours" for a in spec.axes)
    if spec.method != "c" and scenario.settings.detours and not varied:
        # a random base takes the detours of new scenarios: say so now, not in every row
        lines.append(f"[run] method = {spec.method!r} takes no detours, but the runs have "
                     f"detours = {scenario.settings.detours} (from the base; a random base has the "
                     f"default of new scenarios): set [run] detours = 0 or method = \"c\"")
    return lines


def _read_implementation(table: dict, problems: list) -> dict:
    """The [implementation] table of a campaign: each field checked alone (together, and a per-robot
    accel_limit against N, by the probes: the scenario check)."""
    problems += toml_read.unknown_keys(table, IMPLEMENTATION_KEYS, "[implementation]")
    out = {}
    for name in IMPLEMENTATION_KEYS:
        if name in table:
            problem = implementation_problem(name, table[name])
            if problem:
                problems.append(f"[implementation] {name}: {problem}")
            else:
                value = table[name]
                out[name] = tuple(value) if isinstance(value, list) else value
    return out
