"""examples/sampled_loop.c: the sampled-data loop in C, against `mmgen simulate` with the same settings.

Built from the checked-in paper solver under strict warnings, run on the exported paper scenario
with a rate, a limit, a delay and seeded noise, it must end where the runtime ends, at the same
time, in the same state to about 1e-9 (it takes the same steps: same instants, same held inputs,
same noise).  Planted bugs caught: a different noise (counter, seed or Box-Muller), a sample
instant or actuation time off by one, a clip or a braking rule that differs, a step-size control
that restarts differently.
"""
from __future__ import annotations

import numpy as np
import pytest

from mmgen.runtime.run.noise import normals
from mmgen.runtime.scenario.paper import paper_scenario
from test_embedding import EXAMPLES, SOLVER_DIR, STRICT, read_final_state, run, solver_sources

from support import run_mmgen

SETTINGS = {"control_period": 0.01, "accel_limit": 10.0, "delay": 0.02, "noise_position": 1e-3,
            "noise_angle": 1e-3, "noise_speed": 1e-3, "noise_seed": 7, "arrival_dwell": 0.2}


@pytest.fixture(scope="module")
def sampled_loop(tmp_path_factory):
    out = tmp_path_factory.mktemp("sampled") / "sampled_loop"
    run(["gcc", *STRICT, "-O2", f"-I{SOLVER_DIR}", EXAMPLES / "sampled_loop.c", *solver_sources(), "-lm",
         "-o", out])
    return out


def test_the_c_loop_reproduces_mmgen_simulate(sampled_loop, tmp_path):
    from mmgen.runtime.result import load_result
    from mmgen.runtime.scenario.toml_format import save_scenario

    scenario = paper_scenario().with_implementation(**SETTINGS).with_settings(end_time=12.0)
    save_scenario(scenario, tmp_path / "paper.toml")
    assert run_mmgen("export-params", tmp_path / "paper.toml", "-o", tmp_path / "paper.txt").returncode == 0
    simulated = run_mmgen("simulate", tmp_path / "paper.toml", "-q", "-o", tmp_path / "run.npz")
    assert simulated.returncode in (0, 1), simulated.stderr
    result = load_result(tmp_path / "run.npz")
    settings = scenario.settings
    proc = run([sampled_loop, tmp_path / "paper.txt", *(f"{k}={v!r}" for k, v in SETTINGS.items()),
                f"rtol={settings.rtol!r}", f"atol={settings.atol!r}", f"final={tmp_path / 'final.txt'}"],
               check=False)
    assert proc.returncode in (0, 3), proc.stderr
    t, x = read_final_state(tmp_path / "final.txt")
    assert t == pytest.approx(result.steps["t"][-1], abs=1e-9)
    np.testing.assert_allclose(x, result.steps["x"][-1], rtol=0, atol=1e-9)
    assert f"after {result.statistics['control_samples']} samples" in proc.stdout
    assert result.statistics["braking_samples"] >= 0


def test_the_noise_is_splitmix64_box_muller_written_out():
    """The counter-based normals against the recurrence written here with Python integers (mod 2^64)."""
    import math

    mask, golden = 2 ** 64 - 1, 0x9E3779B97F4A7C15

    def mix(z):
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        return z ^ (z >> 31)

    def uniform(key, counter):
        return ((mix((key + (counter + 1) * golden) & mask) >> 11) + 0.5) * 2.0 ** -53

    for seed, sample in ((0, 0), (7, 3), (2 ** 63 - 1, 123456)):
        key = mix((seed + golden) & mask)
        expected = [math.sqrt(-2 * math.log(uniform(key, 2 * (sample * 44 + j))))
                    * math.cos(2 * math.pi * uniform(key, 2 * (sample * 44 + j) + 1)) for j in range(44)]
        np.testing.assert_allclose(normals(seed, sample, 44), expected, rtol=1e-15, atol=1e-15)
    many = np.concatenate([normals(3, k, 44) for k in range(5000)])
    assert abs(many.mean()) < 0.01 and abs(many.std() - 1.0) < 0.01
