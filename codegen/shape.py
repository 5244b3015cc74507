"""The shape of a problem: how many robots, links, ellipses and rods.

A generated solver is specific to one shape and serves every scenario of it:
everything else (geometry, targets, obstacles, weights) is a runtime
parameter.
"""
from __future__ import annotations

import numbers
import os
from bisect import bisect_right
from dataclasses import dataclass
from functools import cached_property

# The generated C indexes its arrays with int.
INDEX_LIMIT = 2**31 - 1
# The robot kernels grow as n^2 (about 4 n^2 operations per robot), and the
# compiler's memory faster: measured for N=1 (cc -O2, peak RSS and wall time
# on a busy 2-core machine) 0.2 GB and 17 s at n = 64, 1.0 GB and 100 s at
# n = 128; each doubling of n multiplies the memory by about 5, so n = 512
# would need some 25 GB.  256 links (about 5 GB) is the limit.
MAX_LINKS = 256
# States a batch call evaluates side by side (codegen/lanes.py, solver_batch.c.j2): the
# batch's share of the work array grows with it, so the size bound here must know it.
BATCH_LANES = 8


class ShapeError(ValueError):
    """A shape value that cannot describe a problem (one line, user facing)."""


def _count(name: str, value, minimum: int) -> int:
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        value = int(value)                   # a count read from a numpy array is a count
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ShapeError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ShapeError(f"{name} must be an integer >= {minimum}, got {value}")
    return value


def _link_count(value, robots: int):
    """n: one integer, or one per robot; a tuple whose entries are all equal is that
    integer, so a uniform shape is the same object however it was written."""
    if isinstance(value, (tuple, list)):
        counts = tuple(_count(f"links (n) of robot {i + 1}", v, 1) for i, v in enumerate(value))
        if len(counts) != robots:
            raise ShapeError(f"links (n): expected one count for every robot or {robots} (one per robot), "
                             f"got {len(counts)}")
        return counts[0] if len(set(counts)) == 1 else counts
    return _count("links (n)", value, 1)


def _uniform_only(what: str, views: str) -> TypeError:
    """The error of a uniform-only view asked of a mixed shape: a programming error
    (code not yet ported to per-robot blocks), never a user message."""
    return TypeError(f"Shape.{what} is undefined when robots have different numbers of links: "
                     f"use the per-robot views ({views})")


