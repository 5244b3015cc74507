"""The scenario file: TOML read with every problem at once, and written back exactly.

A scenario is the parameter vector p (laid out by
:func:`mmgen.layout.parameter_layout`), the initial state, each robot's
target radius and the run settings.  The shape (N, n, q, z) is not written in
the file: it is the number of ``[[robot]]`` tables, of link lengths, of
``[[ellipse]]`` and of ``[[rod]]`` tables.

The tables (a commented example: ``scenarios/two_robots.toml`` beside this
module, written by ``mmgen scenario --example``; lengths in workspace units,
angles in radians):

- ``[workspace]`` size = [eta1, eta2];
- ``[geometry]`` platform_length (l_0), platform_width (b_0), links
  (l_1..l_n), clearance (e1, e2, e3);
- ``[limits]`` vmax, phi_max, wmax (one number or n), limit_floor (eps, default 0);
- each geometry and limit value once for every robot, or as a list of N, one per
  robot (a mixed fleet: ``vmax = [5.0, 5.0, 2.0]``, ``links = [[0.5, 0.5], [0.5, 0.5],
  [0.3, 0.3]]``, ``wmax = [[5.0, 5.0], [5.0, 5.0], [3.0, 3.0]]``); the lists of
  ``links`` may differ in length (robots with different numbers of links: then
  wmax is one number or one list per robot, and a weight given in ``[weights]``
  must fit every robot's n, e.g. one number);
- ``[weights]`` alpha, beta, gamma, sigma, phi, xi, delta for every robot,
  each as one number or in a longer form (see :func:`_weight_forms`);
- ``[run]`` the :class:`RunSettings` fields and the default target_radius;
- ``[[robot]]`` position (end-effector), theta (th_0..th_n), v and omega
  (default 0), target, target_radius, and ``[robot.weights]`` overrides;
- ``[[ellipse]]`` centre, semi_axes, rotation; ``[[rod]]`` start, end.

Loading checks the file in three passes and reports every problem of a pass
at once, one line each: the bytes (a readable UTF-8 text file, a UTF-8 BOM is
accepted; UTF-16, Latin-1, binary data, a folder or an unreadable name get one
line saying so), then the structure and the value ranges (which key, what was
expected, what was found; a missing ``[geometry] links`` or ``[[robot]]``
table does not hide the rest: the file is read on with a provisional shape),
then, when those are sound, the physics with the model
(:func:`mmgen.runtime.scenario.checks.validate`).
"""
from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

import numpy as np

from mmgen.layout import parameter_layout
from mmgen.shape import Shape, ShapeError

from mmgen.runtime.base import toml_read
from mmgen.paths import shown_path
from mmgen.runtime.base.names import fmt, inside, interval, kind, point
from mmgen.runtime.scenario.checks import validate
from mmgen.runtime.scenario.data import (IMPLEMENTATION_KEYS, NONNEGATIVE, POSITIVE, SETTING_RULES,
                                         Implementation, RunSettings, Scenario, ScenarioError, as_real,
                                         implementation_problem, rule_problem, setting_problem)
from mmgen.runtime.scenario.weight_blocks import WEIGHT_KEYS, pad_block, weight_block_shape, weight_forms

_TOP_KEYS = {"name", "description", "workspace", "geometry", "limits", "weights", "run", "implementation",
             "robot", "ellipse", "rod",
             "tuning"}      # what mmgen tune searches; read and checked by mmgen.runtime.tuning.space
_WEIGHT_KEYS = WEIGHT_KEYS
_ROBOT_KEYS = {"position", "theta", "v", "omega", "target", "target_radius", "weights"}
RUN_KEYS = tuple(f.name for f in fields(RunSettings)) + ("target_radius",)     # the [run] table
TARGET_RADIUS = POSITIVE
# how deep the deepest value of a scenario file is, for the nesting message
_DEEPEST = "the deepest scenario value, phi, has 4"


def run_value_problem(key: str, value) -> str | None:
    """What is wrong with ``value`` for the [run] key ``key`` (a RunSettings field or target_radius), or None."""
    return rule_problem(TARGET_RADIUS if key == "target_radius" else SETTING_RULES[key], value)


