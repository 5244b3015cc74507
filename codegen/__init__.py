"""mmgen: symbolic code generation for Lyapunov-based control of multiple
n-link nonholonomic mobile manipulators (Singh, Sharma, Vanualailai, Prasad).

The repository folder ``codegen/`` is this package: the model, the symbolic
derivation and the C emission.  The runtime layer above it (the folder
``runtime/``) integrates, plots and holds the ``mmgen`` command.

``mmgen.solver`` and ``mmgen.generate`` are :func:`mmgen.api.solver` and
:func:`mmgen.api.generate` themselves (real signatures in ``help()``), and
every submodule is an attribute (``mmgen.layout``, ``mmgen.model``, ...);
both are imported on first use, so ``import mmgen`` (and ``mmgen --help``)
stays fast.  ``Shape`` and ``ShapeError`` too: this module imports nothing at
module level, as the ``mmgen`` command imports it before it can handle Ctrl-C
(a signal during an import here would end in a traceback).
"""
__version__ = "0.1.0"

_FUNCTIONS = {"solver": "api", "generate": "api", "Shape": "shape", "ShapeError": "shape"}
_SUBMODULES = ("api", "backends", "build", "commands", "emit", "exits", "fileio", "kernels",
               "layout", "mathops", "model", "printed", "reference", "sampling",
               "shape", "templates", "verify")

__all__ = ["Shape", "ShapeError", "solver", "generate"]


def __getattr__(name: str):
    import importlib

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
