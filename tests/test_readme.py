"""Every code block of README.md, run as a reader would run it.

Each fenced block is extracted and run in its own empty folder (with copies of
``examples/`` and ``generated/`` for the commands that use them):

- ``sh``: every command, in order, must exit 0.  ``.venv/bin/X`` is this
  environment's ``X``.  Two kinds of command are not run here, and only these:
  creating the venv and ``pip install`` (this suite runs from such an install;
  ``.ci/run`` does exactly those steps from a clean clone) and the test
  command itself (it is what is running);
- ``python``: run with this interpreter;
- ``toml``: a scenario, which ``mmgen scenario --check`` must accept (a
  fragment, without ``[[robot]]`` tables, must be valid TOML);
- ``c``: compiled against the checked-in solver's header, warning-free;
- a block without a language starting ``mmgen-params`` is the layout of the
  ``export-params`` file: its keywords must be those of a file the command
  writes, in the same order; other blocks without a language show a
  program's output and are not run.

A block can be left out only by a line ``<!-- readme-test: skip BECAUSE -->``
right before it, with a reason; the skipped blocks are listed by the test.
"""
from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
BIN = Path(sys.executable).parent

SETUP = [re.compile(r"python3 -m venv \.venv"), re.compile(r"\.venv/bin/pip install \S+")]
SELF = ".venv/bin/python -m pytest -q"


SKIP = re.compile(r"<!-- readme-test: skip (.+\S) -->")


def readme_blocks():
    """(line number, language, text, reason to skip or None) of every fenced block."""
    blocks, lines = [], README.read_text(encoding="utf-8").splitlines()
    k = 0
    while k < len(lines):
        match = re.match(r"^```(\S*)\s*$", lines[k])
        if match:
            end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
            skip = SKIP.fullmatch(lines[k - 1].strip()) if k else None
            blocks.append((k + 1, match.group(1), "\n".join(lines[k + 1:end]) + "\n",
                           skip.group(1) if skip else None))
            k = end
        k += 1
    return blocks


BLOCKS = readme_blocks()


def test_the_readme_has_the_blocks_this_test_knows_how_to_run():
    assert BLOCKS and {language for _, language, _, _ in BLOCKS} <= {"sh", "python", "toml", "c", ""}
    skipped = [(line, reason) for line, _, _, reason in BLOCKS if reason]
    assert len(skipped) <= 3, skipped           # the tuning section's, see the module docstring


@pytest.fixture
def workdir(tmp_path, solver_dir):
    for folder in ("examples", "generated"):
        shutil.copytree(REPO / folder, tmp_path / folder, ignore=shutil.ignore_patterns("build", "__pycache__"))
    env = dict(os.environ, MMGEN_CACHE_DIR=str(solver_dir), PATH=f"{BIN}{os.pathsep}{os.environ['PATH']}")
    return tmp_path, env


def _commands(text: str):
    """Each command of an sh block as an argument list (comments dropped, ``&&`` chains split)."""
    for line in text.splitlines():
        words = shlex.split(line, comments=True)
        command = []
        for word in words + ["&&"]:
            if word == "&&":
                if command:
                    yield command
                command = []
            else:
                command.append(word)


def _run_sh(text: str, cwd: Path, env: dict) -> list[str]:
    ran = []
    for command in _commands(text):
        joined = " ".join(command)
        if any(pattern.fullmatch(joined) for pattern in SETUP) or joined == SELF:
            continue
        if command[0] == "cmake" and shutil.which("cmake") is None:
            ran.append(f"(skipped, no cmake) {joined}")
            continue
        if command[0].startswith(".venv/bin/"):
            command[0] = str(BIN / command[0][len(".venv/bin/"):])
        elif command[0] == "mmgen":
            command[0] = str(BIN / "mmgen")
        proc = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, f"README command {joined!r} exited {proc.returncode}:\n{proc.stderr[-2000:]}"
        ran.append(joined)
    return ran


@pytest.mark.parametrize("line, language, text, skip", BLOCKS,
                         ids=[f"line{line}-{lang or 'text'}" for line, lang, _, _ in BLOCKS])
def test_readme_block_runs(line, language, text, skip, workdir):
    if skip:
        pytest.skip(f"README line {line}: {skip}")
    cwd, env = workdir
    if language == "sh":
        assert _run_sh(text, cwd, env)
    elif language == "python":
        proc = subprocess.run([sys.executable, "-c", text], cwd=cwd, env=env, capture_output=True, text=True,
                              timeout=900)
        assert proc.returncode == 0, proc.stderr[-3000:]
    elif language == "toml" and "[[robot]]" not in text:
        import tomllib

        assert isinstance(tomllib.loads(text), dict)
    elif language == "toml":
        (cwd / "block.toml").write_text(text, encoding="utf-8")
        proc = subprocess.run([str(BIN / "mmgen"), "scenario", "--check", "block.toml"], cwd=cwd, env=env,
                              capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr
    elif language == "c":
        compiler = shutil.which("cc") or shutil.which("gcc")
        if compiler is None:
            pytest.skip("no C compiler")
        (cwd / "block.c").write_text(text)
        proc = subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-c",
                               "-I", str(cwd / "generated" / "mm_N4_n3_q7_z7"), "block.c", "-o", "block.o"],
                              cwd=cwd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
    elif not text.startswith("mmgen-params"):
        pytest.skip(f"README line {line}: the output of a program, shown (not a command)")
    else:
        from mmgen.runtime.scenario.paper import paper_scenario
        from mmgen.runtime.scenario.params_file import format_export

        written = [line.split("#", 1)[0].split() for line in format_export(paper_scenario()).splitlines()]
        keywords = [words[0] for words in written if words and not re.match(r"[-+0-9.]", words[0])]
        documented = [row.split()[0] for row in text.splitlines() if row.strip()]
        assert documented == keywords


def test_mmgen_layout_is_there_right_after_import_mmgen():
    """The README's `mmgen.layout.parameter_layout(...)`, in a fresh interpreter with nothing else imported."""
    proc = subprocess.run([sys.executable, "-c", "import mmgen; print(mmgen.layout.parameter_layout("
                           "mmgen.Shape(4, 3, 7, 7)).size)"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and proc.stdout.strip() == "691", proc.stderr
