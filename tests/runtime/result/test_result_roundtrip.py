"""A saved run read back is the same run: every field of SimulationResult, for every way a run ends.

The comparison walks dataclasses.fields(SimulationResult) (and the scenario and its
settings inside it), so a field added later is compared too, and one that
save_npz drops or load_result rebuilds differently fails here: arrays bit for
bit with their shapes and dtype kinds, dicts key by key, NaN where NaN was.
"""
from __future__ import annotations

import dataclasses
import math
import types

import numpy as np
import pytest

import mmgen
import oracle
from mmgen.runtime.run import simulate as sim
from mmgen.runtime.result import SimulationResult, load_result
from mmgen.runtime.scenario import RunSettings, Scenario
from mmgen.sampling import random_problem

from support import wall_case


def assert_same(saved, loaded, where="result"):
    if dataclasses.is_dataclass(saved) and not isinstance(saved, type):
        assert type(loaded) is type(saved), where
        for f in dataclasses.fields(saved):
            assert_same(getattr(saved, f.name), getattr(loaded, f.name), f"{where}.{f.name}")
    elif isinstance(saved, dict):
        assert isinstance(loaded, dict), where
        assert list(loaded) == list(saved), where
        for key in saved:
            assert_same(saved[key], loaded[key], f"{where}[{key!r}]")
    elif isinstance(saved, np.ndarray) or isinstance(loaded, np.ndarray):
        a, b = np.asarray(saved), np.asarray(loaded)
        assert a.shape == b.shape, (where, a.shape, b.shape)
        assert a.dtype.kind == b.dtype.kind or {a.dtype.kind, b.dtype.kind} <= {"i", "f"}, (where, a.dtype, b.dtype)
        if a.dtype.kind in "fc":
            np.testing.assert_array_equal(a, b, err_msg=where)
        else:
            assert a.tolist() == b.tolist(), where
    elif isinstance(saved, (list, tuple)):
        assert len(loaded) == len(saved), where
        for k, (a, b) in enumerate(zip(saved, loaded)):
            assert_same(a, b, f"{where}[{k}]")
    elif isinstance(saved, float) and math.isnan(saved):
        assert isinstance(loaded, float) and math.isnan(loaded), where
    else:
        assert loaded == saved, (where, saved, loaded)
        assert type(loaded) is type(saved) or {type(loaded), type(saved)} <= {int, float}, (where, type(saved))


def small_scenario(seed=0, **settings):
    shape = mmgen.Shape(2, 2, 1, 1)
    p, (x0,) = random_problem(shape, seed=seed)
    values = dict(end_time=40.0, rtol=1e-6, atol=1e-9, output_interval=0.1, arrival_speed=0.02)
    values.update(settings)
    return Scenario(name=f"roundtrip-{seed}", description="a random feasible problem", shape=shape, parameters=p,
                    initial_state=x0, target_radius=np.full(shape.N, 0.2), settings=RunSettings(**values))


def crossing_scenario(end_time=30.0):
    """Robot 2's w_0 runs into its speed limit after arrival (tests/test_simulate.py CROSSING): step_collapse."""
    shape = mmgen.Shape(2, 3, 1, 1)
    p, (x0,) = random_problem(shape, seed=0)
    return Scenario(name="collapse", description="", shape=shape, parameters=p, initial_state=x0,
                    target_radius=np.full(2, 0.2),
                    settings=RunSettings(end_time=end_time, rtol=1e-6, atol=1e-9, output_interval=0.1,
                                         arrival_speed=0.02))


def outside_scenario():
    scenario = small_scenario()
    x0 = scenario.initial_state.copy()
    x0[5] = 10.0                                  # robot 1 v far above vmax
    return dataclasses.replace(scenario, initial_state=x0, name="outside")


class InterruptAfter:
    def __init__(self, n):
        self.n, self.count = n, 0

    def update(self, value):
        self.count += 1
        if self.count == self.n:
            raise KeyboardInterrupt


CASES = {
    "arrived": (small_scenario, {}),
    "end_time": (lambda: crossing_scenario(end_time=1.0), {}),
    "step_collapse": (crossing_scenario, {}),
    "left_domain": (outside_scenario, {}),
    "stalled": (lambda: wall_case(1e-2)[1], {}),
    "interrupted": (small_scenario, {"progress": InterruptAfter(2), "chunk_steps": 20}),
}


