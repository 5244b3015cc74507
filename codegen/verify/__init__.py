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

import tempfile
import time

import numpy as np

from ..layout import parameter_layout
from ..shape import Shape
from .common import FAMILIES
from .report import Report, Row, conclusion, format_report
from .symbolic import RegionOps, SymbolicCheck, _composite_symbolic, _symbolic_verdicts
from .terms import CompositionGaps, _Context, _numeric_rows
from .theorem2 import _ldot_rows

__all__ = ["DEFAULT_DT", "DEFAULT_SAMPLES", "DEFAULT_STEPS", "DEFAULT_TOLERANCE", "FAMILIES", "SYMBOLIC_LIMITS",
           "CompositionGaps", "RegionOps", "Report", "Row", "SymbolicCheck", "conclusion", "format_report",
           "run_check"]

DEFAULT_SAMPLES = 200
DEFAULT_STEPS = 40
DEFAULT_DT = 0.05
DEFAULT_TOLERANCE = 1e-8
# --symbolic compares full sympy expressions of L; beyond this it takes minutes.
SYMBOLIC_LIMITS = {"robots": 2, "links": 3, "ellipses": 2, "rods": 2}


def run_check(shape: Shape, samples: int = DEFAULT_SAMPLES, seed: int = 0, *,
              tolerance: float = DEFAULT_TOLERANCE, symbolic: bool = False,
              steps: int = DEFAULT_STEPS, dt: float = DEFAULT_DT,
              candidate=("casadi", "printed"), output=None, progress=None) -> Report:
    """Compare the solver ``candidate`` = (backend, controller) with the exact one.

    The default candidate is the printed controller; ``("sympy", "exact")``
    checks two derivations of L against each other (every row must match).
    """
    from .. import api, sampling

    started = time.perf_counter()
    if progress:
        progress("drawing states")
    p, states = sampling.random_problem(shape, seed=seed, states=samples)
    p = np.array(p, dtype=float)
    p[parameter_layout(shape)["limit_floor"].offset] = 0.0     # the paper's L
    states = np.array(states)
    with tempfile.TemporaryDirectory(prefix="mmgen-verify-") as scratch:
        where = output or scratch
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
