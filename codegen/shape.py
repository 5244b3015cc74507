"""The shape of a problem: how many robots, links, ellipses and rods.

A generated solver is specific to one shape and serves every scenario of it:
everything else (geometry, targets, obstacles, weights) is a runtime
parameter.
"""
from __future__ import annotations

from dataclasses import dataclass


class ShapeError(ValueError):
    """A shape value that cannot describe a problem (one line, user facing)."""


def _count(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ShapeError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ShapeError(f"{name} must be an integer >= {minimum}, got {value}")
    return value


@dataclass(frozen=True)
class Shape:
    """N robots with n links each, q elliptical and z rod obstacles."""

    robots: int
    links: int
    ellipses: int = 0
    rods: int = 0

    def __post_init__(self):
        object.__setattr__(self, "robots", _count("robots (N)", self.robots, 1))
        object.__setattr__(self, "links", _count("links (n)", self.links, 1))
        object.__setattr__(self, "ellipses", _count("ellipses (q)", self.ellipses, 0))
        object.__setattr__(self, "rods", _count("rods (z)", self.rods, 0))

    # Short names used throughout the model, matching the paper's letters.
    @property
    def N(self) -> int:
        return self.robots

    @property
    def n(self) -> int:
        return self.links

    @property
    def q(self) -> int:
        return self.ellipses

    @property
    def z(self) -> int:
        return self.rods

    @property
    def bodies(self) -> int:
        """Bodies per robot: the platform (m = 0) and n links."""
        return self.links + 1

    @property
    def robot_state_size(self) -> int:
        """(x, y, th_0..th_n, v, w_0..w_n): 2n + 5."""
        return 2 * self.links + 5

    @property
    def state_size(self) -> int:
        return self.robots * self.robot_state_size

    @property
    def pairs(self) -> int:
        """Unordered robot pairs (i < j)."""
        return self.robots * (self.robots - 1) // 2

    @property
    def name(self) -> str:
        return f"mm_N{self.robots}_n{self.links}_q{self.ellipses}_z{self.rods}"

    def as_tuple(self) -> tuple[int, int, int, int]:
        return (self.robots, self.links, self.ellipses, self.rods)
