"""Every code block of README.md and of the documentation pages docs/*.md, run as a reader would run it.

A reader follows a page from top to bottom in one folder, so each page's fenced
blocks run in order in one empty folder of their own (with copies of
``examples/`` and ``generated/``, as in the repository root): a block may use
the files an earlier block of its page wrote, and a page that reuses one file
name for two different files fails here as it would for the reader.

- ``sh``: every command, in order, must exit 0.  ``.venv/bin/X`` is this
  environment's ``X``, and so is a bare ``mmgen`` (this environment is on PATH,
  as activating the venv does).  Three kinds of command are not run here, and
  only these: creating the venv and ``pip install`` (this suite runs from such an
  install; ``.ci/run`` does exactly those steps from a clean clone), activating
  it, and the test command itself (it is what is running);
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
An indented code block (four spaces) would escape all this, so there is none:
every code block is fenced.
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
DOCUMENTS = [README, *sorted((REPO / "docs").glob("*.md"))]
BIN = Path(sys.executable).parent

SETUP = [re.compile(r"python3 -m venv \.venv"), re.compile(r"\.venv/bin/pip install \S+"),
         re.compile(r"\. \.venv/bin/activate")]
SELF = ".venv/bin/python -m pytest -q"


SKIP = re.compile(r"<!-- readme-test: skip (.+\S) -->")


def _name(document: Path) -> str:
    return str(document.relative_to(REPO))


def readme_blocks(document: Path = README):
    """(line number, language, text, reason to skip or None) of every fenced block of ``document``."""
    blocks, lines = [], document.read_text(encoding="utf-8").splitlines()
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


BLOCKS = {_name(document): readme_blocks(document) for document in DOCUMENTS}


def test_the_documents_have_only_blocks_this_test_knows_how_to_run():
    languages = {language for blocks in BLOCKS.values() for _, language, _, _ in blocks}
    assert BLOCKS["README.md"] and languages <= {"sh", "python", "toml", "c", ""}
    skipped = [(name, line, reason) for name, blocks in BLOCKS.items() for line, _, _, reason in blocks if reason]
    assert len(skipped) <= 9, skipped           # searches of minutes or hours, clusters (listed in the test output)


def indented_code_blocks(document: Path) -> list[int]:
    """Lines where Markdown starts an indented code block: 4 spaces after a blank line, outside a
    fence and not continuing a list item."""
    found, fenced, in_list, previous = [], False, False, ""
    for number, line in enumerate(document.read_text(encoding="utf-8").splitlines(), 1):
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced:
            if re.match(r"\s*([-*+]|\d+\.)\s", line):
                in_list = True
            elif line.strip() and not line.startswith(" "):
                in_list = False
            if line.startswith("    ") and line.strip() and not previous.strip() and not in_list:
                found.append(number)
        previous = line
    return found


@pytest.mark.parametrize("document", DOCUMENTS, ids=_name)
def test_every_code_block_is_fenced_so_that_it_is_run(document):
    assert indented_code_blocks(document) == [], f"{_name(document)}: indented code blocks at these lines"


@pytest.fixture
def workdir(tmp_path, solver_dir, request):
    name = request.node.callspec.params.get("name", "README.md")
    runnable = "".join(text for _, _, text, skip in BLOCKS.get(name, []) if not skip)
    folders = ("examples", "generated") + (("benchmarks",) if "benchmarks/" in runnable else ())
    for folder in folders:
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
            ran.append(f"(this environment: not run) {joined}")
            continue
        if command[0] == "cmake" and shutil.which("cmake") is None:
            ran.append(f"(skipped, no cmake) {joined}")
            continue
        command = [command[0]] + [word for part in command[1:]        # the shell's globs, as sh expands them
                                  for word in (sorted(str(Path(m).relative_to(cwd)) for m in cwd.glob(part))
                                               if "*" in part else [part])]
        if command[0].startswith(".venv/bin/"):
            command[0] = str(BIN / command[0][len(".venv/bin/"):])
        elif command[0] == "mmgen":
            command[0] = str(BIN / "mmgen")
        proc = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, f"README command {joined!r} exited {proc.returncode}:\n{proc.stderr[-2000:]}"
        ran.append(joined)
    return ran


def _run_block(name, line, language, text, cwd, env) -> str:
    """Run one block in ``cwd``; what was run, for the test's record ('' for a block only shown)."""
    where = f"{name} line {line}"
    if language == "sh":
        ran = _run_sh(text, cwd, env)
        assert ran, f"{where}: an sh block with no command run"
        return "; ".join(ran)
    if language == "python":
        proc = subprocess.run([sys.executable, "-c", text], cwd=cwd, env=env, capture_output=True, text=True,
                              timeout=900)
        assert proc.returncode == 0, f"{where}:\n{proc.stderr[-3000:]}"
        return "python"
    if language == "toml" and "[[robot]]" not in text:
        import tomllib

        assert isinstance(tomllib.loads(text), dict), where
        return "toml fragment"
    if language == "toml":
        (cwd / "block.toml").write_text(text, encoding="utf-8")
        proc = subprocess.run([str(BIN / "mmgen"), "scenario", "--check", "block.toml"], cwd=cwd, env=env,
                              capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, f"{where}: {proc.stderr}"
        return "scenario checked"
    if language == "c":
        compiler = shutil.which("cc") or shutil.which("gcc")
        assert compiler is not None, "no C compiler (.ci/run installs one)"
        (cwd / "block.c").write_text(text)
        proc = subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-c",
                               "-I", str(cwd / "generated" / "mm_N4_n3_q7_z7"), "block.c", "-o", "block.o"],
                              cwd=cwd, capture_output=True, text=True)
        assert proc.returncode == 0, f"{where}: {proc.stderr}"
        return "C compiled"
    if not text.startswith("mmgen-params"):
        return ""                                   # the output of a program, shown (not a command)
    from mmgen.runtime.scenario.paper import paper_scenario
    from mmgen.runtime.scenario.params_file import format_export

    written = [row.split("#", 1)[0].split() for row in format_export(paper_scenario()).splitlines()]
    keywords = [words[0] for words in written if words and not re.match(r"[-+0-9.]", words[0])]
    documented = [row.split()[0] for row in text.splitlines() if row.strip()]
    assert documented == keywords, where
    return "parameter file layout"


@pytest.mark.parametrize("name", [name for name, blocks in BLOCKS.items() if blocks])
def test_a_documents_blocks_run_in_order_in_one_folder(name, workdir):
    cwd, env = workdir
    record = []
    for line, language, text, skip in BLOCKS[name]:
        if skip:
            record.append(f"line {line}: skipped ({skip})")
            continue
        record.append(f"line {line}: {_run_block(name, line, language, text, cwd, env) or 'shown'}")
    print("\n".join(record))
    assert any(not entry.endswith(("shown", ")")) for entry in record), f"{name}: no block was run"


def test_mmgen_layout_is_there_right_after_import_mmgen():
    """The README's `mmgen.layout.parameter_layout(...)`, in a fresh interpreter with nothing else imported."""
    proc = subprocess.run([sys.executable, "-c", "import mmgen; print(mmgen.layout.parameter_layout("
                           "mmgen.Shape(4, 3, 7, 7)).size)"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and proc.stdout.strip() == "733", proc.stderr
