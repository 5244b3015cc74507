"""Atomic file output: every file mmgen produces appears whole or not at all.

A file is written to a uniquely named temporary file in the target's own
folder (so the final rename never crosses a file system), flushed to disk,
then renamed over the target.  A crash, a second Ctrl-C, a full disk or two
processes writing the same target at once leave either the old file or the
new one, never a truncated mix; the temporary is removed on any failure.
The pattern is pip's ``adjacent_tmp_file`` (pip/_internal/utils/filesystem.py).
"""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


@contextmanager
def atomic_path(target: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; on success it replaces ``target``.

    The temporary keeps the target's suffix, so writers that choose a format
    from the name (``numpy.savez``, ``Figure.savefig``) keep choosing the same
    one.  The caller writes the temporary by any means; nothing is renamed if
    the body raises.
    """
    target = Path(target)
    prefix, suffix = _temporary_affixes(target.name)
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=prefix, suffix=suffix)
    os.close(fd)
    temporary = Path(name)
    try:
        yield temporary
        with open(temporary, "rb+") as handle:
            os.fsync(handle.fileno())
        os.chmod(temporary, 0o666 & ~_UMASK)
        os.replace(temporary, target)
    finally:
        if temporary.exists():
            temporary.unlink()


def _temporary_affixes(name: str) -> tuple[str, str]:
    return f".{name[:64]}.", Path(name).suffix


def temporary_name_length(name: str) -> int:
    """Bytes in the name of the temporary :func:`atomic_path` makes beside a file called ``name``."""
    prefix, suffix = _temporary_affixes(name)
    return len(os.fsencode(prefix)) + _RANDOM_CHARACTERS + len(os.fsencode(suffix))


_RANDOM_CHARACTERS = 8      # tempfile's random part of a name


def atomic_write_bytes(target: str | os.PathLike, data: bytes) -> None:
    with atomic_path(target) as temporary:
        temporary.write_bytes(data)


def atomic_write_text(target: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    atomic_write_bytes(target, text.encode(encoding))


def _read_umask() -> int:
    # Read once at import: os.umask can only be read by setting it, which is a
    # process-wide race once threads write files.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# mkstemp creates 0600 files; a result file gets the mode the user's umask gives.
_UMASK = _read_umask()
