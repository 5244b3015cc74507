"""A progress bar for long runs that stays quiet when nobody is watching.

``progress_bar(total, description)`` is a context manager whose ``update``
takes the position reached (e.g. the simulated time), not an increment,
because an integrator knows where it is, not how far its last step went.
The bar draws on stderr only when stderr is a terminal: in pipes, logs, CI
and tests it prints nothing at all.
"""
from __future__ import annotations

import math
import sys

from tqdm import tqdm


class ProgressBar:
    """A tqdm bar driven by absolute positions in [0, total]."""

    def __init__(self, total: float, description: str, stream=None):
        stream = stream if stream is not None else sys.stderr
        self.total = float(total)
        if not math.isfinite(self.total) or self.total <= 0:
            raise ValueError(f"progress total must be a positive finite number, got {total!r}")
        self._bar = tqdm(
            total=self.total,
            desc=description,
            file=stream,
            disable=not _is_terminal(stream),
            leave=False,
            dynamic_ncols=True,
            mininterval=0.2,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.3g}/{total:.3g} [{elapsed}<{remaining}]",
        )
        self.position = 0.0

    def update(self, to_value: float) -> None:
        """Move the bar to `to_value` (clipped to [0, total]; going back is allowed)."""
        value = min(max(float(to_value), 0.0), self.total)
        step = value - self.position
        self.position = value
        if step:
            self._bar.update(step)

    def close(self) -> None:
        self._bar.close()

    @property
    def enabled(self) -> bool:
        return not self._bar.disable

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _is_terminal(stream) -> bool:
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except (ValueError, OSError):      # a closed or detached stream
        return False


def progress_bar(total: float, description: str, stream=None) -> ProgressBar:
    """A context manager with ``.update(to_value)``; silent unless `stream` (stderr) is a terminal."""
    return ProgressBar(total, description, stream)
