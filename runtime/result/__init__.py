"""The outcome of a run: samples, status, exact accounts, saving (.npz, CSV), summary text.

Two kinds of data come out of a run:

- rows for plotting: the grid samples every output_interval (``t``,
  ``states``, ...), and the step rows (``steps``: the start, every accepted
  step's end and the located extremum points: the solution as computed);
- :class:`RunAccount`: what the run reports (closest approaches, peak
  controls and speeds, arrival times, L, step counts), taken over the whole
  solution by the integrator, never from the rows.

The names of things in words (which robot, which body, which avoidance
function) come from mmgen.runtime.base.names, shared with the scenario checks.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, is_dataclass
from pathlib import Path

import numpy as np

from mmgen.fileio import atomic_path
from mmgen.layout import AVOIDANCE_FAMILIES, avoidance_layout, robot_pairs
from mmgen.shape import Shape

from mmgen.runtime.run.integration import LYAPUNOV_RTOL
from mmgen.runtime.base.names import body_name, describe_avoidance, speed_name, state_component_name  # noqa: F401 (shared names)

STATUSES = ("arrived", "end_time", "step_collapse", "left_domain", "interrupted", "stalled")
# The status in words, as the summary prints it.
STATUS_WORDS = {"arrived": "arrived", "end_time": "time limit", "step_collapse": "step size collapse",
                "left_domain": "outside the domain of L", "interrupted": "interrupted", "stalled": "stalled"}

FAMILY_NAMES = {
    "wall": "walls",
    "ellipse": "ellipses",
    "rod": "rods",
    "robot_pair": "other robots",
    "speed": "speed limits",
    "joint": "joint limits",
}


def _state_columns(shape: Shape) -> list[str]:
    n = shape.n
    names = ["x", "y"] + [f"th{m}" for m in range(n + 1)] + ["v"] + [f"w{m}" for m in range(n + 1)]
    return [f"robot{i + 1}.{name}" for i in range(shape.N) for name in names]


def _control_columns(shape: Shape) -> list[str]:
    return [f"robot{i + 1}.u{r + 1}" for i in range(shape.N) for r in range(shape.n + 2)]


def family_minima(shape: Shape, avoidance) -> np.ndarray:
    """Smallest value of each family (AVOIDANCE_FAMILIES order; +inf if empty)."""
    values = np.asarray(avoidance, dtype=float)
    out = np.full(len(AVOIDANCE_FAMILIES), np.inf)
    for k, f in enumerate(avoidance_layout(shape)):
        if f.size:
            out[k] = values[..., f.offset:f.offset + f.size].min()
    return out


# ------------------------------------------------------------ the exact account

@dataclass(frozen=True)
class Extremum:
    """One extremum of the run: its value, when, which entry of its layout and what that is."""

    value: float
    time: float
    index: int               # into the avoidance layout, or into the controls layout (peaks)
    text: str                # e.g. "robot 1 link 3 against ellipse 4", "robot 1 u_1,2"
    robots: tuple            # 0-based robots it concerns


def _control_name(shape: Shape, k: int) -> str:
    i, r = divmod(k, shape.n + 2)
    return f"robot {i + 1} u_{i + 1},{r + 1}"


def _speed_component_name(shape: Shape, k: int) -> str:
    i, r = divmod(k, shape.n + 2)
    return f"robot {i + 1} {speed_name(r).split(' ')[0]}"


def avoidance_robots(shape: Shape) -> np.ndarray:
    """(AVOIDANCE_SIZE, 2) robots each avoidance value concerns (second = first unless a robot pair)."""
    layout = avoidance_layout(shape)
    out = np.zeros((layout.size, 2), dtype=np.int64)
    for f in layout:
        if not f.size:
            continue
        rows = np.arange(f.size)
        if f.name == "robot_pair":
            pairs = np.array(robot_pairs(shape.N), dtype=np.int64).reshape(-1, 2)
            out[f.offset:f.offset + f.size] = pairs[rows // (f.size // len(pairs))]
        else:
            robot = rows // (f.size // shape.N)
            out[f.offset:f.offset + f.size] = np.stack([robot, robot], axis=1)
    return out


@dataclass(frozen=True)
class RunAccount:
    """What a run reports, taken over the whole solution (see the integrator header).

    Stable fields (a campaign reads them; :meth:`row` flattens them):

    - ``status``: one of :data:`STATUSES`; ``final_time``;
    - ``arrival_time`` (N,): located arrival time of each robot, NaN if it has not arrived;
    - ``clearance_minimum``, ``clearance_minimum_time``, ``clearance_minimum_index``
      (N, len(AVOIDANCE_FAMILIES)): robot i's smallest avoidance value of family f
      over the run (a robot pair counts for both robots; +inf, NaN, -1 for a family
      the shape lacks), when, and which avoidance value (avoidance layout) it was;
    - ``control_peak``, ``control_peak_time`` (CONTROL_SIZE,): max |u_k|;
    - ``speed_peak``, ``speed_peak_time`` (CONTROL_SIZE,): max |v_i|, |w_i0|, ..., |w_in|;
    - ``rate_peak``, ``rate_peak_time`` (N,): max |xdot_i| (Euclidean norm of robot i's block);
    - ``lyapunov_start``, ``lyapunov_end``: L(x(0)), L(x(final_time));
    - ``lyapunov_largest_rise``: the largest rise of L between two compared
      points of accepted steps over L's round-off scale (a run accepts only
      rises up to lyapunov_rtol; negative: it fell everywhere);
    - ``steps_accepted``, ``steps_rejected`` (None if the method does not
      tell), ``rhs_evaluations`` (integration), ``located_evaluations``
      (rates and extremum searches).
    """

    shape: Shape
    status: str
    final_time: float
    arrival_time: np.ndarray
    clearance_minimum: np.ndarray
    clearance_minimum_time: np.ndarray
    clearance_minimum_index: np.ndarray
    control_peak: np.ndarray
    control_peak_time: np.ndarray
    speed_peak: np.ndarray
    speed_peak_time: np.ndarray
    rate_peak: np.ndarray
    rate_peak_time: np.ndarray
    lyapunov_start: float
    lyapunov_end: float
    lyapunov_largest_rise: float
    steps_accepted: int
    steps_rejected: int | None
    rhs_evaluations: int
    located_evaluations: int

    ARRAYS = ("arrival_time", "clearance_minimum", "clearance_minimum_time", "clearance_minimum_index",
              "control_peak", "control_peak_time", "speed_peak", "speed_peak_time", "rate_peak", "rate_peak_time")
    SCALARS = ("status", "final_time", "lyapunov_start", "lyapunov_end", "lyapunov_largest_rise",
               "steps_accepted", "steps_rejected", "rhs_evaluations", "located_evaluations")

    @classmethod
    def from_extrema(cls, shape: Shape, value, time, index, **scalars) -> "RunAccount":
        """From the integrators' EXTREMA layout (maxima stored negated) and robot-family indices."""
        nf, nu = len(AVOIDANCE_FAMILIES), shape.N * (shape.n + 2)
        value, time = np.asarray(value, float), np.asarray(time, float)
        cut = np.cumsum([shape.N * nf, nu, nu])
        clear, control, speed, rate = np.split(value, cut)
        t_clear, t_control, t_speed, t_rate = np.split(time, cut)
        index = np.asarray(index, np.int64).reshape(shape.N, nf)
        t_clear = np.where(index >= 0, t_clear.reshape(shape.N, nf), np.nan)
        return cls(shape=shape, clearance_minimum=clear.reshape(shape.N, nf), clearance_minimum_time=t_clear,
                   clearance_minimum_index=index, control_peak=-control, control_peak_time=t_control,
                   speed_peak=-speed, speed_peak_time=t_speed, rate_peak=-rate, rate_peak_time=t_rate, **scalars)

    def family_minimum(self) -> dict:
        """family -> :class:`Extremum` for every family the shape has (AVOIDANCE_FAMILIES order)."""
        out = {}
        for c, family in enumerate(AVOIDANCE_FAMILIES):
            column = self.clearance_minimum[:, c]
            if self.clearance_minimum_index[:, c].max() < 0:
                continue
            i = int(np.argmin(column))
            k = int(self.clearance_minimum_index[i, c])
            what = describe_avoidance(self.shape, k)
            out[family] = Extremum(float(column[i]), float(self.clearance_minimum_time[i, c]), k, what["text"],
                                   tuple(what["robots"]))
        return out

    def robot_family_minimum(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, time, avoidance index), each (N, len(AVOIDANCE_FAMILIES)); +inf / NaN / -1 if empty."""
        return self.clearance_minimum, self.clearance_minimum_time, self.clearance_minimum_index

    def peak_control(self, robot: int) -> Extremum:
        """The largest |u_i,r| of robot i (0-based) over the run."""
        ns = self.shape.n + 2
        k = robot * ns + int(np.argmax(self.control_peak[robot * ns:(robot + 1) * ns]))
        return Extremum(float(self.control_peak[k]), float(self.control_peak_time[k]), k,
                        _control_name(self.shape, k), (robot,))

    def peak_speed(self, robot: int) -> Extremum:
        """The largest |v_i| or |w_im| of robot i (0-based) over the run."""
        ns = self.shape.n + 2
        k = robot * ns + int(np.argmax(self.speed_peak[robot * ns:(robot + 1) * ns]))
        return Extremum(float(self.speed_peak[k]), float(self.speed_peak_time[k]), k,
                        _speed_component_name(self.shape, k), (robot,))

    def row(self) -> dict:
        """Flat scalars (one table row): the stable fields above, per family and per robot."""
        out = {name: getattr(self, name) for name in self.SCALARS}
        for family, e in self.family_minimum().items():
            out[f"min_{family}"] = e.value
            out[f"min_{family}_time"] = e.time
            out[f"min_{family}_pair"] = e.text
        for i in range(self.shape.N):
            out[f"arrival_time_{i + 1}"] = float(self.arrival_time[i])
            peak = self.peak_control(i)
            out[f"peak_control_{i + 1}"] = peak.value
            out[f"peak_control_{i + 1}_time"] = peak.time
            out[f"peak_speed_{i + 1}"] = self.peak_speed(i).value
            out[f"peak_rate_{i + 1}"] = float(self.rate_peak[i])
        return out

    def to_arrays(self) -> dict:
        """npz-ready arrays (prefix ``account_``)."""
        out = {f"account_{name}": np.asarray(getattr(self, name)) for name in self.ARRAYS}
        out["account_scalars"] = np.str_(json.dumps({name: getattr(self, name) for name in self.SCALARS}))
        return out

    @classmethod
    def from_arrays(cls, shape: Shape, data) -> "RunAccount | None":
        if "account_scalars" not in data:
            return None
        return cls(shape=shape, **{name: data[f"account_{name}"].copy() for name in cls.ARRAYS},
                   **json.loads(str(data["account_scalars"])))


def taken_detours(statistics) -> list:
    """The detour records of a run's statistics that moved a target (a refused one has no waypoint)."""
    return [r for r in (statistics or {}).get("detours", []) if r.get("waypoint") is not None]