@dataclass(frozen=True)
class Shape:
    """N robots with n links each (or n_i links for robot i), q elliptical and z rod obstacles.

    ``links`` is an int for a uniform fleet, a tuple (n_1, ..., n_N) with at least two
    different entries for a mixed one (robots with different numbers of links).
    """

    robots: int
    links: int | tuple
    ellipses: int = 0
    rods: int = 0

    def __post_init__(self):
        object.__setattr__(self, "robots", _count("robots (N)", self.robots, 1))
        object.__setattr__(self, "links", _link_count(self.links, self.robots))
        object.__setattr__(self, "ellipses", _count("ellipses (q)", self.ellipses, 0))
        object.__setattr__(self, "rods", _count("rods (z)", self.rods, 0))
        problem = self._size_problem()
        if problem:
            raise ShapeError(problem)

    def array_sizes(self) -> dict:
        """Lengths of the arrays a solver of this shape indexes (parameters,
        avoidance values, state, work: the sizes layout.py and emit.py lay
        out; tests/test_shape_bounds.py holds them equal)."""
        # A mixed fleet's per-robot fields are padded to the largest robot (layout.py), so
        # they have the sizes of the uniform shape with n = max_links; the state is ragged.
        N, n, q, z, B = self.robots, self.max_links, self.ellipses, self.rods, self.max_links + 1
        tables = self.table_size
        return {
            "parameters": 2 + N * (B + n + 7) + 2 * N + 5 * q + 4 * z + N * B * (4 + q + z)
                          + N * N * B * B + N * (4 * n + 3),
            "avoidance values": N * B * (4 + q + z) + N * (N - 1) // 2 * B * B + N * (3 * n + 1),
            "state": self.state_size,
            "work": max(tables + N * (4 * B + 2) + 2 * N * B,     # one state (printed: the larger)
                        tables + BATCH_LANES * (N * (4 * B + 2) + 2 * N * B + 3 * (2 * n + 5)
                                                + 2 * (n + 2) + (4 + 5 * B) + 1 + (2 * n - 1))),
        }

    def _size_problem(self) -> str | None:
        """Why a solver of this shape cannot be built or run (None if it can)."""
        links = self.links if self.uniform else ",".join(map(str, self.links))
        label = f"shape N={self.robots}, n={links}, q={self.ellipses}, z={self.rods}"
        if self.max_links > MAX_LINKS:
            return (f"{label} is too large: links (n) must be <= {MAX_LINKS} (the generated "
                    f"kernels grow as n^2, about {4 * self.max_links ** 2:.2g} operations per robot, "
                    "and compiling them needs about 5 GB at 256 links)")
        sizes = self.array_sizes()
        name, largest = max(sizes.items(), key=lambda item: item[1])
        if largest > INDEX_LIMIT:
            return (f"{label} is too large: its {name} would have {largest:.3g} entries, more "
                    f"than a C int index reaches ({INDEX_LIMIT:,})")
        needed = 8 * sum(sizes.values())
        available = _physical_memory()
        if available and needed > available:
            return (f"{label} is too large: one evaluation needs {needed / 2**30:.1f} GiB of "
                    f"arrays, more than this machine's {available / 2**30:.1f} GiB of memory")
        return None

    # Short names used throughout the model, matching the paper's letters.
    @property
    def N(self) -> int:
        return self.robots

    @property
    def n(self) -> int:
        if not self.uniform:
            raise _uniform_only("n", "robot_links(i), link_counts, max_links")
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
        if not self.uniform:
            raise _uniform_only("bodies", "robot_bodies(i), max_links + 1")
        return self.links + 1

    @property
    def table_size(self) -> int:
        """Doubles of the tables that depend on p only (solver.c.j2's obstacle_tables):
        ``radius[N][B] | frame[Q][2] | scale[Q][N][B][2] | rod_frame[Z][4]``; the radii
        and the grown ellipse axes are per robot because each robot has its own geometry
        (B = max_links + 1: a smaller robot's block is padded, as in p)."""
        NB = self.robots * (self.max_links + 1)
        return NB + 2 * self.ellipses * (1 + NB) + 4 * self.rods

    @property
    def robot_state_size(self) -> int:
        """(x, y, th_0..th_n, v, w_0..w_n): 2n + 5."""
        if not self.uniform:
            raise _uniform_only("robot_state_size", "robot_state_sizes, robot_state_slice(i)")
        return 2 * self.links + 5

    @property
    def state_size(self) -> int:
        """The sum of the robots' blocks 2 n_i + 5 (closed form when uniform: N may be huge)."""
        if self.uniform:
            return self.robots * (2 * self.links + 5)
        return sum(self.robot_state_sizes)

    # Per-robot views of the shape: code above the generator indexes robots through these, so
    # that it reads each robot's own block when robots have different numbers of links.
    @cached_property
    def link_counts(self) -> tuple[int, ...]:
        """n_i of every robot."""
        return self.links if isinstance(self.links, tuple) else (self.links,) * self.robots

    @property
    def uniform(self) -> bool:
        """Every robot has the same number of links (then ``links`` is an int)."""
        return not isinstance(self.links, tuple)

    @property
    def distinct_link_counts(self) -> tuple[int, ...]:
        """The different n_i, ascending: one robot kernel is generated for each."""
        return tuple(sorted(set(self.link_counts)))

    @property
    def control_size(self) -> int:
        """The sum of the robots' control blocks n_i + 2."""
        if self.uniform:
            return self.robots * (self.links + 2)
        return sum(n + 2 for n in self.link_counts)

    @cached_property
    def robot_control_starts(self) -> tuple[int, ...]:
        """Where robot i's controls (u_i1..u_i,n_i+2) start in u."""
        starts, start = [], 0
        for n in self.link_counts:
            starts.append(start)
            start += n + 2
        return tuple(starts)

    @property
    def links_label(self) -> str:
        """n as a user writes it: "3", or "3,3,1,2" (one count a robot)."""
        return str(self.link_counts[0]) if self.uniform else ",".join(map(str, self.link_counts))

    @property
    def max_links(self) -> int:
        return self.links if self.uniform else max(self.links)

    def robot_links(self, i: int) -> int:
        """n_i: robot i's links (0-based i)."""
        return self.link_counts[i]

    def robot_bodies(self, i: int) -> int:
        """Robot i's bodies: its platform and n_i links."""
        return self.link_counts[i] + 1

    @cached_property
    def robot_state_sizes(self) -> tuple[int, ...]:
        """2 n_i + 5 of every robot."""
        return tuple(2 * n + 5 for n in self.link_counts)

    @cached_property
    def robot_state_starts(self) -> tuple[int, ...]:
        """Where robot i's block (x, y, th_0..th_n, v, w_0..w_n) starts in the state."""
        starts, start = [], 0
        for size in self.robot_state_sizes:
            starts.append(start)
            start += size
        return tuple(starts)

    def robot_state_slice(self, i: int) -> slice:
        """Robot i's block of the flat state (0-based i)."""
        start = self.robot_state_starts[i]
        return slice(start, start + self.robot_state_sizes[i])

    def robot_speed_slice(self, i: int) -> slice:
        """(v, w_0..w_n) of robot i in the flat state: the last n_i + 2 slots of its block."""
        block = self.robot_state_slice(i)
        return slice(block.stop - self.robot_links(i) - 2, block.stop)

    @cached_property
    def robot_control_sizes(self) -> tuple[int, ...]:
        """n_i + 2 controls of every robot: the platform's acceleration and n_i + 1 angular ones."""
        return tuple(n + 2 for n in self.link_counts)

    def robot_control_slice(self, i: int) -> slice:
        """Robot i's block of the flat control vector (0-based i)."""
        start = self.robot_control_starts[i]
        return slice(start, start + self.robot_control_sizes[i])

    def robot_of_state(self, k: int) -> tuple[int, int]:
        """(robot, slot within its block) of flat state index k."""
        return _locate(self.robot_state_starts, self.robot_state_sizes, k)

    def robot_of_control(self, k: int) -> tuple[int, int]:
        """(robot, slot within its block) of flat control index k."""
        return _locate(self.robot_control_starts, self.robot_control_sizes, k)

    @property
    def pairs(self) -> int:
        """Unordered robot pairs (i < j)."""
        return self.robots * (self.robots - 1) // 2

    @property
    def name(self) -> str:
        links = self.links if self.uniform else "-".join(map(str, self.links))
        return f"mm_N{self.robots}_n{links}_q{self.ellipses}_z{self.rods}"

    def as_tuple(self) -> tuple:
        """(N, links, q, z): ``Shape(*shape.as_tuple()) == shape``; links is a tuple when mixed."""
        return (self.robots, self.links, self.ellipses, self.rods)


def _locate(starts, sizes, k: int) -> tuple[int, int]:
    k = int(k)
    if not 0 <= k < starts[-1] + sizes[-1]:
        raise IndexError(f"index {k} outside 0..{starts[-1] + sizes[-1] - 1}")
    robot = bisect_right(starts, k) - 1
    return robot, k - starts[robot]


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None
