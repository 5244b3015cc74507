"""The linearisation of the closed loop at a state, robot by robot, with the limit floor at 0 and above.

Robot i's part of the generated exact Jacobian d xdot / dx (its own
2n + 5 rows and columns, the other robots held where they are; the blocks
between robots are reported as ``coupling``) is decomposed into
eigenvalues lambda = -rate + i omega.  What it tells at a target:

- ``slowest``: the decaying mode with the smallest rate, its coordinate mix
  (each coordinate's share of the unit eigenvector) and how far the state
  still is from the linear equilibrium along it: with f(x) ~ J (x - x*),
  ``to_go`` is the length of the part of x - x* = J^-1 f(x) in the mode's
  real invariant subspace (its line, or a complex pair's plane).  A slow
  mode with much to go is a robot that creeps;
- ``neutral``: every mode with Re lambda >= -tolerance (zero or growing),
  with the coordinates their span covers.  At the target under eps = 0,
  F_i = 0 removes every configuration term but the attraction, so the
  angles th_0..th_n at a fixed end-effector cost nothing: n + 1 zero
  eigenvalues, nothing restoring the arm or the speed limits.

The tolerance is relative: :data:`ZERO_TOLERANCE` times the largest entry of
the block balanced as the eigensolver balances it (LAPACK's gebal: a
diagonal similarity, same eigenvalues), the scale its round-off is relative
to.  Near an active barrier the raw entries span 16 orders of magnitude
(1/S^2 of a joint value S ~ 1e-8) and balancing brings them to 8; the
structural zeros at a target come out as exact zeros either way.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from mmgen.layout import parameter_layout
from mmgen.shape import Shape

ZERO_TOLERANCE = 1e-12
MIX_SHARE = 0.05            # coordinates below this share of a mode are not named


class AnalysisError(ValueError):
    """A state or a setting the analysis cannot use; the message is one line."""


@dataclass(frozen=True)
class Mode:
    """One eigenvalue and what it moves: ((coordinate, share), ...) by decreasing share."""

    eigenvalue: complex
    mix: tuple
    to_go: float = float("nan")

    @property
    def rate(self) -> float:
        return -float(np.real(self.eigenvalue))


@dataclass(frozen=True)
class RobotSpectrum:
    robot: int                      # 0-based
    floor: float                    # the limit floor eps the block was taken with
    eigenvalues: np.ndarray         # by decreasing real part
    distances: np.ndarray           # per eigenvalue: how far the linear equilibrium is along its mode
    slowest: Mode | None            # None when no mode decays
    neutral: tuple                  # Modes with Re >= -tolerance
    neutral_span: tuple             # ((coordinate, share), ...) of the span of the neutral modes
    tolerance: float
    coupling: float                 # largest entry of the robot's rows outside its block


@dataclass(frozen=True)
class LinearAnalysis:
    scenario: str
    shape: Shape
    where: str                      # what the state is, in words
    state: np.ndarray
    floors: tuple
    spectra: tuple                  # per floor: per robot RobotSpectrum
    target_distance: np.ndarray     # per robot, end-effector to target
    peak_speed: np.ndarray          # per robot, max |v|, |w_m|


def coordinate_names(shape: Shape, robot: int = 0) -> list[str]:
    """The names of robot ``robot``'s state coordinates: x, y, th_0..th_n, v, w_0..w_n."""
    n = shape.robot_links(robot)
    return ["x", "y"] + [f"th_{m}" for m in range(n + 1)] + ["v"] + [f"w_{m}" for m in range(n + 1)]


def on_target(scenario, x) -> np.ndarray:
    """``x`` with every end-effector moved onto its target and every speed zero (angles kept):
    the equilibrium of eps = 0 that an arriving run approaches."""
    shape = scenario.shape
    layout = parameter_layout(shape)
    targets = np.asarray(scenario.parameters, float)[layout["target"].slice()].reshape(shape.N, 2)
    y = np.array(x, float)
    for i, start in enumerate(shape.robot_state_starts):
        y[start:start + 2] = targets[i]
        y[start + shape.robot_links(i) + 3:start + shape.robot_state_sizes[i]] = 0.0
    return y


