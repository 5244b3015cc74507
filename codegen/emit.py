"""Rendering a solver's files from the jinja2 templates.

Inputs are the shape, the backend and the controller; the outputs are text
only (header, source, wrapper, layout description), so generation is a pure
function and byte-for-byte deterministic.
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from importlib import resources

import jinja2

from . import __version__
from . import integrator_interface
from .backends import get_backend
from .jacobian import NOMINAL, base_name, jacobian_sparsity, jacobian_specs, jacobian_work_size
from .kernels import kernel_specs, robot_kernel_name
from .lanes import LANES, batch_work_size, lane_kernels
from .layout import avoidance_layout, parameter_layout, robot_state_layout, terms_layout
from .shape import Shape, ShapeError

CONTROLLERS = {
    "exact": "exact derivative of L (G = J^T grad_q L, g = dL/de)",
    "printed": "the paper's printed equations of Section IV.B (mmgen.printed): named terms, g, G"
               " and controls as printed; L, its gradient and system (1) exact",
}


# (template, emitted file name).  Every emitted .c file is compiled into the
# solver's library (mmgen.build), so a template added here is built and shipped.
FILE_TEMPLATES = [
    ("solver.h.j2", "{prefix}.h"),
    ("solver.c.j2", "{prefix}.c"),
    ("wrapper.py.j2", "{prefix}.py"),
    ("integrator.h.j2", "{prefix}_integrator.h"),
    ("integrator.c.j2", "{prefix}_integrator.c"),
    ("held.h.j2", "{prefix}_held.h"),
    ("held.c.j2", "{prefix}_held.c"),
]
# The exact Jacobian (mmgen.jacobian): emitted for the exact controller only, whose
# closed loop it differentiates; a printed-controller solver has none.
JACOBIAN_TEMPLATES = [
    ("jacobian.h.j2", "{prefix}_jacobian.h"),
    ("jacobian.c.j2", "{prefix}_jacobian.c"),
]
@dataclass(frozen=True)
class CodegenConfig:
    """Everything that decides the generated text (and nothing else does)."""

    shape: Shape
    backend: str = "casadi"
    controller: str = "exact"

    def __post_init__(self):
        if not self.shape.uniform and self.controller != "exact":
            raise ShapeError(f"controller {self.controller}: robots with different numbers of links "
                             f"({','.join(map(str, self.shape.links))}) are generated with the exact "
                             "controller only (for now)")

    @property
    def prefix(self) -> str:
        """The solver's C prefix, folder and file names: the shape's name as a C identifier
        (a mixed fleet's mm_N4_n3-3-1-2_q7_z7 is mm_N4_n3_3_1_2_q7_z7)."""
        name = self.shape.name.replace("-", "_")
        if self.backend != "casadi":
            name += f"_{self.backend}"
        if self.controller != "exact":
            name += f"_{self.controller}"
        return name


@dataclass
class GeneratedSolver:
    config: CodegenConfig
    files: dict                      # file name -> text
    kernels: list
    operations: int                  # arithmetic operations per right-hand side
    timings: dict = field(default_factory=dict)


def _environment() -> jinja2.Environment:
    loader = jinja2.FunctionLoader(
        lambda name: resources.files("mmgen.templates").joinpath(name).read_text())
    return jinja2.Environment(loader=loader, trim_blocks=True, lstrip_blocks=True,
                              keep_trailing_newline=True, undefined=jinja2.StrictUndefined)


def _rows(layout, dims_text=True):
    rows = []
    for f in layout:
        dims = "".join(f"[{label}]" for label, _ in f.dims)
        rows.append(f"{f.offset:>6}  {f.size:>6}  {f.name}{dims if dims_text else ''}: {f.doc}")
    return rows


def kernel_calls(shape: Shape) -> dict:
    """How often each kernel runs per right-hand side (for the op count): a mixed fleet's
    body kernels once per body a robot has, its robot kernels per robot of that link count."""
    N = shape.N
    bodies = sum(shape.robot_bodies(i) for i in range(N))
    pairs = sum(shape.robot_bodies(i) * shape.robot_bodies(j) for i in range(N) for j in range(i + 1, N))
    calls = {"ellipse_frame": shape.q, "ellipse_scale": shape.q * bodies,
             "rod_frame": shape.z, "body_wall": bodies,
             "body_ellipse": bodies * shape.q, "body_rod": bodies * shape.z,
             "body_pair": pairs,
             "printed_body_wall": bodies, "printed_body_ellipse": bodies * shape.q,
             "printed_body_rod": bodies * shape.z, "printed_body_pair": pairs}
    for k in shape.distinct_link_counts:
        robots = shape.link_counts.count(k)
        for name, count in (("radii", robots), ("robot_kinematics", robots), ("robot_closure", robots),
                            ("robot_plant", 0)):
            calls[robot_kernel_name(shape, name, k)] = count
    return calls


def single_state_work_size(shape: Shape, controller: str) -> int:
    """Doubles of scratch one state's evaluation uses (the layout in solver.c.j2)."""
    B = shape.max_links + 1         # a mixed fleet's blocks are padded to its largest robot
    return (shape.table_size + shape.N * (4 * B + 2)
            + (2 * shape.N * B if controller == "printed" else 0))


def solver_work_size(shape: Shape, controller: str) -> int:
    """Doubles of scratch a call of the solver uses: the larger of one state's
    and a batch's (solver_batch.c.j2), so one work array serves every function.
    A mixed fleet's batch is single calls one after the other: one state's."""
    if not shape.uniform:
        return single_state_work_size(shape, controller)
    return max(single_state_work_size(shape, controller),
               batch_work_size(shape, controller, terms_layout(shape).size))


def _robot_blocks(shape: Shape) -> list[dict]:
    """Where each robot's own block of x (and of u) lies: the ragged state of a mixed fleet."""
    return [{"robot": i + 1, "links": shape.robot_links(i), "state_start": shape.robot_state_starts[i],
             "state_size": shape.robot_state_sizes[i], "control_start": shape.robot_control_starts[i],
             "control_size": shape.robot_links(i) + 2,
             "fields": robot_state_layout(shape, i).describe()} for i in range(shape.N)]


def render(config: CodegenConfig, progress=None) -> GeneratedSolver:
    if config.controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {config.controller!r}: expected one of "
                         + ", ".join(CONTROLLERS))
    shape = config.shape
    backend = get_backend(config.backend)
    params = parameter_layout(shape)
    terms = terms_layout(shape)
    avoidance = avoidance_layout(shape)

    started = time.perf_counter()
    kernels = []
    for spec in kernel_specs(shape, config.controller):
        if progress:
            progress(f"deriving kernel {spec.name}")
        kernels.append(backend.derive(spec, shape))
    jacobian_kernels = []
    if config.controller == "exact":
        for spec in jacobian_specs(shape):
            if progress:
                progress(f"deriving kernel {spec.name}")
            jacobian_kernels.append(backend.derive(spec, shape))
    derived = time.perf_counter()

    calls = kernel_calls(shape)
    total_operations = sum(k.operations * calls[k.name] for k in kernels)
    prefix = config.prefix
    links = shape.links if shape.uniform else ",".join(map(str, shape.links))
    command = (f"mmgen --robots {shape.N} --links {links} --ellipses {shape.q} --rods {shape.z}"
               + (f" --backend {config.backend}" if config.backend != "casadi" else "")
               + (f" --controller {config.controller}" if config.controller != "exact" else ""))
    banner_lines = [
        f"Generated by mmgen {__version__} for N={shape.N}, n={links}, q={shape.q}, z={shape.z}",
        f"(backend {config.backend}, controller {config.controller}). Do not edit: regenerate with",
        f"  {command}",
    ]
    work_size = solver_work_size(shape, config.controller)
    colind, rows = jacobian_sparsity(shape) if jacobian_kernels else ([], [])
    jacobian = {
        "format": "csc", "nrow": shape.state_size, "ncol": shape.state_size, "nnz": len(rows),
        "work_size": jacobian_work_size(shape), "colind": colind, "row": rows,
    } if jacobian_kernels else None
    layout_text = json.dumps({
        "name": prefix,
        "shape": {"robots": shape.N, "links": shape.n if shape.uniform else list(shape.links),
                  "ellipses": shape.q, "rods": shape.z},
        "backend": config.backend,
        "controller": config.controller,
        "state": robot_state_layout(shape).describe() if shape.uniform else _robot_blocks(shape),
        "parameters": params.describe(),
        "terms_per_robot": terms.describe(),
        "avoidance": avoidance.describe(),
        "work_size": work_size,
        **({"jacobian": jacobian} if jacobian else {}),
    }, indent=1) + "\n"
    context = {
        "banner": "/*\n" + "".join(f" * {line}\n" for line in banner_lines) + " */",
        "py_banner": "".join(f"# {line}\n" for line in banner_lines).rstrip("\n"),
        "command": command,
        "guard": prefix.upper() + "_H",
        "prefix": prefix,
        "P": prefix.upper(),
        "shape": shape,
        "backend": config.backend,
        "controller": config.controller,
        "controller_doc": CONTROLLERS[config.controller],
        "params": params,
        "terms": terms,
        "avoidance": avoidance,
        "param_rows": _rows(params),
        "terms_rows": _rows(terms),
        "avoidance_rows": _rows(avoidance),
        "robot_state_rows": _rows(robot_state_layout(shape)) if shape.uniform else [],
        "robot_blocks": _robot_blocks(shape),
        "robot_state_rows_of": [_rows(robot_state_layout(shape, i)) for i in range(shape.N)],
        "kernels": kernels,
        "lane_kernels": lane_kernels(kernels),
        "lanes": LANES,
        "interface": integrator_interface,
        "total_operations": total_operations,
        "work_size": work_size,
        "layout_digest": hashlib.sha256(layout_text.encode()).hexdigest(),
        "jacobian_kernels": jacobian_kernels,
        "nominal_kernels": [k for k in kernels if base_name(k.name) in NOMINAL],
        "jacobian_nnz": len(rows),
        "jacobian_work_size": jacobian_work_size(shape) if jacobian_kernels else 0,
        "jacobian_colind": colind,
        "jacobian_row": rows,
    }
    env = _environment()
    templates = FILE_TEMPLATES + (JACOBIAN_TEMPLATES if jacobian_kernels else [])
    files = {
        target.format(prefix=prefix): env.get_template(template).render(context)
        for template, target in templates
    }
    # The digest of this file is compiled into the library and the wrapper, so
    # a loader can tell a library generated for another layout from its own.
    files[f"{prefix}_layout.json"] = layout_text
    rendered = time.perf_counter()
    return GeneratedSolver(config, files, kernels, total_operations,
                           {"derive": derived - started, "emit": rendered - derived})
