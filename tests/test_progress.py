"""The progress bar: drawn on a terminal, silent on a pipe, driven by absolute positions."""
from __future__ import annotations

import fcntl
import io
import os
import pty
import select
import struct
import subprocess
import sys
import termios

import pytest

from mmgen.runtime.progress import progress_bar

# A child that walks a bar over simulated time 0..10 in 20 updates.
CHILD = """
import time
from mmgen.runtime.progress import progress_bar
with progress_bar(10.0, "simulating") as bar:
    for k in range(21):
        bar.update(k / 2)
        time.sleep(0.02)
print("done")
"""


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_silent_when_stderr_is_a_pipe():
    result = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout == "done\n"
    assert result.stderr == ""


def test_drawn_when_stderr_is_a_terminal():
    controller, terminal = pty.openpty()
    # a pseudo-terminal starts 0 columns wide; give it a real width as a terminal window would
    fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    child = subprocess.Popen([sys.executable, "-c", CHILD], stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=terminal)
    os.close(terminal)
    seen = b""
    while select.select([controller], [], [], 30)[0]:
        try:
            chunk = os.read(controller, 4096)
        except OSError:          # the child closed its end
            break
        if not chunk:
            break
        seen += chunk
    os.close(controller)
    assert child.wait(timeout=30) == 0
    text = seen.decode("utf-8", "replace")
    assert "simulating" in text
    assert "100%" in text and "10/10" in text


def test_update_takes_positions_not_increments():
    stream = FakeTerminal()
    with progress_bar(8.0, "run", stream=stream) as bar:
        assert bar.enabled
        bar.update(2.0)
        bar.update(2.0)          # same position again: no progress
        assert bar.position == 2.0
        bar.update(6.0)
        assert bar.position == 6.0
        assert bar._bar.n == 6.0     # what tqdm itself counts
        bar.update(3.0)          # going back is allowed (a retried stretch)
        assert bar._bar.n == 3.0
        bar.update(99.0)         # clipped to the total
        assert bar.position == 8.0 and bar._bar.n == 8.0
    assert "run" in stream.getvalue()


def test_disabled_stream_gets_nothing():
    stream = io.StringIO()       # not a terminal
    with progress_bar(5.0, "run", stream=stream) as bar:
        assert not bar.enabled
        bar.update(5.0)
    assert stream.getvalue() == ""


@pytest.mark.parametrize("total", [0.0, -1.0, float("nan"), float("inf")])
def test_total_must_be_positive_and_finite(total):
    with pytest.raises(ValueError, match="positive finite"):
        progress_bar(total, "run", stream=io.StringIO())
