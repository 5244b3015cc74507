"""The runtime layer of mmgen: scenarios, runs, results, figures, campaigns, tuning, and the commands.

Its packages read bottom to top; each imports only mmgen's code-generation
layer and the packages before it (tests/test_layering.py checks every
import, including those inside functions):

    base       names in messages, signals, output paths, the progress bar
    scenario   the frozen Scenario and RunSettings, checks, the TOML format, builders
    solvers    the one place that gets a compiled solver (cache, thread and file lock)
    result     a run's data, its account, files, the solution interpolant
    run        one scenario run: integrator bindings, stretches, detours
    analysis   the closed loop at a state: each robot's linearisation (mmgen analyze)
    plots      figures from results (never calling the run)
    campaign   many runs, here or on a Dask cluster, into one Parquet table
    tuning     weights that bring every robot home
    commands   the ``mmgen`` entry point and one module per command
"""
