"""What ``mmgen verify`` refuses, and how it fails (issue 24, classes B, C and D).

- B: every numeric option takes its value through the one CLI rule: text that is not an ASCII
  decimal in the option's range is one line and exit 2, whatever the text;
- C: no usable C compiler (or no folder to build the solvers in) is one line and exit 3;
- D: work sizes that cannot fit are refused before any work (exit 2, naming the value and the
  bound), the RK4 states of Theorem 2 are summarised rather than kept (memory does not grow with
  --steps), and a MemoryError left over is one line and exit 3.

The command runs in-process (mmgen.runtime.commands.main.main) so that a refusal costs
microseconds; run_check is replaced by one that fails the test wherever only a refusal is expected.
"""
from __future__ import annotations

import contextlib
import io
import math
import re
import tempfile
import tracemalloc
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmgen import sampling, verify
from mmgen.commands import rules
from mmgen.commands import verify as verify_command
from mmgen.runtime.commands.main import _build_parser, main
from mmgen.shape import Shape
from mmgen.verify import theorem2

DEFAULT_SHAPE = Shape(4, 3, 7, 7)
SMALL = ["--robots", "1", "--links", "2", "--ellipses", "1", "--rods", "1", "--samples", "2", "--steps", "0"]


def _must_not_run(*args, **kwargs):
    raise AssertionError("the check ran: the input should have been refused before any work")


def run_verify(*args, check=_must_not_run):
    """(exit status, stderr lines) of ``mmgen verify ARGS`` run in-process, with run_check replaced by ``check``."""
    stderr, stdout = io.StringIO(), io.StringIO()
    with mock.patch.object(verify_command, "run_check", check), contextlib.redirect_stderr(stderr), \
            contextlib.redirect_stdout(stdout):
        status = main(["verify", *map(str, args)])
    return status, stderr.getvalue().strip().splitlines()


def accepted(option, text):
    """Whether the command's parser and its checks before any work take ``option text``."""
    parser, _ = _build_parser("verify")
    try:
        verify_command._validate(parser.parse_args([option, text]))
    except rules.UsageError:
        return False
    return True


# ------------------------------------------------------------ B: numbers through the one CLI rule

def ascii_integer(text):
    return text.isascii() and re.fullmatch(r"[+-]?[0-9]+", text) is not None


def ascii_real(text):
    """A finite ASCII decimal number as the rule defines it: what float() takes, minus
    underscores, spaces and non-ASCII digits (which float() also takes)."""
    if not text.isascii() or "_" in text or any(c.isspace() for c in text) or not text:
        return None
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


# option -> (integer?, smallest, largest or None for "Shape decides")
NUMERIC_OPTIONS = {
    "--seed": (True, 0, rules.MAX_SEED),
    "--steps": (True, 0, verify.MAX_STEPS),
    "--samples": (True, 1, verify.max_samples(DEFAULT_SHAPE)),
    "--robots": (True, 1, None),
    "--links": (True, 1, None),
    "--ellipses": (True, 0, None),
    "--rods": (True, 0, None),
    "--dt": (False, 0.0, None),
    "--tolerance": (False, 0.0, None),
}


def texts(option):
    integer, low, high = NUMERIC_OPTIONS[option]
    near = [low, high if high is not None else 10 ** 6]
    return st.one_of(
        st.text(max_size=8),
        st.from_regex(r"[ +-]?[0-9٠-٩０-９_.eE ]{1,5}( )?", fullmatch=True),
        st.sampled_from(["-1", "３", "０.０５", " 2 ", "+2", "2**200", "nan", "inf", "-inf", "0", "1e-400",
                         "1e400", "0x10", "1_0", "١٢", "", "--", "-K", str(2 ** 63), str(2 ** 200)]),
        st.integers(-10, 10 ** 20).map(str),
        st.one_of(*[st.integers(v - 3, v + 3).map(str) for v in near]),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
    )


def in_range(option, text):
    integer, low, high = NUMERIC_OPTIONS[option]
    if integer:
        if not ascii_integer(text):
            return False
        value = int(text)
        return value >= low and (high is None or value <= high)
    value = ascii_real(text)
    return value is not None and value > low


@pytest.mark.parametrize("option", NUMERIC_OPTIONS)
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_a_numeric_option_takes_only_an_ascii_decimal_in_range(option, data):
    text = data.draw(texts(option), label="text")
    if in_range(option, text):
        if NUMERIC_OPTIONS[option][2] is None and NUMERIC_OPTIONS[option][0]:
            return          # a shape option in range: Shape's own bounds decide (test_shape_bounds.py)
        assert accepted(option, text), (option, text)
        return
    status, lines = run_verify(option, text)
    assert status == 2, (option, text, lines)
    assert len(lines) == 1 and lines[0].startswith("mmgen verify: error: "), (option, text, lines)


