"""Hostile input to the runtime commands: one clear line, the right exit status, no lost output.

The classes of issue 9 held here (the scenario files' own are in scenario/test_hostile_files.py,
the signal rules in base/test_signals.py, the codegen side has its own tests):

- output paths checked before any work (item 7);
- one exit-status scheme, bad numbers refused alike (item 8);
- a command stopped by signals saves the whole run, and a write that fails keeps the old file (item 2).
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from mmgen.commands import rules
from mmgen.runtime.commands.scenario import example_text
from mmgen.runtime.scenario.toml_format import load_scenario, scenario_from_toml

from support import run_mmgen

EXAMPLE = example_text()


# ------------------------------------------------------------ item 8: numbers on the command line

@settings(max_examples=300, deadline=None)
@given(text=st.one_of(st.text(max_size=8), st.from_regex(r"[+-]?[0-9٠-٩０-９_ ]{1,4}(\.[0-9]{0,2})?", fullmatch=True)))
def test_a_positive_number_option_takes_only_finite_ascii_positives(text):
    import argparse

    try:
        value = rules.positive(text)
    except argparse.ArgumentTypeError as exc:
        assert str(exc).startswith("expected a positive number, got ")
        return
    assert text.isascii() and "_" not in text and " " not in text
    assert math.isfinite(value) and value > 0 and value == float(text)


@settings(max_examples=200, deadline=None)
@given(text=st.one_of(st.text(max_size=6), st.integers(-10, 10 ** 20).map(str)))
def test_a_seed_is_an_ascii_integer_in_range(text):
    import argparse

    try:
        value = rules.seed(text)
    except argparse.ArgumentTypeError:
        return
    assert text.isascii() and 0 <= value <= rules.MAX_SEED and str(value) == text.lstrip("+").lstrip("0") or value == 0


@pytest.mark.parametrize("command, option, value", [
    ("simulate", "--end-time", "-inf"), ("simulate", "--end-time", "-1"), ("simulate", "--rtol", "nan"),
    ("simulate", "--end-time", "\u0661\u0662"), ("simulate", "--max-step", "１"), ("simulate", "--atol", "1_0"),
    ("export-params", "--step", "-1e-3"), ("export-params", "--end-time", "inf"),
    ("scenario", "--seed", "-1"), ("scenario", "--seed", "\u0663"), ("scenario", "--robots", "٢"),
])
def test_bad_numbers_are_one_line_and_exit_2(tmp_path, command, option, value):
    extra = {"export-params": ["-o", "p.txt"], "scenario": ["--random"]}.get(command, [])
    proc = run_mmgen(command, *extra, option, value, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mmgen {command}: error: argument {option}"), lines
    assert "expected" in lines[0] and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["simulate", "scenario", "export-params"])
def test_help_documents_the_exit_status(command):
    proc = run_mmgen(command, "--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    assert "exit status: 0" in text and "2 bad usage" in text.replace("2 bad input or usage", "2 bad usage")
    assert "3 environment" in text and "replaced (atomically)" in text


def test_simulate_exit_status_0_1_2_3(tmp_path, solver_dir):
    scenario = tmp_path / "two.toml"
    scenario.write_text(EXAMPLE)
    arrived = run_mmgen("simulate", scenario, "-q", "--solver-dir", solver_dir, "-o", "a.npz", cwd=tmp_path)
    assert arrived.returncode == 0, arrived.stderr
    short = run_mmgen("simulate", scenario, "-q", "--end-time", "1", "--solver-dir", solver_dir, "-o", "b.npz",
                      cwd=tmp_path)
    assert short.returncode == 1, short.stderr
    bad = run_mmgen("simulate", scenario, "--method", "fortran", cwd=tmp_path)
    assert bad.returncode == 2
    (tmp_path / "a-file").write_text("")
    no_cache = run_mmgen("simulate", scenario, "-q", "--solver-dir", tmp_path / "a-file" / "cache", cwd=tmp_path)
    assert no_cache.returncode == 2, no_cache.stderr          # the path itself is wrong (issue 24, A)
    assert len(no_cache.stderr.strip().splitlines()) == 1 and "Traceback" not in no_cache.stderr


# ------------------------------------------------------------ item 7: outputs checked before the run

@pytest.mark.parametrize("options, expected, status", [
    (["--plots", "a-file"], "--plots a-file: is a file, expected a folder", 2),
    (["--csv", "a-file/csv"], "--csv a-file/csv: a-file is not a folder", 2),
    (["-o", "a-file/out.npz"], "a-file is not a folder", 2),
    (["-o", "folder"], "--output folder: is a folder, expected a file name", 2),
    (["-o", "two.toml"], "is an input of this command", 2),
    (["-o", "same.gif", "--gif", "same.gif"], "--gif same.gif: is also --output", 2),
    (["-o", "x" * 300 + ".npz"], "bytes long, the file system allows 255", 2),
    (["--plots", "/sys/mmgen-plots"], "cannot write in /sys: Permission denied", 3),
])
def test_output_paths_are_checked_before_any_work(tmp_path, options, expected, status):
    (tmp_path / "two.toml").write_text(EXAMPLE)
    (tmp_path / "a-file").write_text("keep")
    (tmp_path / "folder").mkdir()
    if status == 3 and os.access("/sys", os.W_OK) and not _sys_refuses_files():
        pytest.skip("/sys accepts files here")
    cache = tmp_path / "cache"                  # untouched: nothing generated or compiled
    proc = run_mmgen("simulate", "two.toml", "-q", "--solver-dir", cache, *options, cwd=tmp_path)
    assert proc.returncode == status, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], lines
    assert not cache.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "folder", "two.toml"]
    assert (tmp_path / "a-file").read_text() == "keep"


def _sys_refuses_files() -> bool:
    import tempfile

    try:
        fd, name = tempfile.mkstemp(dir="/sys")
    except OSError:
        return True
    os.close(fd)
    os.unlink(name)
    return False


def test_outputs_in_missing_folders_are_created_and_replaced(tmp_path, solver_dir):
    (tmp_path / "two.toml").write_text(EXAMPLE)
    for _ in range(2):                          # the second run replaces every output
        proc = run_mmgen("simulate", "two.toml", "-q", "--end-time", "2", "--solver-dir", solver_dir,
                         "-o", "runs/a/out.npz", "--csv", "runs/csv", cwd=tmp_path)
        assert proc.returncode == 1, proc.stderr
    assert (tmp_path / "runs/a/out.npz").is_file() and (tmp_path / "runs/csv/trajectory.csv").is_file()
    assert not [p for p in (tmp_path / "runs").rglob(".*")]      # no temporaries left


# ------------------------------------------------------------ item 2: signals, as the commands take them

def _stuck_file(tmp_path) -> Path:
    from support import stuck_scenario, write_toml

    return write_toml(stuck_scenario(), tmp_path / "stuck.toml")


def _start(tmp_path, solver_dir, output, **kwargs):
    """The stuck scenario's long run on a terminal, returned once its progress bar has moved."""
    from support import OnTerminal

    command = [sys.executable, "-m", "mmgen.runtime.commands", "simulate", str(_stuck_file(tmp_path)), "--method", "scipy",
               "--end-time", "20000", "--output", str(output), "--csv", str(tmp_path / "csv"),
               "--solver-dir", str(solver_dir)]
    proc = OnTerminal(command, cwd=tmp_path, **kwargs)
    proc.read_until(lambda text: "simulating stuck" in text, "the run started")
    proc.bar_moved()
    return proc


