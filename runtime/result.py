"""The outcome of a run: samples, status, saving (.npz, CSV), summary text.

The names of things in words (which robot, which body, which avoidance
function) come from mmgen.runtime.names, shared with the scenario checks.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, is_dataclass
from pathlib import Path

import numpy as np

from mmgen import model
from mmgen.layout import AVOIDANCE_FAMILIES, avoidance_layout
from mmgen.mathops import FloatOps
from mmgen.shape import Shape

from .integration import LYAPUNOV_RTOL
from .names import body_name, describe_avoidance, state_component_name  # noqa: F401 (shared names)

STATUSES = ("arrived", "end_time", "step_collapse", "left_domain", "interrupted", "stalled")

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


# ------------------------------------------------------------ the result

@dataclass
class SimulationResult:
    """Samples of one run and how it ended.

    ``clearance`` maps each avoidance family the shape has (walls, ellipses,
    rods, other robots, speed limits, joint limits) to its smallest value at
    each sample.  ``status`` is one of :data:`STATUSES`; ``message`` says why
    in words (which robot, which constraint, when, how far from its target).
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

    # ------------------------------------------------------- derived
    @property
    def converged(self) -> bool:
        return self.status == "arrived"

    def lyapunov_rise(self) -> tuple[float, int]:
        """Largest rise of L between consecutive samples over its allowance, and where.

        The allowance is lyapunov_rtol times L's round-off scale (or times L
        when the scale was not recorded); a ratio <= 1 means non-increasing.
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
        k = int(np.argmax(ratio))
        return float(ratio[k]), k

    def lyapunov_non_increasing(self) -> bool:
        return self.lyapunov_rise()[0] <= 1.0

    def closest_approach(self) -> dict:
        """family -> {"value", "time", "text"}: the smallest value over the run and whose it is."""
        out = {}
        if not len(self.t):
            return out
        shape = self.scenario.shape
        p = [float(v) for v in np.asarray(self.scenario.parameters)]
        layout = avoidance_layout(shape)
        for family, values in self.clearance.items():
            values = np.asarray(values, dtype=float)
            k = int(np.argmin(values))
            f = layout[family]
            avoidance = model.avoidance_values(FloatOps, shape, [float(v) for v in self.states[k]], p)
            local = int(np.argmin(avoidance[f.offset:f.offset + f.size]))
            out[family] = {"value": float(values[k]), "time": float(self.t[k]),
                           "text": describe_avoidance(shape, f.offset + local)["text"]}
        return out

    def summary(self) -> str:
        """A few lines for a terminal: outcome, per robot, per family, L."""
        sc = self.scenario
        shape = sc.shape
        stats = self.statistics
        lines = [f"scenario {sc.name}: N={shape.N}, n={shape.n}, q={shape.q}, z={shape.z}; "
                 f"method {self.method}; integration {self.wall_time:.3f} s"]
        if stats:
            lines.append(f"  {stats.get('accepted', 0)} steps accepted, {stats.get('rejected', 0)} rejected "
                         f"({stats.get('rejected_error', 0)} error, {stats.get('rejected_domain', 0)} domain, "
                         f"{stats.get('rejected_lyapunov', 0)} L rising), "
                         f"{stats.get('evaluations', 0)} right-hand side evaluations")
        lines.append(f"status: {self.status}: {self.message}")
        lines.append("  robot  arrival time  final error (end-effector to target)")
        for i in range(shape.N):
            arrival = "-" if not np.isfinite(self.arrival_time[i]) else f"{self.arrival_time[i]:.3f}"
            lines.append(f"  {i + 1:>5}  {arrival:>12}  {self.final_error[i]:.4g}")
        lines.append("closest approach (smallest avoidance value over the run; > 0 is clear):")
        for family, info in self.closest_approach().items():
            lines.append(f"  {FAMILY_NAMES[family]:<13} {info['value']:>11.4g} at t = {info['time']:<8.4g} "
                         f"({info['text']})")
        ratio, k = self.lyapunov_rise()
        if len(self.t) >= 2:
            L = np.asarray(self.lyapunov)
            if ratio <= 1.0:
                detail = ("it decreased between every two samples" if ratio <= 0 else
                          f"largest rise between samples {ratio:.2g} of the round-off allowance")
                verdict = f"yes, from {L[0]:.6g} to {L[-1]:.6g} ({detail})"
            else:
                verdict = (f"NO: rose by {L[k + 1] - L[k]:.3g} between t = {self.t[k]:.4g} and "
                           f"{self.t[k + 1]:.4g} ({ratio:.3g} times the round-off allowance)")
            lines.append(f"L non-increasing: {verdict}")
        return "\n".join(lines)

    # ------------------------------------------------------- saving
    def save_npz(self, path) -> Path:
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
        with open(path, "wb") as handle:
            np.savez_compressed(handle, **arrays)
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
        np.savetxt(trajectory, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
        robots = directory / "robots.csv"
        with open(robots, "w") as handle:
            handle.write("robot,arrived,arrival_time,final_error\n")
            for i in range(shape.N):
                arrived = bool(np.isfinite(self.arrival_time[i]))
                handle.write(f"{i + 1},{int(arrived)},{self.arrival_time[i]:.17g},{self.final_error[i]:.17g}\n")
        return [trajectory, robots]


def load_result(path) -> SimulationResult:
    """A result saved by :meth:`SimulationResult.save_npz`, with its scenario."""
    from .scenario import RunSettings, Scenario

    with np.load(Path(path), allow_pickle=False) as data:
        shape = Shape(*[int(v) for v in data["scenario_shape"]])
        scenario = Scenario(name=str(data["scenario_name"]), description=str(data["scenario_description"]),
                            shape=shape, parameters=data["scenario_parameters"].copy(),
                            initial_state=data["scenario_initial_state"].copy(),
                            target_radius=data["scenario_target_radius"].copy(),
                            settings=RunSettings(**json.loads(str(data["scenario_settings"]))))
        scale = data["lyapunov_scale"].copy()
        return SimulationResult(
            t=data["t"].copy(), states=data["states"].copy(), controls=data["controls"].copy(),
            lyapunov=data["lyapunov"].copy(),
            clearance={str(f): data[f"clearance_{f}"].copy() for f in data["families"]},
            status=str(data["status"]), message=str(data["message"]),
            arrival_time=data["arrival_time"].copy(), final_error=data["final_error"].copy(),
            scenario=scenario, method=str(data["method"]), wall_time=float(data["wall_time"]),
            lyapunov_scale=None if np.all(np.isnan(scale)) else scale,
            statistics=json.loads(str(data["statistics"])), failure=json.loads(str(data["failure"])))
