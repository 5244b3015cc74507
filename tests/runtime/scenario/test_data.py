"""RunSettings and Scenario check themselves: a bad setting cannot be made, every problem is listed."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mmgen.shape import Shape
from mmgen.runtime.scenario import RunSettings, Scenario, ScenarioError
from mmgen.runtime.scenario import checks, paper as paper_builder, random as random_builder


# ------------------------------------------------------------ RunSettings checks itself

FIELDS = [f.name for f in dataclasses.fields(RunSettings)]
bad_reals = st.one_of(st.just(0.0), st.just(-1e-300), st.floats(max_value=0.0, exclude_max=False),
                      st.just(math.inf), st.just(-math.inf), st.just(math.nan), st.just(10 ** 400),
                      st.text(max_size=5), st.booleans(), st.none(), st.lists(st.floats(), max_size=2))


@settings(max_examples=150, deadline=None)
@given(name=st.sampled_from([f for f in FIELDS if f not in ("arrival_speed", "max_steps", "detours")]),
       value=bad_reals)
def test_a_bad_setting_cannot_be_made(name, value):
    with pytest.raises(ScenarioError) as info:
        RunSettings(**{name: value})
    assert len(info.value.problems) == 1
    assert info.value.problems[0].startswith(f"settings {name}: expected a number > 0, got ")


@settings(max_examples=60, deadline=None)
@given(value=st.one_of(st.integers(max_value=0), st.floats(), st.booleans(), st.text(max_size=3)))
def test_max_steps_is_a_positive_integer(value):
    if isinstance(value, int) and not isinstance(value, bool) and value >= 1:
        return
    with pytest.raises(ScenarioError, match="settings max_steps: expected an integer >= 1"):
        RunSettings(max_steps=value)


@settings(max_examples=60, deadline=None)
@given(value=st.one_of(st.integers(max_value=-1), st.integers(min_value=2 ** 63), st.floats(), st.booleans(),
                       st.text(max_size=3)))
def test_detours_is_an_integer_from_0_that_fits_64_bits(value):
    with pytest.raises(ScenarioError, match=r"settings detours: expected an integer >= 0( and < 2\*\*63)?, "):
        RunSettings(detours=value)


def test_counts_above_a_c_long_are_refused_not_wrapped():
    assert RunSettings(max_steps=2 ** 63 - 1).max_steps == 2 ** 63 - 1
    for name in ("max_steps", "detours"):
        with pytest.raises(ScenarioError, match=fr"settings {name}: expected an integer >= [01] and < 2\*\*63, "
                                                r"got an integer too large for a double"):
            RunSettings(**{name: 10 ** 30})


def test_settings_are_frozen_normalised_and_every_problem_is_listed():
    s = RunSettings(end_time=50, max_steps=np.int64(10))
    assert s.end_time == 50.0 and type(s.end_time) is float and type(s.max_steps) is int
    assert s == RunSettings(end_time=50.0, max_steps=10) and hash(s) == hash(RunSettings(end_time=50.0,
                                                                                         max_steps=10))
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.end_time = 1.0
    with pytest.raises(ScenarioError) as info:
        RunSettings(end_time=-1, rtol="x", arrival_speed=-0.5)
    assert [p.split(":")[0] for p in info.value.problems] == ["settings end_time", "settings rtol",
                                                               "settings arrival_speed"]
    with pytest.raises(ScenarioError, match="unknown setting 'end'"):
        s.replace(end=3)
    assert s.replace(rtol=1e-8).rtol == 1e-8


# ------------------------------------------------------------ Scenario.with_parameters

def test_with_parameters_sets_weight_families_and_refuses_unknown_names():
    scenario = paper_builder.paper_scenario()
    shape, layout = scenario.shape, __import__("mmgen.layout", fromlist=["x"]).parameter_layout(scenario.shape)
    block = np.arange(1, shape.bodies * shape.q + 1, dtype=float).reshape(shape.bodies, shape.q) / 100
    changed = scenario.with_parameters(gamma=block, xi=0.25)
    view = changed.view()
    assert all(view.gamma(i, m, l) == block[m, l] for i in range(shape.N) for m in range(shape.bodies)
               for l in range(shape.q))
    assert view.xi(2) == [0.25] * (2 * shape.n - 1)
    untouched = [f.name for f in layout if f.name not in ("gamma", "xi")]
    for name in untouched:
        f = layout[name]
        assert np.array_equal(changed.parameters[f.offset:f.offset + f.size],
                              scenario.parameters[f.offset:f.offset + f.size])
    assert checks.validate(changed) == []
    with pytest.raises(ScenarioError, match="unknown parameter 'gama'"):
        scenario.with_parameters(gama=1.0)
    with pytest.raises(ScenarioError, match="parameter gamma: expected a number or an array that broadcasts"):
        scenario.with_parameters(gamma=np.ones(5))
    assert isinstance(changed, Scenario) and changed.settings is scenario.settings


def test_with_parameters_names_the_extents_a_value_must_broadcast_to():
    """gamma of the paper's shape is N x (n + 1) x q = 4 x 4 x 7; vmax is one number per robot (4)."""
    scenario = paper_builder.paper_scenario()
    with pytest.raises(ScenarioError) as info:
        scenario.with_parameters(gamma=np.ones(5))
    assert info.value.problems == ["parameter gamma: expected a number or an array that broadcasts to 4 x 4 x 7, "
                                   "got shape (5,)"]
    with pytest.raises(ScenarioError) as info:
        scenario.with_parameters(vmax=[1.0, 2.0])
    assert info.value.problems == ["parameter vmax: expected a number or an array that broadcasts to 4, "
                                   "got shape (2,)"]
    # a value that is not numbers says what it is (hostile pass, session 4: 'a' was 'got shape ()')
    with pytest.raises(ScenarioError) as info:
        scenario.with_parameters(vmax="a", platform_width=[0.5, [0.6]])
    assert info.value.problems == [
        "parameter vmax: expected a number or an array of numbers that broadcasts to 4, got the string 'a'",
        "parameter platform_width: expected a number or an array of numbers that broadcasts to 4, got a list of 2"]