class _Reader:
    """Walks the TOML tables, converting values and collecting problems."""

    def __init__(self):
        self.problems: list[str] = []
        # (where, key) of accepted keys a mistyped one stands for ('[weigths]' for 'weights'): their
        # "missing" lines would only repeat the typo the unknown-key line already names
        self.mistyped: set[tuple[str, str]] = set()

    def problem(self, text: str):
        self.problems.append(text)

    def keys(self, table: dict, allowed, where: str):
        self.problems += toml_read.unknown_keys(table, sorted(allowed), where)     # listed alphabetically
        self.mistyped |= {(where, key) for key in toml_read.misspelled_keys(table, allowed)}

    def table(self, data: dict, key: str, required: bool = True) -> dict | None:
        return toml_read.table(data, key, self.problems, required and ("top level", key) not in self.mistyped)

    def tables(self, data: dict, key: str) -> list:
        value = data.get(key, [])
        if isinstance(value, dict):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            self.problem(f"{key}: expected [[{key}]] tables, got {kind(value)}")
            return []
        return value

    def number(self, value, where: str, low=None, high=None, low_open=True, high_open=True,
               what: str | None = None) -> float:
        """A finite real in the given interval, or nan after recording a problem."""
        expected = what or interval(low, high, low_open, high_open)
        real = as_real(value)
        if real is None:
            self.problem(f"{where}: expected {expected}, got {kind(value)}")
            return math.nan
        if not inside(real, low, high, low_open, high_open):
            self.problem(f"{where}: expected {expected}, got {fmt(real)}")
            return math.nan
        return real

    def vector(self, value, count: int, where: str, meaning: str, **bounds) -> list[float]:
        """Exactly ``count`` numbers; ``meaning`` says what they are (for the message)."""
        if not isinstance(value, list) or len(value) != count or any(isinstance(v, list) for v in value):
            if not isinstance(value, list):
                got = kind(value)
            elif any(isinstance(v, list) for v in value):
                got = "a nested list"
            else:
                got = f"{len(value)} numbers"
            self.problem(f"{where}: expected a list of {count} numbers ({meaning}), got {got}")
            return [math.nan] * count
        return [self.number(v, f"{where}[{k}]", **bounds) for k, v in enumerate(value)]

    def required(self, table: dict, key: str, where: str, expected: str):
        if key not in table:
            if (where, key) not in self.mistyped:
                self.problem(f"{where}: missing {key!r} ({expected})")
            return None
        return table[key]

    def weight(self, value, forms, where: str, **bounds) -> np.ndarray:
        """A weight in one of its accepted forms, broadcast to the full per-robot block.

        ``forms``: [(shape of the written value, description, function to the full block)].
        """
        array = _numeric_array(value)
        if array is not None:
            for shape, _, expand in forms:
                if array.shape == shape:
                    flat = [self.number(array[idx], where + "".join(f"[{k}]" for k in idx), **bounds)
                            for idx in np.ndindex(*shape)]
                    return expand(np.array(flat, dtype=float).reshape(shape))
        described = "; or ".join(text for _, text, _ in forms)
        self.problem(f"{where}: expected {described}; got {_describe_value(value)}")
        return forms[0][2](np.float64(math.nan))


def _describe_value(value) -> str:
    array = _numeric_array(value)
    if array is None:
        return kind(value)
    if array.ndim == 0:
        return f"the number {array.item()}"
    return "an array of shape " + " x ".join(str(s) for s in array.shape)


def _numeric_array(value):
    """A rectangular nested list of numbers as an array (object dtype kept for the checks), else None."""
    try:
        array = np.array(value, dtype=object)
    except ValueError:
        return None
    if any(isinstance(v, (list, dict, str)) for v in array.ravel()) and array.ndim > 0:
        return None
    if array.ndim == 0 and not isinstance(value, (int, float)):
        return None
    return array


