"""Numbers on the command line of the runtime commands: one rule for every option.

A number is written in ASCII decimal notation (``12``, ``-0.5``, ``1e-9``);
Python's own ``float`` and ``int`` also take Arabic-Indic or full-width digits,
underscores and surrounding spaces, which a user who typed them did not mean
as a number of ours.  Every value is checked against the option's range here,
so ``--seed -1``, ``--end-time -inf``, ``--rtol nan`` and ``--end-time ١٢``
all get the same one-line "expected ..., got '...'" and exit status 2.
"""
from __future__ import annotations

import argparse
import math
import re

_REAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|infinity|nan)", re.ASCII | re.I)
_INTEGER = re.compile(r"[+-]?\d+", re.ASCII)

# argparse takes "-inf" or "-1e3" for an option name unless told it looks like a negative number
NEGATIVE_VALUE = re.compile(r"^-(?:\d|\.\d|inf|nan)", re.I)

MAX_SEED = 2 ** 63 - 1


def accept_negative_values(parser) -> None:
    """Let ``--end-time -inf`` reach the option's check (which then refuses it in words)."""
    parser._negative_number_matcher = NEGATIVE_VALUE


def real(expected: str, low=None, low_open=True):
    """An argparse type: a finite ASCII decimal number above ``low``."""
    def parse(text: str) -> float:
        if not _REAL.fullmatch(text):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        value = float(text)
        if not math.isfinite(value) or (low is not None and (value <= low if low_open else value < low)):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text}")
        return value

    parse.__name__ = "number"
    return parse


def integer(minimum: int, maximum: int | None = None, expected: str | None = None):
    """An argparse type: an ASCII decimal integer in [minimum, maximum]."""
    expected = expected or f"an integer >= {minimum}" + (f" and <= {maximum}" if maximum is not None else "")

    def parse(text: str) -> int:
        if not _INTEGER.fullmatch(text):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        value = int(text)
        if value < minimum or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value

    parse.__name__ = "integer"
    return parse


positive = real("a positive number", low=0.0)
nonnegative = real("a number >= 0", low=0.0, low_open=False)
seed = integer(0, MAX_SEED, "an integer in 0..2^63-1")


def use_ascii_integers(parser, minimum_of: dict) -> None:
    """Replace the type of the options ``minimum_of`` names (dest -> minimum) by :func:`integer`."""
    for action in parser._actions:
        if action.dest in minimum_of:
            action.type = integer(minimum_of[action.dest])
