"""Flat vector layouts: parameters p, state x, named terms, avoidance values.

One :class:`Layout` object per vector names every slot.  The generator reads
offsets from it, the C header prints it as macros and a table, the Python
wrapper and the scenario loader pack and unpack with it (``p[f.slice()]``,
``f.view(p)``).  Nothing else in the project computes an offset by hand.

Robots with different numbers of links (a mixed shape, ``Shape(4, (3, 3, 1, 2))``):

- p, the avoidance values and the named terms are PADDED: every per-robot field has
  the extents of the largest robot (B = max_links + 1 bodies, max_links links), and
  robot i uses the first B_i = n_i + 1 bodies (n_i links, n_i + 2 speeds, 2 n_i - 1
  joints) of its block.  The other slots are padding: unused in p (the model and the
  C never read them; a scenario writes 0 there), +inf in the avoidance values (no
  constraint: never the closest, never outside) and 0 in the named terms.  Padding
  was chosen over ragged fields because it keeps every field a rectangular array
  (one offset rule, ``f.index(i, m)``, ``f.view(p)[i, :B_i]``), keeps the C's
  index arithmetic as it is (the loops only stop at B_i), and leaves a uniform
  shape's layouts, header and code byte-identical; it costs a few unused doubles.
- the state x (and xdot, the gradient) and the controls u are RAGGED: robot i's
  block is its own 2 n_i + 5 values starting at ``shape.robot_state_starts[i]``
  (u: n_i + 2 values at ``shape.robot_control_starts[i]``), because they are the
  integrator's vector, where a padded slot would be a state with no dynamics.
  :func:`state_layout` has one field per robot (robot_1, robot_2, ...) then.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
from itertools import product
from math import prod

from .shape import Shape


@dataclass(frozen=True)
class Field:
    name: str            # C-friendly identifier, e.g. "gamma"
    dims: tuple          # ((index name, extent), ...), row-major, may be empty
    doc: str
    offset: int = 0

    # cached: read for every slice and view (a scenario check reads hundreds); a frozen
    # Field never changes, and cached_property writes past the frozen __setattr__
    @cached_property
    def size(self) -> int:
        return prod(extent for _, extent in self.dims) if self.dims else 1

    @cached_property
    def extents(self) -> tuple[int, ...]:
        return tuple(extent for _, extent in self.dims)

    def index(self, *idx: int) -> int:
        """Flat offset of element ``idx`` (zero-based, row-major)."""
        if len(idx) != len(self.dims):
            raise IndexError(f"{self.name} takes {len(self.dims)} indices, got {len(idx)}")
        return self.offset + self._flat(idx)

    def slice(self, *leading: int) -> slice:
        """Where the field lies in its flat vector, for ``p[f.slice()]`` (read, write, ``*=``).

        With leading indices, the block under them: ``f.slice(i)`` is robot
        i's block of a per-robot field, ``f.slice(i, j)`` the (i, j) block.
        """
        if not leading:
            return self._whole
        if len(leading) > len(self.dims):
            raise IndexError(f"{self.name} takes at most {len(self.dims)} indices, got {len(leading)}")
        block = prod(self.extents[len(leading):])
        start = self.offset + self._flat(leading) * block
        return slice(start, start + block)

    @cached_property
    def _whole(self) -> slice:
        return slice(self.offset, self.offset + self.size)

    def view(self, vector, *leading: int):
        """``vector[self.slice(*leading)]`` of a 1-D NumPy array, shaped as the field's remaining dims."""
        return vector[self.slice(*leading)].reshape(self.extents[len(leading):])

    def _flat(self, idx) -> int:
        """Row-major position of the leading indices ``idx`` among the blocks they name."""
        flat = 0
        for (label, extent), k in zip(self.dims, idx):
            if not 0 <= k < extent:
                raise IndexError(f"{self.name}: {label}={k} outside 0..{extent - 1}")
            flat = flat * extent + k
        return flat

    def slot_names(self) -> list[str]:
        if not self.dims:
            return [self.name]
        ranges = [range(extent) for extent in self.extents]
        labels = [label for label, _ in self.dims]
        return [
            self.name + "[" + ",".join(f"{lab}={k}" for lab, k in zip(labels, ks)) + "]"
            for ks in product(*ranges)
        ]


