"""Scenarios: what a run needs besides the generated solver, read from TOML.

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
- ``[weights]`` alpha, beta, gamma, sigma, phi, xi, delta for every robot,
  each as one number or in a longer form (see :func:`_weight_forms`);
- ``[run]`` the :class:`RunSettings` fields and the default target_radius;
- ``[[robot]]`` position (end-effector), theta (th_0..th_n), v and omega
  (default 0), target, target_radius, and ``[robot.weights]`` overrides;
- ``[[ellipse]]`` centre, semi_axes, rotation; ``[[rod]]`` start, end.

Loading checks the file in two passes and reports every problem of a pass at
once, one line each: first the structure and the value ranges (which key,
what was expected, what was found), then, when those are sound, the physics
with the model (:func:`validate`): every body strictly inside the domain of
L at the start, every target reachable.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from mmgen import model
from mmgen.layout import parameter_layout, robot_pairs
from mmgen.mathops import FloatOps
from mmgen.shape import Shape


# ------------------------------------------------------------ data

@dataclass
class RunSettings:
    """How a scenario is integrated (not part of the model)."""

    end_time: float = 200.0
    rtol: float = 1e-6
    atol: float = 1e-9
    output_interval: float = 0.1      # sampling interval of the saved output
    arrival_speed: float = 1e-3       # arrived: inside the target and |v|, |w_m| below this
    min_step: float = 1e-10           # a step size below this ends the run with a report
    max_steps: int = 1_000_000        # step attempts before giving up


@dataclass
class Scenario:
    """One runnable problem: p, x(0), target radii and run settings."""

    name: str
    description: str
    shape: Shape
    parameters: np.ndarray            # parameter_layout(shape) order
    initial_state: np.ndarray         # (x_1, ..., x_N), 2n+5 values per robot
    target_radius: np.ndarray         # (N,) arrival disk radius rt_i
    settings: RunSettings = field(default_factory=RunSettings)

    def view(self) -> model.ParameterView:
        """Typed access to the parameters (targets, ellipses, weights ...)."""
        return model.ParameterView(self.shape, [float(v) for v in np.asarray(self.parameters)])

    def with_parameters(self, **values) -> "Scenario":
        """A copy with some parameter fields replaced (scalars broadcast), e.g. limit_floor=1.0."""
        layout = parameter_layout(self.shape)
        p = np.array(self.parameters, dtype=float)
        for name, value in values.items():
            f = layout[name]
            p[f.offset:f.offset + f.size] = np.broadcast_to(np.asarray(value, float),
                                                            f.extents if f.dims else ()).ravel()
        return replace(self, parameters=p)


class ScenarioError(ValueError):
    """A scenario that cannot run; ``problems`` holds one line per violation."""

    def __init__(self, problems, source: str | None = None):
        self.problems = list(problems)
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__("\n".join(prefix + p for p in self.problems))


# ------------------------------------------------------------ naming

def body_name(shape: Shape, m: int) -> str:
    if m == 0:
        return "platform"
    return f"link {m} (gripper)" if m == shape.n else f"link {m}"


def _fmt(value: float) -> str:
    return f"{value:.6g}"


def _point(xy) -> str:
    return f"({_fmt(xy[0])}, {_fmt(xy[1])})"


# ------------------------------------------------------------ TOML reading

_TOP_KEYS = {"name", "description", "workspace", "geometry", "limits", "weights", "run",
             "robot", "ellipse", "rod"}
_WEIGHT_KEYS = ("alpha", "beta", "gamma", "sigma", "phi", "xi", "delta")
_ROBOT_KEYS = {"position", "theta", "v", "omega", "target", "target_radius", "weights"}


class _Reader:
    """Walks the TOML tables, converting values and collecting problems."""

    def __init__(self):
        self.problems: list[str] = []

    def problem(self, text: str):
        self.problems.append(text)

    def keys(self, table: dict, allowed, where: str):
        for key in table:
            if key not in allowed:
                self.problem(f"{where}: unknown key {key!r} (expected one of: {', '.join(sorted(allowed))})")

    def table(self, data: dict, key: str, required: bool = True) -> dict | None:
        if key not in data:
            if required:
                self.problem(f"missing table [{key}]")
            return None
        value = data[key]
        if not isinstance(value, dict):
            self.problem(f"{key}: expected a table [{key}], got {_kind(value)}")
            return None
        return value

    def tables(self, data: dict, key: str) -> list:
        value = data.get(key, [])
        if isinstance(value, dict):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            self.problem(f"{key}: expected [[{key}]] tables, got {_kind(value)}")
            return []
        return value

    def number(self, value, where: str, low=None, high=None, low_open=True, high_open=True,
               what: str | None = None) -> float:
        """A finite real in the given interval, or nan after recording a problem."""
        expected = what or _interval(low, high, low_open, high_open)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.problem(f"{where}: expected {expected}, got {_kind(value)}")
            return math.nan
        value = float(value)
        if not math.isfinite(value) or not _inside(value, low, high, low_open, high_open):
            self.problem(f"{where}: expected {expected}, got {_fmt(value)}")
            return math.nan
        return value

    def vector(self, value, count: int, where: str, meaning: str, **bounds) -> list[float]:
        """Exactly ``count`` numbers; ``meaning`` says what they are (for the message)."""
        if not isinstance(value, list) or len(value) != count or any(isinstance(v, list) for v in value):
            if not isinstance(value, list):
                got = _kind(value)
            elif any(isinstance(v, list) for v in value):
                got = "a nested list"
            else:
                got = f"{len(value)} numbers"
            self.problem(f"{where}: expected a list of {count} numbers ({meaning}), got {got}")
            return [math.nan] * count
        return [self.number(v, f"{where}[{k}]", **bounds) for k, v in enumerate(value)]

    def required(self, table: dict, key: str, where: str, expected: str):
        if key not in table:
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


def _kind(value) -> str:
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, (int, float)):
        return f"the number {value}"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _describe_value(value) -> str:
    array = _numeric_array(value)
    if array is None:
        return _kind(value)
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


def _interval(low, high, low_open, high_open) -> str:
    if low is None and high is None:
        return "a finite number"
    if high is None:
        return f"a number {'>' if low_open else '>='} {_fmt(low)}"
    if low is None:
        return f"a number {'<' if high_open else '<='} {_fmt(high)}"
    left, right = "(" if low_open else "[", ")" if high_open else "]"
    return f"a number in {left}{_fmt(low)}, {_fmt(high)}{right}"


def _inside(value, low, high, low_open, high_open) -> bool:
    if low is not None and (value <= low if low_open else value < low):
        return False
    if high is not None and (value >= high if high_open else value > high):
        return False
    return True


POSITIVE = dict(low=0.0)
NONNEGATIVE = dict(low=0.0, low_open=False)


def _weight_forms(shape: Shape, name: str):
    """Accepted written shapes of weight ``name`` for one robot, each with its expansion
    to the robot's full block (the first form, one number, sets every entry)."""
    B, n, q, z, N = shape.bodies, shape.n, shape.q, shape.z, shape.N
    if name == "alpha":
        full = (B, 4)
        forms = [((4,), "4 numbers (left, lower, right, upper wall; every body)",
                  lambda a: np.tile(a, (B, 1))),
                 ((B, 4), f"{B} rows of 4 (body x wall side)", lambda a: a)]
    elif name in ("beta", "delta"):
        full = (n + 2,)
        label = "speed limits of v, w_0, w_1..w_n" if name == "beta" else "h = 1..n+2: v, w_0, w_1..w_n"
        forms = [((n + 2,), f"{n + 2} numbers ({label})", lambda a: a)]
    elif name == "xi":
        full = (2 * n - 1,)
        forms = [((2 * n - 1,), f"{2 * n - 1} numbers (joint limits p = 1..2n-1)", lambda a: a)]
    elif name in ("gamma", "sigma"):
        count, what = (q, "ellipse") if name == "gamma" else (z, "rod")
        full = (B, count)
        forms = [((count,), f"{count} numbers (one per {what}, every body)", lambda a: np.tile(a, (B, 1))),
                 ((B, count), f"{B} rows of {count} (body x {what})", lambda a: a)]
    else:  # phi: body m of this robot against body u of another
        full = (N, B, B)
        forms = [((B, B), f"{B} rows of {B} (this robot's body x the other's body; every other robot)",
                  lambda a: np.broadcast_to(a, (N, B, B)).copy()),
                 ((N, B, B), f"{N} blocks of {B} x {B} (other robot x body x body)", lambda a: a)]
    return [((), "one number (every entry)", lambda a: np.full(full, float(a)))] + forms


