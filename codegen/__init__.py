"""mmgen: symbolic code generation for Lyapunov-based control of multiple
n-link nonholonomic mobile manipulators (Singh, Sharma, Vanualailai, Prasad).

The repository folder ``codegen/`` is this package: the model, the symbolic
derivation and the C emission.  ``mmgen.runtime`` integrates and plots.
"""
from .shape import Shape, ShapeError

__all__ = ["Shape", "ShapeError", "solver", "generate"]
__version__ = "0.1.0"


def solver(*args, **kwargs):
    """Generate (or reuse) a compiled solver and return it loaded; see :func:`mmgen.api.solver`."""
    from .api import solver as _solver

    return _solver(*args, **kwargs)


def generate(*args, **kwargs):
    """Generate (and compile) a solver's files; see :func:`mmgen.api.generate`."""
    from .api import generate as _generate

    return _generate(*args, **kwargs)
