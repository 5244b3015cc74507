"""What a new scenario gets: the limit floor eps of (F_i + eps) R_i^lim and the detours setting.

``mmgen analyze`` compares eps = 0 with this floor when the scenario has none.
The paper's scenario keeps the paper's L (eps = 0, no detours: paper.py).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ScenarioDefaults:
    limit_floor: float      # eps of (F_i + eps) R_i^lim
    detours: int            # [run] detours: per robot, round a rod or an ellipse it rests against


NEW_SCENARIO_DEFAULTS = ScenarioDefaults(limit_floor=0.01, detours=2)
# The paper's closed loop as printed.
PAPER_L = ScenarioDefaults(limit_floor=0.0, detours=0)
