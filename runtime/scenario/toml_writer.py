"""The scenario file written: :func:`scenario_to_toml` gives the TOML text that
:func:`mmgen.runtime.scenario.toml_format.scenario_from_toml` reads back exactly (one value where
every robot agrees, each weight in its smallest written form)."""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from mmgen.fileio import atomic_write_text
from mmgen.layout import parameter_layout

from mmgen.runtime.scenario.data import IMPLEMENTATION_KEYS, IMPLEMENTATION_RULES, Implementation, Scenario
from mmgen.runtime.scenario.weight_blocks import WEIGHT_KEYS, own_block, weight_forms


def _escape(text: str, newlines: bool = False) -> str:
    """``text`` inside a TOML basic string: backslash, quote and every control character but tab
    escaped (TOML forbids them raw), newlines kept raw only in a multi-line string."""
    out = []
    for ch in text:
        if ch in '\\"':
            out.append("\\" + ch)
        elif ch == "\t" or (ch == "\n" and newlines):
            out.append(ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return "".join(out)


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string, quotes included (every writer of TOML here uses it)."""
    return '"' + _escape(text) + '"'


def _toml_value(value) -> str:
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, list) and len({np.shape(v) for v in value}) > 1:    # ragged: a mixed fleet's phi
        return "[\n" + ",\n".join("    " + _toml_value(v) for v in value) + ",\n]"
    array = np.asarray(value)
    if array.ndim == 0:
        item = array.item()
        if isinstance(item, (bool, np.bool_)):
            return "true" if item else "false"
        if isinstance(item, int):
            return str(item)
        return repr(float(item))
    if array.ndim >= 2 and array.size > 8:      # one row per line, readable and diffable
        rows = ",\n".join("    " + _toml_value(row) for row in array)
        return "[\n" + rows + ",\n]"
    return "[" + ", ".join(_toml_value(v) for v in array) + "]"


def _compress(block: np.ndarray, forms):
    """The smallest written form of one robot's weight block that expands back to it exactly."""
    for shape, _, expand in forms:
        if shape == ():
            candidate = np.asarray(block.ravel()[0]) if block.size else None
        elif len(shape) < block.ndim and block.shape[-len(shape):] == shape:
            candidate = block.reshape(-1, *shape)[0]
        elif block.shape == shape:
            candidate = block
        else:
            continue
        if candidate is not None and np.array_equal(expand(np.asarray(candidate, float)), block):
            return candidate
    return block


def _block(scenario: Scenario, name: str, i: int) -> np.ndarray:
    """Robot i's own block of weight ``name`` (a mixed fleet's padding left out)."""
    shape = scenario.shape
    p = np.asarray(scenario.parameters, float)
    return own_block(shape, name, i, p[parameter_layout(shape)[name].slice(i)])


def _mixed_phi_value(blocks):
    """A mixed fleet robot's phi as written: one number when every entry is the same, else its blocks."""
    values = np.concatenate([np.ravel(b) for b in blocks])
    if values.size and np.all(values == values[0]):
        return np.asarray(values[0])
    return [np.asarray(b) for b in blocks]


def _fleet_value(robots, value) -> str:
    """One value when every robot has it (the uniform file of before), else a list of one per robot."""
    values = [value(robot) for robot in robots]
    if all(np.array_equal(np.asarray(v, float), np.asarray(values[0], float)) for v in values):
        return _toml_value(values[0])
    rows = ",\n".join("    " + _toml_value(v) for v in values)
    return "[\n" + rows + ",\n]"


def scenario_to_toml(scenario: Scenario) -> str:
    """The TOML text of ``scenario``; :func:`scenario_from_toml` reads it back exactly."""
    shape, view = scenario.shape, scenario.view()
    robots = view.robots()
    n = shape.links_label
    x0 = np.asarray(scenario.initial_state, float)
    out = ["# mmgen scenario: lengths in workspace units, angles in radians, times in time units.",
           f"# Shape N={shape.N} robots, n={n} links, q={shape.q} ellipses, z={shape.z} rods "
           "(counted from the tables below).",
           f"name = {_toml_value(scenario.name)}"]
    if scenario.description:
        # a multi-line basic string: the newline after the opening quotes is not part of it
        out.append(f'description = """\n{_escape(scenario.description, newlines=True)}"""')
    out += ["", "[workspace]", f"size = {_toml_value(view.eta)}  # eta1 (x extent), eta2 (y extent)",
            "", "[geometry]",
            f"platform_length = {_fleet_value(robots, lambda r: r.link_length[0])}  # l_0",
            f"platform_width = {_fleet_value(robots, lambda r: r.platform_width)}  # b_0",
            f"links = {_fleet_value(robots, lambda r: r.link_length[1:])}  # l_1..l_{n if shape.uniform else 'n'}",
            f"clearance = {_fleet_value(robots, lambda r: r.clearance)}  # e1, e2 (platform), e3 (gripper)",
            "", "[limits]",
            f"vmax = {_fleet_value(robots, lambda r: r.vmax)}  # |v| < vmax",
            f"phi_max = {_fleet_value(robots, lambda r: r.phi_max)}  # steering limit (rad): "
            "|w_0| < vmax tan(phi_max) / l_0",
            f"wmax = {_fleet_value(robots, lambda r: r.wmax)}  # |w_m| < wmax[m-1], m = 1..{n if shape.uniform else 'n'}",
            f"limit_floor = {_fleet_value(robots, lambda r: r.limit_floor)}  # eps added to F_i in the speed "
            "and joint barriers; 0 = the paper's L"]
    shared, own = {}, {i: {} for i in range(shape.N)}
    for name in WEIGHT_KEYS:
        if parameter_layout(shape)[name].size == 0:
            continue
        blocks = [_block(scenario, name, i) for i in range(shape.N)]
        if shape.uniform:
            forms = weight_forms(shape, name)
            if all(np.array_equal(b, blocks[0]) for b in blocks):
                shared[name] = _compress(blocks[0], forms)
            else:
                for i, b in enumerate(blocks):
                    own[i][name] = _compress(b, forms)
            continue
        # a mixed fleet reads [weights] per link count: shared only as one number that fits every robot
        written = [_mixed_phi_value(b) if name == "phi" else np.asarray(_compress(b, weight_forms(shape, name, i)))
                   for i, b in enumerate(blocks)]
        scalars = [not isinstance(w, list) and np.ndim(w) == 0 for w in written]      # a list: phi's blocks
        if all(scalars) and all(np.array_equal(w, written[0]) for w in written):
            shared[name] = written[0]
        else:
            for i, w in enumerate(written):
                own[i][name] = w
    notes = {"alpha": "walls", "beta": "speed limits v, w_0, w_1..w_n", "gamma": "ellipses",
             "sigma": "rods", "phi": "other robots", "xi": "joint limits", "delta": "convergence, h = 1..n+2"}
    out += ["", "[weights]  # every robot; a robot's [robot.weights] overrides"]
    out += [f"{name} = {_toml_value(value)}  # {notes[name]}" for name, value in shared.items()]
    settings = asdict(scenario.settings)
    radius = np.asarray(scenario.target_radius, float)
    common_radius = bool(np.all(radius == radius[0]))
    out += ["", "[run]"] + [f"{key} = {_toml_value(value)}" for key, value in settings.items()]
    if common_radius:
        out.append(f"target_radius = {_toml_value(radius[0])}  # every robot's arrival disk")
    out += implementation_toml(scenario.implementation)
    for i in range(shape.N):
        state, n = x0[shape.robot_state_slice(i)], shape.robot_links(i)
        out += ["", "[[robot]]",
                f"position = {_toml_value(state[:2])}  # end-effector",
                f"theta = {_toml_value(state[2:n + 3])}  # th_0 heading, th_1..th_{n} relative",
                f"v = {_toml_value(state[n + 3])}",
                f"omega = {_toml_value(state[n + 4:])}",
                f"target = {_toml_value(view.target(i))}"]
        if not common_radius:
            out.append(f"target_radius = {_toml_value(radius[i])}")
        if own[i]:
            out += ["", "[robot.weights]"] + [f"{name} = {_toml_value(value)}" for name, value in own[i].items()]
    for l in range(shape.q):
        o1, o2, A, B, psi = view.ellipse(l)
        out += ["", "[[ellipse]]", f"centre = {_toml_value([o1, o2])}", f"semi_axes = {_toml_value([A, B])}",
                f"rotation = {_toml_value(psi)}"]
    for k in range(shape.z):
        a1, b1, a2, b2 = view.rod(k)
        out += ["", "[[rod]]", f"start = {_toml_value([a1, b1])}", f"end = {_toml_value([a2, b2])}"]
    return "\n".join(out) + "\n"


def save_scenario(scenario: Scenario, path) -> Path:
    """Write ``scenario`` as TOML to ``path``, atomically (the old file or the new one, never a part)."""
    path = Path(path)
    atomic_write_text(path, scenario_to_toml(scenario))
    return path


def implementation_toml(implementation: Implementation) -> list[str]:
    """The [implementation] table of a scenario file: none for the ideal loop, so its files stay as they were."""
    if implementation.ideal:
        return []
    lines = ["", "[implementation]"]
    for name in IMPLEMENTATION_KEYS:
        value = getattr(implementation, name)
        value = list(value) if isinstance(value, tuple) else value
        lines.append(f"{name} = {_toml_value(value)}  # {IMPLEMENTATION_RULES[name][1]}")
    return lines
