"""The progress bar: drawn on a terminal, silent on a pipe, driven by absolute positions."""
from __future__ import annotations

import io
import subprocess
import sys

import pytest

from mmgen.runtime.base.progress import progress_bar
from support import OnTerminal

# A child that moves a bar over simulated time 0..10: to 5, then to 10.  tqdm
# redraws at most every `mininterval` seconds, so before each move the child
# lets that much time pass: a loaded machine only lengthens the pause, so
# both positions are drawn however slow the machine (a child that moved
# every 0.02 s drew 10/10 only when a redraw happened to fall on the last move).
CHILD = """
import time
from mmgen.runtime.base.progress import progress_bar
with progress_bar(10.0, "simulating") as bar:
    pause = 2 * bar._bar.mininterval if bar.enabled else 0.0
    for position in (5.0, 10.0):
        time.sleep(pause)
        bar.update(position)
print("done")
"""


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_silent_when_stderr_is_a_pipe():
    result = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert result.stdout == "done\n"
    assert result.stderr == ""


def test_drawn_when_stderr_is_a_terminal():
    child = OnTerminal([sys.executable, "-c", CHILD])
    try:
        status, text, stdout = child.finish()
    finally:
        child.kill()
    assert status == 0 and stdout == "done\n", text
    assert "simulating" in text
    assert "50%" in text and "5/10" in text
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
