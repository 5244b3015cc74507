"""The record of one detour (mmgen.runtime.run.detours decides them; the result, the plots,
the campaign rows and the tuning benchmark read them).

A run with ``[run] detours`` keeps one :class:`DetourRecord` per detour it
took or refused in ``statistics["detours"]`` (in the order they began).  In
a saved run they are JSON objects with the same field names
(:meth:`DetourRecord.as_dict`, :meth:`DetourRecord.from_dict`).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace


@dataclass(frozen=True)
class DetourRecord:
    """One detour of one robot: when it began, what held the robot, where it went, how it ended.

    - ``robot``: 1-based; ``time``: when the robot's rest was judged and the detour began;
    - ``held_by``: the avoidance term pushing hardest on it, in words ("nothing" if none);
    - ``obstacle``: "rod k" or "ellipse l" it goes round, None if held by something else;
    - ``waypoint``: (x, y) its target moved to, None for a refused detour;
    - ``ended``: when the real target came back, None if it did not (still on it, or refused);
    - ``how``: why it ended, or why it was refused ("no detour: ..."), or None while on it.
    """

    robot: int
    time: float
    held_by: str
    obstacle: str | None = None
    waypoint: tuple[float, float] | None = None
    ended: float | None = None
    how: str | None = None

    @property
    def taken(self) -> bool:
        """Did it move a target (a refused detour has no waypoint)?"""
        return self.waypoint is not None

    def with_end(self, how: str, ended: float | None = None) -> "DetourRecord":
        return replace(self, how=how, ended=ended)

    def as_dict(self) -> dict:
        out = asdict(self)
        out["waypoint"] = None if self.waypoint is None else list(self.waypoint)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "DetourRecord":
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"a detour record has unknown fields {sorted(unknown)}")
        values = dict(data)
        if values.get("waypoint") is not None:
            values["waypoint"] = tuple(float(v) for v in values["waypoint"])
        return cls(**values)


def taken_detours(statistics) -> list[DetourRecord]:
    """The detour records of a run's statistics that moved a target."""
    return [r for r in (statistics or {}).get("detours", []) if r.taken]


def detour_summary(records) -> str:
    """One clause per detour record (taken or refused), for a run's message."""
    parts = []
    for r in records:
        if r.waypoint is None:
            parts.append(f"robot {r.robot} at t = {r.time:.6g}: {r.how}")
        else:
            back = (f"back to its target at t = {r.ended:.6g} ({r.how})" if r.ended is not None
                    else r.how or "still on it")
            parts.append(f"robot {r.robot} round {r.obstacle} by ({r.waypoint[0]:.3f}, "
                         f"{r.waypoint[1]:.3f}) from t = {r.time:.6g}, {back}")
    return "; ".join(parts)


def statistics_to_json(statistics: dict) -> dict:
    """The statistics with their detour records as plain dicts (for a file)."""
    if "detours" not in statistics:
        return statistics
    return {**statistics, "detours": [r.as_dict() for r in statistics["detours"]]}


def statistics_from_json(statistics: dict) -> dict:
    """Statistics read from a file, their detour records as :class:`DetourRecord`."""
    if "detours" not in statistics:
        return statistics
    return {**statistics, "detours": [DetourRecord.from_dict(r) for r in statistics["detours"]]}