@pytest.mark.parametrize("method", ["c", "scipy"])
@pytest.mark.parametrize("status", list(CASES))
def test_saved_run_reads_back_field_for_field(solver_dir, tmp_path, status, method):
    make, options = CASES[status]
    if method == "scipy":
        options = {k: v for k, v in options.items() if k != "chunk_steps"}
        if "progress" in options:
            options["progress"] = InterruptAfter(2)
    result = sim.simulate(make(), method, solver_output=solver_dir, **options)
    assert result.status == status, result.message
    if status != "arrived":
        assert result.message
    loaded = load_result(result.save_npz(tmp_path / "run.npz"))
    assert_same(result, loaded)
    assert loaded.summary() == result.summary()
    # and saving what was loaded writes the same arrays again
    again = load_result(loaded.save_npz(tmp_path / "again.npz"))
    assert_same(result, again)


def test_the_comparison_sees_a_dropped_or_altered_field(solver_dir, tmp_path):
    """The walk above is not vacuous: a changed nested value, a NaN lost, a missing key each fail it."""
    result = sim.simulate(crossing_scenario(end_time=1.0), "c", solver_output=solver_dir)
    loaded = load_result(result.save_npz(tmp_path / "run.npz"))
    for change in (lambda r: r.statistics.update(accepted=-1),
                   lambda r: r.scenario.parameters.__setitem__(0, r.scenario.parameters[0] + 1e-12),
                   lambda r: r.clearance.pop(next(iter(r.clearance))),
                   lambda r: r.arrival_time.__setitem__(0, 0.0 if math.isnan(r.arrival_time[0]) else math.nan)):
        altered = load_result(result.save_npz(tmp_path / "x.npz"))
        change(altered)
        with pytest.raises(AssertionError):
            assert_same(loaded, altered)


def test_saved_states_are_judged_inside_the_domain_by_the_oracle(solver_dir, tmp_path):
    """The failed run's saved samples (collapse after arrival) all lie inside the domain of L."""
    scenario = crossing_scenario()
    loaded = load_result(sim.simulate(scenario, "c", solver_output=solver_dir).save_npz(tmp_path / "c.npz"))
    P = oracle.unpack(scenario.shape.as_tuple(), loaded.scenario.parameters)
    assert min(oracle.flat_avoidance(P, x).min() for x in loaded.states) > 0
    assert loaded.failure["family"] == "speed" and loaded.failure["robots"] == [2]


def grid_only_result(lyapunov, scale=None, rtol=None):
    """A run with only its grid samples of L (no account: a result written before runs kept one)."""
    L = np.asarray(lyapunov, float)
    empty = np.zeros((L.size, 0))
    return SimulationResult(t=np.arange(L.size, dtype=float), states=empty, controls=empty, lyapunov=L,
                                clearance={}, status="arrived", message="", arrival_time=np.zeros(0),
                                final_error=np.zeros(0), scenario=None, method="c", wall_time=0.0,
                                lyapunov_scale=None if scale is None else np.asarray(scale, float),
                                statistics={} if rtol is None else {"lyapunov_rtol": rtol})


def test_lyapunov_rise_from_the_grid_over_its_allowance():
    """rise / (rtol max(scale_k, scale_k+1)), worked by hand; a rise where the allowance is 0 is infinite."""
    result = grid_only_result([10.0, 9.0, 9.5, 8.0], scale=[4.0, 2.0, 5.0, 1.0], rtol=0.01)
    # rises -1, 0.5, -1.5 over allowances 0.04, 0.05, 0.05
    assert result.lyapunov_rise() == (pytest.approx(10.0, rel=1e-12), 1)
    assert not result.lyapunov_non_increasing()
    without_scale = grid_only_result([3.0, 3.0 + 0.25e-8, 2.0], rtol=1e-9)        # scale = |L|
    ratio = 0.25e-8 / (1e-9 * (3.0 + 0.25e-8))
    assert without_scale.lyapunov_rise() == (pytest.approx(ratio, rel=1e-6), 0) and ratio < 1   # 3 + 2.5e-9 rounds
    assert without_scale.lyapunov_non_increasing()
    zero_allowance = grid_only_result([0.0, 0.5, 0.0], scale=[0.0, 0.0, 0.0], rtol=1e-9)
    assert zero_allowance.lyapunov_rise() == (math.inf, 0)
    flat = grid_only_result([0.0, 0.0, -1.0], scale=[0.0, 0.0, 0.0], rtol=1e-9)
    assert flat.lyapunov_rise() == (0.0, 0)


def test_a_rise_of_exactly_the_allowance_is_non_increasing():
    """ratio <= 1 is the rule (the integrator's own acceptance test), on the grid and in the account."""
    exactly = grid_only_result([1.0, 1.5, 1.0], scale=[1.0, 0.5, 0.5], rtol=0.5)       # 0.5 / (0.5 * 1.0)
    assert exactly.lyapunov_rise() == (1.0, 0) and exactly.lyapunov_non_increasing()
    account = dataclasses.replace(exactly, account=types.SimpleNamespace(lyapunov_largest_rise=1.0))
    assert account.lyapunov_non_increasing()
    account.account.lyapunov_largest_rise = 1.0 + 2 ** -52
    assert not account.lyapunov_non_increasing()


