"""The command-line rules every ``mmgen`` command shares: usage errors, numbers, shape options.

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

from mmgen import exits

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


positive_integer = integer(1)
count = integer(0)

EXIT_STATUS_HELP = ("exit status: 0 done, 1 ran but did not converge, 2 bad input or usage, "
                    "3 environment (no C compiler, a file or folder that cannot be read or written)")

# The one output policy of every command, printed at the end of each one's --help.
OUTPUT_POLICY_HELP = ("outputs: a file the command writes is replaced (atomically) if it exists, and missing "
                      "folders are created; work that --resume continues (a campaign folder's rows, a tuning "
                      "journal) is never thrown away: without --resume (or, for tune, --force to start over) the "
                      "command refuses it")


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit status mmgen.exits.USAGE (2)."""

    status = exits.USAGE


def link_counts(text: str):
    """--links: n, or n for each robot (``3,3,1,2``: a tuple, which Shape checks against --robots;
    all equal is that n)."""
    counts = tuple(positive_integer(part) for part in text.split(","))     # ASCII decimals only, as every count
    return counts[0] if len(counts) == 1 else counts        # a list's length is Shape's to check


link_counts.__name__ = "links"


class Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are :class:`UsageError` (one line, exit 2), not SystemExit."""

    def error(self, message):
        raise UsageError(message)


def add_shape_arguments(parser, default_ellipses=7, default_rods=7):
    """--robots, --links, --ellipses, --rods: shared by every command that builds a solver."""
    parser.add_argument("--robots", "-N", type=positive_integer, default=4, metavar="N",
                        help="number of robots N (default 4)")
    parser.add_argument("--links", "-n", type=link_counts, default=3, metavar="n",
                        help="links per robot n (default 3), or one per robot, comma-separated "
                             "(3,3,1,2: robots with different numbers of links)")
    parser.add_argument("--ellipses", "-q", type=count, default=default_ellipses, metavar="q",
                        help=f"elliptical obstacles q (default {default_ellipses})")
    parser.add_argument("--rods", "-z", type=count, default=default_rods, metavar="z",
                        help=f"rod obstacles z (default {default_rods})")
