"""Hostile scenario files: one clear line for every file that is not a scenario, never another exception.

The classes of issue 9 held here:

- files that are not UTF-8 TOML, too deep, not files at all: one line each (item 6);
- any value anywhere in a scenario: a Scenario or a ScenarioError of one-line
  problems, never another exception; an accepted scenario has L(x0) and every
  avoidance value finite and the avoidance values > 0 (items 5, 6);
- values that overflow L: the term is named (item 5).
"""
from __future__ import annotations

import codecs
import copy
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from mmgen.runtime.scenario import ScenarioError, checks
from mmgen.runtime.commands.scenario import example_text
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


def _nested(inner):
    """Arrays and tables of ``inner`` values: what a TOML value can hold."""
    return st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=4), inner, max_size=3))


toml_values = st.recursive(
    st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(), st.just(10 ** 400),
              st.just(-(10 ** 400)), st.sampled_from([1e308, -1e308, 5e-324, 1e-300, 0.0, -0.0]),
              st.booleans(), st.text(max_size=8)),
    _nested,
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
