"""The outcome of a run: its data, its exact account, how it ended in words, its files.

One module per job:

- :mod:`.data`: :class:`SimulationResult` (samples, step rows, account, status) and :func:`load_result`;
- :mod:`.account`: :class:`RunAccount`, the whole-run extrema the integrator took, and the EXTREMA layout;
- :mod:`.terms`: which robots each avoidance value concerns, its weight in L, minima per robot and family;
- :mod:`.detour`: :class:`DetourRecord`, one detour taken or refused;
- :mod:`.status`: the statuses and their words (summary and campaign row), kept once;
- :mod:`.outcome`: the status and message of a run in words (arrived, stalled, collapsed, ...);
- :mod:`.build`: :func:`build_result`, the result of a run record (the run calls it);
- :mod:`.solution`: the solution interpolant; :mod:`.summary`: the summary text;
- :mod:`.files`: the .npz key table (with its format version) and the CSV tables.

The names of things in words (which robot, which body, which avoidance
function) come from mmgen.runtime.base.names, shared with the scenario checks.
"""
from __future__ import annotations

from mmgen.runtime.result.account import LYAPUNOV_RTOL, Extremum, RunAccount
from mmgen.runtime.result.build import build_result
from mmgen.runtime.result.data import SimulationResult, across_changes, load_result
from mmgen.runtime.result.detour import DetourRecord, detour_summary, taken_detours
from mmgen.runtime.result.files import FORMAT_VERSION
from mmgen.runtime.result.solution import Solution
from mmgen.runtime.result.status import ROW_WORDS, STATUS_TABLE, STATUS_WORDS, STATUSES
from mmgen.runtime.result.summary import FAMILY_NAMES
from mmgen.runtime.result.terms import avoidance_robots, family_minima, robot_clearances

__all__ = ["SimulationResult", "load_result", "RunAccount", "Extremum", "LYAPUNOV_RTOL", "build_result",
           "across_changes", "DetourRecord", "detour_summary", "taken_detours", "FORMAT_VERSION", "Solution",
           "STATUSES", "STATUS_WORDS", "ROW_WORDS", "STATUS_TABLE", "FAMILY_NAMES", "avoidance_robots",
           "family_minima", "robot_clearances"]
