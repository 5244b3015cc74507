"""Hostile input to the runtime commands: one clear line, the right exit status, no lost output.

The classes of issue 9 held here (the codegen side has its own tests):

- files that are not UTF-8 TOML, too deep, not files at all: one line each (item 6);
- any value anywhere in a scenario: a Scenario or a ScenarioError of one-line
  problems, never another exception; an accepted scenario has L(x0) and every
  avoidance value finite and the avoidance values > 0 (items 5, 6);
- values that overflow L: the term is named (item 5);
- output paths checked before any work (item 7);
- one exit-status scheme, bad numbers refused alike (item 8);
- SIGTERM like Ctrl-C, and signals during a save held until the file is whole (item 2).
"""
from __future__ import annotations

import codecs
import copy
import math
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from mmgen.commands import rules as cli_values
from mmgen.runtime.scenario import checks
from mmgen.runtime.scenario import ScenarioError
from mmgen.runtime.commands.scenario import example_text
from mmgen.runtime.base.signals import Terminated, signals_deferred, stop_on_signals
from mmgen.runtime.scenario.toml_format import load_scenario, parse_scenario, scenario_from_toml, scenario_to_toml

from support import run_mmgen

EXAMPLE = example_text()
EXAMPLE_DATA = tomllib.loads(EXAMPLE)


def one_problem(call) -> str:
    with pytest.raises(ScenarioError) as info:
        call()
    assert len(info.value.problems) == 1, info.value.problems
    assert "\n" not in info.value.problems[0]
    return info.value.problems[0]


# ------------------------------------------------------------ item 6: the bytes of a file

BAD_FILES = {
    "latin1": (EXAMPLE.replace("Two 2-link", "Deux robots à 2 bras,").encode("latin-1"),
               "is not UTF-8 text: byte 0xE0 at line 10, column"),
    "utf16": (EXAMPLE.encode("utf-16"), "is UTF-16 text (it starts with the byte-order mark FF FE)"),
    "utf16be": (codecs.BOM_UTF16_BE + EXAMPLE.encode("utf-16-be"), "is UTF-16 text"),
    "utf32": (EXAMPLE.encode("utf-32"), "is UTF-32 text"),
    "utf16-no-bom": (EXAMPLE.encode("utf-16-le"), "is not a text file (a NUL byte at offset 1)"),
    "binary": (bytes(range(256)) * 4, "is not a text file (a NUL byte at offset 0)"),
    "deep-array": (b"x = " + b"[" * 5000 + b"]" * 5000 + b"\n", "nested too deeply"),
    "deep-table": (b"x = " + b"{a = " * 5000 + b"1" + b"}" * 5000 + b"\n", "nested too deeply"),
    "deep-but-parsable": (b"name = " + b"[" * 200 + b"1" + b"]" * 200 + b"\n",
                          "nested more than 16 levels deep"),
    "not-toml": (b"this is = = not toml\n", "not valid TOML: "),
    "empty": (b"", "missing table [workspace]"),
}


@pytest.mark.parametrize("kind", sorted(BAD_FILES))
def test_a_file_that_is_not_a_utf8_toml_scenario_is_one_line(tmp_path, kind):
    data, expected = BAD_FILES[kind]
    path = tmp_path / f"{kind}.toml"
    path.write_bytes(data)
    if kind == "empty":          # an empty document is TOML: every missing table is listed
        with pytest.raises(ScenarioError) as info:
            load_scenario(path)
        assert expected in info.value.problems and "missing table [geometry]" in info.value.problems
        return
    assert expected in one_problem(lambda: load_scenario(path))


def test_a_utf8_bom_is_accepted():
    assert scenario_from_toml("\ufeff" + EXAMPLE).name == "two robots"


def test_paths_that_are_not_readable_files_are_one_line(tmp_path):
    (tmp_path / "a-file").write_text("")
    cases = {tmp_path: "is a folder, expected a scenario TOML file",
             tmp_path / "missing.toml": "the scenario file does not exist",
             tmp_path / ("x" * 300 + ".toml"): "the file name is too long for the file system (305 characters",
             tmp_path / "a-file" / "s.toml": "a part of the path before the file name is not a folder"}
    for path, expected in cases.items():
        with pytest.raises(ScenarioError) as info:
            load_scenario(path)
        assert info.value.problems == [expected] or expected in info.value.problems[0], info.value.problems
        assert info.value.exit_status == 2
        assert len(str(info.value)) < 250         # a 300-character name is shortened in the message


