"""A run's files: the .npz that keeps everything (written and read from one key table) and the CSV tables.

Every key of a saved run is declared once, in :data:`KEYS` (one per field of
the result and of its scenario) and :data:`GROUPS` (keys that come one per
family, step-row column or account entry); :func:`write_npz` and
:func:`read_npz` both go through them.  The file stores its
``format_version``:

- 1: the keys of mmgen 0.1 before the version was stored (a file without
  ``format_version`` is read as version 1 if it has every version-1 key);
- 2: ``format_version``, ``robot_clearance`` and ``steps_robot_clearance``
  (each robot's clearances per family at every sample and step row, what the
  overview figure draws); a version-1 file reads with ``robot_clearance`` None;
- 3: the same keys, ``scenario_parameters`` in the layout of per-robot geometry and limits
  (:data:`FLEET_FIELDS` one block per robot); an older file's single block is given to every
  robot, so a run saved before mixed fleets reads as the same uniform scenario;
- 4: the same keys, and ``scenario_links`` (n_i of every robot) when the robots have different
  numbers of links; ``scenario_shape`` then holds (robots, the largest n_i, ellipses, rods).
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path

import numpy as np

from mmgen.fileio import atomic_path
from mmgen.shape import Shape

from mmgen.runtime.scenario import RunSettings, Scenario
from mmgen.runtime.scenario.data import Implementation
from mmgen.runtime.result.account import RunAccount
from mmgen.runtime.result.detour import statistics_from_json, statistics_to_json
from mmgen.runtime.result.solution import dense_from_rows

FORMAT_VERSION = 4
LINKS_KEY = "scenario_links"
VERSION_KEY = "format_version"
# The parameter fields that format 3 holds once per robot; formats 1 and 2 held one block for all
# robots, in the same order of fields.
FLEET_FIELDS = ("link_length", "platform_width", "clearance", "vmax", "phi_max", "wmax", "limit_floor")


@dataclass(frozen=True)
class Key:
    """One key of the .npz: the field it holds (of the result, or of its scenario) and how it is stored."""

    owner: str                 # "result" or "scenario"
    field: str
    kind: str                  # a key of _CODECS
    since: int = 1             # the format version that added it
    optional: bool = False     # absent when the field is None

    @property
    def name(self) -> str:
        return self.field if self.owner == "result" else f"scenario_{self.field}"


def _shape(stored) -> Shape:
    """The Shape a file stores: exactly four integers (robots, links, ellipses, rods); int() of a float
    or a shorter array would read another shape (2.5 robots as 2, three entries with z = 0)."""
    stored = np.asarray(stored)
    if stored.shape != (4,) or stored.dtype.kind not in "iu":
        raise ValueError(f"scenario_shape is {stored.tolist()}, not a shape (four integers: robots, links, "
                         "ellipses, rods)")
    return Shape(*[int(x) for x in stored])


def _settings_json(settings) -> str:
    return json.dumps(asdict(settings) if is_dataclass(settings) else dict(vars(settings)))


# kind -> (to the file: value, result -> array; from the file: array -> value)
_CODECS = {
    "floats": (lambda v, r: np.asarray(v, float), lambda a: a.copy()),
    "text": (lambda v, r: np.str_(v), lambda a: str(a)),
    "number": (lambda v, r: np.float64(v), lambda a: float(a)),
    "json": (lambda v, r: np.str_(json.dumps(v)), lambda a: json.loads(str(a))),
    # NaN rows when the scale was not recorded
    "scale": (lambda v, r: np.asarray(v if v is not None else np.full(len(r.t), np.nan), float),
              lambda a: None if np.all(np.isnan(a)) else a.copy()),
    "statistics": (lambda v, r: np.str_(json.dumps(statistics_to_json(v))),
                   lambda a: statistics_from_json(json.loads(str(a)))),
    # a mixed fleet's n_i are in scenario_links (write_npz); its scenario_shape holds the largest
    "shape": (lambda v, r: np.array((v.N, v.max_links, v.q, v.z), dtype=np.int64), _shape),
    "settings": (lambda v, r: np.str_(_settings_json(v)), lambda a: RunSettings(**json.loads(str(a)))),
    # the [implementation] fields as JSON (accel_limit a number or a list); absent: the ideal loop
    "implementation": (lambda v, r: np.str_(json.dumps(_implementation_json(v))),
                       lambda a: Implementation(**{k: tuple(v) if isinstance(v, list) else v
                                                   for k, v in json.loads(str(a)).items()})),
}


def _implementation_json(implementation) -> dict:
    out = asdict(implementation)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in out.items()
            if not (k == "accel_limit" and v == float("inf"))}        # no limit: the default, not "Infinity"

KEYS = (
    Key("result", "t", "floats"),
    Key("result", "states", "floats"),
    Key("result", "controls", "floats"),
    Key("result", "lyapunov", "floats"),
    Key("result", "lyapunov_scale", "scale"),
    Key("result", "status", "text"),
    Key("result", "message", "text"),
    Key("result", "arrival_time", "floats"),
    Key("result", "final_error", "floats"),
    Key("result", "method", "text"),
    Key("result", "wall_time", "number"),
    Key("result", "statistics", "statistics"),
    Key("result", "failure", "json"),
    Key("result", "robot_clearance", "floats", since=2, optional=True),
    Key("scenario", "name", "text"),
    Key("scenario", "description", "text"),
    Key("scenario", "shape", "shape"),
    Key("scenario", "parameters", "floats"),
    Key("scenario", "initial_state", "floats"),
    Key("scenario", "target_radius", "floats"),
    Key("scenario", "settings", "settings"),
    # written for a sampled run only: the file of an ideal run is what it always was
    Key("scenario", "implementation", "implementation", since=2, optional=True),
)
# Keys that come one per something (prefix: what they hold; since version 1 unless said).
GROUPS = {
    "families": "the avoidance families of the clearance samples (text array), each in clearance_<family>",
    "clearance_": "clearance_<family>: the family's smallest avoidance value at each sample",
    "steps_": "steps_<column>: the step rows (t, x, controls, lyapunov, lyapunov_scale, clearance; "
              "robot_clearance since 2); the dense output as steps_dense_corrections (r3..r5: r1, r2 "
              "follow from the rows bit for bit)",
    "account_": "account_<array> and account_scalars (JSON): the RunAccount (RunAccount.ARRAYS, .SCALARS)",
}


def write_npz(result, path) -> Path:
    """Everything in one .npz (numpy reads it), written atomically."""
    path = Path(path)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    owners = {"result": result, "scenario": result.scenario}
    arrays = {VERSION_KEY: np.int64(FORMAT_VERSION)}
    for key in KEYS:
        value = getattr(owners[key.owner], key.field)
        if key.optional and (value is None or getattr(value, "ideal", False)):
            continue
        arrays[key.name] = _CODECS[key.kind][0](value, result)
    arrays["families"] = np.array(list(result.clearance), dtype=str)
    for family, values in result.clearance.items():
        arrays[f"clearance_{family}"] = np.asarray(values, float)
    for name, values in (result.steps or {}).items():
        if name == "dense":
            nx = np.shape(values)[1] // 5
            arrays["steps_dense_corrections"] = np.asarray(values, float)[:, 2 * nx:]
        else:
            arrays[f"steps_{name}"] = np.asarray(values, float)
    if result.account is not None:
        arrays.update(result.account.to_arrays())
    shape = result.scenario.shape
    if not shape.uniform:
        arrays[LINKS_KEY] = np.array(shape.link_counts, dtype=np.int64)
    with atomic_path(path) as temporary, open(temporary, "wb") as handle:
        np.savez(handle, **arrays)       # uncompressed: doubles barely compress, and zlib cost 4x the run
    return path


def file_version(data, path="the file") -> int:
    """The format version of an opened .npz (1 for a file that does not store one).

    A stored version that is not an integer >= 1 is refused: int() would read 2.5 as 2, and 0 or -1
    would pass every 'since' test as a file of no keys."""
    if VERSION_KEY not in data.files:
        return 1
    stored = data[VERSION_KEY]
    if stored.shape != () or stored.dtype.kind not in "iu" or int(stored) < 1:
        raise ValueError(f"{path}: {VERSION_KEY} is {stored!s}, not a file format (an integer >= 1)")
    return int(stored)


def read_npz(path) -> dict:
    """The fields of the :class:`SimulationResult` saved in ``path``, its scenario made again."""
    path = Path(path)
    with np.load(path, allow_pickle=False) as data:
        version = file_version(data, path)
        if version > FORMAT_VERSION:
            raise ValueError(f"{path}: saved run of file format {version}; this mmgen reads up to "
                             f"{FORMAT_VERSION}")
        missing = [key.name for key in KEYS if key.since <= version and not key.optional
                   and key.name not in data.files]
        missing += [name for name in ("families",) if name not in data.files]
        if missing:
            raise ValueError(f"{path}: not a saved run of file format {version}: no {', '.join(missing)}")
        fields = {"result": {}, "scenario": {}}
        for key in KEYS:
            present = key.name in data.files
            try:
                fields[key.owner][key.field] = _CODECS[key.kind][1](data[key.name]) if present else None
            except ValueError as exc:
                text = str(exc).splitlines()[0] if str(exc) else "cannot be read"
                raise ValueError(f"{path}: {text}" if text.startswith(key.name) else
                                 f"{path}: {key.name}: {text}") from None
        if fields["scenario"]["implementation"] is None:
            fields["scenario"]["implementation"] = Implementation()
        if LINKS_KEY in data.files:
            fields["scenario"]["shape"] = _mixed_shape(path, fields["scenario"]["shape"], data[LINKS_KEY])
        if version < 3 and isinstance(fields["scenario"]["shape"], Shape):
            fields["scenario"]["parameters"] = _fleet_parameters(path, fields["scenario"]["shape"],
                                                                 fields["scenario"]["parameters"])
        _check_sizes(path, fields, data)
        scenario = Scenario(**fields["scenario"])
        _check_values(path, scenario)
        # the step columns in the order they were saved, the dense output made again from the rows
        steps = {("dense" if name == "steps_dense_corrections" else name[len("steps_"):]): data[name].copy()
                 for name in data.files if name.startswith("steps_")}
        if "dense" in steps:
            steps["dense"] = dense_from_rows(steps["x"], steps["dense"])
        return {**fields["result"], "scenario": scenario,
                "clearance": {str(f): data[f"clearance_{f}"].copy() for f in data["families"]},
                "steps": steps or None, "account": RunAccount.from_arrays(scenario.shape, data)}


def _mixed_shape(path, shape: Shape, links) -> Shape:
    """The shape of a file that stores each robot's link count (format 4, a mixed fleet)."""
    links = np.asarray(links)
    if links.shape != (shape.N,) or links.dtype.kind not in "iu" or links.min() < 1 \
            or int(links.max()) != shape.max_links:
        raise ValueError(f"{path}: {LINKS_KEY} is {links.tolist()}, not the link counts of {shape.N} robots "
                         f"(integers >= 1, the largest {shape.max_links} as scenario_shape says)")
    return Shape(shape.N, tuple(int(n) for n in links), shape.q, shape.z)


