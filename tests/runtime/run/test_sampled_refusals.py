"""A sampled run that cannot reach its end time is refused before any work, wherever its settings are made.

Found by a hostile pass: control_period = 1e-12 ran a million steps (15-25 s, a 368 MB file) and
ended as a "step size collapse"; delay = 1e300 ran with no input ever acting and was reported as a
stall against a wall 1.5 away.
"""
from __future__ import annotations

import pytest

from mmgen.shape import Shape
from mmgen.runtime.scenario import ScenarioError
from mmgen.runtime.scenario.checks import validate
from mmgen.runtime.scenario.random import random_scenario

from tests.support import run_mmgen

TOO_MANY = "asks for 5e+12 samples, more than [run] max_steps = 1000000"
NO_INPUT = "delay: 1e+300 is not less than end_time 5: no measured input would act"


@pytest.fixture(scope="module")
def scenario():
    return random_scenario(Shape(1, 1, 0, 0), 1).with_settings(end_time=5.0, detours=0)


def test_a_period_that_needs_more_samples_than_max_steps_is_refused(scenario):
    with pytest.raises(ScenarioError) as caught:
        scenario.with_implementation(control_period=1e-12)
    assert any(TOO_MANY in line and "control_period must be at least 5e-06" in line for line in caught.value.problems)
    sampled = scenario.with_implementation(control_period=1e-5)          # 5e5 samples: fits
    with pytest.raises(ScenarioError, match="more than \\[run\\] max_steps = 100000 "):
        sampled.with_settings(max_steps=100_000)                         # the other side changes
    assert validate(sampled) == []


def test_a_delay_not_shorter_than_the_run_is_refused(scenario):
    with pytest.raises(ScenarioError) as caught:
        scenario.with_implementation(control_period=0.01, delay=1e300)
    assert any(NO_INPUT in line for line in caught.value.problems)
    late = scenario.with_implementation(control_period=0.01, delay=4.0)
    with pytest.raises(ScenarioError, match="delay: 4 is not less than end_time 3"):
        late.with_settings(end_time=3.0)


def test_the_command_refuses_in_one_line(tmp_path, scenario):
    from mmgen.runtime.scenario.toml_format import scenario_to_toml

    (tmp_path / "s.toml").write_text(scenario_to_toml(scenario))
    proc = run_mmgen("simulate", "s.toml", "--control-period", "1e-12", "-o", "r.npz", cwd=tmp_path)
    assert proc.returncode == 2 and not (tmp_path / "r.npz").exists()
    assert proc.stderr.count("\n") == 1 and TOO_MANY in proc.stderr, proc.stderr