@pytest.mark.parametrize("kind", ["latin1", "utf16", "binary", "deep-array"])
def test_the_commands_report_a_bad_file_in_one_line_with_exit_2(tmp_path, kind):
    path = tmp_path / "bad.toml"
    path.write_bytes(BAD_FILES[kind][0])
    for command in (["scenario", "--check", path], ["simulate", path], ["export-params", path, "-o", "p.txt"]):
        proc = run_mmgen(*command, cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and BAD_FILES[kind][1] in lines[0], (command, proc.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_a_missing_links_list_does_not_hide_the_other_problems():
    data = copy.deepcopy(EXAMPLE_DATA)
    del data["geometry"]["links"]
    data["limits"]["vmax"] = -1.0
    data["robot"][1]["target"] = [1.0, "x"]
    data["run"]["end_time"] = "soon"
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    assert info.value.problems == [
        "[geometry]: missing 'links' (a list of n >= 1 link lengths l_1..l_n)",
        "[limits] vmax: expected a number > 0, got -1",
        "[run] end_time: expected a number > 0, got the string 'soon'",
        "robot 2 target[1]: expected a finite number, got the string 'x'",
    ]
    del data["robot"]
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    assert "no [[robot]] table: expected one per robot (N >= 1)" in info.value.problems
    assert "[limits] vmax: expected a number > 0, got -1" in info.value.problems


# ------------------------------------------------------------ items 5, 6: any value anywhere

def _leaves(value, path=()):
    """Paths of every leaf value (and every list and table) in a TOML document."""
    yield path
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(value, list):
        for k, v in enumerate(value):
            yield from _leaves(v, path + (k,))


LEAVES = [p for p in _leaves(EXAMPLE_DATA) if p]

toml_values = st.recursive(
    st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(), st.just(10 ** 400),
              st.just(-(10 ** 400)), st.sampled_from([1e308, -1e308, 5e-324, 1e-300, 0.0, -0.0]),
              st.booleans(), st.text(max_size=8)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=4), inner, max_size=3)),
    max_leaves=8)


def _replace(data, path, value):
    data = copy.deepcopy(data)
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return data


@pytest.mark.parametrize("code", list(range(0x20)) + [0x22, 0x5C, 0x7F])
def test_names_and_descriptions_with_any_character_survive_the_file(code):
    """TOML forbids raw control characters in strings: the writer escapes every one (found by the
    property test below, with an ESC in a name, which was written raw and could not be read back)."""
    from dataclasses import replace

    from mmgen.runtime.scenario.paper import paper_scenario

    ch = chr(code)
    for name, description in [("a" + ch + "b", ch), ("x", "a" + ch), ("x", ch + "end"), ("x", '"' + ch + '"'),
                              ("x" + ch, "line\n" + ch + "\r\n\u2028\U0001F600")]:
        scenario = replace(paper_scenario(), name=name, description=description)
        back = scenario_from_toml(scenario_to_toml(scenario))
        assert (back.name, back.description) == (name, description)


def test_a_tuned_campaign_file_keeps_any_text_it_carries():
    """The fleet tuner writes the campaign back as TOML with the scenario writer's strings: JSON's
    quoting (used before) writes a character beyond the BMP as a surrogate pair, which TOML refuses."""
    from mmgen.runtime.tuning.fleet import toml_text

    for text in ["smile \U0001F600", "a\x1bb\x7f", 'q"\\', "tab\tend"]:
        data = {"description": text, "odd key": {"an odd key": text}}
        assert tomllib.loads(toml_text(data)) == data


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edits=st.lists(st.tuples(st.sampled_from(LEAVES), toml_values), min_size=1, max_size=3))
def test_any_value_anywhere_is_a_scenario_or_one_line_problems(edits):
    data = EXAMPLE_DATA
    for path, value in edits:
        try:
            data = _replace(data, path, value)
        except (KeyError, IndexError, TypeError):
            continue               # an earlier edit removed the place
    try:
        scenario = parse_scenario(data, "edited")
    except ScenarioError as exc:
        assert exc.problems and all(p and "\n" not in p for p in exc.problems), exc.problems
        return
    # accepted: the start is strictly inside the domain of L, and L is finite there
    start = checks._Start(scenario)
    values = np.asarray(__import__("mmgen.model", fromlist=["x"]).flatten_avoidance(start.values), float)
    assert np.all(np.isfinite(values)) and np.all(values > 0)
    assert np.isfinite(start.L)
    assert scenario_from_toml(scenario_to_toml(scenario)).parameters.tolist() == scenario.parameters.tolist()


@settings(max_examples=200, deadline=None)
@given(text=st.text(max_size=200))
def test_any_text_is_a_scenario_or_one_line_problems(text):
    try:
        scenario_from_toml(text)
    except ScenarioError as exc:
        assert exc.problems and all("\n" not in p for p in exc.problems)


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=300))
def test_any_bytes_are_a_scenario_or_one_line_problems(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("bytes") / "s.toml"
    path.write_bytes(data)
    try:
        load_scenario(path)
    except ScenarioError as exc:
        assert exc.problems and all("\n" not in p for p in exc.problems)


OVERFLOWS = [
    ({"weights": {"alpha": 1e308}}, "alpha / W = 1e+308 / "),
    ({"weights": {"xi": 1e308}}, "xi / S = 1e+308 / "),
    ({"weights": {"beta": [1e308] * 4}}, "beta / U = 1e+308 / "),
    ({"limits": {"limit_floor": 1e308}}, "F_i + limit_floor = 1e+308"),
    ({"robot": {0: {"theta": [0.0, 0.3, 5e-324]}}}, "link 2 not straight (|th_2| > 0)): xi / S = 0.05 / 4.94066e-324"),
    ({"geometry": {"links": [1e308, 0.5]}}, "its avoidance value at the start is"),
    ({"geometry": {"platform_length": 1e-300}}, "speed limit on w_0 (platform turning rate): its avoidance value"),
    ({"robot": {0: {"position": [1e200, 3.0]}}}, "starts outside the workspace"),
    ({"limits": {"vmax": 10 ** 400}}, "[limits] vmax: expected a number > 0, got an integer too large for a double"),
]


def _edit(data, changes):
    data = copy.deepcopy(data)
    for key, value in changes.items():
        if isinstance(value, dict) and key in data:
            target = data[key]
            for sub, v in value.items():
                if isinstance(target, list):
                    target[sub].update(v)
                else:
                    target[sub] = v
        else:
            data[key] = value
    return data


@pytest.mark.parametrize("changes, expected", OVERFLOWS)
def test_values_that_overflow_L_are_named(changes, expected):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_edit(EXAMPLE_DATA, changes))
    assert any(expected in p for p in info.value.problems), info.value.problems


