"""Scenarios: one runnable problem (p, the initial state, targets, run settings) and its files.

The modules read bottom to top, each importing only the ones before it
(tests/test_layering.py reads the imports):

    data         the frozen Scenario and RunSettings, checked as they are made
    checks       every problem that keeps a scenario from running (validate)
    toml_format  the TOML format: reading with all problems at once, writing
    defaults     the limit floor and detours new scenarios get (chosen by measurement)
    paper        the paper's scenario (Section V, a documented reconstruction)
    random       random feasible scenarios of any shape
    params_file  the plain-text parameter file that C programs read

The names most callers need are imported here.
"""
from mmgen.runtime.scenario.data import (INTEGER_END, INTEGER_SETTINGS, SETTING_RULES, RunSettings, Scenario,
                                         ScenarioError, setting_problem)
from mmgen.runtime.scenario.checks import target_clearance_radius, validate
from mmgen.runtime.scenario.toml_format import (load_scenario, parse_scenario, save_scenario, scenario_from_toml,
                                                scenario_to_toml)
from mmgen.runtime.scenario.defaults import NEW_SCENARIO_DEFAULTS, PAPER_L, ScenarioDefaults
from mmgen.runtime.scenario.paper import paper_scenario
from mmgen.runtime.scenario.random import random_scenario

__all__ = ["Scenario", "RunSettings", "ScenarioError", "SETTING_RULES", "INTEGER_SETTINGS", "INTEGER_END",
           "setting_problem", "validate", "target_clearance_radius", "parse_scenario", "load_scenario",
           "scenario_from_toml", "scenario_to_toml", "save_scenario", "paper_scenario", "random_scenario",
           "NEW_SCENARIO_DEFAULTS", "PAPER_L", "ScenarioDefaults"]