class Layout:
    """An ordered set of fields packed back to back into one double array."""

    def __init__(self, title: str, fields: list[Field]):
        self.title = title
        placed = []
        offset = 0
        for field in fields:
            placed.append(Field(field.name, field.dims, field.doc, offset))
            offset += field.size
        self.fields = placed
        self.size = offset
        self._by_name = {f.name: f for f in placed}
        if len(self._by_name) != len(placed):
            raise ValueError(f"duplicate field names in layout {title}")

    def __getitem__(self, name: str) -> Field:
        return self._by_name[name]

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def __iter__(self):
        return iter(self.fields)

    def slot_names(self) -> list[str]:
        names: list[str] = []
        for field in self.fields:
            names.extend(field.slot_names())
        return names

    def describe(self) -> list[dict]:
        return [
            {
                "name": f.name,
                "offset": f.offset,
                "size": f.size,
                "dims": [list(d) for d in f.dims],
                "doc": f.doc,
            }
            for f in self.fields
        ]


@lru_cache(maxsize=64)
def parameter_layout(shape: Shape) -> Layout:
    """Every scenario quantity the solver reads at run time.

    One object per shape, shared (callers only read it): a random scenario is
    built and checked with it four times, and making one took 0.06 ms of CPU at
    (4,3,7,7), a tenth of the whole budget of a campaign's scenario.
    """
    # padded to the largest robot (module docstring): robot i uses bodies 0..n_i of its blocks
    N, n, q, z, B = shape.N, shape.max_links, shape.q, shape.z, shape.max_links + 1
    fields = [
        Field("eta", (("axis", 2),), "workspace size: eta1 (x extent), eta2 (y extent)"),
        # Geometry and limits are per robot: a fleet may mix platforms, arms and speeds.
        Field("link_length", (("robot", N), ("body", B)),
              "per robot: l_0 (platform length), l_1..l_n (link lengths)"),
        Field("platform_width", (("robot", N),), "per robot: b_0, platform width"),
        Field("clearance", (("robot", N), ("k", 3)),
              "per robot: e1, e2 (platform clearances), e3 (gripper safety)"),
        Field("vmax", (("robot", N),), "per robot: maximal platform speed |v| < vmax"),
        Field("phi_max", (("robot", N),),
              "per robot: maximal steering angle (rad); |w_0| < vmax tan(phi_max) / l_0"),
        Field("wmax", (("robot", N), ("link", n)), "per robot: maximal angular speed of links 1..n"),
        Field("limit_floor", (("robot", N),),
              "per robot: eps >= 0 added to F_i in the speed- and joint-limit barriers;"
              " 0 is the paper's L"),
        Field("target", (("robot", N), ("axis", 2)), "target centre (p_i1, p_i2) per robot"),
        Field("ellipse", (("ellipse", q), ("k", 5)),
              "per ellipse: centre o_l1, o_l2, semi-axes A_l, B_l, rotation psi_l (rad)"),
        Field("rod", (("rod", z), ("k", 4)), "per rod: end points a_k1, b_k1, a_k2, b_k2"),
        Field("alpha", (("robot", N), ("s", 4 * B)),
              "wall weights alpha_is, s = 4m+1..4m+4 stored at 4m..4m+3 (left, lower, right, upper)"),
        Field("gamma", (("robot", N), ("body", B), ("ellipse", q)), "ellipse weights gamma_iml"),
        Field("sigma", (("robot", N), ("body", B), ("rod", z)), "rod weights sigma_imk"),
        Field("phi", (("robot", N), ("other", N), ("body", B), ("other_body", B)),
              "inter-robot weights phi_muij: body m of robot i against body u of robot j"
              " (entries with j == i are unused)"),
        Field("beta", (("robot", N), ("r", n + 2)), "speed-limit weights beta_ir, r = 1..n+2"),
        Field("xi", (("robot", N), ("p", 2 * n - 1)), "joint-limit weights xi_ip, p = 1..2n-1"),
        Field("delta", (("robot", N), ("h", n + 2)), "convergence parameters delta_ih, h = 1..n+2"),
    ]
    return Layout("parameters", fields)


