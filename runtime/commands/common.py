"""What several commands do the same way.

:func:`write_output`: a command's text file written atomically with Ctrl-C and
SIGTERM held until it is whole, and an OSError turned into the one line and
exit status 3 every command gives for a file it cannot write.
"""
from __future__ import annotations

import sys
from pathlib import Path

from mmgen import exits


def write_output(command: str, path, text: str, *, prepare: bool = False) -> int | None:
    """Write ``text`` to ``path``; None once it is there, else exits.ENVIRONMENT after one line on stderr.

    The file is replaced atomically (an old one stays whole until the new one
    is), and SIGINT/SIGTERM that come while it is written are held and
    delivered once it is (:func:`mmgen.runtime.base.signals.signals_deferred`).
    ``prepare``: create its missing folders first (:func:`mmgen.runtime.base.outputs.prepare`).
    The line: ``mmgen COMMAND: error: cannot write PATH: REASON``.
    """
    from mmgen.fileio import atomic_write_text
    from mmgen.runtime.base.outputs import prepare as prepared
    from mmgen.runtime.base.signals import signals_deferred

    path = Path(path)
    try:
        with signals_deferred():
            atomic_write_text(prepared(path) if prepare else path, text)
    except OSError as exc:
        print(f"mmgen {command}: error: cannot write {path}: {exc.strerror or exc}", file=sys.stderr)
        return exits.ENVIRONMENT
    return None


def out_of_memory(command: str) -> int:
    """The one line for a MemoryError no check foresaw, and exits.ENVIRONMENT (the machine's memory)."""
    print(f"mmgen {command}: error: out of memory (the run's rows, or the figures, do not fit in this "
          f"machine's memory: a coarser output_interval or a shorter end_time keeps fewer)", file=sys.stderr)
    return exits.ENVIRONMENT
