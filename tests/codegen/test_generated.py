"""generated/ holds the paper's solver exactly as the generator writes it now.

The checked-in files make every generator change a reviewable diff of
generated code; these tests keep them honest by regenerating (as a user
would, with the mmgen command in a fresh folder) and comparing bytes, and
show that the output does not depend on the process (hash seed).
"""
from __future__ import annotations

import difflib
import fnmatch
from pathlib import Path

import pytest

from support import REPO, run_mmgen

SOLVER = "mm_N4_n3_q7_z7"
CHECKED_IN = REPO / "generated" / SOLVER
COMMAND = ("--links", "3", "--robots", "4", "--no-compile")
REFRESH = f"mmgen {' '.join(COMMAND)}"
# What a build adds beside the sources (gitignored, never checked in).
BUILD_ARTIFACTS = ("*.so", "*.dylib", "*.dll", ".lib*.hash", ".*.lock", "__pycache__", "build")


def solver_files(directory: Path) -> dict:
    """name -> bytes of every generated (non-build) file in ``directory``."""
    return {path.name: path.read_bytes() for path in sorted(directory.iterdir())
            if not any(fnmatch.fnmatch(path.name, pattern) for pattern in BUILD_ARTIFACTS)}


def regenerate(folder: Path, hash_seed: int, monkeypatch) -> dict:
    """Run the refresh command in ``folder`` with the given PYTHONHASHSEED."""
    folder.mkdir(parents=True, exist_ok=True)
    monkeypatch.setenv("PYTHONHASHSEED", str(hash_seed))
    proc = run_mmgen(*COMMAND, cwd=folder)
    assert proc.returncode == 0, f"'{REFRESH}' failed:\n{proc.stdout}\n{proc.stderr}"
    return solver_files(folder / "generated" / SOLVER)


def first_difference(name: str, old: bytes, new: bytes, lines: int = 30) -> str:
    diff = difflib.unified_diff(old.decode(errors="replace").splitlines(),
                                new.decode(errors="replace").splitlines(),
                                f"generated/{SOLVER}/{name} (checked in)",
                                f"{name} (generator now)", lineterm="", n=2)
    excerpt = list(diff)
    more = f"\n... ({len(excerpt) - lines} more diff lines)" if len(excerpt) > lines else ""
    return "\n".join(excerpt[:lines]) + more


def test_checked_in_solver_matches_the_generator(tmp_path, monkeypatch):
    assert CHECKED_IN.is_dir(), (f"generated/{SOLVER} is missing: run '{REFRESH}' in the "
                                 f"repository root ({REPO})")
    fresh = regenerate(tmp_path, 0, monkeypatch)
    checked = solver_files(CHECKED_IN)
    missing = sorted(set(fresh) - set(checked))
    stale = sorted(set(checked) - set(fresh))
    changed = sorted(name for name in set(fresh) & set(checked) if fresh[name] != checked[name])
    if missing or stale or changed:
        problems = []
        if changed:
            problems.append("differs: " + ", ".join(changed))
        if missing:
            problems.append("not checked in: " + ", ".join(missing))
        if stale:
            problems.append("no longer generated: " + ", ".join(stale))
        detail = first_difference(changed[0], checked[changed[0]], fresh[changed[0]]) \
            if changed else ""
        pytest.fail(
            f"generated/{SOLVER} is out of date with the generator ({'; '.join(problems)}).\n"
            f"Refresh it: run '{REFRESH}' in the repository root ({REPO}), delete files that are "
            f"no longer generated, and commit the diff.\n{detail}", pytrace=False)


def test_generation_is_deterministic_across_processes(tmp_path, monkeypatch):
    """Different hash seeds (set and dict orders) give byte-identical files."""
    runs = {seed: regenerate(tmp_path / f"seed{seed}", seed, monkeypatch) for seed in (1, 4242)}
    first, second = runs[1], runs[4242]
    assert sorted(first) == sorted(second)
    assert {f"{SOLVER}.h", f"{SOLVER}.c", f"{SOLVER}.py", f"{SOLVER}_layout.json"} <= set(first)
    for name in first:
        assert first[name] == second[name], (
            f"{name} depends on PYTHONHASHSEED:\n" + first_difference(name, first[name],
                                                                     second[name]))