@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_stop_signal_then_a_storm_of_them_still_saves_the_whole_run(tmp_path, solver_dir, signum, status):
    """The storm lands wherever the command is on its way out: in the run's end, the save, the summary."""
    from mmgen.runtime.result import load_result

    for attempt in range(3):
        output = tmp_path / f"stopped{attempt}.npz"
        proc = _start(tmp_path, solver_dir, output)
        try:
            proc.process.send_signal(signum)
            while proc.process.poll() is None:          # Ctrl-C pressed again and again until it ends
                proc.process.send_signal(signal.SIGINT)
                proc.pump(0.002 * (attempt + 1))
            returncode, stderr, _ = proc.finish()
        finally:
            proc.kill()
        assert returncode == status, stderr
        assert "Traceback" not in stderr
        result = load_result(output)
        assert result.status == "interrupted" and 0 < result.t[-1] < 20000
        assert (tmp_path / "csv" / "trajectory.csv").is_file()
        assert not list(tmp_path.glob(".stopped*")) and not list((tmp_path / "csv").glob(".*"))


def test_started_with_ctrl_c_ignored_the_run_keeps_ignoring_it_and_stops_on_sigterm(tmp_path, solver_dir):
    """`mmgen simulate ... &` in a script: the shell ignores SIGINT for it, and so does the command
    (as Python and the other mmgen commands do); `kill` still stops it with the run saved."""
    from mmgen.runtime.result import load_result
    from support import signal_ignored, sigint_ignored

    output = tmp_path / "background.npz"
    proc = _start(tmp_path, solver_dir, output, preexec_fn=sigint_ignored)
    try:
        assert signal_ignored(proc.pid, signal.SIGINT)          # its stop handlers are in place by now
        assert not signal_ignored(proc.pid, signal.SIGTERM)
        proc.process.send_signal(signal.SIGINT)                 # dropped by the kernel
        proc.process.send_signal(signal.SIGTERM)
        returncode, stderr, _ = proc.finish()
    finally:
        proc.kill()
    assert returncode == 143, stderr
    assert load_result(output).status == "interrupted"


