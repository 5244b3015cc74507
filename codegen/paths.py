"""The one rule of which output paths are unusable as given: bad usage, before any work.

Both layers apply it: the generator to its output folder (``mmgen generate
--output``, the solver cache of ``--solver-dir``), the runtime commands to
every output they write (the runtime's output check, which adds what only
trying can tell: a folder that cannot be written, the environment).

A path is unusable as given (exit 2, the user must name another) when

- a folder is to be filled and the path is an existing file (or a dangling
  symbolic link), or a file is to be written and the path is a folder;
- a folder on the way is a file (``afile/sub``): nothing can be created under it;
- a name to be created on the way is longer than the file system allows
  (``os.pathconf(..., "PC_NAME_MAX")`` of the nearest existing folder), the
  atomic write's temporary beside a file included (mmgen.fileio);
- the whole path, as the system calls will see it (absolute: tempfile gives
  absolute temporaries on Python >= 3.12), with the longest name written
  under it, reaches ``PC_PATH_MAX``.

What it does not decide: permission, a read-only or full file system, I/O
errors, which only writing shows and which are the machine's (exit 3).
"""
from __future__ import annotations

import os
from pathlib import Path

from .fileio import temporary_name_length

# What a folder output holds when the caller does not list its names: mmgen
# writes names shorter than this (figures, CSV files, their temporaries).
FOLDER_NAMES_ALLOWANCE = 100


class OutputPathError(ValueError):
    """An output path that is unusable as given (``reason`` follows ``<option> <path>: ``)."""

    def __init__(self, path, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{shown_path(path)}: {reason}")

    def line(self, option: str) -> str:
        """The one line naming the option that gave the path."""
        return f"{option} {shown_path(self.path)}: {self.reason}"


def shown_path(path) -> str:
    """A path as messages print it: very long names shortened, so the message stays one line."""
    text = str(path)
    return text if len(text) <= 100 else f"{text[:60]}...{text[-20:]} ({len(text)} characters)"


def _limit(folder: Path, name: str, default: int) -> int:
    try:
        return os.pathconf(folder, name)
    except (OSError, ValueError):
        return default


def nearest_existing(path: Path) -> Path:
    """The longest leading part of ``path`` (absolute) that exists (a dangling link counts)."""
    for candidate in [path, *path.parents]:
        try:
            if candidate.exists() or candidate.is_symlink():
                return candidate
        except OSError:             # not searchable: look further up; writing will say why
            continue
    return Path(path.anchor or ".")


def _as_given(given, path: Path) -> Path:
    """``path`` relative to the working folder when the user gave a relative path."""
    return path if Path(given).is_absolute() else Path(os.path.relpath(path))


def _too_long(name: str, limit: int) -> str | None:
    size = len(os.fsencode(name))
    if size > limit:
        return f"the name {name[:20]}... is {size} bytes long, the file system allows {limit}"
    return None


def path_problem(given, *, folder: bool = False, inside=()) -> str | None:
    """Why ``given`` cannot be used as an output, worded to follow ``"<option> <path>: "``; None if it can.

    ``folder``: the path is a folder to create or fill, else a file to
    replace.  ``inside``: the relative names a folder output will hold (each
    with its temporary); without them :data:`FOLDER_NAMES_ALLOWANCE` bytes
    are kept for them.
    """
    path = Path(os.path.abspath(given))
    existing = nearest_existing(path)
    where = existing if existing.is_dir() else existing.parent
    name_max = _limit(where, "PC_NAME_MAX", 255)
    path_max = _limit(where, "PC_PATH_MAX", 4096)
    created = list(path.relative_to(existing).parts) if existing != path else []
    for part in created:
        problem = _too_long(part, name_max)
        if problem:
            return problem
    if folder:
        names = [Path(name) for name in inside]
        for name in names:
            for part in name.parts[:-1]:
                problem = _too_long(part, name_max)
                if problem:
                    return problem
        longest = max((len(os.fsencode(str(name.parent / "x"))) - 1
                       + max(len(os.fsencode(name.name)), temporary_name_length(name.name))
                       for name in names), default=FOLDER_NAMES_ALLOWANCE)
    else:
        if temporary_name_length(path.name) > name_max:
            return (f"the name {path.name[:20]}... is too long for the temporary file beside it "
                    f"({temporary_name_length(path.name)} bytes, the file system allows {name_max})")
        longest = 0
    size = len(os.fsencode(str(path))) + (1 + longest if longest else 0)
    if size >= path_max:
        inner = " with the names written in it" if longest else ""
        return f"the path{inner} is {size} bytes long, the file system allows {path_max - 1}"
    if existing == path:
        if folder and not path.is_dir():
            if path.is_symlink() and not path.exists():
                return "is a symbolic link to nothing, expected a folder (or a path that does not exist)"
            return "is a file, expected a folder (or a path that does not exist)"
        if not folder and path.is_dir():
            return "is a folder, expected a file name"
    elif not existing.is_dir():
        return f"{shown_path(_as_given(given, existing))} is not a folder"
    return None


def check_output(given, *, folder: bool = False, inside=()) -> None:
    """Raise :class:`OutputPathError` if ``given`` is unusable (:func:`path_problem`)."""
    problem = path_problem(given, folder=folder, inside=inside)
    if problem:
        raise OutputPathError(given, problem)


__all__ = ["path_problem", "check_output", "OutputPathError", "shown_path", "nearest_existing",
           "FOLDER_NAMES_ALLOWANCE"]