def test_two_samples_are_enough_for_a_rise_of_l():
    """The grid's rise of L needs two samples: with two, a rise over the allowance is reported (one
    sample has no rise)."""
    two = grid_only_result([1.0, 2.0], scale=[1.0, 1.0], rtol=0.5)         # rise 1 over 0.5 * 1
    assert two.lyapunov_rise() == (2.0, 0) and not two.lyapunov_non_increasing()
    assert grid_only_result([1.0], scale=[1.0], rtol=0.5).lyapunov_rise() == (0.0, 0)


# ------------------------------------------------------------ the file format

def _rewrite(source, target, drop=(), **replace):
    """Copy a saved run without the keys ``drop`` and with some keys replaced (a file of another version)."""
    with np.load(source, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files if k not in drop}
    arrays.update(replace)
    with open(target, "wb") as handle:
        np.savez(handle, **arrays)
    return target


def _uniform_parameters(scenario) -> np.ndarray:
    """p in the layout of formats 1 and 2: robot 1's block of each geometry and limit field, for all."""
    from mmgen.layout import parameter_layout

    fleet = {"link_length", "platform_width", "clearance", "vmax", "phi_max", "wmax", "limit_floor"}
    p = np.asarray(scenario.parameters, float)
    return np.concatenate([p[f.slice(0)] if f.name in fleet else p[f.slice()]
                           for f in parameter_layout(scenario.shape)])


def test_a_saved_run_holds_its_format_version_and_the_keys_of_the_one_table(solver_dir, tmp_path):
    from mmgen.runtime.result import files

    result = sim.simulate(crossing_scenario(end_time=1.0), "c", solver_output=solver_dir)
    with np.load(result.save_npz(tmp_path / "run.npz")) as data:
        assert int(data["format_version"]) == files.FORMAT_VERSION == 4
        # every key but the optional ones (the implementation of a sampled run; an ideal run has none)
        assert {key.name for key in files.KEYS if not key.optional} <= set(data.files)
        assert "scenario_implementation" not in data.files
        # every other key is one of a declared group
        others = set(data.files) - {key.name for key in files.KEYS} - {"format_version"}
        assert all(any(k == g or k.startswith(g) for g in files.GROUPS) for k in others), others
        assert data["robot_clearance"].shape == (result.t.size, 2, 6)
        assert data["steps_robot_clearance"].shape == (result.steps["t"].size, 2, 6)


def test_a_file_without_a_version_reads_as_version_1(solver_dir, tmp_path):
    """Files written before the version was stored have no robot clearances: they read with None."""
    result = sim.simulate(crossing_scenario(end_time=1.0), "c", solver_output=solver_dir)
    path = result.save_npz(tmp_path / "run.npz")
    old = _rewrite(path, tmp_path / "v1.npz", drop=("format_version", "robot_clearance", "steps_robot_clearance"),
                   scenario_parameters=_uniform_parameters(result.scenario))
    loaded = load_result(old)
    assert loaded.robot_clearance is None and "robot_clearance" not in loaded.steps
    expected = dataclasses.replace(result, robot_clearance=None,
                                   steps={k: v for k, v in result.steps.items() if k != "robot_clearance"})
    assert_same(expected, loaded)
    # saved again, it is a file of today's version that still has no robot clearances, and reads the same
    again = load_result(loaded.save_npz(tmp_path / "again.npz"))
    assert_same(expected, again)
    with np.load(tmp_path / "again.npz") as data:
        assert int(data["format_version"]) == 4 and "robot_clearance" not in data.files


def test_a_file_of_a_later_version_or_without_a_key_of_its_version_is_refused(solver_dir, tmp_path):
    result = sim.simulate(crossing_scenario(end_time=1.0), "c", solver_output=solver_dir)
    path = result.save_npz(tmp_path / "run.npz")
    later = _rewrite(path, tmp_path / "v5.npz", format_version=np.int64(5))
    with pytest.raises(ValueError, match="file format 5; this mmgen reads up to 4"):
        load_result(later)
    for version, drop in ((1, ("format_version", "message")), (4, ("scenario_settings",))):
        broken = _rewrite(path, tmp_path / f"broken{version}.npz", drop=drop)
        with pytest.raises(ValueError, match=f"not a saved run of file format {version}: no {drop[-1]}"):
            load_result(broken)
