"""What a new scenario gets: the limit floor eps of (F_i + eps) R_i^lim and the detours setting.

The random builder (``mmgen scenario --random``, a campaign's random base, the
layouts a fleet search tunes), ``mmgen scenario --example`` and the campaign
example start from :data:`NEW_SCENARIO_DEFAULTS`; a search over the floor
starts from the scenario's own, hence from this one for them, and ``mmgen
analyze`` compares eps = 0 with it.  The paper's scenario keeps the paper's L
(eps = 0, no detours: paper.py), and so does a scenario file that sets neither.

Chosen by measurement (benchmarks/campaigns/defaults_floor_detours.toml, 40
fresh layouts per shape and cell, benchmarks/results/defaults_table.csv,
docs/analysis.md).  At (8,3,14,14) with detours 2: eps = 0 arrives 38/40 with a
step collapse (F_i -> 0 at the target switches the speed and joint barriers
off: a robot parked 6e-12 from its target crossed a joint limit); eps = 0.001
and 0.01 arrive 39/40 with no collapse and the same median last arrival (79.9),
0.01 holding the joints further from their limits (smallest value 0.017
against 0.012); eps = 0.1 arrives as often but later (103.4); eps = 1 never
(the robots creep inside their targets).  Without detours 24-25 of 40 arrive.
The old behaviour is one setting away: ``limit_floor = 0.0`` in ``[limits]``
and ``detours = 0`` in ``[run]``, or ``random_scenario(..., defaults=PAPER_L)``.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ScenarioDefaults:
    limit_floor: float      # eps of (F_i + eps) R_i^lim
    detours: int            # [run] detours: per robot, round a rod or an ellipse it rests against


NEW_SCENARIO_DEFAULTS = ScenarioDefaults(limit_floor=0.01, detours=2)
# The paper's closed loop as printed: what every scenario got before issue 20.
PAPER_L = ScenarioDefaults(limit_floor=0.0, detours=0)