def _fleet_parameters(path, shape: Shape, old) -> np.ndarray:
    """p of a format-1 or 2 file (one geometry and limits block for all robots) in today's layout."""
    from mmgen.layout import parameter_layout

    layout = parameter_layout(shape)
    old = np.asarray(old)
    if old.dtype.kind not in "fiu":
        raise ValueError(f"{path}: scenario_parameters holds {old.dtype} values, not real numbers")
    old = old.astype(float)
    sizes = [f.size // shape.N if f.name in FLEET_FIELDS else f.size for f in layout]
    if old.shape != (sum(sizes),):
        raise ValueError(f"{path}: scenario_parameters has shape {old.shape}, a file of format 1 or 2 of "
                         f"{shape.name} holds ({sum(sizes)},)")
    new, start = np.empty(layout.size), 0
    for f, size in zip(layout, sizes):
        block = old[start:start + size]
        new[f.slice()] = np.tile(block, shape.N) if f.name in FLEET_FIELDS else block
        start += size
    return new


def _check_sizes(path, fields: dict, data) -> None:
    """Refuse (ValueError, one line) a file whose arrays do not have its shape's sizes: a damaged or
    hand-edited file would otherwise fail deep inside the model with an IndexError, or be read wrong."""
    from mmgen.layout import parameter_layout

    shape = fields["scenario"]["shape"]
    if not isinstance(shape, Shape):
        raise ValueError(f"{path}: scenario_shape is not a shape (robots, links, ellipses, rods)")
    state = shape.state_size
    expected = {"scenario_parameters": (parameter_layout(shape).size,), "scenario_initial_state": (state,)}
    held = {"scenario_parameters": fields["scenario"]["parameters"]}
    for name, size in expected.items():
        if name in data.files and np.shape(held.get(name, data[name])) != size:
            raise ValueError(f"{path}: {name} has shape {np.shape(data[name])}, {shape.name} needs {size}")
    for name in [n for n in data.files if n.startswith("steps_")] + ["states"]:
        if name not in data.files:
            continue
        values = data[name]
        if values.dtype.kind not in "fiu":
            raise ValueError(f"{path}: {name} holds {values.dtype} values, not real numbers")
        if name in ("states", "steps_x") and (values.ndim != 2 or values.shape[1] != state):
            raise ValueError(f"{path}: {name} has shape {values.shape}, {shape.name} needs (rows, {state})")
    if "steps_x" in data.files and len(data["steps_x"]) == 0:
        raise ValueError(f"{path}: steps_x has no rows: a saved run has at least its initial state")


def _check_values(path, scenario) -> None:
    """Refuse (ValueError, one line) a scenario whose values no run could have had: a nan in p read as
    'the state is outside the domain of L', a target_radius of the wrong count was read as it came."""
    from mmgen.runtime.scenario.checks import value_problems

    problems = value_problems(scenario)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise ValueError(f"{path}: the saved scenario: {problems[0]}{more}")


def _state_columns(shape: Shape) -> list[str]:
    def names(n):
        return ["x", "y"] + [f"th{m}" for m in range(n + 1)] + ["v"] + [f"w{m}" for m in range(n + 1)]
    return [f"robot{i + 1}.{name}" for i in range(shape.N) for name in names(shape.robot_links(i))]


def _control_columns(shape: Shape) -> list[str]:
    return [f"robot{i + 1}.u{r + 1}" for i in range(shape.N) for r in range(shape.robot_control_sizes[i])]


def write_csv(result, directory) -> list[Path]:
    """trajectory.csv (one row per sample) and robots.csv (arrival, final error)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    shape = result.scenario.shape
    families = list(result.clearance)
    header = (["t"] + _state_columns(shape) + _control_columns(shape) + ["L"]
              + [f"clearance.{f}" for f in families])
    columns = [np.asarray(result.t)[:, None], np.asarray(result.states), np.asarray(result.controls),
               np.asarray(result.lyapunov)[:, None]]
    columns += [np.asarray(result.clearance[f])[:, None] for f in families]
    table = np.hstack(columns) if len(result.t) else np.zeros((0, len(header)))
    trajectory = directory / "trajectory.csv"
    with atomic_path(trajectory) as temporary:
        np.savetxt(temporary, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    robots = directory / "robots.csv"
    account = result.account
    with atomic_path(robots) as temporary, open(temporary, "w") as handle:
        handle.write("robot,arrived,arrival_time,final_error,peak_control,peak_control_time,"
                     "peak_speed,peak_speed_time\n")
        for i in range(shape.N):
            arrived = bool(np.isfinite(result.arrival_time[i]))
            control = account.peak_control(i) if account else None
            speed = account.peak_speed(i) if account else None
            peaks = (f"{control.value:.17g},{control.time:.17g},{speed.value:.17g},{speed.time:.17g}"
                     if account else "nan,nan,nan,nan")
            handle.write(f"{i + 1},{int(arrived)},{result.arrival_time[i]:.17g},{result.final_error[i]:.17g},"
                         f"{peaks}\n")
    return [trajectory, robots]
