"""Shared fixtures: compiled solvers are built once per test session."""
from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import pytest
from hypothesis import settings as hypothesis_settings


# A suite that passed passes again: the property tests draw the same examples on every run
# (derandomize, so CI cannot fail on a draw no earlier run made); HYPOTHESIS_PROFILE=explore
# draws fresh examples each run, as hypothesis does by default.
hypothesis_settings.register_profile("reproducible", derandomize=True)
hypothesis_settings.register_profile("explore", derandomize=False)
hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "reproducible"))


@pytest.fixture(autouse=True)
def signal_handling_unchanged():
    """Every test leaves SIGINT, SIGTERM and sys.unraisablehook as it found them: a test that leaked
    them would make the tests after it depend on the order (issue 24 H), so it fails itself."""
    before = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM), sys.unraisablehook)
    yield
    after = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM), sys.unraisablehook)
    assert after == before, f"the test changed the signal handling (SIGINT, SIGTERM, unraisablehook): {after}"


@pytest.fixture
def sigint_default():
    """Ctrl-C at Python's default and SIGTERM at the system's, as in a terminal (pytest started by
    `cmd &` has SIGINT ignored, and its children inherit that), and both back to what they were
    afterwards."""
    previous = (signal.signal(signal.SIGINT, signal.default_int_handler),
                signal.signal(signal.SIGTERM, signal.SIG_DFL))
    yield
    signal.signal(signal.SIGINT, previous[0])
    signal.signal(signal.SIGTERM, previous[1])


@pytest.fixture(scope="session")
def solver_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("solvers")


@pytest.fixture(scope="session")
def make_solver(solver_dir):
    """make_solver(N, n, q, z, backend="casadi", controller="exact") -> loaded Solver (cached)."""
    import mmgen

    cache = {}

    def make(robots, links, ellipses=0, rods=0, backend="casadi", controller="exact"):
        key = (robots, links, ellipses, rods, backend, controller)
        if key not in cache:
            cache[key] = mmgen.solver(robots, links, ellipses, rods, backend=backend,
                                      controller=controller, output=solver_dir)
        return cache[key]

    return make


@pytest.fixture(scope="module")
def small(solver_dir):
    """(scenario, its C run): a feasible random (2, 2, 1, 1) problem, seed 0 (support.make_scenario)."""
    from support import SMALL, make_scenario

    from mmgen.runtime.run.simulate import simulate

    scenario = make_scenario(SMALL, seed=0)
    return scenario, simulate(scenario, "c", solver_output=solver_dir)


def pytest_terminal_summary(terminalreporter, config):
    """The random order's seed, also under -q (whose header hides it): a failure that depends on the
    order is reproduced with the same -p randomly --randomly-seed=N."""
    seed = getattr(config.option, "randomly_seed", None)
    if seed is not None and getattr(config.option, "randomly_reorganize", True):
        terminalreporter.write_line(f"test order: random, reproduce with -p randomly --randomly-seed={seed}")