def _read_weights(reader: _Reader, table: dict, shape: Shape, where: str, robot: int = 0,
                  check_keys: bool = True) -> dict:
    """Weight name -> robot ``robot``'s own block, for the weights ``table`` gives."""
    if check_keys:
        reader.keys(table, _WEIGHT_KEYS, where)
    values = {}
    for name in _WEIGHT_KEYS:
        if name == "phi" and name in table and not shape.uniform and isinstance(table[name], list) \
                and not where.startswith("[weights]"):     # [weights]: one number (a list would read per robot)
            values[name] = _mixed_phi(reader, table[name], shape, robot, f"{where} phi")
        elif name in table:
            values[name] = reader.weight(table[name], weight_forms(shape, name, robot), f"{where} {name}",
                                         **POSITIVE)
    return values


def _mixed_phi(reader: _Reader, value: list, shape: Shape, robot: int, where: str) -> np.ndarray:
    """A mixed fleet's phi of robot ``robot`` written as N blocks, block j of B_i rows of B_j (robot
    j's bodies) or one number, in p's padded layout; robot ``robot``'s own block (j = i) is not used."""
    N, B = shape.N, shape.robot_bodies(robot)
    if len(value) != N:
        reader.problem(f"{where}: expected one number, or {N} blocks (one per robot j, B_i x B_j: this robot's "
                       f"body x robot j's body), got a list of {len(value)}")
        return pad_block(shape, "phi", robot, [np.full((B, shape.robot_bodies(j)), math.nan) for j in range(N)])
    blocks = []
    for j, block in enumerate(value):
        expected = (B, shape.robot_bodies(j))
        # one number fills the block (the first form: what a bad block reads as, NaN, after its problem)
        form = [((), "one number", lambda a, e=expected: np.full(e, float(a))),
                (expected, f"{expected[0]} rows of {expected[1]} (this robot's body x robot {j + 1}'s body)",
                 lambda a: a)]
        blocks.append(reader.weight(block, form, f"{where}[{j}]", **POSITIVE))
    return pad_block(shape, "phi", robot, blocks)


def _shared_weights(reader: _Reader, table: dict, shape: Shape) -> list[dict]:
    """[weights] as each robot reads it: once for a uniform fleet, once per link count for a mixed
    one (a weight's written forms depend on n), each robot taking its link count's."""
    if shape.uniform:
        return [_read_weights(reader, table, shape, "[weights]")] * shape.N
    reader.keys(table, _WEIGHT_KEYS, "[weights]")
    by_count = {}
    for i, n in enumerate(shape.link_counts):
        if n not in by_count:
            by_count[n] = _read_weights(reader, table, shape, f"[weights] (robots of {n} link{'s' * (n > 1)})", i,
                                        check_keys=False)
    return [by_count[n] for n in shape.link_counts]


