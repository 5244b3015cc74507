"""The result of a run, built from what the integrator hands back (``mmgen.runtime.run.integration.Run``).

The run calls :func:`build_result` with the solver it ran on: the outcome in
words (:mod:`.outcome`), the exact account from the integrator's extrema
(:mod:`.account`), and each robot's clearances at every sample and step row
(:func:`.terms.robot_clearances`, what the overview figure draws) are taken here.
"""
from __future__ import annotations

import numpy as np

from mmgen import model
from mmgen.layout import AVOIDANCE_FAMILIES, avoidance_layout

from mmgen.runtime.result.account import RunAccount, effort_of_steps, extrema_values
from mmgen.runtime.result.data import SimulationResult
from mmgen.runtime.result.outcome import describe_outcome, distance_to_target
from mmgen.runtime.result.terms import robot_clearances


def sample_clearances(shape, solver, p, states) -> np.ndarray:
    """(rows, N, len(AVOIDANCE_FAMILIES)): each robot's smallest avoidance value per family at each state."""
    states = np.asarray(states, float).reshape(-1, shape.state_size)
    if not states.shape[0]:
        return np.zeros((0, shape.N, len(AVOIDANCE_FAMILIES)))
    return robot_clearances(shape, solver.avoidance(states, p))


def build_result(scenario, run, method: str, wall_time: float, solver, robot_clearance: bool = True) -> SimulationResult:
    """The :class:`SimulationResult` of ``run`` (an integration path's run record) of ``scenario``;
    ``robot_clearance=False``: without each robot's clearances (None), which only the overview figure
    reads and which cost an evaluation of the avoidance values at every sample and step row."""
    shape = scenario.shape
    p = np.asarray(scenario.parameters, float)
    p_view = model.ParameterView(shape, [float(v) for v in p])
    solution = run.steps if run.steps is not None and len(run.steps["t"]) else {"t": run.t, "x": run.states}
    x_final = np.asarray(solution["x"][-1])
    t_final = float(solution["t"][-1])
    final = solver.evaluate(x_final, p)
    distance = distance_to_target(shape, p_view, x_final)
    arrival = np.where(run.arrived, run.arrival_time, np.nan)
    status, message, failure = describe_outcome(scenario, run, solver, final, distance)
    clearance = {family: run.clearance[:, k] for k, family in enumerate(AVOIDANCE_FAMILIES)
                 if avoidance_layout(shape)[family].size}
    if run.extrema_value is not None:
        value, time_, index = run.extrema_value, run.extrema_time, run.extrema_index
    else:       # no step taken (outside the domain at the start): the initial state is the whole run
        start = solver.evaluate(np.asarray(scenario.initial_state, float), p)
        value, index = extrema_values(shape, scenario.initial_state, start["xdot"], start["controls"],
                                      start["avoidance"])
        time_ = np.zeros(value.size)
    effort = run.statistics.get("effort")
    if effort is not None:          # a sampled run counts its held inputs exactly (mmgen.runtime.run.sampled)
        square, saturated = effort["square_integral"], effort["robot_saturated_time"]
    elif run.steps is not None and len(run.steps["t"]):
        square, saturated = effort_of_steps(shape, run.steps["t"], run.steps["controls"])
    else:
        square, saturated = effort_of_steps(shape, run.t, run.controls)
    account = RunAccount.from_extrema(
        shape, value, time_, index, status=status, final_time=t_final, arrival_time=arrival,
        lyapunov_start=float(run.lyapunov_start if np.isfinite(run.lyapunov_start) else run.lyapunov[0]),
        lyapunov_end=float(np.ravel(final["lyapunov"])[0]), lyapunov_largest_rise=float(run.largest_rise),
        steps_accepted=int(run.statistics.get("accepted", 0)),
        steps_rejected=(None if run.statistics.get("rejected_error", 0) is None
                        else int(run.statistics.get("rejected", 0))),
        rhs_evaluations=int(run.statistics.get("evaluations", 0)),
        located_evaluations=int(run.statistics.get("located_evaluations", 0)),
        control_square_integral=square, saturated_time=saturated)
    steps = run.steps
    if steps is not None and robot_clearance:        # a sampled run has them from its avoidance values
        steps = {**steps, "robot_clearance": steps["robot_clearance"] if "robot_clearance" in steps
                 else sample_clearances(shape, solver, p, steps["x"])}
    elif steps is not None:
        steps = {k: v for k, v in steps.items() if k != "robot_clearance"}
    return SimulationResult(t=np.asarray(run.t), states=np.asarray(run.states), controls=np.asarray(run.controls),
                            lyapunov=np.asarray(run.lyapunov), clearance=clearance, status=status,
                            message=message, arrival_time=arrival, final_error=distance, scenario=scenario,
                            method=method, wall_time=wall_time, lyapunov_scale=np.asarray(run.scale),
                            statistics=run.statistics, failure=failure, steps=steps, account=account,
                            robot_clearance=(None if not robot_clearance else run.robot_clearance
                                             if run.robot_clearance is not None
                                             else sample_clearances(shape, solver, p, run.states)))
