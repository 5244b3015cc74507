"""The ``mmgen`` commands: the only modules that parse argv, print and exit.

:mod:`.main` is the entry point and dispatches, by a lazy table of module
names, to one module per command here (simulate, scenario, export-params,
campaign, tune) and to the code-generation layer's own commands
(:mod:`mmgen.commands.generate`, :mod:`mmgen.commands.verify`).  The
libraries below (scenario, run, result, plots, campaign, tuning) never
import a command.
"""
