"""How a run ended, in words: one table of statuses and the words each is printed as.

A run's ``status`` is one of :data:`STATUSES`.  Two texts show it, and both
are read by users, so both stay as they are, as two columns of one table:

- ``summary``: the run's summary and messages ("status: step size collapse: ...");
- ``row``: a campaign row's ``status`` column, stored in Parquet and printed by
  the campaign report and the tuner ("step collapse"); None for a status that
  never becomes a row (an interrupted run stores no row).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StatusWords:
    summary: str
    row: str | None


STATUS_TABLE = {
    "arrived": StatusWords("arrived", "arrived"),
    "end_time": StatusWords("time limit", "time limit"),
    "step_collapse": StatusWords("step size collapse", "step collapse"),
    "left_domain": StatusWords("outside the domain of L", "left the domain"),
    "interrupted": StatusWords("interrupted", None),
    "stalled": StatusWords("stalled", "stalled"),
    # At the time limit every robot is inside its target disk but some still move faster than
    # arrival_speed (a positive limit floor keeps the arms creeping): not a failure to get there,
    # and not "arrived" either, so it has a word of its own rather than "time limit".
    "settling": StatusWords("settling", "settling"),
    # a sampled run ([implementation]) ends where the plant leaves the domain of L (mmgen.runtime.run.contact)
    "contact": StatusWords("contact", "contact"),
    "speed_limit": StatusWords("speed limit exceeded", "speed limit"),
    "joint_limit": StatusWords("joint limit reached", "joint limit"),
}
STATUSES = tuple(STATUS_TABLE)
# The status in words, as the summary prints it.
STATUS_WORDS = {status: words.summary for status, words in STATUS_TABLE.items()}
# The status in words, as a campaign row stores it.
ROW_WORDS = {status: words.row for status, words in STATUS_TABLE.items() if words.row is not None}