def test_state_slot_names_are_the_documented_robot_block():
    """The robot block x, y, th_0..th_n, v, w_0..w_n (README, generated header), written out by hand for n = 2;
    the names reach users in the exported file's comment and in NaN messages."""
    import mmgen
    from mmgen.layout import robot_state_layout, state_slot_names
    from mmgen.runtime.scenario.params_file import format_export

    shape = mmgen.Shape(2, 2, 0, 0)
    block = ["x", "y", "theta[body=0]", "theta[body=1]", "theta[body=2]", "v",
             "omega[body=0]", "omega[body=1]", "omega[body=2]"]
    assert robot_state_layout(shape).slot_names() == block
    assert state_slot_names(shape) == [f"robot{i}.{name}" for i in (1, 2) for name in block]
    for n in (1, 3, 5):
        assert len(robot_state_layout(mmgen.Shape(1, n, 0, 0)).slot_names()) == mmgen.Shape(1, n, 0, 0).robot_state_size
    text = format_export(random_builder.random_scenario(shape, 0))
    assert "# one robot per line: " + " ".join(block) + "\n" in text


# ------------------------------------------------------------ checked once, where it is made

def test_validate_marks_a_scenario_it_accepts_and_a_copy_with_other_values_is_checked_again():
    scenario = paper_builder.paper_scenario()               # the builder validated it
    assert scenario.validated
    bare = dataclasses.replace(scenario)                      # a copy: nothing says it was checked
    assert not bare.validated and bare == scenario
    assert checks.validate(bare) == [] and bare.validated
    assert not scenario.with_parameters(alpha=0.5).validated  # other values: validate again
    assert scenario.with_settings(end_time=5.0).validated     # settings check themselves
    bad = dataclasses.replace(scenario, target_radius=np.full(scenario.shape.N, -1.0))
    assert checks.validate(bad) and not bad.validated
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.parameters = np.zeros(3)                     # no field swapped after the check


def test_the_run_checks_only_a_scenario_nobody_validated(monkeypatch, solver_dir):
    from mmgen.runtime.run import simulate as run_module
    from mmgen.runtime.run.integration import SimulationError

    calls = []
    real = checks.value_problems
    monkeypatch.setattr(checks, "value_problems", lambda s: calls.append(s) or real(s))
    scenario = random_builder.random_scenario(Shape(1, 1, 0, 0), 0).with_settings(end_time=0.5)
    calls.clear()
    run_module.simulate(scenario, solver_output=solver_dir)
    assert calls == []                                          # validated where it was made
    bare = dataclasses.replace(scenario)
    run_module.simulate(bare, solver_output=solver_dir)
    assert calls == [bare]                                      # made by hand: checked by the run
    wrong = dataclasses.replace(scenario, parameters=np.zeros(3))
    with pytest.raises(SimulationError, match="parameters: expected"):
        run_module.simulate(wrong, solver_output=solver_dir)