def _weight_block_shape(shape: Shape, name: str) -> tuple:
    """The full per-robot block of weight ``name`` (what the one-number form expands to)."""
    return _weight_forms(shape, name)[0][2](np.float64(0)).shape


def _read_weights(reader: _Reader, table: dict, shape: Shape, where: str) -> dict:
    reader.keys(table, _WEIGHT_KEYS, where)
    values = {}
    for name in _WEIGHT_KEYS:
        if name in table:
            values[name] = reader.weight(table[name], _weight_forms(shape, name), f"{where} {name}",
                                         **POSITIVE)
    return values


def parse_scenario(data: dict, source: str = "scenario") -> Scenario:
    """A Scenario from a TOML document already read into ``data``; raises ScenarioError."""
    reader = _Reader()
    reader.keys(data, _TOP_KEYS, "top level")
    title = data.get("name", Path(source).stem if source else "scenario")
    if not isinstance(title, str) or not title.strip():
        reader.problem(f"name: expected a non-empty string, got {_kind(title)}")
        title = "scenario"
    description = data.get("description", "")
    if not isinstance(description, str):
        reader.problem(f"description: expected a string, got {_kind(description)}")
        description = ""

    workspace = reader.table(data, "workspace") or {}
    geometry = reader.table(data, "geometry") or {}
    limits = reader.table(data, "limits") or {}
    weights = reader.table(data, "weights", required=False) or {}
    run = reader.table(data, "run", required=False) or {}
    robots = reader.tables(data, "robot")
    ellipses = reader.tables(data, "ellipse")
    rods = reader.tables(data, "rod")

    reader.keys(geometry, {"platform_length", "platform_width", "links", "clearance"}, "[geometry]")
    links_value = reader.required(geometry, "links", "[geometry]", "a list of n >= 1 link lengths l_1..l_n")
    if links_value is not None and not (isinstance(links_value, list) and links_value):
        reader.problem(f"[geometry] links: expected a list of n >= 1 link lengths l_1..l_n, "
                       f"got {_kind(links_value)}")
        links_value = None
    if not robots:
        reader.problem("no [[robot]] table: expected one per robot (N >= 1)")
    if reader.problems and (links_value is None or not robots):
        raise ScenarioError(reader.problems, source)
    shape = Shape(len(robots), len(links_value), len(ellipses), len(rods))
    N, n = shape.N, shape.n
    layout = parameter_layout(shape)
    p = np.full(layout.size, math.nan)

    def put(field_name, value, *index):
        f = layout[field_name]
        if f.size == 0:          # e.g. gamma without ellipses
            return
        if index:
            start = f.index(*index, *([0] * (len(f.dims) - len(index))))
            block = int(np.prod(f.extents[len(index):])) if len(f.dims) > len(index) else 1
            p[start:start + block] = np.ravel(value)
        else:
            p[f.offset:f.offset + f.size] = np.ravel(value)

    # workspace and robot geometry
    reader.keys(workspace, {"size"}, "[workspace]")
    size = reader.required(workspace, "size", "[workspace]", "[eta1, eta2], the x and y extent")
    put("eta", reader.vector(size, 2, "[workspace] size", "eta1, eta2", **POSITIVE)
        if size is not None else [math.nan] * 2)
    l0 = reader.required(geometry, "platform_length", "[geometry]", "l_0, a number > 0")
    put("link_length", [reader.number(l0, "[geometry] platform_length", **POSITIVE) if l0 is not None
                        else math.nan]
        + [reader.number(v, f"[geometry] links[{k}]", **POSITIVE) for k, v in enumerate(links_value)])
    b0 = reader.required(geometry, "platform_width", "[geometry]", "b_0, a number > 0")
    put("platform_width", reader.number(b0, "[geometry] platform_width", **POSITIVE) if b0 is not None
        else math.nan)
    clearance = reader.required(geometry, "clearance", "[geometry]", "[e1, e2, e3], numbers >= 0")
    put("clearance", reader.vector(clearance, 3, "[geometry] clearance", "e1, e2, e3", **NONNEGATIVE)
        if clearance is not None else [math.nan] * 3)

    # limits
    reader.keys(limits, {"vmax", "phi_max", "wmax", "limit_floor"}, "[limits]")
    vmax = reader.required(limits, "vmax", "[limits]", "a number > 0")
    put("vmax", reader.number(vmax, "[limits] vmax", **POSITIVE) if vmax is not None else math.nan)
    phi_max = reader.required(limits, "phi_max", "[limits]", "the steering limit in (0, pi/2) rad")
    put("phi_max", reader.number(phi_max, "[limits] phi_max", low=0.0, high=math.pi / 2,
                                 what="a steering angle in (0, pi/2) rad")
        if phi_max is not None else math.nan)
    wmax = reader.required(limits, "wmax", "[limits]", f"a number > 0 or a list of {n}")
    if wmax is None:
        put("wmax", [math.nan] * n)
    elif isinstance(wmax, list):
        put("wmax", reader.vector(wmax, n, "[limits] wmax", "w_1..w_n limits", **POSITIVE))
    else:
        put("wmax", [reader.number(wmax, "[limits] wmax", **POSITIVE)] * n)
    put("limit_floor", reader.number(limits.get("limit_floor", 0.0), "[limits] limit_floor", **NONNEGATIVE))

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
            reader.problem(f"{where}: start and end are the same point {_point(a)}; a rod needs length > 0")
        put("rod", a + b, k)

    # run settings
    reader.keys(run, {f.name for f in fields(RunSettings)} | {"target_radius"}, "[run]")
    settings = {}
    for f in fields(RunSettings):
        if f.name in run:
            if f.name == "max_steps":
                value = run[f.name]
                if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                    reader.problem(f"[run] max_steps: expected an integer >= 1, got {_kind(value)}")
                else:
                    settings[f.name] = value
            else:
                bounds = NONNEGATIVE if f.name == "arrival_speed" else POSITIVE
                value = reader.number(run[f.name], f"[run] {f.name}", **bounds)
                if not math.isnan(value):
                    settings[f.name] = value
    default_radius = (reader.number(run["target_radius"], "[run] target_radius", **POSITIVE)
                      if "target_radius" in run else None)

    # weights for every robot, then each robot
    defaults = _read_weights(reader, weights, shape, "[weights]")
    radius = np.full(N, math.nan)
    x0 = np.full(shape.state_size, math.nan)
    missing: dict[str, list[int]] = {}
    for i, table in enumerate(robots):
        where = f"robot {i + 1}"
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
        x0[i * shape.robot_state_size:(i + 1) * shape.robot_state_size] = state
        put("target", reader.vector(target, 2, f"{where} target", "x, y") if target is not None
            else [math.nan] * 2, i)
        if "target_radius" in table:
            radius[i] = reader.number(table["target_radius"], f"{where} target_radius", **POSITIVE)
        elif default_radius is not None:
            radius[i] = default_radius
        else:
            reader.problem(f"{where}: missing 'target_radius' (a number > 0; or give one for every "
                           f"robot as [run] target_radius)")
        own = table.get("weights", {})
        if not isinstance(own, dict):
            reader.problem(f"{where} weights: expected a table [robot.weights], got {_kind(own)}")
            own = {}
        own = _read_weights(reader, own, shape, f"{where} [robot.weights]")
        for name in _WEIGHT_KEYS:
            value = own.get(name, defaults.get(name))
            if value is None:
                missing.setdefault(name, []).append(i + 1)
                value = np.full(_weight_block_shape(shape, name), math.nan)
            put(name, value, i)
    for name, which in missing.items():
        needed = not ((name == "gamma" and shape.q == 0) or (name == "sigma" and shape.z == 0)
                      or (name == "phi" and N == 1))
        if not needed:
            put(name, np.ones(layout[name].size))      # no such terms in L: any value
        elif len(which) == N:
            reader.problem(f"[weights] {name}: missing (give it in [weights] for every robot, or in "
                           f"each robot's [robot.weights])")
        else:
            reader.problem(f"robot{'s' if len(which) > 1 else ''} {', '.join(map(str, which))}: no weight "
                           f"{name!r} (not in [weights] nor in the robot's [robot.weights])")

    if reader.problems:
        raise ScenarioError(reader.problems, source)
    scenario = Scenario(name=title, description=description, shape=shape, parameters=p,
                        initial_state=x0, target_radius=radius, settings=RunSettings(**settings))
    problems = validate(scenario)
    if problems:
        raise ScenarioError(problems, source)
    return scenario


