"""mmgen: symbolic code generation for Lyapunov-based control of multiple
n-link nonholonomic mobile manipulators (Singh, Sharma, Vanualailai, Prasad).

The repository folder ``codegen/`` is this package: the model, the symbolic
derivation and the C emission.  The runtime layer above it (the folder
``runtime/``) integrates, plots and holds the ``mmgen`` command.

``mmgen.solver`` and ``mmgen.generate`` are :func:`mmgen.api.solver` and
:func:`mmgen.api.generate` themselves (real signatures in ``help()``), and
every submodule is an attribute (``mmgen.layout``, ``mmgen.model``, ...);
both are imported on first use, so ``import mmgen`` (and ``mmgen --help``)
stays fast.
"""
from __future__ import annotations

import importlib

from .shape import Shape, ShapeError

__version__ = "0.1.0"

_FUNCTIONS = {"solver": "api", "generate": "api"}
_SUBMODULES = ("api", "backends", "build", "commands", "emit", "exits", "fileio", "kernels",
               "layout", "mathops", "model", "printed", "reference", "sampling",
               "shape", "templates", "verify")

__all__ = ["Shape", "ShapeError", "solver", "generate"]


def __getattr__(name: str):
    if name in _FUNCTIONS:
        value = getattr(importlib.import_module(f".{_FUNCTIONS[name]}", __name__), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__) | set(_SUBMODULES))
