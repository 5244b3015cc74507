"""Shared fixtures: compiled solvers are built once per test session."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from hypothesis import settings as hypothesis_settings

REPO = Path(__file__).resolve().parent.parent

# A suite that passed passes again: the property tests draw the same examples on every run
# (derandomize, so CI cannot fail on a draw no earlier run made); HYPOTHESIS_PROFILE=explore
# draws fresh examples each run, as hypothesis does by default.
hypothesis_settings.register_profile("reproducible", derandomize=True)
hypothesis_settings.register_profile("explore", derandomize=False)
hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "reproducible"))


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


def run_mmgen(*args, cwd=None, timeout=600):
    """Run the installed `mmgen` command as a user would (a subprocess)."""
    from processes import mmgen_command

    env = dict(os.environ)
    return subprocess.run(mmgen_command(*args), cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