def load_scenario(path) -> Scenario:
    """Read and check a scenario file; raises ScenarioError listing every problem found."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError([f"cannot read the scenario file: {exc.strerror}"], str(path)) from None
    return scenario_from_toml(text, str(path))


def scenario_from_toml(text: str, source: str = "<string>") -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"not valid TOML: {exc}"], source) from None
    return parse_scenario(data, source)


# ------------------------------------------------------------ checks

def _value_problems(scenario: Scenario) -> list[str]:
    """Ranges of every parameter, the state size and the settings (programmatic scenarios)."""
    shape, problems = scenario.shape, []
    layout = parameter_layout(shape)
    p = np.asarray(scenario.parameters, dtype=float)
    x0 = np.asarray(scenario.initial_state, dtype=float)
    radius = np.asarray(scenario.target_radius, dtype=float)
    if p.shape != (layout.size,):
        return [f"parameters: expected {layout.size} values for {shape.name}, got shape {p.shape}"]
    if x0.shape != (shape.state_size,):
        return [f"initial_state: expected {shape.state_size} values for {shape.name}, got shape {x0.shape}"]
    if radius.shape != (shape.N,):
        return [f"target_radius: expected {shape.N} values, got shape {radius.shape}"]
    rules = {"eta": "> 0", "link_length": "> 0", "platform_width": "> 0", "clearance": ">= 0",
             "vmax": "> 0", "phi_max": "(0, pi/2)", "wmax": "> 0", "limit_floor": ">= 0",
             "target": "finite", "ellipse": "finite", "rod": "finite", "alpha": "> 0", "gamma": "> 0",
             "sigma": "> 0", "phi": "> 0", "beta": "> 0", "xi": "> 0", "delta": "> 0"}
    for f in layout:
        values = p[f.offset:f.offset + f.size]
        rule = rules[f.name]
        ok = np.isfinite(values)
        if rule == "> 0":
            ok &= values > 0
        elif rule == ">= 0":
            ok &= values >= 0
        elif rule == "(0, pi/2)":
            ok &= (values > 0) & (values < math.pi / 2)
        if f.name == "phi":      # entries of a robot against itself are unused
            N, B = shape.N, shape.bodies
            unused = np.zeros((N, N, B, B), bool)
            for i in range(N):
                unused[i, i] = True
            ok |= unused.ravel()
        if not ok.all():
            bad = np.flatnonzero(~ok)
            names = f.slot_names()
            first = ", ".join(f"{names[k]} = {_fmt(values[k])}" for k in bad[:3])
            more = f" and {len(bad) - 3} more" if len(bad) > 3 else ""
            problems.append(f"parameter {f.name} must be {rule}: {first}{more}")
    if layout["ellipse"].size:
        axes = p[layout["ellipse"].offset:][:layout["ellipse"].size].reshape(shape.q, 5)[:, 2:4]
        for l in np.flatnonzero(~(axes > 0).all(axis=1)):
            problems.append(f"ellipse {l + 1}: semi-axes must be > 0, got {_fmt(axes[l, 0])}, {_fmt(axes[l, 1])}")
    if layout["rod"].size:
        rods = p[layout["rod"].offset:][:layout["rod"].size].reshape(shape.z, 4)
        for k in np.flatnonzero(np.hypot(rods[:, 2] - rods[:, 0], rods[:, 3] - rods[:, 1]) == 0):
            problems.append(f"rod {k + 1}: start and end are the same point; a rod needs length > 0")
    for k in np.flatnonzero(~np.isfinite(x0)):
        problems.append(f"initial_state[{k}] must be finite, got {x0[k]}")
    for i in np.flatnonzero(~(np.isfinite(radius) & (radius > 0))):
        problems.append(f"robot {i + 1} target_radius must be > 0, got {_fmt(radius[i])}")
    s = scenario.settings
    for name in ("end_time", "rtol", "atol", "output_interval", "min_step"):
        value = getattr(s, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            problems.append(f"settings {name} must be a number > 0, got {value!r}")
    if not (isinstance(s.arrival_speed, (int, float)) and math.isfinite(s.arrival_speed)
            and s.arrival_speed >= 0):
        problems.append(f"settings arrival_speed must be a number >= 0, got {s.arrival_speed!r}")
    if isinstance(s.max_steps, bool) or not isinstance(s.max_steps, int) or s.max_steps < 1:
        problems.append(f"settings max_steps must be an integer >= 1, got {s.max_steps!r}")
    return problems


def _avoidance_at_start(scenario: Scenario):
    """The model's avoidance values at x(0), nested per family (see mmgen.model.lyapunov_parts).

    Evaluated in numpy doubles so that a value of exactly 0 (a body touching a
    wall, a straight joint) gives an infinite barrier instead of an exception.
    """
    shape = scenario.shape
    x0 = [np.float64(v) for v in scenario.initial_state]
    p = [np.float64(v) for v in scenario.parameters]
    q_state, nu = model.split_state(shape, x0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        _, values = model.lyapunov_parts(FloatOps, shape, q_state,
                                         [model.kinetic_variables(s) for s in nu], p)
    return values, q_state, nu


def _joint_problem(i: int, theta, k: int, n: int) -> str:
    """Words for joint-limit value k (S_i,k+1) of robot i being <= 0."""
    if k == 2 * n - 2:
        return (f"robot {i + 1} theta[1] (th_1) = {_fmt(theta[1])}: link 1 must stay strictly within "
                f"(-pi/2, pi/2) of the platform")
    m = 2 + k // 2
    what = "straight (th_m = 0)" if k % 2 == 0 else "folded back (|th_m| = pi)"
    return (f"robot {i + 1} theta[{m}] (th_{m}) = {_fmt(theta[m])}: link {m} is {what}, a singularity; "
            f"links 2..n need 0 < |th_m| < pi")


def _start_problems(scenario: Scenario) -> list[str]:
    """Every avoidance function of L at the initial state, in words."""
    shape = scenario.shape
    view = scenario.view()
    values, q_state, nu = _avoidance_at_start(scenario)
    radii = view.radii(FloatOps)
    centres = [model.body_centres(FloatOps, float(q[0]), float(q[1]), view.link_length,
                                  [float(t) for t in q[2:]]) for q in q_state]
    problems = []
    sides = ("left wall: x_c - r", "lower wall: y_c - r", "right wall: eta1 - (x_c + r)",
             "upper wall: eta2 - (y_c + r)")
    for i in range(shape.N):
        for m in range(shape.bodies):
            body = f"robot {i + 1} {body_name(shape, m)}"
            for s, value in enumerate(values["wall"][i][m]):
                if not value > 0:
                    problems.append(f"{body} starts outside the workspace: its protective circle "
                                    f"(radius {_fmt(radii[m])}) at {_point(centres[i][m])} crosses the "
                                    f"{sides[s]} = {_fmt(value)} (must be > 0)")
            for l, value in enumerate(values["ellipse"][i][m]):
                if not value > 0:
                    problems.append(f"{body} starts inside ellipse {l + 1} (grown by the body radius "
                                    f"{_fmt(radii[m])}): EO = {_fmt(value)} (must be > 0)")
            for k, value in enumerate(values["rod"][i][m]):
                if not value > 0:
                    problems.append(f"{body} starts on rod {k + 1}: its centre {_point(centres[i][m])} is "
                                    f"closer to the rod than its radius {_fmt(radii[m])} "
                                    f"(RO = {_fmt(value)}, must be > 0)")
    for pair, (i, j) in enumerate(robot_pairs(shape.N)):
        for m in range(shape.bodies):
            for u in range(shape.bodies):
                value = values["robot_pair"][pair][m][u]
                if not value > 0:
                    a, b = centres[i][m], centres[j][u]
                    problems.append(f"robot {i + 1} {body_name(shape, m)} overlaps robot {j + 1} "
                                    f"{body_name(shape, u)}: centres {_fmt(math.dist(a, b))} apart, "
                                    f"radii sum {_fmt(radii[m] + radii[u])} (MO = {_fmt(value)}, must be > 0)")
    w0_max = view.vmax * math.tan(view.phi_max) / view.link_length[0]
    limits = [("v", "vmax", view.vmax), ("omega[0] (w_0)", "vmax tan(phi_max) / l_0", w0_max)]
    limits += [(f"omega[{m}] (w_{m})", f"wmax[{m - 1}]", view.wmax[m - 1]) for m in range(1, shape.n + 1)]
    for i in range(shape.N):
        for r, value in enumerate(values["speed"][i]):
            if not value > 0:
                label, limit_name, limit = limits[r]
                problems.append(f"robot {i + 1} {label} = {_fmt(nu[i][r])}: its size must be below "
                                f"{limit_name} = {_fmt(limit)}")
        theta = [float(t) for t in q_state[i][2:]]
        for k, value in enumerate(values["joint"][i]):
            if not value > 0:
                problems.append(_joint_problem(i, theta, k, shape.n))
    return problems


def target_clearance_radius(scenario: Scenario) -> np.ndarray:
    """rt_i + l_n + e3: the gripper's circle fits around any point of target disk i."""
    view = scenario.view()
    return np.asarray(scenario.target_radius, float) + view.link_length[-1] + view.clearance[2]