def parse_scenario(data: dict, source: str = "scenario") -> Scenario:
    """A Scenario from a TOML document already read into ``data``; raises ScenarioError."""
    reader = _Reader()
    reader.keys(data, _TOP_KEYS, "top level")
    title = toml_read.name_value(data, source, "scenario", reader.problems)
    description = toml_read.description_value(data, reader.problems)

    workspace = reader.table(data, "workspace") or {}
    geometry = reader.table(data, "geometry") or {}
    limits = reader.table(data, "limits") or {}
    weights = reader.table(data, "weights", required=False) or {}
    run = reader.table(data, "run", required=False) or {}
    implementation_table = reader.table(data, "implementation", required=False) or {}
    robots = reader.tables(data, "robot")
    ellipses = reader.tables(data, "ellipse")
    rods = reader.tables(data, "rod")

    reader.keys(geometry, {"platform_length", "platform_width", "links", "clearance"}, "[geometry]")
    links_value = reader.required(geometry, "links", "[geometry]", "a list of n >= 1 link lengths l_1..l_n")
    links_value = _link_lists(reader, links_value, len(robots))
    if not robots:
        reader.problem("no [[robot]] table: expected one per robot (N >= 1)")
    # Without the links or the robots the shape is not known; the file is read
    # on with a provisional one, so that its other problems are reported too.
    provisional = links_value is None or not robots
    try:
        shape = Shape(max(1, len(robots)), _link_count(links_value) if links_value is not None
                      else _links_from_robots(robots), len(ellipses), len(rods))
    except ShapeError as exc:
        reader.problem(f"the shape counted from the tables: {exc}")
        raise ScenarioError(reader.problems, source) from None
    N, counts = shape.N, shape.link_counts
    layout = parameter_layout(shape)
    p = np.full(layout.size, math.nan)

    def put(field_name, value, *index):
        f = layout[field_name]
        if f.size == 0:          # e.g. gamma without ellipses
            return
        p[f.slice(*index)] = np.ravel(value)

    # workspace and robot geometry
    reader.keys(workspace, {"size"}, "[workspace]")
    size = reader.required(workspace, "size", "[workspace]", "[eta1, eta2], the x and y extent")
    put("eta", reader.vector(size, 2, "[workspace] size", "eta1, eta2", **POSITIVE)
        if size is not None else [math.nan] * 2)
    # geometry and limits: one value for every robot, or a list of N (one per robot)
    each = _PerRobot(reader, N)
    l0 = reader.required(geometry, "platform_length", "[geometry]", "l_0, a number > 0")
    platform = each.numbers(l0, "[geometry] platform_length", **POSITIVE)
    if links_value is None:
        arms = [[math.nan] * n for n in counts]
    elif isinstance(links_value[0], list):
        arms = [[reader.number(v, f"[geometry] links robot {i + 1}[{k}]", **POSITIVE) for k, v in enumerate(row)]
                for i, row in enumerate(links_value)]
    else:
        arms = [[reader.number(v, f"[geometry] links[{k}]", **POSITIVE) for k, v in enumerate(links_value)]] * N
    put("link_length", [_padded([platform[i]] + arms[i], shape.max_links + 1) for i in range(N)])
    b0 = reader.required(geometry, "platform_width", "[geometry]", "b_0, a number > 0")
    put("platform_width", each.numbers(b0, "[geometry] platform_width", **POSITIVE))
    clearance = reader.required(geometry, "clearance", "[geometry]", "[e1, e2, e3], numbers >= 0")
    put("clearance", each.vectors(clearance, 3, "[geometry] clearance", "e1, e2, e3", **NONNEGATIVE))

    reader.keys(limits, {"vmax", "phi_max", "wmax", "limit_floor"}, "[limits]")
    vmax = reader.required(limits, "vmax", "[limits]", "a number > 0")
    put("vmax", each.numbers(vmax, "[limits] vmax", **POSITIVE))
    phi_max = reader.required(limits, "phi_max", "[limits]", "the steering limit in (0, pi/2) rad")
    put("phi_max", each.numbers(phi_max, "[limits] phi_max", low=0.0, high=math.pi / 2,
                                what="a steering angle in (0, pi/2) rad"))
    wmax = reader.required(limits, "wmax", "[limits]", "a number > 0, a list of n or one list per robot")
    if wmax is None:
        rows = [[math.nan] * n for n in counts]
    elif isinstance(wmax, list) and any(isinstance(v, list) for v in wmax):     # per robot (an entry a list)
        rows = each.vectors(wmax, counts, "[limits] wmax", "w_1..w_n limits", **POSITIVE)
    elif isinstance(wmax, list) and not shape.uniform:
        reader.problem(f"[limits] wmax: the robots have different numbers of links ({shape.links_label}): "
                       "expected one number for every link of every robot, or one list per robot")
        rows = [[math.nan] * n for n in counts]
    elif isinstance(wmax, list):
        rows = [each.flat(wmax, shape.n, "[limits] wmax", "w_1..w_n limits", **POSITIVE)] * N
    else:
        rows = [[reader.number(wmax, "[limits] wmax", **POSITIVE)] * n for n in counts]
    put("wmax", [_padded(row, shape.max_links) for row in rows])
    put("limit_floor", each.numbers(limits.get("limit_floor", 0.0), "[limits] limit_floor", **NONNEGATIVE))

    # obstacles
    for l, table in enumerate(ellipses):
        where = f"ellipse {l + 1}"
        reader.keys(table, {"centre", "semi_axes", "rotation"}, where)
        centre = reader.required(table, "centre", where, "[x, y]")
        axes = reader.required(table, "semi_axes", where, "[A, B], numbers > 0")
        values = (reader.vector(centre, 2, f"{where} centre", "x, y") if centre is not None else [math.nan] * 2)
        values += (reader.vector(axes, 2, f"{where} semi_axes", "A, B", **POSITIVE)
                   if axes is not None else [math.nan] * 2)
        values.append(reader.number(table.get("rotation", 0.0), f"{where} rotation"))
        put("ellipse", values, l)
    for k, table in enumerate(rods):
        where = f"rod {k + 1}"
        reader.keys(table, {"start", "end"}, where)
        start = reader.required(table, "start", where, "[x, y] of one end")
        end = reader.required(table, "end", where, "[x, y] of the other end")
        a = reader.vector(start, 2, f"{where} start", "x, y") if start is not None else [math.nan] * 2
        b = reader.vector(end, 2, f"{where} end", "x, y") if end is not None else [math.nan] * 2
        if all(math.isfinite(v) for v in a + b) and a == b:
            reader.problem(f"{where}: start and end are the same point {point(a)}; a rod needs length > 0")
        put("rod", a + b, k)

    # run settings
    reader.keys(run, RUN_KEYS, "[run]")
    settings = {}
    for f in fields(RunSettings):
        if f.name in run:
            problem = setting_problem(f.name, run[f.name])
            if problem:
                reader.problem(f"[run] {f.name}: {problem}")
            else:
                settings[f.name] = run[f.name]
    default_radius = (reader.number(run["target_radius"], "[run] target_radius", **TARGET_RADIUS)
                      if "target_radius" in run else None)
    implementation = read_implementation(implementation_table, N, reader.problems)

    # weights for every robot, then each robot
    shared = _shared_weights(reader, weights, shape)
    radius = np.full(N, math.nan)
    x0 = np.full(shape.state_size, math.nan)
    missing: dict[str, list[int]] = {}
    for i, table in enumerate(robots):
        where, n = f"robot {i + 1}", shape.robot_links(i)
        reader.keys(table, _ROBOT_KEYS, where)
        position = reader.required(table, "position", where, "[x, y] of the end-effector")
        theta = reader.required(table, "theta", where, f"{n + 1} angles th_0..th_{n} (rad)")
        target = reader.required(table, "target", where, "[x, y] of the target centre")
        state = reader.vector(position, 2, f"{where} position", "end-effector x, y") \
            if position is not None else [math.nan] * 2
        state += reader.vector(theta, n + 1, f"{where} theta", f"th_0 heading, th_1..th_{n} relative, rad") \
            if theta is not None else [math.nan] * (n + 1)
        state.append(reader.number(table.get("v", 0.0), f"{where} v"))
        state += reader.vector(table.get("omega", [0.0] * (n + 1)), n + 1, f"{where} omega", f"w_0..w_{n}")
        x0[shape.robot_state_slice(i)] = state
        put("target", reader.vector(target, 2, f"{where} target", "x, y") if target is not None
            else [math.nan] * 2, i)
        if "target_radius" in table:
            radius[i] = reader.number(table["target_radius"], f"{where} target_radius", **TARGET_RADIUS)
        elif default_radius is not None:
            radius[i] = default_radius
        elif ("top level", "run") not in reader.mistyped and ("[run]", "target_radius") not in reader.mistyped:
            reader.problem(f"{where}: missing 'target_radius' (a number > 0; or give one for every "
                           f"robot as [run] target_radius)")
        own = table.get("weights", {})
        if not isinstance(own, dict):
            reader.problem(f"{where} weights: expected a table [robot.weights], got {kind(own)}")
            own = {}
        own = _read_weights(reader, own, shape, f"{where} [robot.weights]", i)
        for name in _WEIGHT_KEYS:
            value = own.get(name, shared[i].get(name))
            if value is None:
                missing.setdefault(name, []).append(i + 1)
                value = np.full(weight_block_shape(shape, name, i), math.nan)
            put(name, pad_block(shape, name, i, value), i)
    for name, which in missing.items():
        needed = not ((name == "gamma" and shape.q == 0) or (name == "sigma" and shape.z == 0)
                      or (name == "phi" and N == 1))
        if not needed:
            put(name, np.ones(layout[name].size))      # no such terms in L: any value
        elif ("top level", "weights") in reader.mistyped or ("[weights]", name) in reader.mistyped:
            pass                                       # the mistyped key's line says it already
        elif len(which) == N:
            reader.problem(f"[weights] {name}: missing (give it in [weights] for every robot, or in "
                           f"each robot's [robot.weights])")
        else:
            reader.problem(f"robot{'s' if len(which) > 1 else ''} {', '.join(map(str, which))}: no weight "
                           f"{name!r} (not in [weights] nor in the robot's [robot.weights])")

    if reader.problems or provisional:
        raise ScenarioError(reader.problems, source)
    scenario = Scenario(name=title, description=description, shape=shape, parameters=p,
                        initial_state=x0, target_radius=radius, settings=RunSettings(**settings),
                        implementation=implementation)
    problems = validate(scenario)
    if problems:
        raise ScenarioError(problems, source)
    return scenario


