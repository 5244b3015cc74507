"""``mmgen verify``: the paper's printed equations against the exact derivative of L.

For one problem shape the check draws seeded random states inside the domain
of L (:func:`mmgen.sampling.random_problem`) and compares, term by term and
index by index, two generated solvers of that shape:

- the exact one (``--controller exact``): the named terms of
  :func:`mmgen.layout.terms_layout` are partial derivatives of L;
- the printed one (``--controller printed``): the same terms as Section IV.B
  prints them (:mod:`mmgen.printed`), composed into G and the controls of
  Theorem 1 exactly as printed.

Where a term differs the check says where: which obstacle family carries the
difference (the weights of the others are set to zero), whether a composed
term (G, u, Ldot) inherits it from its inputs or differs on its own, and,
for G_i(m+2), which chain-rule parts the printed formula lacks (sympy).
Theorem 2 is checked along RK4 solutions of both closed loops.  With
``--symbolic`` each f and g term is also compared with sympy (the difference
simplifies to zero, or a witness shows it does not).

The printed terms are the paper's for ``limit_floor`` = 0, which the check
uses.  The Python entry point is :func:`run_check`, here with the names the
command (:mod:`mmgen.commands.verify`) and the tests import; the work is in
modules that import each other one way only, bottom to top:

- :mod:`.report` and :mod:`.common`: the rows and the report; the obstacle
  families, the error measure, a robot's named terms;
- :mod:`.terms`: the printed terms against the exact ones, and the diagnoses;
- :mod:`.theorem2`: the Ldot rows and the RK4 closed loops;
- :mod:`.symbolic`: the sympy verdicts (``--symbolic``).
"""
from __future__ import annotations

import contextlib
import tempfile
import time

import numpy as np

from ..build import OutputError
from ..layout import avoidance_layout, parameter_layout, terms_layout
from ..shape import Shape
from .common import FAMILIES
from .report import Report, Row, conclusion, format_report
from .symbolic import RegionOps, SymbolicCheck, _composite_symbolic, _symbolic_verdicts
from .terms import CompositionGaps, _Context, _numeric_rows
from .theorem2 import _ldot_rows

__all__ = ["DEFAULT_DT", "DEFAULT_SAMPLES", "DEFAULT_STEPS", "DEFAULT_TOLERANCE", "FAMILIES", "MAX_STEPS",
           "MEMORY_BUDGET", "SYMBOLIC_LIMITS", "CompositionGaps", "RegionOps", "Report", "Row", "SymbolicCheck",
           "bytes_per_sample", "conclusion", "format_report", "max_samples", "run_check"]

DEFAULT_SAMPLES = 200
DEFAULT_STEPS = 40
DEFAULT_DT = 0.05
DEFAULT_TOLERANCE = 1e-8
# --symbolic compares full sympy expressions of L; beyond this it takes minutes.
SYMBOLIC_LIMITS = {"robots": 2, "links": 3, "ellipses": 2, "rods": 2}

# What the check may hold at once; the command refuses a --samples that would need more.
MEMORY_BUDGET = 2 * 2 ** 30
# The RK4 states are summarised as they are visited, so --steps costs time, not memory; the
# bound keeps the step counters far inside int64 (10^9 steps of one state is hours already).
MAX_STEPS = 10 ** 9


def bytes_per_sample(shape: Shape) -> int:
    """An upper estimate of the memory the check holds per sampled state.

    Every sampled state is evaluated by 12 solvers' worth of outputs (the
    exact and the candidate solver, and both again with each of the five
    obstacle families alone, for the family breakdown), each its xdot,
    gradient, controls, terms and avoidance values; twice that for the
    temporaries the comparisons make, and the Python views of each robot
    (4 KB).  Measured with tracemalloc, per state added: 2.6 KB at N=1 n=2
    q=1 z=1 (estimate 17 KB), 69 KB at N=6 n=2 q=3 z=3 (estimate 140 KB),
    at most 103 KB at the default N=4 n=3 q=7 z=7 (estimate 137 KB).  The
    diagnoses' views of the first 50 states are a fixed cost on top.
    """
    floats = (2 * shape.state_size + shape.N * (shape.n + 2) + shape.N * terms_layout(shape).size
              + avoidance_layout(shape).size)
    return 8 * 24 * floats + 4096 * shape.N


def max_samples(shape: Shape) -> int:
    """The most sampled states whose memory (:func:`bytes_per_sample`) fits in MEMORY_BUDGET."""
    return MEMORY_BUDGET // bytes_per_sample(shape)


def _solver_folder(output):
    """``output``, or a temporary folder removed afterwards; OutputError if none can be made."""
    if output is not None:
        return contextlib.nullcontext(output)
    try:
        return tempfile.TemporaryDirectory(prefix="mmgen-verify-")
    except OSError as exc:      # $TMPDIR (or /tmp) missing, read-only or full
        raise OutputError(f"cannot create a temporary folder for the solvers ({exc}): "
                          "set TMPDIR to a writable folder") from None


def run_check(shape: Shape, samples: int = DEFAULT_SAMPLES, seed: int = 0, *,
              tolerance: float = DEFAULT_TOLERANCE, symbolic: bool = False,
              steps: int = DEFAULT_STEPS, dt: float = DEFAULT_DT,
              candidate=("casadi", "printed"), output=None, progress=None) -> Report:
    """Compare the solver ``candidate`` = (backend, controller) with the exact one.

    The default candidate is the printed controller; ``("sympy", "exact")``
    checks two derivations of L against each other (every row must match).
    Raises CompilerError (no usable C compiler), OutputError (no writable
    folder for the solvers) or SamplingError (no state inside the domain).
    """
    from .. import api, sampling

    started = time.perf_counter()
    if progress:
        progress("drawing states")
    p, states = sampling.random_problem(shape, seed=seed, states=samples)
    p = np.array(p, dtype=float)
    p[parameter_layout(shape)["limit_floor"].slice()] = 0.0     # the paper's L, every robot
    states = np.array(states)
    with _solver_folder(output) as where:
        if progress:
            progress("generating solvers")
        exact = api.solver(*shape.as_tuple(), output=where)
        other = api.solver(*shape.as_tuple(), backend=candidate[0], controller=candidate[1], output=where)
        ctx = _Context(shape, p, states, exact, other, min(samples, 50))
        gaps = CompositionGaps(shape.n) if candidate[1] == "printed" else None
        if progress:
            progress("comparing terms")
        rows = _numeric_rows(ctx, tolerance, gaps)
        if progress:
            progress("Theorem 2 along both closed loops")
        rows += _ldot_rows(ctx, tolerance, steps, dt, gaps,
                           ("exact", candidate[1] if candidate[1] != "exact" else
                            f"exact ({candidate[0]})"))
    if symbolic:
        termwise = _symbolic_verdicts(rows, shape, p, states, progress)
        _composite_symbolic(rows, termwise, gaps or CompositionGaps(shape.n), shape)
    report = Report(shape, samples, seed, tolerance, rows, time.perf_counter() - started)
    report.conclusion = conclusion(report)
    return report