def across_changes(t, changes) -> np.ndarray:
    """Per pair of consecutive rows at times t: does it span a target change (so that the two L
    values are of different targets)?  The rows of one change time hold the state twice."""
    t = np.asarray(t, float)
    out = np.zeros(max(t.size - 1, 0), dtype=bool)
    for s in np.asarray(changes, float):
        out |= ((t[:-1] < s) & (s <= t[1:])) | ((t[:-1] == s) & (t[1:] == s))
    return out


def _dense_from_rows(x, corrections) -> np.ndarray:
    """The step rows' dense coefficients from their states (r1, r2) and the saved r3..r5."""
    corrections = np.asarray(corrections, float)
    ends = np.flatnonzero(np.isfinite(corrections[:, 0]))
    starts = np.concatenate([[0], ends[:-1]])
    dense = np.full((len(x), 5 * x.shape[1]), np.nan)
    nx = x.shape[1]
    dense[ends, :nx] = x[starts]
    dense[ends, nx:2 * nx] = x[ends] - x[starts]
    dense[ends, 2 * nx:] = corrections[ends]
    return dense


class Solution:
    """The run's solution at any time: the dense output of every accepted step.

    Built from the step rows' ``dense`` coefficients (the C integrator
    records them): ``solution(t)`` evaluates the same 4th-order interpolant
    the integrator used, at one time or an array of times inside the run.
    """

    def __init__(self, steps: dict):
        dense = np.asarray(steps["dense"], float)
        t = np.asarray(steps["t"], float)
        ends = np.flatnonzero(np.isfinite(dense[:, 0]))
        if not ends.size:
            raise ValueError("the run kept no dense output")
        nx = dense.shape[1] // 5
        self.end = t[ends]
        self.start = np.concatenate([[t[0]], self.end[:-1]])
        self.coefficients = dense[ends].reshape(-1, 5, nx)

    def __call__(self, t):
        t = np.asarray(t, float)
        k = np.clip(np.searchsorted(self.end, t, side="left"), 0, len(self.end) - 1)
        s = ((t - self.start[k]) / (self.end[k] - self.start[k]))[..., None]
        r = self.coefficients[k]
        r1, r2, r3, r4, r5 = (r[..., j, :] for j in range(5))
        return r1 + s * (r2 + (1 - s) * (r3 + s * (r4 + (1 - s) * r5)))