def read_implementation(table: dict, robots: int, problems: list) -> Implementation:
    """The [implementation] table (absent: the ideal loop); every problem appended to ``problems``."""
    problems += toml_read.unknown_keys(table, sorted(IMPLEMENTATION_KEYS), "[implementation]")
    values, bad = {}, False
    for name in IMPLEMENTATION_KEYS:
        if name in table:
            problem = implementation_problem(name, table[name], robots)
            if problem:
                problems.append(f"[implementation] {name}: {problem}")
                bad = True
            else:
                values[name] = table[name]
    if bad:
        return Implementation()
    try:
        return Implementation(**values)
    except ScenarioError as exc:        # what the fields ask for together (effects need a sampled loop)
        problems += exc.problems
        return Implementation()


class _PerRobot:
    """Reads a geometry or limit value written once (every robot) or as a list of N (one per robot)."""

    def __init__(self, reader: _Reader, robots: int):
        self.reader, self.N = reader, robots

    def _rows(self, value, where: str, per_robot: bool) -> list | None:
        """The N per-robot entries of ``value``, or None when it is one value for all.

        ``per_robot``: the value is written per robot (each entry is then checked as one robot's, so
        ``vmax = [[5.0], 5, 4, 3]`` names robot 1 instead of calling the list of 4 not a number)."""
        if not (isinstance(value, list) and value and per_robot):
            return None
        if len(value) != self.N:
            self.reader.problem(f"{where}: expected one value for every robot or a list of {self.N} (one per "
                                f"robot), got a list of {len(value)}")
            return [None] * self.N
        return value

    def numbers(self, value, where: str, **bounds) -> list[float]:
        if value is None:
            return [math.nan] * self.N
        rows = self._rows(value, where, True)       # one number is never a list
        if rows is None:
            return [self.reader.number(value, where, **bounds)] * self.N
        return [math.nan if v is None else self.reader.number(v, f"{where} robot {i + 1}", **bounds)
                for i, v in enumerate(rows)]

    def flat(self, value, count: int, where: str, meaning: str, **bounds) -> list[float]:
        """One list of ``count`` numbers for every robot; a flat list of N numbers (N != count) is most
        likely meant per robot, and the per-robot form of a list field is a list of lists: say so."""
        if (isinstance(value, list) and len(value) == self.N != count
                and not any(isinstance(v, (list, dict)) for v in value)):
            self.reader.problem(f"{where}: expected a list of {count} numbers ({meaning}) for every robot, got "
                                f"{len(value)} numbers; one list per robot is a list of {self.N} lists")
            return [math.nan] * count
        return self.reader.vector(value, count, where, meaning, **bounds)

    def vectors(self, value, count, where: str, meaning: str, **bounds) -> list[list[float]]:
        """``count`` numbers per robot (an int, or one count per robot: a mixed fleet's wmax)."""
        counts = [count] * self.N if isinstance(count, int) else list(count)
        if value is None:
            return [[math.nan] * c for c in counts]
        rows = self._rows(value, where, isinstance(value, list) and any(isinstance(v, list) for v in value))
        if rows is None:
            return [self.flat(value, counts[0], where, meaning, **bounds)] * self.N
        return [[math.nan] * c if v is None else self.reader.vector(v, c, f"{where} robot {i + 1}", meaning, **bounds)
                for i, (v, c) in enumerate(zip(rows, counts))]