@pytest.mark.parametrize("option, value", [
    ("--seed", "-1"), ("--seed", "３"), ("--steps", "３"), ("--dt", "０.０５"), ("--seed", " 2 "),
    ("--seed", "2**200"), ("--tolerance", "nan"), ("--samples", "0"), ("--steps", str(2 ** 200)),
    ("--steps", "1000000001"), ("--dt", "1e400"), ("--tolerance", "-1e-9"),
])
def test_the_issues_numbers_are_one_line_and_exit_2(option, value):
    status, lines = run_verify(option, value)
    assert status == 2 and len(lines) == 1 and f"argument {option}" in lines[0], lines


# ------------------------------------------------------------ C: no compiler, no folder: exit 3

@pytest.mark.parametrize("environment, needle", [
    ({"CC": "/nonexistent"}, "$CC is '/nonexistent'"),
    ({"CC": "false"}, "false failed on"),
    ("no compiler on PATH", "no C compiler found"),
])
def test_no_working_compiler_is_one_line_and_exit_3(environment, needle, monkeypatch, tmp_path):
    if environment == "no compiler on PATH":
        (tmp_path / "empty-bin").mkdir()
        monkeypatch.delenv("CC", raising=False)
        monkeypatch.setenv("PATH", str(tmp_path / "empty-bin"))
    else:
        for name, value in environment.items():
            monkeypatch.setenv(name, value)
    status, lines = run_verify(*SMALL, check=verify.run_check)
    assert status == 3, lines
    assert len(lines) == 1 and lines[0].startswith("mmgen verify: error: ") and needle in lines[0], lines


def test_no_folder_for_the_solvers_is_one_line_and_exit_3(monkeypatch, tmp_path):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "missing"))
    status, lines = run_verify(*SMALL, check=verify.run_check)
    assert status == 3, lines
    assert len(lines) == 1 and "cannot create a temporary folder for the solvers" in lines[0], lines


# ------------------------------------------------------------ D: work sizes

def test_samples_that_cannot_fit_are_refused_naming_the_value_and_the_bound():
    bound = verify.max_samples(DEFAULT_SHAPE)
    status, lines = run_verify("--samples", "1000000000")
    assert status == 2 and len(lines) == 1, lines
    assert "--samples 1000000000" in lines[0] and f"at most {bound} fit" in lines[0], lines
    assert accepted("--samples", str(bound)) and not accepted("--samples", str(bound + 1))
    # the bound follows the shape: 40 robots hold far more per state
    status, lines = run_verify("--robots", "40", "--samples", str(bound))
    assert status == 2 and f"at most {verify.max_samples(Shape(40, 3, 7, 7))} fit" in lines[0], lines


def test_the_bounds_are_in_help():
    parser, _ = _build_parser("verify")
    text = " ".join(parser.format_help().split())
    assert f"at most {verify.MAX_STEPS}" in text and "2 GiB" in text
    assert f"({verify.max_samples(DEFAULT_SHAPE)} there" in text


def test_memory_left_over_is_one_line_and_exit_3():
    def out_of_memory(*args, **kwargs):
        raise MemoryError

    status, lines = run_verify(*SMALL, check=out_of_memory)
    assert status == 3 and len(lines) == 1 and "out of memory" in lines[0], lines


def test_theorem_2_memory_does_not_grow_with_the_steps(make_solver):
    """The RK4 states are summarised as they are visited: 400 steps hold what 4 do."""
    shape = Shape(1, 2, 1, 1)
    exact, printed = make_solver(1, 2, 1, 1), make_solver(1, 2, 1, 1, controller="printed")
    p, states = sampling.random_problem(shape, seed=0, states=20)
    states = np.array(states)

    def peak(steps):
        tracemalloc.start()
        row = theorem2._theorem2_row("printed", printed, exact, states, np.array(p), shape, steps, 0.05, 1e-8)
        held = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return held, row

    few, _ = peak(4)
    many, row = peak(400)
    assert row.samples > 20 * 100          # the solutions did take the steps
    # keeping them would hold states, xdot, gradient and products: 4 x 8000 x 9 x 8 B = 2.3 MB
    assert many - few < 200_000, (few, many)
