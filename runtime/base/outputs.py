"""Where a command writes, checked before it starts working; one overwrite policy.

The policy, the same for every mmgen command: an output file that exists is
replaced, atomically (mmgen.fileio: a reader sees the old file or the new one,
never a part); missing folders on the way to an output are created; an
output is never one of the command's input files, nor another of its outputs.

:func:`output_problems` finds, before any computing, every output that could
not be written: a path unusable as given (mmgen.paths, the rule the generator
applies to its folder too: a name or a whole path too long for the file
system, a folder where a file is to go or a file where a folder is, a path
through a file), the same file twice, an input given as an output (all bad
usage, exit 2), a folder that
cannot be written (permission, read-only file system, no space: the
environment, exit 3).  Writability is probed by creating and removing a
temporary file in the nearest existing folder, which is what the atomic
write will do.
"""
from __future__ import annotations

import errno
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from mmgen.exits import ENVIRONMENT, USAGE
from mmgen.paths import nearest_existing, path_problem

from mmgen.paths import shown_path as _shown

_USAGE_ERRORS = {errno.ENAMETOOLONG, errno.ENOTDIR, errno.EISDIR, errno.ELOOP, errno.EINVAL}


@dataclass(frozen=True)
class Output:
    """One thing a command writes: a file, or a folder it fills (``folder=True``)."""

    option: str                 # how the user named it, e.g. "--output" or "--plots"
    path: Path
    folder: bool = False


@dataclass(frozen=True)
class OutputProblem:
    line: str
    exit_status: int


def _one(output: Output) -> OutputProblem | None:
    where = f"{output.option} {_shown(output.path)}"
    problem = path_problem(output.path, folder=output.folder)      # the path as given: bad usage
    if problem:
        return OutputProblem(f"{where}: {problem}", USAGE)
    path = Path(os.path.abspath(output.path))
    existing = nearest_existing(path)
    folder = existing if existing.is_dir() else existing.parent
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".mmgen-write-probe.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        status = USAGE if exc.errno in _USAGE_ERRORS else ENVIRONMENT
        return OutputProblem(f"{where}: cannot write in {_shown(_as_given(output.path, folder))}: "
                             f"{exc.strerror}", status)
    return None


def _as_given(given: Path, path: Path) -> Path:
    """``path`` relative to the working folder when the user gave a relative path."""
    return path if Path(given).is_absolute() else Path(os.path.relpath(path))


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.abspath(a) == os.path.abspath(b)


def output_problems(outputs: list[Output], inputs=()) -> list[OutputProblem]:
    """Every output of ``outputs`` that could not be written, one line each (empty: all can)."""
    problems = []
    for k, output in enumerate(outputs):
        for source in inputs:
            if source is not None and _same(output.path, Path(source)):
                problems.append(OutputProblem(f"{output.option} {_shown(output.path)}: is an input of this "
                                              f"command; writing it would replace the input", USAGE))
                break
        else:
            for other in outputs[:k]:
                if not output.folder and not other.folder and _same(output.path, other.path):
                    problems.append(OutputProblem(f"{output.option} {_shown(output.path)}: is also "
                                                  f"{other.option}; give each output its own file", USAGE))
                    break
            else:
                problem = _one(output)
                if problem:
                    problems.append(problem)
    return problems


def exit_status(problems: list[OutputProblem]) -> int:
    """Bad usage (2) if any problem is one, else the environment (3)."""
    return USAGE if any(p.exit_status == USAGE for p in problems) else ENVIRONMENT


def prepare(path, folder: bool = False) -> Path:
    """Create the missing folders of an output (the policy above); returns the path."""
    path = Path(path)
    (path if folder else path.parent).mkdir(parents=True, exist_ok=True)
    return path