def _link_lists(reader: _Reader, value, robots: int):
    """[geometry] links: l_1..l_n for every robot, or a list of N such lists (None after a problem).

    The lists may differ in length: robots with different numbers of links."""
    if value is None:
        return None
    if not (isinstance(value, list) and value):
        reader.problem(f"[geometry] links: expected a list of n >= 1 link lengths l_1..l_n, got {kind(value)}")
        return None
    if not any(isinstance(v, list) for v in value):
        return value
    if not all(isinstance(v, list) for v in value):
        reader.problem("[geometry] links: expected a list of link lengths l_1..l_n, or one such list per "
                       "robot; got a list mixing numbers and lists")
        return None
    empty = [i + 1 for i, v in enumerate(value) if not v]
    if empty:
        reader.problem(f"[geometry] links robot {empty[0]}: expected a list of n >= 1 link lengths l_1..l_n, "
                       "got a list of 0")
        return None
    if robots and len(value) != robots:
        reader.problem(f"[geometry] links: expected a flat list l_1..l_n (every robot) or {robots} lists (one "
                       f"per robot), got {len(value)} list{'s' * (len(value) > 1)}")
        return None
    return value


def _link_count(links_value):
    """n, or n_i per robot (a Shape normalises equal counts to one)."""
    return tuple(map(len, links_value)) if isinstance(links_value[0], list) else len(links_value)


