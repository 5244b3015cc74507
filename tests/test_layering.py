"""The import graph of the whole package: layers that read bottom to top, no cycle anywhere.

Every import counts, at module level or inside a function, relative or
absolute, and so does every module named as a string (``importlib``, the
command table): an import that points up, or any cycle, fails here with
the modules that make it.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
ROOTS = {"mmgen.runtime": REPO / "runtime", "mmgen.templates": REPO / "templates", "mmgen": REPO / "codegen"}

# Bottom to top.  A module may import its own layer's modules and those of the layers before it.
LAYERS = [
    ("code generation", r"mmgen(\.(?!commands\b|runtime\b)[\w.]+)?"),
    ("code generation commands", r"mmgen\.commands(\.[\w.]+)?"),
    ("runtime", r"mmgen\.runtime"),
    ("base", r"mmgen\.runtime\.base(\.[\w.]+)?"),
    ("scenario", r"mmgen\.runtime\.scenario(\.[\w.]+)?"),
    ("solvers", r"mmgen\.runtime\.solvers"),
    ("result", r"mmgen\.runtime\.result(\.[\w.]+)?"),
    ("run", r"mmgen\.runtime\.run(\.[\w.]+)?"),
    ("analysis", r"mmgen\.runtime\.analysis(\.[\w.]+)?"),
    ("plots", r"mmgen\.runtime\.plots(\.[\w.]+)?"),
    ("campaign", r"mmgen\.runtime\.campaign(\.[\w.]+)?"),
    ("tuning", r"mmgen\.runtime\.tuning(\.[\w.]+)?"),
    ("commands", r"mmgen\.runtime\.commands(\.[\w.]+)?"),
]
# Inside the scenario package the modules read in this order, too.
SCENARIO_ORDER = ["data", "checks", "weight_blocks", "toml_writer", "toml_format", "defaults", "paper", "random",
                  "params_file"]
COMMAND_LAYERS = {"code generation commands", "commands"}


def _modules() -> dict[str, Path]:
    found = {}
    for prefix, root in ROOTS.items():
        for path in root.rglob("*.py"):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[0] == "runtime" and prefix == "mmgen":
                continue
            if parts[-1] == "__init__":
                parts = parts[:-1]
            if parts and parts[-1] == "__main__":
                continue
            found[".".join([prefix] + parts)] = path
    return found


MODULES = _modules()
_NAMED = re.compile(r"['\"](mmgen(?:\.\w+)+)['\"]")


def _resolve(name: str) -> str | None:
    """The module ``name`` denotes, or the nearest package holding it (an attribute of a module)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(module: str) -> set[str]:
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    source = path.read_text()
    targets = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module or ""
            if not origin.startswith("mmgen"):
                continue
            for alias in node.names:
                full = f"{origin}.{alias.name}"
                targets.add(full if full in MODULES else origin)
        elif isinstance(node, ast.Import):
            targets.update(a.name for a in node.names if a.name.startswith("mmgen"))
    targets.update(_NAMED.findall(source))            # importlib.import_module("..."), dispatch tables
    resolved = {_resolve(t) for t in targets} - {None, module}
    return resolved


GRAPH = {m: imports_of(m) for m in MODULES}


def layer_of(module: str) -> int:
    matches = [i for i, (_, pattern) in enumerate(LAYERS) if re.fullmatch(pattern, module)]
    assert matches, f"{module} belongs to no layer: add its package to LAYERS"
    return max(matches)


def test_every_module_belongs_to_a_layer():
    for module in MODULES:
        layer_of(module)
    assert "mmgen.runtime.run.simulate" in MODULES and "mmgen.verify" in MODULES


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_import_points_up(module):
    own = layer_of(module)
    up = sorted(t for t in GRAPH[module] if layer_of(t) > own)
    assert not up, f"{module} ({LAYERS[own][0]}) imports {up} from a layer above it"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_only_commands_import_commands(module):
    if LAYERS[layer_of(module)][0] in COMMAND_LAYERS:
        return
    commands = sorted(t for t in GRAPH[module] if LAYERS[layer_of(t)][0] in COMMAND_LAYERS)
    assert not commands, f"{module} is a library but imports the commands {commands}"


def test_no_import_cycle_anywhere():
    # Tarjan's strongly connected components: any component of two or more modules is a cycle.
    index, low, stack, on_stack, cycles, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_scenario_modules_import_only_earlier_ones():
    for position, name in enumerate(SCENARIO_ORDER):
        module = f"mmgen.runtime.scenario.{name}"
        inside = {t.rsplit(".", 1)[1] for t in GRAPH[module] if t.startswith("mmgen.runtime.scenario.")}
        later = inside - set(SCENARIO_ORDER[:position])
        assert not later, f"{module} imports {sorted(later)}, which come after it"


def test_code_generation_never_names_the_runtime():
    for module, path in MODULES.items():
        if layer_of(module) < 2:
            assert "mmgen.runtime" not in path.read_text(), f"{path.relative_to(REPO)} names mmgen.runtime"


def test_the_graph_sees_function_level_and_string_imports():
    # the checks above are only as good as the graph: it must see what they guard against
    assert "mmgen.runtime.commands.simulate" in GRAPH["mmgen.runtime.commands.main"]     # a string in a table
    assert "mmgen.api" in GRAPH["mmgen.commands.generate"]                             # inside a function


HAND_WRITTEN_LIMIT = 700


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_hand_written_module_is_over_700_lines(module):
    lines = MODULES[module].read_text().count("\n")
    assert lines <= HAND_WRITTEN_LIMIT, f"{MODULES[module].relative_to(REPO)} has {lines} lines"


def _other_hand_written() -> list[Path]:
    """The hand-written Python beside the package: tests, benchmarks, examples (generated/ is not)."""
    found = []
    for folder in ("tests", "benchmarks", "examples"):
        found += [p for p in sorted((REPO / folder).rglob("*.py")) if "results" not in p.relative_to(REPO).parts]
    return found


@pytest.mark.parametrize("path", _other_hand_written(), ids=lambda p: str(p.relative_to(REPO)))
def test_no_hand_written_file_beside_the_package_is_over_700_lines(path):
    lines = path.read_text().count("\n")
    assert lines <= HAND_WRITTEN_LIMIT, f"{path.relative_to(REPO)} has {lines} lines"
