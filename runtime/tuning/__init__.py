"""Tuning: the weights under which every robot arrives, for one scenario or a fleet of layouts.

Modules, each importing only earlier ones: :mod:`.objective` (the cost of a
run and of a fleet), :mod:`.space` (the families searched, in log space,
and the ``[tuning]`` table), :mod:`.study` (CMA-ES from ``cma`` with a
journal that makes a search resumable bit for bit), :mod:`.evaluate` (the
candidates as runs of the campaign engine), :mod:`.tune` (the problems), :mod:`.report`
and :mod:`.fleet` (a campaign's layouts as one problem, with its success rates).  None
of them prints or exits: the command is :mod:`mmgen.runtime.commands.tune`
(:mod:`~mmgen.runtime.commands.tune_fleet` for ``--campaign``).

    from mmgen.runtime.tuning import ScenarioProblem, tune, parse_space, reference_clearances
    from mmgen.runtime.tuning import read_fleet, tune_fleet
"""
from mmgen.runtime.tuning.objective import RunOutcome, fleet_cost, reference_clearances, run_cost
from mmgen.runtime.tuning.space import FAMILIES, SearchSpace, TuningError, apply_settings, parse_space
from mmgen.runtime.tuning.study import Journal, JournalError, StudySettings, Trial, search
from mmgen.runtime.tuning.tune import FleetProblem, ScenarioProblem, TuningRun, tune
from mmgen.runtime.tuning.fleet import Fleet, FleetTuning, read_fleet, tune_fleet

__all__ = ["RunOutcome", "fleet_cost", "reference_clearances", "run_cost", "FAMILIES",
           "SearchSpace", "TuningError", "apply_settings", "parse_space", "Journal", "JournalError",
           "StudySettings", "Trial", "search", "FleetProblem", "ScenarioProblem", "TuningRun", "tune",
           "Fleet", "FleetTuning", "read_fleet", "tune_fleet"]
