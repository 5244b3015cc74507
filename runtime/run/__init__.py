"""One scenario run: the integrator bindings, a stretch from t0, detours, the loop that joins them.

    integration    what both integrators share: the Run record, the dip search, arrivals, joint crossings
    c_stretch      the generated C integrator through ctypes: one stretch from t0
    scipy_stretch  the whole run with scipy.integrate's methods on the generated rhs
    detours        the detour planner: when a resting robot goes round a rod or an ellipse (it alone
                   knows each robot's real target)
    restarts       the C run as stretches: the loop that starts the integrator again at each target change
    simulate       the entry point: one scenario, one solver, one result (built in mmgen.runtime.result)
"""