def robot_state_layout(shape: Shape, i: int | None = None) -> Layout:
    """One robot's block of x: robot i's (0-based), or every robot's of a uniform shape."""
    n = shape.n if i is None else shape.robot_links(i)
    return Layout("robot state", [
        Field("x", (), "end-effector x"),
        Field("y", (), "end-effector y"),
        Field("theta", (("body", n + 1),),
              "th_0 platform heading, th_m (m >= 1) angle of link m relative to body m-1"),
        Field("v", (), "platform translational speed"),
        Field("omega", (("body", n + 1),), "angular velocities w_0..w_n"),
    ])


def state_layout(shape: Shape) -> Layout:
    """x = (x_1, ..., x_N), each robot's block laid out as robot_state_layout.

    Mixed shape: one field per robot, ``robot_<i+1>`` of 2 n_i + 5 values, at
    ``shape.robot_state_starts[i]``."""
    if not shape.uniform:
        return Layout("state", [
            Field(f"robot_{i + 1}", (("k", size),), f"robot {i + 1} ({shape.robot_links(i)} links): x, y, "
                  f"th_0..th_{shape.robot_links(i)}, v, w_0..w_{shape.robot_links(i)}")
            for i, size in enumerate(shape.robot_state_sizes)])
    return Layout("state", [
        Field("robot", (("robot", shape.N), ("k", shape.robot_state_size)),
              "per robot: x, y, th_0..th_n, v, w_0..w_n"),
    ])


def state_slot_names(shape: Shape) -> list[str]:
    return [f"robot{i + 1}.{name}" for i in range(shape.N)
            for name in robot_state_layout(shape, i).slot_names()]


def terms_layout(shape: Shape) -> Layout:
    """The paper's named terms of Section IV.B for one robot, derived from L.

    f_1, f_2: partials of L in the end-effector position with body centres held
    fixed; f_body: partials in the body centres (x_im, y_im), i.e. f_i,2m+3 and
    f_i,2m+4; g_theta: direct partials in th_im (g_i0 = 0); g_v = g_i,n+1 and
    g_omega = g_i,n+m+2 (dL/dv = g_v v, dL/dw_m = g_omega_m w_m); G_1 and
    G_omega = G_i,m+2, the coefficients of v and w_m in dL/dt.
    Padded to the largest robot (module docstring): robot i's slots of bodies
    m > n_i are 0.
    """
    B = shape.max_links + 1
    return Layout("named terms (per robot)", [
        Field("f_1", (), "f_i1 = dL/dx_i with body centres held fixed"),
        Field("f_2", (), "f_i2 = dL/dy_i with body centres held fixed"),
        Field("f_body", (("body", B), ("axis", 2)), "f_i,2m+3 = dL/dx_im, f_i,2m+4 = dL/dy_im"),
        Field("g_theta", (("body", B),), "g_im = direct dL/dth_im (g_i0 = 0)"),
        Field("g_v", (), "g_i,n+1: dL/dv = g_i,n+1 v"),
        Field("g_omega", (("body", B),), "g_i,n+m+2: dL/dw_im = g_i,n+m+2 w_im"),
        Field("G_1", (), "G_i1: coefficient of v_i in dL/dt"),
        Field("G_omega", (("body", B),), "G_i,m+2: coefficient of w_im in dL/dt"),
    ])