def _mix(vector, names) -> tuple:
    share = np.abs(vector) ** 2
    share = share / share.sum()
    order = np.argsort(-share, kind="stable")
    return tuple((names[k], float(share[k])) for k in order if share[k] >= MIX_SHARE)


def _span(vectors, names) -> tuple:
    """Each coordinate's share of the span of ``vectors`` (columns, complex): |P e_k|^2, summing to its
    dimension, by decreasing share."""
    if vectors.shape[1] == 0:
        return ()
    real = np.concatenate([vectors.real, vectors.imag], axis=1)
    u, s, _ = np.linalg.svd(real, full_matrices=False)
    basis = u[:, s > 1e-6 * s[0]]
    share = (basis ** 2).sum(axis=1)
    order = np.argsort(-share, kind="stable")
    return tuple((names[k], float(share[k])) for k in order if share[k] >= MIX_SHARE)


def equilibrium_distances(values, vectors, xdot) -> np.ndarray:
    """Per mode, the length of the part of x - x* = J^-1 xdot in its real invariant subspace (its line,
    or a complex pair's plane, which holds c v + conj(c v)); inf for a zero eigenvalue that xdot drives,
    NaN for all when the eigenvectors are no basis (a defective block)."""
    try:
        coordinates = np.linalg.solve(vectors, np.asarray(xdot, complex))
    except np.linalg.LinAlgError:
        return np.full(values.size, np.nan)
    distances = np.empty(values.size)
    for k, (value, c) in enumerate(zip(values, coordinates)):
        if value == 0:
            distances[k] = 0.0 if c == 0 else np.inf
            continue
        part = c / value * vectors[:, k]
        distances[k] = np.linalg.norm(2 * part.real if value.imag != 0 else part.real)
    return distances


def robot_spectrum(jacobian, xdot, shape: Shape, robot: int, floor: float) -> RobotSpectrum:
    """The spectrum of robot ``robot``'s block of ``jacobian`` (d xdot / dx at a state where the
    rhs is ``xdot``)."""
    own = shape.robot_state_slice(robot)
    block = jacobian[own, own]
    rows = np.array(jacobian[own], float)
    rows[:, own] = 0.0
    names = coordinate_names(shape, robot)
    scale = float(np.max(np.abs(scipy.linalg.matrix_balance(block, permute=False)[0]))) if block.any() else 0.0
    tolerance = ZERO_TOLERANCE * max(scale, np.finfo(float).tiny)
    values, vectors = np.linalg.eig(block)
    order = np.argsort(-values.real, kind="stable")
    values, vectors = values[order], vectors[:, order]
    neutral = values.real >= -tolerance
    distances = equilibrium_distances(values, vectors, xdot[own])
    slowest = None
    decaying = np.flatnonzero(~neutral)
    if decaying.size:
        k = int(decaying[0])
        slowest = Mode(complex(values[k]), _mix(vectors[:, k], names), float(distances[k]))
    modes = tuple(Mode(complex(values[k]), _mix(vectors[:, k], names)) for k in np.flatnonzero(neutral))
    return RobotSpectrum(robot, floor, values, distances, slowest, modes, _span(vectors[:, neutral], names),
                         tolerance, float(np.max(np.abs(rows))) if rows.size else 0.0)