def _padded(values, size: int) -> list:
    """``values`` followed by zeros up to ``size``: a mixed fleet's padding in p (codegen/layout.py)."""
    return list(values) + [0.0] * (size - len(values))


def _links_from_robots(robots):
    """n_i as each robot's theta list gives it (th_0..th_n), for reading on without usable [geometry]
    links: the other fields are then checked against the counts the robots were written with."""
    counts = [len(t["theta"]) - 1 if isinstance(t.get("theta"), list) and len(t["theta"]) >= 2 else None
              for t in robots]
    known = [c for c in counts if c is not None]
    if not known:
        return 1
    return tuple(known[0] if c is None else c for c in counts) if len(counts) > 1 else known[0]


# ------------------------------------------------------------ reading a file

def read_scenario_bytes(path) -> bytes:
    """The bytes of a scenario file; one-line ScenarioError when it is not a readable file."""
    return toml_read.read_bytes(path, "scenario", ScenarioError)


def decode_scenario(data: bytes, source: str | None = "<bytes>") -> str:
    """UTF-8 text of a scenario file (a UTF-8 BOM dropped); one-line ScenarioError otherwise."""
    return toml_read.decode(data, source, "scenario", ScenarioError)


def scenario_toml_data(text: str | bytes, source: str | None = "<string>") -> dict:
    """The TOML document of a scenario (text or bytes), nested no deeper than toml_read.MAX_NESTING;
    a one-line ScenarioError otherwise."""
    return toml_read.document(text, source, "scenario", ScenarioError, _DEEPEST)


def scenario_from_toml(text: str | bytes, source: str = "<string>") -> Scenario:
    """A Scenario from TOML text (or the file's bytes); raises ScenarioError listing every problem found."""
    return parse_scenario(scenario_toml_data(text, source), source)


def load_scenario(path) -> Scenario:
    """Read and check a scenario file; raises ScenarioError listing every problem found."""
    path = Path(path)
    source = shown_path(path)
    return scenario_from_toml(decode_scenario(read_scenario_bytes(path), source), source)


# the writer, where the readers of before import it from
from mmgen.runtime.scenario.toml_writer import (implementation_toml, save_scenario, scenario_to_toml,  # noqa: E402
                                                toml_string)