def _target_problems(scenario: Scenario) -> list[str]:
    shape, view = scenario.shape, scenario.view()
    eta1, eta2 = view.eta
    reach = target_clearance_radius(scenario)
    problems = []
    needs = "rt + l_n + e3"
    for i in range(shape.N):
        target, R = view.target(i), float(reach[i])
        where = f"robot {i + 1} target {_point(target)}"
        if not (0 < target[0] < eta1 and 0 < target[1] < eta2):
            problems.append(f"{where} is outside the workspace [0, {_fmt(eta1)}] x [0, {_fmt(eta2)}]")
            continue
        walls = model.wall_avoidance(target[0], target[1], R, eta1, eta2)
        if min(walls) <= 0:
            problems.append(f"{where} is too close to a wall: the gripper anywhere in the target disk needs "
                            f"{needs} = {_fmt(R)} from every wall, it has {_fmt(min(walls) + R)}")
        for l in range(shape.q):
            o1, o2, A, B, psi = view.ellipse(l)
            value = model.ellipse_avoidance(target[0], target[1], R, o1, o2, A, B,
                                            *model.ellipse_frame(FloatOps, psi))
            if value <= 0:
                inside = model.ellipse_avoidance(target[0], target[1], 0.0, o1, o2, A, B,
                                                 *model.ellipse_frame(FloatOps, psi)) <= 0
                problems.append(f"{where} is {'inside' if inside else 'too close to'} ellipse {l + 1}: the "
                                f"gripper anywhere in the target disk needs clearance {needs} = {_fmt(R)}")
        for k in range(shape.z):
            a1, b1, a2, b2 = view.rod(k)
            value = model.rod_avoidance(FloatOps, target[0], target[1], R, a1, b1, a2, b2)
            if value <= 0:
                c, d, _, _ = _closest(target, (a1, b1, a2, b2))
                problems.append(f"{where} is too close to rod {k + 1}: {_fmt(math.dist(target, (c, d)))} "
                                f"from it, the gripper anywhere in the target disk needs {needs} = {_fmt(R)}")
    for i, j in robot_pairs(shape.N):
        a, b = view.target(i), view.target(j)
        need = float(reach[i] + reach[j])
        if math.dist(a, b) <= need:
            problems.append(f"robots {i + 1} and {j + 1} have targets {_fmt(math.dist(a, b))} apart: both "
                            f"grippers fit only if they are more than {_fmt(need)} apart")
    return problems