# ------------------------------------------------------------ the result

@dataclass
class SimulationResult:
    """Rows of one run, its exact account, and how it ended.

    ``t``, ``states``, ``controls``, ``lyapunov``, ``clearance`` are the grid
    samples (every output_interval, for plotting and export); ``clearance``
    maps each avoidance family the shape has to its smallest value at each
    sample.  ``steps`` holds the step rows (t, x, controls, lyapunov,
    lyapunov_scale, clearance as arrays; see the module docstring).
    ``account`` (:class:`RunAccount`) is what the run reports.  ``status``
    is one of :data:`STATUSES`; ``message`` says why in words (which robot,
    which constraint, when, how far from its target).
    """

    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    lyapunov: np.ndarray
    clearance: dict
    status: str
    message: str
    arrival_time: np.ndarray
    final_error: np.ndarray
    scenario: object
    method: str
    wall_time: float
    lyapunov_scale: np.ndarray | None = None
    statistics: dict = field(default_factory=dict)
    failure: dict | None = None
    steps: dict | None = None
    account: RunAccount | None = None

    # ------------------------------------------------------- derived
    @property
    def converged(self) -> bool:
        return self.status == "arrived"

    def lyapunov_rise(self) -> tuple[float, int]:
        """Largest rise of L between consecutive grid samples over its allowance, and where.

        The allowance is lyapunov_rtol times L's round-off scale (or times L
        when the scale was not recorded); a ratio <= 1 means non-increasing.
        The whole-run figure is ``account.lyapunov_largest_rise``.
        """
        L = np.asarray(self.lyapunov, dtype=float)
        if L.size < 2:
            return 0.0, 0
        rtol = float(self.statistics.get("lyapunov_rtol", LYAPUNOV_RTOL))
        scale = np.asarray(self.lyapunov_scale if self.lyapunov_scale is not None else np.abs(L), float)
        allowance = rtol * np.maximum(scale[:-1], scale[1:])
        rise = np.diff(L)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(allowance > 0, rise / allowance, np.where(rise > 0, np.inf, 0.0))
        ratio[across_changes(np.asarray(self.t, float), self.target_changes())] = -np.inf
        k = int(np.argmax(ratio))
        return float(ratio[k]), k

    def target_changes(self) -> np.ndarray:
        """Times at which a detour moved a robot's target to a waypoint or back (L changes there)."""
        times = []
        for record in taken_detours(self.statistics):
            times.append(record["time"])
            if record.get("ended") is not None:
                times.append(record["ended"])
        return np.array(sorted(set(times)), float)

    def solution(self) -> Solution | None:
        """The solution at any time (:class:`Solution`), if the run kept its dense output."""
        if not self.steps or "dense" not in self.steps or not np.isfinite(self.steps["dense"][:, 0]).any():
            return None
        return Solution(self.steps)

    def lyapunov_non_increasing(self) -> bool:
        if self.account is not None:
            return self.account.lyapunov_largest_rise <= 1.0
        return self.lyapunov_rise()[0] <= 1.0

    def closest_approach(self) -> dict:
        """family -> {"value", "time", "text"}: the smallest value over the whole run and whose it is."""
        if self.account is None:
            return {}
        return {family: {"value": e.value, "time": e.time, "text": e.text}
                for family, e in self.account.family_minimum().items()}

    def summary(self) -> str:
        """A few lines for a terminal: outcome, per robot, per family, L; every number from the account."""
        sc = self.scenario
        shape = sc.shape
        stats = self.statistics
        account = self.account
        lines = [f"scenario {sc.name}: N={shape.N}, n={shape.n}, q={shape.q}, z={shape.z}; "
                 f"method {self.method}; integration {self.wall_time:.3f} s"]
        if stats:
            rejected = stats.get("rejected_error")
            error = "error rejections not counted by this method" if rejected is None else f"{rejected} error"
            lines.append(f"  {stats.get('accepted', 0)} steps accepted, {stats.get('rejected', 0)} rejected "
                         f"({error}, {stats.get('rejected_domain', 0)} domain, "
                         f"{stats.get('rejected_lyapunov', 0)} L rising), "
                         f"{stats.get('evaluations', 0)} right-hand side evaluations, "
                         f"{stats.get('located_evaluations', 0)} more to locate extrema")
        lines.append(f"status: {STATUS_WORDS.get(self.status, self.status)}: {self.message}")
        if account is None:
            return "\n".join(lines)
        lines.append("  robot  arrival time  final error  peak control (when)         peak speed (when)")
        for i in range(shape.N):
            arrival = "-" if not np.isfinite(account.arrival_time[i]) else f"{account.arrival_time[i]:.6f}"
            control, speed = account.peak_control(i), account.peak_speed(i)
            lines.append(f"  {i + 1:>5}  {arrival:>12}  {self.final_error[i]:>11.4g}  "
                         f"{control.value:>8.4g} |u_{i + 1},{control.index % (shape.n + 2) + 1}| "
                         f"(t = {control.time:<8.5g}) {speed.value:>8.4g} "
                         f"{speed.text.split(' ', 2)[2]} (t = {speed.time:.5g})")
        lines.append("closest approach over the whole run (smallest avoidance value; > 0 is clear; "
                     "to 4 digits):")
        for family, e in account.family_minimum().items():
            if e.value <= 0:
                lines.append(f"  WARNING: {e.text} reached {e.value:.3g} at t = {e.time:.6g}: the solution's "
                             f"dense output left the domain of L between the points the integrator checked")
            lines.append(f"  {FAMILY_NAMES[family]:<13} {e.value:>10.4g} at t = {e.time:<8.5g} ({e.text})")
        ratio = account.lyapunov_largest_rise / float(stats.get("lyapunov_rtol", LYAPUNOV_RTOL) or 1.0)
        if ratio <= 1.0:
            detail = ("it fell between every two compared points of every step" if ratio <= 0 else
                      f"largest rise {ratio:.2g} of the round-off allowance")
            verdict = f"yes, from {account.lyapunov_start:.6g} to {account.lyapunov_end:.6g} ({detail})"
        else:
            verdict = f"NO: it rose by {ratio:.3g} times the round-off allowance"
        stretches = int(stats.get("stretches", 1) or 1)
        if stretches > 1:       # the targets, and with them L, changed between stretches (detours)
            lines.append(f"L non-increasing along each of the {stretches} stretches between target changes "
                         f"(detours; L jumps where a target changes): {verdict}")
        else:
            lines.append(f"L non-increasing: {verdict}")
        return "\n".join(lines)

    # ------------------------------------------------------- saving
    def save_npz(self, path) -> Path:
        """Everything in one .npz (numpy reads it), written atomically."""
        path = Path(path)
        if path.parent and not path.parent.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
        sc = self.scenario
        settings = sc.settings
        arrays = {
            "t": np.asarray(self.t, float),
            "states": np.asarray(self.states, float),
            "controls": np.asarray(self.controls, float),
            "lyapunov": np.asarray(self.lyapunov, float),
            "lyapunov_scale": np.asarray(self.lyapunov_scale if self.lyapunov_scale is not None
                                         else np.full(len(self.t), np.nan), float),
            "status": np.str_(self.status),
            "message": np.str_(self.message),
            "arrival_time": np.asarray(self.arrival_time, float),
            "final_error": np.asarray(self.final_error, float),
            "method": np.str_(self.method),
            "wall_time": np.float64(self.wall_time),
            "statistics": np.str_(json.dumps(self.statistics)),
            "failure": np.str_(json.dumps(self.failure)),
            "families": np.array(list(self.clearance), dtype=str),
            "scenario_name": np.str_(sc.name),
            "scenario_description": np.str_(sc.description),
            "scenario_shape": np.array(sc.shape.as_tuple(), dtype=np.int64),
            "scenario_parameters": np.asarray(sc.parameters, float),
            "scenario_initial_state": np.asarray(sc.initial_state, float),
            "scenario_target_radius": np.asarray(sc.target_radius, float),
            "scenario_settings": np.str_(json.dumps(asdict(settings) if is_dataclass(settings)
                                                    else dict(vars(settings)))),
        }
        for family, values in self.clearance.items():
            arrays[f"clearance_{family}"] = np.asarray(values, float)
        for name, values in (self.steps or {}).items():
            if name == "dense":
                # r1, r2 are the step's start state and its difference to the end: the rows give
                # them bit for bit, so only r3..r5 are saved
                nx = np.shape(values)[1] // 5
                arrays["steps_dense_corrections"] = np.asarray(values, float)[:, 2 * nx:]
            else:
                arrays[f"steps_{name}"] = np.asarray(values, float)
        if self.account is not None:
            arrays.update(self.account.to_arrays())
        with atomic_path(path) as temporary, open(temporary, "wb") as handle:
            np.savez(handle, **arrays)       # uncompressed: doubles barely compress, and zlib cost 4x the run
        return path

    def save_csv(self, directory) -> list[Path]:
        """trajectory.csv (one row per sample) and robots.csv (arrival, final error)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        shape = self.scenario.shape
        families = list(self.clearance)
        header = (["t"] + _state_columns(shape) + _control_columns(shape) + ["L"]
                  + [f"clearance.{f}" for f in families])
        columns = [np.asarray(self.t)[:, None], np.asarray(self.states), np.asarray(self.controls),
                   np.asarray(self.lyapunov)[:, None]]
        columns += [np.asarray(self.clearance[f])[:, None] for f in families]
        table = np.hstack(columns) if len(self.t) else np.zeros((0, len(header)))
        trajectory = directory / "trajectory.csv"
        with atomic_path(trajectory) as temporary:
            np.savetxt(temporary, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
        robots = directory / "robots.csv"
        account = self.account
        with atomic_path(robots) as temporary, open(temporary, "w") as handle:
            handle.write("robot,arrived,arrival_time,final_error,peak_control,peak_control_time,"
                         "peak_speed,peak_speed_time\n")
            for i in range(shape.N):
                arrived = bool(np.isfinite(self.arrival_time[i]))
                control = account.peak_control(i) if account else None
                speed = account.peak_speed(i) if account else None
                peaks = (f"{control.value:.17g},{control.time:.17g},{speed.value:.17g},{speed.time:.17g}"
                         if account else "nan,nan,nan,nan")
                handle.write(f"{i + 1},{int(arrived)},{self.arrival_time[i]:.17g},{self.final_error[i]:.17g},"
                             f"{peaks}\n")
        return [trajectory, robots]


def load_result(path) -> SimulationResult:
    """A result saved by :meth:`SimulationResult.save_npz`, with its scenario."""
    from mmgen.runtime.scenario import RunSettings, Scenario

    with np.load(Path(path), allow_pickle=False) as data:
        shape = Shape(*[int(v) for v in data["scenario_shape"]])
        scenario = Scenario(name=str(data["scenario_name"]), description=str(data["scenario_description"]),
                            shape=shape, parameters=data["scenario_parameters"].copy(),
                            initial_state=data["scenario_initial_state"].copy(),
                            target_radius=data["scenario_target_radius"].copy(),
                            settings=RunSettings(**json.loads(str(data["scenario_settings"]))))
        scale = data["lyapunov_scale"].copy()
        steps = {name[len("steps_"):]: data[name].copy() for name in data.files
                 if name.startswith("steps_") and name != "steps_dense_corrections"}
        if "steps_dense_corrections" in data.files:
            steps["dense"] = _dense_from_rows(steps["x"], data["steps_dense_corrections"])
        return SimulationResult(
            t=data["t"].copy(), states=data["states"].copy(), controls=data["controls"].copy(),
            lyapunov=data["lyapunov"].copy(),
            clearance={str(f): data[f"clearance_{f}"].copy() for f in data["families"]},
            status=str(data["status"]), message=str(data["message"]),
            arrival_time=data["arrival_time"].copy(), final_error=data["final_error"].copy(),
            scenario=scenario, method=str(data["method"]), wall_time=float(data["wall_time"]),
            lyapunov_scale=None if np.all(np.isnan(scale)) else scale,
            statistics=json.loads(str(data["statistics"])), failure=json.loads(str(data["failure"])),
            steps=steps or None, account=RunAccount.from_arrays(shape, data))
