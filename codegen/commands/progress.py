"""A slow step announced on a terminal: what ``mmgen generate`` and ``mmgen verify`` print while they work."""
from __future__ import annotations

import sys
import threading
import time


class Progress:
    """Prints a step's name when it has run for more than a second, on a terminal.

    Off a terminal (a log, a pipe, a test) it stays quiet, so that stderr
    holds only the one-line error, if any.
    """

    def __init__(self, stream=sys.stderr):
        self.stream = stream
        self._timer = None
        self._step = None
        self._started = None
        try:
            self.enabled = stream.isatty()
        except (AttributeError, ValueError):
            self.enabled = False

    def __call__(self, step: str):
        self.done()
        if not self.enabled:
            return
        self._step, self._started = step, time.perf_counter()
        self._timer = threading.Timer(1.0, self._announce)
        self._timer.daemon = True
        self._timer.start()

    def _announce(self):
        print(f"  ... {self._step}", file=self.stream, flush=True)

    def done(self):
        if self._timer:
            self._timer.cancel()
        self._timer = None