def _closest(point, rod):
    a1, b1, a2, b2 = rod
    da, db = a2 - a1, b2 - b1
    lam = min(max(((point[0] - a1) * da + (point[1] - b1) * db) / (da * da + db * db), 0.0), 1.0)
    return a1 + lam * da, b1 + lam * db, da, db


def validate(scenario: Scenario) -> list[str]:
    """Every problem that keeps ``scenario`` from running, one line each (empty: it can run).

    Value ranges first; when they hold, the physics with the model: each body
    of each robot strictly inside the domain of L at t = 0 (inside the
    workspace, outside every ellipse, rod and other robot, speeds below their
    limits, joints away from the singularities), and each target reachable
    (inside the workspace, with room for the gripper in the whole target disk:
    clearance rt_i + l_n + e3 from walls, ellipses, rods and other targets).
    """
    problems = _value_problems(scenario)
    if problems:
        return problems
    return _start_problems(scenario) + _target_problems(scenario)


# ------------------------------------------------------------ TOML writing

def _toml_value(value) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    array = np.asarray(value)
    if array.ndim == 0:
        item = array.item()
        if isinstance(item, (bool, np.bool_)):
            return "true" if item else "false"
        if isinstance(item, int):
            return str(item)
        return repr(float(item))
    if array.ndim >= 2 and array.size > 8:      # one row per line, readable and diffable
        rows = ",\n".join("    " + _toml_value(row) for row in array)
        return "[\n" + rows + ",\n]"
    return "[" + ", ".join(_toml_value(v) for v in array) + "]"