def linear_analysis(scenario, x, solver, floors, where: str = "the given state") -> LinearAnalysis:
    """Every robot's spectrum at ``x`` for each limit floor of ``floors`` (the scenario's p otherwise).

    Raises :class:`AnalysisError` for a state of the wrong size, not finite, or outside the domain
    of L, and for a negative floor.
    """
    shape = scenario.shape
    x = np.asarray(x, float)
    if x.shape != (shape.state_size,):
        raise AnalysisError(f"the state has shape {x.shape}; {shape.name} needs ({shape.state_size},)")
    if not np.all(np.isfinite(x)):
        raise AnalysisError(f"the state is not finite at {np.flatnonzero(~np.isfinite(x)).size} coordinates")
    layout = parameter_layout(shape)
    p = np.array(scenario.parameters, float)
    outside = solver.outside_count(x, p)
    if outside:
        raise AnalysisError(f"the state is outside the domain of L ({outside} avoidance values <= 0): "
                            "the linearisation needs a state every barrier admits")
    spectra = []
    for floor in floors:
        # one number for every robot, or one per robot (a fleet's own floors, each robot labelled with its own)
        each = np.broadcast_to(np.asarray(floor, float), (shape.N,))
        for value in each:
            if not value >= 0.0:
                raise AnalysisError(f"limit floor {value:g}: expected a number >= 0")
        p[layout["limit_floor"].slice()] = each
        jacobian, xdot = solver.jacobian(x, p), solver.rhs(x, p)
        spectra.append(tuple(robot_spectrum(jacobian, xdot, shape, i, float(each[i])) for i in range(shape.N)))
    starts = np.asarray(shape.robot_state_starts)
    targets = p[layout["target"].slice()].reshape(shape.N, 2)
    speeds = [np.max(np.abs(x[shape.robot_speed_slice(i)])) for i in range(shape.N)]
    return LinearAnalysis(scenario.name, shape, where, x, tuple(floors), tuple(spectra),
                          np.hypot(x[starts] - targets[:, 0], x[starts + 1] - targets[:, 1]), np.array(speeds))


def _eigenvalue(value: complex) -> str:
    if value.imag == 0.0:
        return f"{value.real:.3g}"
    return f"{value.real:.3g} {'+' if value.imag > 0 else '-'} {abs(value.imag):.3g}i"


def _shares(mix) -> str:
    return ", ".join(f"{name} {share:.2f}" for name, share in mix)


def _robot_lines(spectrum: RobotSpectrum) -> list[str]:
    label = f"  eps = {spectrum.floor:<6g}"
    pad = " " * len(label)
    lines = []
    if spectrum.slowest is None:
        lines.append(f"{label} no decaying mode")
    else:
        mode = spectrum.slowest
        lines.append(f"{label} slowest decay rate {mode.rate:.3g} /s (time constant {1 / mode.rate:.3g} s, "
                     f"eigenvalue {_eigenvalue(mode.eigenvalue)}) along {_shares(mode.mix)}; "
                     f"its linear equilibrium {mode.to_go:.3g} away along it")
    if not spectrum.neutral:
        lines.append(f"{pad} zero or positive real part: none (|Re| <= {spectrum.tolerance:.1e} counts as zero)")
    else:
        growing = [m for m in spectrum.neutral if m.eigenvalue.real > spectrum.tolerance]
        lines.append(f"{pad} zero or positive real part: {len(spectrum.neutral)} "
                     f"({len(growing)} growing; |Re| <= {spectrum.tolerance:.1e} counts as zero), "
                     f"spanning {_shares(spectrum.neutral_span)}")
        for mode in growing:
            lines.append(f"{pad}   growing {_eigenvalue(mode.eigenvalue)} along {_shares(mode.mix)}")
    return lines


def analysis_text(analysis: LinearAnalysis) -> str:
    """The report ``mmgen analyze`` prints: per robot, one block per limit floor."""
    shape = analysis.shape
    lines = [f"linear analysis of {analysis.scenario} ({shape.name}) at {analysis.where}",
             "robot i's own block of d xdot / dx (the generated exact Jacobian; other robots held): "
             "rate = -Re(eigenvalue)"]
    for i in range(shape.N):
        coupling = max(s[i].coupling for s in analysis.spectra)
        lines.append(f"robot {i + 1}: end-effector {analysis.target_distance[i]:.3g} from its target, "
                     f"speeds up to {analysis.peak_speed[i]:.3g}, coupling to other robots {coupling:.3g}")
        for spectra in analysis.spectra:
            lines += _robot_lines(spectra[i])
    return "\n".join(lines)
