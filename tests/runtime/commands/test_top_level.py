"""`mmgen` itself (issue 23, item 10): a bare `mmgen` asks for help, `mmgen generate --help` tells the truth."""
from __future__ import annotations

from mmgen.runtime.commands.main import SUBCOMMANDS

from support import run_mmgen


def test_mmgen_without_arguments_prints_the_commands_and_writes_nothing(tmp_path):
    proc = run_mmgen(cwd=tmp_path, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith("usage: mmgen")
    for name in SUBCOMMANDS:
        assert f"\n  {name} " in proc.stderr
    assert list(tmp_path.iterdir()) == []            # it used to generate a solver into ./generated


def test_generate_help_names_its_command_its_defaults_and_only_its_exit_statuses():
    proc = run_mmgen("generate", "--help")
    assert proc.returncode == 0, proc.stderr
    text = " ".join(proc.stdout.split())
    assert text.startswith("usage: mmgen generate [-h] [--robots N] [--links n]")
    assert "number of robots N (default 4)" in text and "links per robot n (default 3)" in text
    assert "exit status: 0 done, 2 bad input or usage, 3 environment" in text
    assert "did not converge" not in text                  # generation has no negative answer
    assert "printed: the f, g, G terms and controls as the paper prints them" in text


def test_the_top_usage_shows_the_shape_options_as_optional_with_their_defaults():
    proc = run_mmgen("--help")
    assert proc.returncode == 0
    first = proc.stdout.splitlines()[:2]
    assert first[0] == "usage: mmgen [generate] [--robots N] [--links n] [--ellipses q] [--rods z] [options]"
    assert "N = 4, n = 3, q = 7, z = 7" in first[1]
