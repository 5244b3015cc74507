"""Commands started as a terminal starts them, and waits on what they do, never on the clock.

A test that interrupts a command must know the command reached the point
it means to interrupt: a line it printed, its progress bar moving, a file
it wrote.  A sleep only guesses, and on a loaded machine guesses wrong.

``HANG_GUARD`` bounds every wait so that a broken product fails the test
instead of hanging the suite; it is never the thing a test asserts.
"""
from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import signal
import struct
import subprocess
import sys
import tempfile
import termios
import time
from pathlib import Path

HANG_GUARD = 600.0


def mmgen_command(*args) -> list:
    script = Path(sys.executable).parent / "mmgen"
    command = [str(script)] if script.exists() else [sys.executable, "-m", "mmgen.runtime.commands"]
    return command + [str(a) for a in args]


def sigint_as_in_a_terminal() -> None:
    """preexec_fn: SIGINT at its default, as in a terminal's foreground job.

    A process started in the background of a non-interactive shell (a CI
    script's ``pytest &``) has SIGINT ignored, and its children inherit that:
    without this reset a Ctrl-C sent by the test would never arrive.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def sigint_ignored() -> None:
    """preexec_fn: SIGINT ignored, as a shell starts ``command &`` in a script."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def start(command, *, preexec_fn=sigint_as_in_a_terminal, **kwargs) -> subprocess.Popen:
    """Popen with SIGINT really deliverable (see :func:`sigint_as_in_a_terminal`)."""
    return subprocess.Popen(command, preexec_fn=preexec_fn, **kwargs)


def wait_until(predicate, process: subprocess.Popen | None = None, what: str = "the event") -> None:
    """Poll ``predicate()`` until it holds; fail if ``process`` ends first (or at HANG_GUARD)."""
    deadline = time.monotonic() + HANG_GUARD
    while not predicate():
        if process is not None and process.poll() is not None:
            if predicate():
                return
            raise AssertionError(f"the command ended (exit {process.returncode}) before {what}")
        if time.monotonic() > deadline:
            raise AssertionError(f"no {what} after {HANG_GUARD:g} s: the command hangs")
        time.sleep(0.02)


def complete_lines(path: Path) -> int:
    """Lines of ``path`` that end in a newline (a line being appended is not one yet)."""
    try:
        return path.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


def signal_ignored(pid: int, signum: int) -> bool:
    """Whether process ``pid`` ignores ``signum`` (Linux: the SigIgn mask of /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigIgn:"):
            return bool(int(line.split()[1], 16) >> (signum - 1) & 1)
    raise AssertionError(f"no SigIgn line in /proc/{pid}/status")


# The position of mmgen.runtime.base.progress's bar: "...| 12.3/2e+04 [..."
BAR_POSITION = re.compile(r"\| ?([0-9.e+-]+)/[0-9.e+-]+ \[")


class OnTerminal:
    """A command whose stderr is a pseudo-terminal 100 columns wide, read as it runs.

    On a terminal the command draws its progress bar, which is the event the
    tests wait on ("the integrator has taken steps").  stdout goes to a file.
    """

    def __init__(self, command, *, cwd=None, env=None, preexec_fn=sigint_as_in_a_terminal, **kwargs):
        self.controller, terminal = pty.openpty()
        # a pseudo-terminal starts 0 columns wide; give it a real width as a terminal window would
        fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
        self._stdout = tempfile.TemporaryFile()
        try:
            self.process = start(command, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=self._stdout,
                                 stderr=terminal, preexec_fn=preexec_fn, **kwargs)
        finally:
            os.close(terminal)
        self._seen = b""
        self.closed = False

    @property
    def pid(self) -> int:
        return self.process.pid

    @property
    def text(self) -> str:
        return self._seen.decode("utf-8", "replace").replace("\r\n", "\n")

    def _read(self, timeout: float) -> bool:
        """Read what is there (waiting up to ``timeout``); False once the command closed the terminal."""
        if self.closed:
            return False
        if select.select([self.controller], [], [], timeout)[0]:
            try:
                chunk = os.read(self.controller, 65536)
            except OSError:          # EIO: every holder of the terminal's other end is gone
                chunk = b""
            if not chunk:
                self.closed = True
                os.close(self.controller)
                return False
            self._seen += chunk
        return True

    def read_until(self, predicate, what: str) -> str:
        """Read the terminal until ``predicate(text)`` holds; fail if the command ends first."""
        deadline = time.monotonic() + HANG_GUARD
        while not predicate(self.text):
            if not self._read(1.0):
                raise AssertionError(f"the command ended before {what}: {self.text}")
            if time.monotonic() > deadline:
                raise AssertionError(f"no {what} after {HANG_GUARD:g} s: {self.text}")
        return self.text

    def bar_moved(self, beyond: float = 0.0) -> str:
        """Wait until the progress bar shows a position > ``beyond``: the run has accepted steps up to there."""
        return self.read_until(lambda text: any(float(v) > beyond for v in BAR_POSITION.findall(text)),
                               f"the progress bar passed {beyond:g}")

    def pump(self, timeout: float = 0.0) -> None:
        """Read whatever the command drew (a full terminal would block it)."""
        self._read(timeout)

    def finish(self) -> tuple[int, str, str]:
        """Read to the end; (exit status, what the terminal showed, stdout)."""
        deadline = time.monotonic() + HANG_GUARD
        while self._read(1.0):
            if time.monotonic() > deadline:
                self.process.kill()
                raise AssertionError(f"the command did not end within {HANG_GUARD:g} s: {self.text}")
        status = self.process.wait(timeout=HANG_GUARD)
        self._stdout.seek(0)
        stdout = self._stdout.read().decode("utf-8", "replace")
        self._stdout.close()
        return status, self.text, stdout

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        if not self.closed:
            self.closed = True
            os.close(self.controller)