def _compress(block: np.ndarray, forms):
    """The smallest written form of one robot's weight block that expands back to it exactly."""
    for shape, _, expand in forms:
        if shape == ():
            candidate = np.asarray(block.ravel()[0]) if block.size else None
        elif len(shape) < block.ndim and block.shape[-len(shape):] == shape:
            candidate = block.reshape(-1, *shape)[0]
        elif block.shape == shape:
            candidate = block
        else:
            continue
        if candidate is not None and np.array_equal(expand(np.asarray(candidate, float)), block):
            return candidate
    return block


def _block(scenario: Scenario, name: str, i: int) -> np.ndarray:
    shape = scenario.shape
    f = parameter_layout(shape)[name]
    p = np.asarray(scenario.parameters, float)
    per_robot = f.size // shape.N
    full = _weight_block_shape(shape, name)
    return p[f.offset + i * per_robot:f.offset + (i + 1) * per_robot].reshape(full)


def scenario_to_toml(scenario: Scenario) -> str:
    """The TOML text of ``scenario``; :func:`scenario_from_toml` reads it back exactly."""
    shape, view = scenario.shape, scenario.view()
    n, rs = shape.n, shape.robot_state_size
    x0 = np.asarray(scenario.initial_state, float)
    out = ["# mmgen scenario: lengths in workspace units, angles in radians, times in time units.",
           f"# Shape N={shape.N} robots, n={n} links, q={shape.q} ellipses, z={shape.z} rods "
           "(counted from the tables below).",
           f"name = {_toml_value(scenario.name)}"]
    if scenario.description:
        # a multi-line basic string: the newline after the opening quotes is not part of it
        text = scenario.description.replace("\\", "\\\\").replace('"', '\\"')
        out.append(f'description = """\n{text}"""')
    out += ["", "[workspace]", f"size = {_toml_value(view.eta)}  # eta1 (x extent), eta2 (y extent)",
            "", "[geometry]",
            f"platform_length = {_toml_value(view.link_length[0])}  # l_0",
            f"platform_width = {_toml_value(view.platform_width)}  # b_0",
            f"links = {_toml_value(view.link_length[1:])}  # l_1..l_{n}",
            f"clearance = {_toml_value(view.clearance)}  # e1, e2 (platform), e3 (gripper)",
            "", "[limits]",
            f"vmax = {_toml_value(view.vmax)}  # |v| < vmax",
            f"phi_max = {_toml_value(view.phi_max)}  # steering limit (rad): |w_0| < vmax tan(phi_max) / l_0",
            f"wmax = {_toml_value(view.wmax)}  # |w_m| < wmax[m-1], m = 1..{n}",
            f"limit_floor = {_toml_value(view.limit_floor)}  # eps added to F_i in the speed and joint "
            "barriers; 0 = the paper's L"]
    shared, own = {}, {i: {} for i in range(shape.N)}
    for name in _WEIGHT_KEYS:
        if parameter_layout(shape)[name].size == 0:
            continue
        forms = _weight_forms(shape, name)
        blocks = [_block(scenario, name, i) for i in range(shape.N)]
        if all(np.array_equal(b, blocks[0]) for b in blocks):
            shared[name] = _compress(blocks[0], forms)
        else:
            for i, b in enumerate(blocks):
                own[i][name] = _compress(b, forms)
    notes = {"alpha": "walls", "beta": "speed limits v, w_0, w_1..w_n", "gamma": "ellipses",
             "sigma": "rods", "phi": "other robots", "xi": "joint limits", "delta": "convergence, h = 1..n+2"}
    out += ["", "[weights]  # every robot; a robot's [robot.weights] overrides"]
    out += [f"{name} = {_toml_value(value)}  # {notes[name]}" for name, value in shared.items()]
    settings = asdict(scenario.settings)
    radius = np.asarray(scenario.target_radius, float)
    common_radius = bool(np.all(radius == radius[0]))
    out += ["", "[run]"] + [f"{key} = {_toml_value(value)}" for key, value in settings.items()]
    if common_radius:
        out.append(f"target_radius = {_toml_value(radius[0])}  # every robot's arrival disk")
    for i in range(shape.N):
        state = x0[i * rs:(i + 1) * rs]
        out += ["", "[[robot]]",
                f"position = {_toml_value(state[:2])}  # end-effector",
                f"theta = {_toml_value(state[2:n + 3])}  # th_0 heading, th_1..th_{n} relative",
                f"v = {_toml_value(state[n + 3])}",
                f"omega = {_toml_value(state[n + 4:])}",
                f"target = {_toml_value(view.target(i))}"]
        if not common_radius:
            out.append(f"target_radius = {_toml_value(radius[i])}")
        if own[i]:
            out += ["", "[robot.weights]"] + [f"{name} = {_toml_value(value)}" for name, value in own[i].items()]
    for l in range(shape.q):
        o1, o2, A, B, psi = view.ellipse(l)
        out += ["", "[[ellipse]]", f"centre = {_toml_value([o1, o2])}", f"semi_axes = {_toml_value([A, B])}",
                f"rotation = {_toml_value(psi)}"]
    for k in range(shape.z):
        a1, b1, a2, b2 = view.rod(k)
        out += ["", "[[rod]]", f"start = {_toml_value([a1, b1])}", f"end = {_toml_value([a2, b2])}"]
    return "\n".join(out) + "\n"


def save_scenario(scenario: Scenario, path) -> Path:
    path = Path(path)
    path.write_text(scenario_to_toml(scenario))
    return path


# ------------------------------------------------------------ random scenarios

def random_scenario(shape: Shape, seed: int = 0) -> Scenario:
    """A feasible random scenario of ``shape``: see :func:`mmgen.runtime.paper.random_layout`."""
    from .paper import random_layout

    return random_layout(shape, seed)