def avoidance_layout(shape: Shape) -> Layout:
    """Every avoidance function of L (each must stay > 0 inside the domain).

    Padded to the largest robot (module docstring): the slots of bodies, speeds and
    joints a robot does not have hold +inf."""
    N, B, q, z, n = shape.N, shape.max_links + 1, shape.q, shape.z, shape.max_links
    return Layout("avoidance functions", [
        Field("wall", (("robot", N), ("body", B), ("side", 4)),
              "W_i,4m+1..4m+4: left, lower, right, upper wall clearance"),
        Field("ellipse", (("robot", N), ("body", B), ("ellipse", q)), "EO_iml"),
        Field("rod", (("robot", N), ("body", B), ("rod", z)), "RO_imk"),
        Field("robot_pair", (("pair", shape.pairs), ("body", B), ("other_body", B)),
              "MO_muij for pairs i < j in order (1,2), (1,3), ..., (N-1,N)"),
        Field("speed", (("robot", N), ("r", n + 2)), "U_i1 (v), U_i2 (w_0), U_i,m+2 (w_m)"),
        Field("joint", (("robot", N), ("p", 2 * n - 1)),
              "S_i,2m-3 = |th_m|, S_i,2m-2 = pi - |th_m| (m = 2..n), S_i,2n-1 (link 1)"),
    ])


AVOIDANCE_FAMILIES = ("wall", "ellipse", "rod", "robot_pair", "speed", "joint")


# How many leading entries of robot i's block of a padded field it uses, per body count B_i = n_i + 1.
_USED_PARAMETERS = {"link_length": lambda n: n + 1, "wmax": lambda n: n, "alpha": lambda n: 4 * (n + 1),
                    "beta": lambda n: n + 2, "xi": lambda n: 2 * n - 1, "delta": lambda n: n + 2}
_USED_AVOIDANCE = {"speed": lambda n: n + 2, "joint": lambda n: 2 * n - 1}


def _padding(layout: Layout, shape: Shape, used: dict, bodies: tuple, pair_field: str) -> tuple[int, ...]:
    """Flat indices of the padding (module docstring) of ``layout``'s per-robot fields."""
    out = []
    counts = shape.link_counts
    for f in layout:
        if f.size == 0:
            continue
        for i, n in enumerate(counts):
            if f.name in used:
                block = f.slice(i)
                out += range(block.start + used[f.name](n), block.stop)
            elif f.name in bodies:                       # [robot][body][...]: bodies past n_i
                for m in range(n + 1, shape.max_links + 1):
                    block = f.slice(i, m)
                    out += range(block.start, block.stop)
        if f.name == pair_field:
            pairs = [(i, j) for i in range(shape.N) for j in range(shape.N)] if f.name == "phi" \
                else robot_pairs(shape.N)
            for k, (i, j) in enumerate(pairs):
                for m in range(shape.max_links + 1):
                    for u in range(shape.max_links + 1):
                        if m > counts[i] or u > counts[j]:
                            out.append(f.index(i, j, m, u) if f.name == "phi" else f.index(k, m, u))
    return tuple(sorted(out))


@lru_cache(maxsize=64)
def parameter_padding(shape: Shape) -> tuple[int, ...]:
    """Flat indices of p that a mixed fleet pads (unused: 0 in files and builders); () if uniform."""
    if shape.uniform:
        return ()
    return _padding(parameter_layout(shape), shape, _USED_PARAMETERS, ("gamma", "sigma"), "phi")


@lru_cache(maxsize=64)
def avoidance_padding(shape: Shape) -> tuple[int, ...]:
    """Flat indices of the avoidance values that a mixed fleet pads (+inf); () if uniform."""
    if shape.uniform:
        return ()
    return _padding(avoidance_layout(shape), shape, _USED_AVOIDANCE, ("wall", "ellipse", "rod"), "robot_pair")


def robot_pairs(N: int) -> list[tuple[int, int]]:
    """Unordered pairs (i, j), i < j, in the order the avoidance layout uses."""
    return [(i, j) for i in range(N) for j in range(i + 1, N)]
