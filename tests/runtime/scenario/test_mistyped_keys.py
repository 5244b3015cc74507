"""A mistyped key (issue 23, item 10): one line naming it with the nearest accepted key, not the
"missing" lines its absence would cause; a table that is really missing is still reported.

Run as a user runs it: `mmgen scenario --check` on the commented example with one word changed.
"""
from __future__ import annotations

import pytest

from mmgen.runtime.commands.campaign import example_text as campaign_example
from mmgen.runtime.commands.scenario import example_text

from support import run_mmgen


def _check(tmp_path, text: str, command=("scenario", "--check", "edited.toml")):
    (tmp_path / "edited.toml").write_text(text, encoding="utf-8")
    proc = run_mmgen(*command, cwd=tmp_path, timeout=300)
    return proc.returncode, [line for line in proc.stderr.splitlines() if line.strip()]


@pytest.mark.parametrize("old, new, line", [
    ("[weights]", "[weigths]",
     "edited.toml: top level: unknown key 'weigths' (did you mean 'weights'? expected one of:"),
    ("[run]", "[rnu]", "edited.toml: top level: unknown key 'rnu' (did you mean 'run'? expected one of:"),
    ("\nlinks", "\nlniks", "edited.toml: [geometry]: unknown key 'lniks' (did you mean 'links'? expected one of:"),
])
def test_a_mistyped_key_is_one_line_with_the_nearest_key(tmp_path, old, new, line):
    text = example_text()
    assert text.count(old) == 1
    status, lines = _check(tmp_path, text.replace(old, new))
    assert status == 2
    assert len(lines) == 1 and lines[0].startswith(line), lines       # no knock-on "missing" lines


def test_a_table_that_is_missing_without_a_near_miss_is_still_reported_per_weight(tmp_path):
    text = example_text()
    start = text.index("[weights]")
    end = text.index("\n[", start + 1)
    status, lines = _check(tmp_path, text[:start] + text[end + 1:])   # [weights] gone, nothing in its place
    assert status == 2
    assert any(line.startswith("edited.toml: [weights] alpha: missing") for line in lines), lines
    assert not any("did you mean" in line for line in lines)


def test_a_key_nothing_is_near_gets_no_suggestion(tmp_path):
    status, lines = _check(tmp_path, example_text().replace("[weights]", "[zzzzzz]"))
    assert status == 2
    assert lines[0].startswith("edited.toml: top level: unknown key 'zzzzzz' (expected one of:")
    assert any("[weights] alpha: missing" in line for line in lines)     # the absence is real: said


def test_a_campaign_file_gets_the_suggestion_too(tmp_path):
    text = campaign_example()
    assert text.count("[vary]\n") == 1
    status, lines = _check(tmp_path, text.replace("[vary]\n", "[vray]\n"),
                           command=("campaign", "edited.toml", "--output", "out"))
    assert status == 2
    assert any("unknown key 'vray' (did you mean 'vary'?" in line for line in lines), lines
