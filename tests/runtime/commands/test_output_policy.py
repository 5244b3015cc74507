"""One output policy for every command (issue 23, item 3), as a user meets it on the command line.

A file a command writes is replaced if it exists; work that --resume continues is never thrown away.
Each command is run over an output file that is already there: a command that refused it (as
`campaign --example`, `campaign show` and `tune` did) or wrote somewhere else fails here.
"""
from __future__ import annotations

import pytest

from mmgen.commands.rules import OUTPUT_POLICY_HELP
from mmgen.runtime.commands.main import SUBCOMMANDS
from mmgen.runtime.commands.campaign import example_text as campaign_example
from mmgen.runtime.commands.scenario import example_text
from mmgen.runtime.scenario.paper import paper_scenario
from mmgen.runtime.scenario.params_file import format_export

from support import run_mmgen, small_campaign

OLD = "# a file the user had before\n"


def _campaign_folder(tmp_path, solver_dir):
    (tmp_path / "c.toml").write_text(small_campaign(seeds=1, end_time=5.0))
    done = run_mmgen("campaign", "c.toml", "--output", "results", "--workers", "0", "--quiet", cwd=tmp_path,
                     timeout=300)
    assert done.returncode == 0, done.stderr
    return "results"


@pytest.mark.parametrize("command, arguments, output, expected", [
    ("scenario", ["--example"], "out.toml", example_text),
    ("scenario", ["--random", "-N", "1", "-n", "1", "-q", "0", "-z", "0"], "out.toml", None),
    ("export-params", [], "out.txt", lambda: format_export(paper_scenario())),
    ("simulate", ["two.toml", "--quiet", "--end-time", "5"], "out.npz", None),
    ("campaign", ["--example"], "out.toml", campaign_example),
    ("campaign", ["show", "CAMPAIGN", "000000"], "out.toml", None),
    ("tune", ["two.toml", "--budget", "1", "--quiet"], "out.toml", None),
])
def test_an_output_file_that_exists_is_replaced(tmp_path, solver_dir, command, arguments, output, expected):
    (tmp_path / "two.toml").write_text(example_text())
    if "CAMPAIGN" in arguments:
        arguments = [_campaign_folder(tmp_path, solver_dir) if a == "CAMPAIGN" else a for a in arguments]
    extra = ["--solver-dir", solver_dir] if command in ("simulate", "tune") else []
    (tmp_path / output).write_text(OLD)
    proc = run_mmgen(command, *arguments, "-o", output, *extra, cwd=tmp_path, timeout=300)
    # simulate with --end-time 5 does not arrive (1): the run is saved all the same
    assert proc.returncode in ((0, 1) if command == "simulate" else (0,)), proc.stderr
    written = (tmp_path / output).read_bytes()
    assert written != OLD.encode() and written
    if expected is not None:
        assert written.decode() == expected()
    if output.endswith(".toml") and command != "campaign" or arguments[:1] == ["show"]:
        check = run_mmgen("scenario", "--check", output, "--solver-dir", solver_dir, cwd=tmp_path, timeout=300)
        assert check.returncode == 0, check.stderr            # the new file is a whole scenario


@pytest.mark.parametrize("command", sorted(SUBCOMMANDS))
def test_every_command_states_the_policy_in_its_help(command):
    proc = run_mmgen(command, "--help")
    assert proc.returncode == 0, proc.stderr
    assert " ".join(OUTPUT_POLICY_HELP.split()) in " ".join(proc.stdout.split())


def test_a_tuning_journal_is_not_thrown_away_without_resume_or_force(tmp_path, solver_dir):
    (tmp_path / "two.toml").write_text(example_text())
    first = run_mmgen("tune", "two.toml", "-o", "t.toml", "--budget", "1", "--quiet", "--solver-dir", solver_dir,
                      cwd=tmp_path, timeout=300)
    assert first.returncode == 0, first.stderr
    journal = tmp_path / "t.tuning" / "journal.jsonl"
    kept = journal.read_bytes()
    again = run_mmgen("tune", "two.toml", "-o", "t.toml", "--budget", "1", "--quiet", "--solver-dir", solver_dir,
                      cwd=tmp_path, timeout=300)
    assert again.returncode == 2 and "--resume" in again.stderr and len(again.stderr.strip().splitlines()) == 1
    assert journal.read_bytes() == kept
    over = run_mmgen("tune", "two.toml", "-o", "t.toml", "--budget", "1", "--quiet", "--force",
                     "--solver-dir", solver_dir, cwd=tmp_path, timeout=300)
    assert over.returncode == 0, over.stderr


def test_a_campaign_folder_with_rows_is_not_rerun_without_resume(tmp_path, solver_dir):
    folder = _campaign_folder(tmp_path, solver_dir)
    again = run_mmgen("campaign", "c.toml", "--output", folder, "--workers", "0", "--quiet", cwd=tmp_path,
                      timeout=300)
    assert again.returncode == 2 and "--resume" in again.stderr, again.stderr