def test_the_solver_start_check_names_a_non_finite_control(make_solver):
    from mmgen.runtime.scenario.toml_format import scenario_from_toml

    scenario = scenario_from_toml(EXAMPLE)
    solver = make_solver(*scenario.shape.as_tuple())
    assert checks.solver_start_problems(scenario, solver) == []
    broken = scenario.with_parameters(delta=np.inf)      # controls divide by delta: 0 * inf
    problems = checks.solver_start_problems(broken, solver)
    assert problems and any("control u_" in p for p in problems), problems


# ------------------------------------------------------------ item 8: numbers on the command line

@settings(max_examples=300, deadline=None)
@given(text=st.one_of(st.text(max_size=8), st.from_regex(r"[+-]?[0-9٠-٩０-９_ ]{1,4}(\.[0-9]{0,2})?", fullmatch=True)))
def test_a_positive_number_option_takes_only_finite_ascii_positives(text):
    import argparse

    try:
        value = cli_values.positive(text)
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
        value = cli_values.seed(text)
    except argparse.ArgumentTypeError:
        return
    assert text.isascii() and 0 <= value <= cli_values.MAX_SEED and str(value) == text.lstrip("+").lstrip("0") or value == 0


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
    assert no_cache.returncode == 3, no_cache.stderr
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


# ------------------------------------------------------------ item 2: signals
# signal.raise_signal delivers to this thread and runs the Python handler
# before it returns, so each line below sees the signal's effect at once (os.kill
# to the own pid may be taken by another thread of the process and handled
# later, which a sleep after it only guessed at).

def test_signals_deferred_holds_a_signal_until_the_block_ends(sigint_default):
    done = []
    with pytest.raises(KeyboardInterrupt):
        with signals_deferred() as pending:
            signal.raise_signal(signal.SIGINT)
            signal.raise_signal(signal.SIGTERM)
            done.append("saved")
            assert pending == [signal.SIGINT, signal.SIGTERM]
    assert done == ["saved"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_stop_on_signals_raises_terminated_for_sigterm_and_records_the_rest(sigint_default):
    with stop_on_signals() as received:
        with pytest.raises(Terminated):               # before the run: at once
            signal.raise_signal(signal.SIGTERM)
        signal.raise_signal(signal.SIGINT)          # recorded: the command is already stopping
        assert received.signal == signal.SIGTERM and received.held == [signal.SIGINT]
        received.release()
        assert received.exit_status() == 143
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_during_the_run_the_signal_is_raised_by_the_progress_call_only(sigint_default):
    seen = []
    with stop_on_signals() as received:
        progress = received.running(seen.append)
        progress.update(1.0)
        signal.raise_signal(signal.SIGTERM)         # recorded, not raised here
        signal.raise_signal(signal.SIGINT)
        with pytest.raises(Terminated):
            progress.update(2.0)
        progress.update(3.0)                        # raised once: the integrator is stopping
        received.hold()
        received.release()
    assert seen == [1.0, 2.0, 3.0] and received.exit_status() == 143 and received.held == [signal.SIGINT]


def test_a_first_signal_during_the_save_waits_for_it_and_one_after_the_save_raises(sigint_default):
    with stop_on_signals() as received:
        received.running()
        received.hold()
        signal.raise_signal(signal.SIGINT)          # the save goes on
        received.release()
        assert received.signal == signal.SIGINT and received.exit_status() == 130
    with stop_on_signals() as received:
        received.running()
        received.hold()
        received.release()
        with pytest.raises(KeyboardInterrupt):      # drawing figures: stops at once
            signal.raise_signal(signal.SIGINT)


def test_a_sigterm_decides_the_exit_status_even_after_a_ctrl_c(sigint_default):
    with stop_on_signals() as received:
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
        assert received.exit_status() == 130
        signal.raise_signal(signal.SIGTERM)          # recorded: a supervisor asked the command to end
        assert received.exit_status() == 143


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
    from mmgen.runtime.run.simulate import load_result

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
    from mmgen.runtime.run.simulate import load_result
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