# ------------------------------------------------------------ item 2: a write that fails leaves the old file

def _limit_file_size(limit: int):
    import resource

    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)       # a write past the limit fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


@pytest.mark.parametrize("command", [["scenario", "-o", "out.txt"], ["export-params", "-o", "out.txt"]])
def test_a_write_that_fails_midway_keeps_the_old_file_and_exits_3(tmp_path, command):
    old = "the old file\n"
    (tmp_path / "out.txt").write_text(old)
    script = Path(sys.executable).parent / "mmgen"
    proc = subprocess.run([str(script), *command], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          preexec_fn=_limit_file_size(4096))
    assert proc.returncode == 3, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot write out.txt" in lines[0] and "File too large" in lines[0], lines
    assert (tmp_path / "out.txt").read_text() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]       # the temporary is gone


def test_save_scenario_replaces_atomically(tmp_path):
    from mmgen.runtime.scenario.toml_format import save_scenario

    target = tmp_path / "s.toml"
    target.write_text("old")
    save_scenario(scenario_from_toml(EXAMPLE), target)
    assert load_scenario(target).name == "two robots"
    assert [p.name for p in tmp_path.iterdir()] == ["s.toml"]


# ------------------------------------------------------------ item 11: what a new user hits

def test_plot_robot_creates_a_missing_folder(tmp_path, solver_dir):
    from mmgen.runtime.plots import plot_robot
    from mmgen.runtime.run.simulate import simulate

    result = simulate(scenario_from_toml(EXAMPLE).with_settings(end_time=0.5), solver_output=solver_dir)
    written = plot_robot(result, 0, tmp_path / "not" / "yet")
    assert written and all(path.is_file() and path.parent == tmp_path / "not" / "yet" for path in written)


def test_the_license_is_mit_and_declared_the_current_way():
    import importlib.metadata

    from support import REPO

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert (REPO / "LICENSE").read_text().startswith("MIT License")
    assert importlib.metadata.metadata("mmgen")["License-Expression"] == "MIT"


# ------------------------------------------------------------ an input that is there but cannot be read: exit 3

def _unreadable(tmp_path, how) -> Path:
    """A scenario file that exists and cannot be read, or skip where this machine cannot make one."""
    if how == "mode 000":
        path = tmp_path / "locked.toml"
        path.write_text(EXAMPLE)
        path.chmod(0)
        if os.access(path, os.R_OK):           # root reads it anyway
            pytest.skip("this user reads a file of mode 000 (root)")
        return path
    # reading /proc/self/mem from offset 0 fails with EIO for every user, root included
    path = Path("/proc/self/mem")
    if not path.exists():
        pytest.skip("no /proc/self/mem")
    return path


@pytest.mark.parametrize("how", ["mode 000", "an I/O error"])
@pytest.mark.parametrize("command", ["simulate", "scenario --check", "campaign", "campaign base",
                                     "tune", "tune --campaign", "tune --campaign base"])
def test_an_input_that_cannot_be_read_is_named_and_exit_3(tmp_path, solver_dir, how, command):
    unreadable = _unreadable(tmp_path, how)
    if command in ("campaign base", "tune --campaign base"):
        (tmp_path / "c.toml").write_text(f'name = "c"\n[base]\nscenario = "{unreadable}"\n')
        args, what = [*command.split()[:-1], tmp_path / "c.toml"], "scenario"
        shown = f"{tmp_path / 'c.toml'}: "
    elif command in ("campaign", "tune --campaign"):
        args, what, shown = [*command.split(), unreadable], "campaign", f"{unreadable}: "
    else:
        args, what, shown = [*command.split(), unreadable], "scenario", ""
    if command.startswith("tune"):
        args += ["-o", tmp_path / "out.toml"]
        shown = "mmgen tune: error: " + (shown or f"{unreadable}: ")
    elif command.startswith("campaign"):
        args += ["-o", tmp_path / "out"]
    proc = run_mmgen(*args, "--solver-dir", solver_dir, cwd=tmp_path) if command == "simulate" else \
        run_mmgen(*args, cwd=tmp_path)
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[1:] == ([f"{shown[:-2]}: 1 problem"] if command.startswith("campaign") else []), lines
    first = lines[0]
    assert f"cannot read the {what} file: " in first and first.startswith(shown), proc.stderr
    assert ("Permission denied" if how == "mode 000" else "Input/output error") in first
    assert not (tmp_path / "out").exists()
