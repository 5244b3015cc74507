"""Unusable output paths are bad usage in every command (issue 24, class A): one line naming the
option and the path, exit 2, nothing written, the solver folder included (the rule of mmgen.paths)."""
from __future__ import annotations

import pytest

from mmgen.runtime.commands.scenario import example_text

from support import run_mmgen, small_campaign

LONG = "x" * 300


@pytest.mark.parametrize("command, options, expected", [
    ("simulate", ["two.toml", "--solver-dir", "afile"], "--solver-dir afile: is a file, expected a folder"),
    ("simulate", ["two.toml", "--solver-dir", "afile/sub"], "--solver-dir afile/sub: afile is not a folder"),
    ("simulate", ["two.toml", "--solver-dir", LONG], "bytes long, the file system allows 255"),
    ("scenario", ["--check", "two.toml", "--solver-dir", "afile"], "--solver-dir afile: is a file"),
    ("tune", ["two.toml", "-o", "t.toml", "--solver-dir", "afile"], "--solver-dir afile: is a file"),
    ("tune", ["two.toml", "-o", "t.toml", "--report", "afile"], "--report afile: is a file"),
    ("tune", ["two.toml", "-o", "t.toml", "--report", "afile/r"], "--report afile/r: afile is not a folder"),
    ("campaign", ["c.toml", "--output", "afile"], "--output afile: is a file, expected a folder"),
    ("campaign", ["c.toml", "--output", "afile/sub"], "--output afile/sub: afile is not a folder"),
    ("campaign", ["c.toml", "--output", LONG], "bytes long, the file system allows 255"),
])
def test_an_unusable_output_path_is_one_line_and_exit_2(tmp_path, command, options, expected):
    (tmp_path / "two.toml").write_text(example_text())
    (tmp_path / "c.toml").write_text(small_campaign(seeds=1))
    (tmp_path / "afile").write_text("keep")
    before = sorted(p.name for p in tmp_path.iterdir())
    proc = run_mmgen(command, *options, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], lines
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "afile").read_text() == "keep"


def test_the_solver_cache_named_by_the_environment_is_checked_alike(tmp_path):
    import os
    import subprocess
    import sys

    (tmp_path / "two.toml").write_text(example_text())
    (tmp_path / "afile").write_text("keep")
    env = dict(os.environ, MMGEN_CACHE_DIR=str(tmp_path / "afile"))
    proc = subprocess.run([sys.executable, "-m", "mmgen.runtime.commands", "simulate", "two.toml", "-q"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"mmgen simulate: error: $MMGEN_CACHE_DIR {tmp_path / 'afile'}: is a file, expected a folder "
        "(or a path that does not exist)"]
