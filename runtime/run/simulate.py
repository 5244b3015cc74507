"""Running a scenario: the closed loop integrated inside the domain of L.

``simulate(scenario)`` compiles (or reuses) the scenario shape's solver and
integrates xdot = f(x, p) from the scenario's initial state with

- ``method="c"``: the generated Dormand-Prince 5(4) integrator
  (templates/integrator.c.j2), the whole run in C, called in chunks of
  step attempts so that a progress bar moves and Ctrl-C stops it between
  chunks with everything up to there kept;
- ``method="scipy"``: one of scipy.integrate.solve_ivp's methods (RK45,
  DOP853, Radau, BDF, LSODA, RK23) on the compiled right-hand side.  The
  method object is stepped the way solve_ivp steps it, so that each step can
  be checked like the C integrator checks it and, if it fails, rejected and
  retried smaller from the last accepted state.

Both paths apply the same acceptance rules (see the integrator header): a
step whose stages, end or output samples leave the domain of L (any
avoidance value <= 0, or a joint angle th_m, m >= 2, changing sign), or
along which L rises by more than round-off, is never accepted.  Both record
samples on the grid k * output_interval from the method's dense output (for
plotting), step rows (every accepted step), and the run's exact account:
extrema of every avoidance value, control, speed and |xdot| over the whole
solution and arrival times located on the dense output (see the integrator
header).

The result (:class:`SimulationResult`) holds the rows, the account
(:class:`RunAccount`), how the run ended and why, and saves itself as .npz
and CSV.
"""
from __future__ import annotations

import time

import numpy as np

from mmgen.runtime.result import LYAPUNOV_RTOL, STATUS_WORDS, SimulationResult, build_result
from mmgen.runtime.run.c_stretch import CHUNK_STEPS, CIntegrator
from mmgen.runtime.run.restarts import run_in_stretches
from mmgen.runtime.run.sampled import SampledLoop
from mmgen.runtime.run.detours import DetourPlanner
from mmgen.runtime.run.integration import SimulationError
from mmgen.runtime.run.scipy_stretch import SCIPY_METHODS, ScipyIntegrator
from mmgen.runtime.solvers import load_solver

__all__ = ["simulate", "SimulationError", "SCIPY_METHODS"]


def _check_settings(scenario):
    """Sizes and ranges of the arrays the C run reads, unless validate() accepted the scenario (a
    file, a builder, a campaign run: checked once, where it was made; its RunSettings checked
    themselves when made)."""
    from mmgen.runtime.scenario.checks import value_problems

    if getattr(scenario, "validated", False):
        return
    problems = value_problems(scenario)
    if problems:
        raise SimulationError("; ".join(problems))


# ------------------------------------------------------------ entry point

def simulate(scenario, method: str = "c", scipy_method: str = "RK45", progress=None, solver_output=None,
             *, solver=None, lyapunov_rtol: float = LYAPUNOV_RTOL, max_step: float = 0.0,
             chunk_steps: int = CHUNK_STEPS, keep_dense: bool = True,
             robot_clearance: bool = True) -> SimulationResult:
    """Integrate ``scenario`` from its initial state; see the module docstring.

    ``progress``: an object with ``.update(t)`` (e.g. mmgen.runtime.base.progress's
    bar over the end time) or a callable taking t.  ``solver_output``: folder of
    the compiled solvers (default :func:`mmgen.runtime.solvers.default_solver_dir`);
    ``solver``: the shape's loaded solver, for a caller that already has it
    (a command that loaded it to report a build failure in its own words).  ``max_step``
    bounds the step size (0: none).  ``keep_dense``: keep every step's dense
    output (C path), so that ``result.solution()`` evaluates the solution at
    any time.  ``robot_clearance``: keep each robot's clearances at every row (what
    the overview figure draws; they cost an evaluation of the avoidance values per
    row, 40 ms of a 0.1 s paper run).  Ctrl-C returns the run so far with status
    "interrupted".
    """
    from mmgen.runtime.base.signals import ctrl_c_between_steps

    if method not in ("c", "scipy"):
        raise SimulationError(f"unknown method {method!r}: expected 'c' or 'scipy'")
    if method == "scipy" and scenario.settings.detours:
        raise SimulationError(f"[run] detours = {scenario.settings.detours}: detours are taken by the C "
                              f"integrator only; use method 'c' or set detours = 0")
    sampled = scenario.implementation.sampled
    if sampled and method == "scipy":
        raise SimulationError("[implementation] control_period > 0: the sampled loop is integrated by the generated "
                              "held-interval integrator only (scipy's methods would step across the sample "
                              "instants); use method 'c'")
    if sampled and scenario.settings.detours:
        raise SimulationError(f"[run] detours = {scenario.settings.detours}: detours are planned for the continuous "
                              f"loop only; set detours = 0 for a sampled run ([implementation] control_period > 0)")
    _check_settings(scenario)
    shape = scenario.shape
    # Ctrl-C before the run raises at once; during it, between steps (the
    # integrator keeps the run so far); after the loop it waits for the account
    with ctrl_c_between_steps() as received:
        started = time.perf_counter()
        if solver is None:
            solver = load_solver(shape, solver_output)
        setup = time.perf_counter() - started
        if received is not None:
            progress = received.running(progress)
        if sampled:
            loop = SampledLoop(solver, scenario)
            started = time.perf_counter()
            run = loop.run(progress)
            label = f"c sampled (T = {scenario.implementation.control_period:g}, held-interval Dormand-Prince 5(4))"
        elif method == "c":
            integrator = CIntegrator(solver, shape)
            detours = (DetourPlanner(shape, scenario, solver, scenario.settings.detours)
                       if scenario.settings.detours else None)
            started = time.perf_counter()
            run = run_in_stretches(integrator, scenario, progress, lyapunov_rtol, chunk_steps, max_step, keep_dense,
                                   detours=detours)
            label = "c (Dormand-Prince 5(4))"
        else:
            integrator = ScipyIntegrator(solver, shape, scipy_method)
            started = time.perf_counter()
            run = integrator.run(scenario, progress, lyapunov_rtol, max_step if max_step > 0 else np.inf)
            label = f"scipy ({scipy_method})"
        wall_time = time.perf_counter() - started
        if received is not None:
            received.hold()
        run.statistics["setup_time"] = setup
        started = time.perf_counter()
        result = build_result(scenario, run, label, wall_time, solver, robot_clearance=robot_clearance)
        run.statistics["accounting_time"] = time.perf_counter() - started
    if received is not None and received.signal is not None and result.status != "interrupted":
        result = _interrupted_as_it_ended(result)
    return result


def _interrupted_as_it_ended(result: SimulationResult) -> SimulationResult:
    """The whole run, marked "interrupted": Ctrl-C came after its last step, while it was accounted.

    The caller learns of the Ctrl-C the way it learns of one during the run
    (a campaign stops, storing no row); the message and ``statistics["ended_as"]``
    keep how the run itself ended.
    """
    import dataclasses

    ended = result.status
    result.statistics["ended_as"] = ended
    return dataclasses.replace(
        result, status="interrupted",
        message=f"interrupted as the run ended (the whole run is kept; it had ended: "
                f"{STATUS_WORDS.get(ended, ended)}: {result.message})",
        account=dataclasses.replace(result.account, status="interrupted") if result.account else None)
