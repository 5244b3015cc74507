"""The accounting's screen (may_search in templates/integrator_accounting.c.j2) changes no number.

A step whose entries all stay out of reach of the dip rule (plan_dip) gets no rates, the one
evaluation per step that most of the accounting costs.  The screen only decides which steps need
them: the rule, the rates of the steps it keeps and every located point must stay what they are
when every step gets its rates (the build with MMGEN_ACCOUNTING_NO_SCREEN), bit for bit.  Planted
and caught: the screen without its margins for the rates' errors (-DSCREEN_MARGIN=0 -DSCREEN_FLOOR=0,
the constant-curvature model alone: the speed peak of (2, 2, 1, 1) seed 0 differs).  Not caught: a
late start rate taken with this step's h instead of status->last_step (a 1e-6 relative change of
the difference step that moves no decision in these runs).
"""
from __future__ import annotations

import numpy as np
import pytest
from support import SMALL, make_scenario

from mmgen.build import find_compiler
from mmgen.runtime.result.account import RunAccount
from mmgen.runtime.run import simulate as sim

CASES = [(SMALL, 0), ((3, 2, 2, 2), 1), ((2, 3, 2, 1), 5), ((1, 2, 0, 0), 3)]


@pytest.fixture(scope="module")
def unscreened_dir(tmp_path_factory):
    """A solver folder whose libraries are built with every step's rates (no screen)."""
    return tmp_path_factory.mktemp("unscreened")


def run(scenario, solver_dir, monkeypatch, screened: bool):
    with monkeypatch.context() as patch:
        if not screened:
            patch.setenv("CC", f"{find_compiler()} -DMMGEN_ACCOUNTING_NO_SCREEN")
        return sim.simulate(scenario, "c", solver_output=solver_dir)


def test_the_screen_saves_rates_and_changes_no_number(solver_dir, unscreened_dir, monkeypatch):
    saved = 0
    for shape, seed in CASES:
        scenario = make_scenario(shape, seed, end_time=12.0)
        screened = run(scenario, solver_dir, monkeypatch, screened=True)
        every = run(scenario, unscreened_dir, monkeypatch, screened=False)
        for name in RunAccount.ARRAYS:
            np.testing.assert_array_equal(getattr(screened.account, name), getattr(every.account, name),
                                          err_msg=f"{shape} seed {seed}: {name}")
        np.testing.assert_array_equal(screened.steps["t"], every.steps["t"])
        np.testing.assert_array_equal(screened.steps["x"], every.steps["x"])
        np.testing.assert_array_equal(screened.states, every.states)
        for count in ("accepted", "evaluations", "searches"):
            assert screened.statistics[count] == every.statistics[count], (shape, seed, count)
        # every kept step costs its end rate, and its start rate if the step before was screened out
        assert screened.statistics["located_evaluations"] <= every.statistics["located_evaluations"]
        saved += every.statistics["located_evaluations"] - screened.statistics["located_evaluations"]
    assert saved > 0       # measured: 75 rates over the four runs

