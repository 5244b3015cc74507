"""One scenario run: the integrator bindings, a stretch from t0, detours, the loop that joins them.

    integration  what both integrators share: the Run record, tolerances, the EXTREMA layout
    c_stretch    the generated C integrator through ctypes, one stretch from t0
    scipy_stretch  the same stretch with scipy.integrate on the generated rhs
    detours      the detour planner: when a resting robot goes round a rod or an ellipse
    simulate     the run: the restart loop that owns the real targets, its result
"""
