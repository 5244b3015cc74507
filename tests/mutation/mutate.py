"""A small mutation tester for mmgen's model, layout, printed terms, scenario checks, results, detours
and the C integrator (its two templates, stepping and accounting, and its ctypes driver).

Not part of the default pytest run (nothing here is named test_*).  Needs coverage.py
(pip install '.[mutation]').  Usage, from the repository root:

    nice -n 5 python tests/mutation/mutate.py --target model --sample 25 --seed 0 \
        --tests-before BEFORE_TESTS_DIR --json tests/mutation/results/model.json

For each target file it lists every mutant its operators can make and draws ``--sample`` of them
(seeded; all with --sample 0).  Each mutant is applied to a shadow copy of the package (codegen/
as mmgen, runtime/ as mmgen.runtime, templates/ as mmgen.templates) put first on PYTHONPATH.

Which tests a mutant runs: once per tests folder, the pool of test files (POOL) runs cleanly
under tests/mutation/tracer.py, which records per test, with coverage.py, the lines of every
target file it executes, counting what it gets from shared set-ups (module fixtures, the solvers
cached by make_solver and the runtime, whose generation runs the model) and from the CLI
processes it starts.  The trace is cached under tests/mutation/.traces by the content of the
package, the pool and the helpers.  A mutant then runs, with ``pytest -x``, only the tests that
passed cleanly and executed its line (the statement holding it; a mutant in code that runs on
import, or in the C template, runs every test that reaches the file, for the template every test
that drives the compiled integrator through runtime/run/c_stretch.py, and those of COMPILES_TEMPLATE,
which compile it themselves).  A mutant no test reaches
survives without a run.  Its timeout is --timeout-factor times those tests' clean time (each
shared set-up counted once) plus STARTUP seconds; a mutant that times out is run once more with
the factor times --retry-factor, and only then counted as a timeout (never as killed).

``--tests-before DIR`` (the suite before, e.g. ``git archive <commit> tests | tar -x -C OLD``)
adds a first stage with that folder, traced the same way; tests of the old suite that fail on
today's code cannot judge a mutant and are never selected (the trace lists them).  In the
"after" stage a mutant killed before first runs the test that killed it, if it still exists;
a mutant that survived skips the tests it already passed from byte-identical test files.

Why a mutator of our own rather than mutmut or cosmic-ray: one of the targets is a jinja2
template of C code, and every mutant has to be regenerated and compiled through the real
toolchain; both tools mutate Python only and drive their own runners.  The operators are the
classic ones: arithmetic (+ -, * /, ** -> *), comparisons (< <=, > >=, == !=, < >), and/or,
dropped `not` and unary minus, constants (n -> n + 1, x -> 2 x, True <-> False, a message
string altered), an if condition negated, a call statement removed; in C, the same on
operators and literals outside jinja tags, comments and preprocessor lines.

tests/test_generated.py is never in the pool: it compares generated/ byte for byte, so it
would kill every change to the model or the templates without saying anything about behaviour.
"""
from __future__ import annotations

import argparse
import ast
import hashlib
import importlib.util
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from mutants import Mutant, Offsets, c_template_mutants, python_mutants  # noqa: E402 (beside this file)

REPO = Path(__file__).resolve().parents[2]

TARGETS = {
    "model": "codegen/model.py",
    "layout": "codegen/layout.py",
    "printed": "codegen/printed.py",
    "scenario": "runtime/scenario/data.py",
    "checks": "runtime/scenario/checks.py",
    "toml_io": "runtime/scenario/toml_format.py",
    "result": "runtime/result/account.py",
    "result_files": "runtime/result/files.py",
    "outcome": "runtime/result/outcome.py",
    "integrator": "templates/integrator.c.j2",
    "integrator_accounting": "templates/integrator_accounting.c.j2",
    "detours": "runtime/run/detours.py",
    "c_integrator": "runtime/run/c_stretch.py",
}
# A C template has no lines a Python tracer sees: a test runs the integrator when it runs its ctypes driver.
TRACED_AS = {"templates/integrator.c.j2": "runtime/run/c_stretch.py",
             "templates/integrator_accounting.c.j2": "runtime/run/c_stretch.py"}
# Test files that compile the template themselves and call it without the ctypes driver (every passing
# test of theirs runs on a template mutant too).
COMPILES_TEMPLATE = {"templates/integrator.c.j2": ["test_integrator_search.py"],
                     "templates/integrator_accounting.c.j2": ["test_integrator_search.py"]}
TRACED_FILES = sorted({TRACED_AS.get(f, f) for f in TARGETS.values()})
# The test files traced (the suite less: test_generated.py compares generated/ byte for byte and would kill every
# change to the model or the templates without saying anything about behaviour; the campaign, tuning and README
# tests run whole campaigns and the README's programs, minutes each, through the same simulate and result code).
# Named by file name: tests/ mirrors the packages in folders, and located() finds a name in them (an
# older, flat tests folder given as --tests-before is found the same way).
POOL = ["test_oracle.py", "test_derivative.py", "test_verify.py", "test_printed_terms.py", "test_toml_format.py",
        "test_checks.py", "test_result_roundtrip.py", "test_integrator_rules.py", "test_integrator_search.py",
        "test_integrator_steps.py", "test_simulate.py", "test_plots.py",
        "test_generator.py", "test_data.py", "test_nonfinite.py", "test_shape_bounds.py",
        "test_hostile_input.py", "test_embedding.py", "test_paper_scenario.py", "test_library_checks.py",
        "test_progress.py", "test_solver_threads.py", "test_build_cache.py", "test_detours.py"]
# a test that sends Ctrl-C after a fixed sleep: on a loaded machine it fails with no mutant at all
DESELECT = ["test_simulate.py::test_command_ctrl_c_writes_the_run_so_far",
            # it sends SIGTERM to its own process; under the tracer it fails and ends the pytest session
            "test_hostile_input.py::test_stop_on_signals_raises_terminated_for_sigterm_and_records_the_rest"]
# seconds a pytest run takes before its first test (interpreter, sympy, casadi, collection), added to each timeout
STARTUP = 30.0


def all_mutants(relative: str):
    path = REPO / relative
    raw = c_template_mutants(path) if relative.endswith(".j2") else python_mutants(
        path, strings=relative.startswith("runtime/"))
    return [Mutant(k, *m) for k, m in enumerate(raw)]


# ------------------------------------------------------------------ which tests run what

def shadow_package(root: Path):
    """codegen/ as mmgen, runtime/ as mmgen.runtime, templates/ as mmgen.templates under root/pkg."""
    pkg = root / "pkg" / "mmgen"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(REPO / "codegen", pkg, ignore=ignore)
    shutil.copytree(REPO / "runtime", pkg / "runtime", ignore=ignore)
    shutil.copytree(REPO / "templates", pkg / "templates", ignore=ignore)
    return root / "pkg"


def target_path(pkg: Path, relative: str) -> Path:
    top, rest = relative.split("/", 1)
    return pkg / "mmgen" / ({"codegen": "", "runtime": "runtime", "templates": "templates"}[top]) / rest


def _digest(paths) -> str:
    h = hashlib.sha256()
    for path in sorted(paths):
        h.update(str(path.name).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


class Trace:
    """One clean run of the pool under tests/mutation/tracer.py: per test, its lines in each traced file and its time."""

    def __init__(self, record: dict):
        self.tests = record["tests"]            # nodeid -> {"lines": {file: [line]}, "seconds", "outcome", "extra"}
        self.order = list(self.tests)
        self.shared_seconds = record["shared_seconds"]      # context -> seconds (fixture set-up, solver builds)

    def reaching(self, relative: str, lines=None) -> list:
        """Tests that passed cleanly and ran ``relative`` (any line, or one of ``lines``), in run order."""
        chosen = []
        for nodeid in self.order:
            entry = self.tests[nodeid]
            if entry["outcome"] != "passed":
                continue
            ran = entry["lines"].get(relative)
            if ran and (lines is None or not set(lines).isdisjoint(ran)):
                chosen.append(nodeid)
        return chosen

    def estimate(self, nodeids) -> float:
        """Seconds the tests took in the clean run, with each shared set-up (fixture, solver build) once."""
        shared = set()
        total = 0.0
        for nodeid in nodeids:
            total += self.tests[nodeid]["seconds"]
            shared.update(self.tests[nodeid]["shared"])
        return total + sum(self.shared_seconds.get(c, 0.0) for c in shared)


def _combine_trace(scratch: Path, pkg: Path, tests_dir: Path, record: dict, traced: dict) -> dict:
    import coverage

    cov = coverage.Coverage(data_file=str(scratch / "trace" / "lines"), config_file=False)
    cov.combine(data_paths=[str(scratch / "trace")], strict=False)
    data = cov.get_data()
    by_context = {}
    names = {str(path.resolve()): relative for relative, path in traced.items()}
    for measured in data.measured_files():
        relative = names.get(str(Path(measured).resolve()))
        if relative is None:
            continue
        for line, contexts in data.contexts_by_lineno(measured).items():
            for context in contexts:
                by_context.setdefault(context, {}).setdefault(relative, set()).add(line)
    uses = record["uses"]
    tests = {}
    for nodeid, entry in record["tests"].items():
        contexts = {nodeid, *entry["fixtures"]}
        frontier = list(contexts)
        while frontier:       # a fixture may itself have read a solver another test built
            for used in uses.get(frontier.pop(), []):
                if used not in contexts:
                    contexts.add(used)
                    frontier.append(used)
        lines = {}
        for context in contexts:
            for relative, found in by_context.get(context, {}).items():
                lines.setdefault(relative, set()).update(found)
        tests[nodeid] = {"lines": {k: sorted(v) for k, v in lines.items()}, "seconds": entry["seconds"],
                         "outcome": entry["outcome"], "shared": sorted(contexts - {nodeid})}
    shared_seconds = dict(record["fixture_seconds"])
    for context, seconds in record["build_seconds"].items():
        shared_seconds[context] = shared_seconds.get(context, 0.0) + seconds
    return {"tests": tests, "shared_seconds": shared_seconds}


def located(tests_dir: Path, name: str) -> str:
    """``name`` (a test file's name, perhaps with ``::test``) as a path relative to tests_dir, found in its
    folders; unchanged when no file of that name is there."""
    filename, sep, rest = name.partition("::")
    found = sorted(tests_dir.rglob(filename)) if not Path(filename).parent.parts else []
    found = [f for f in found if "mutation" not in f.relative_to(tests_dir).parts]
    return (found[0].relative_to(tests_dir).as_posix() if found else filename) + sep + rest


def trace(pkg: Path, tests_dir: Path, scratch: Path, cache: Path, label: str, pool=POOL) -> Trace:
    """The pool run once, cleanly, recording per test the lines of every traced file (cached by content)."""
    traced = {relative: target_path(pkg, relative) for relative in TRACED_FILES}
    # what the run depends on: the package, the pool's test files and the helpers beside them (conftest, oracle)
    pool = [located(tests_dir, name) for name in pool]
    pooled = {name.split("::")[0] for name in pool}
    key = _digest([p for p in pkg.rglob("*") if p.is_file()]
                  + [p for p in sorted(tests_dir.rglob("*.py")) if "mutation" not in p.relative_to(tests_dir).parts
                     and (p.relative_to(tests_dir).as_posix() in pooled or not p.name.startswith("test_"))]
                  + [Path(__file__).with_name("tracer.py"), Path(__file__).parent / "trace_site" / "sitecustomize.py"])
    key += "-" + hashlib.sha256(" ".join(pool).encode()).hexdigest()[:8]
    stored = cache / f"trace-{label}-{key}.json"
    if stored.exists():
        print(f"{label}: trace {stored.name} reused", flush=True)
        return Trace(json.loads(stored.read_text()))
    work = scratch / "trace"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    here = Path(__file__).resolve().parent
    env = _environment(pkg, tests_dir, scratch)
    env["PYTHONPATH"] = os.pathsep.join([str(here / "trace_site"), str(here), env["PYTHONPATH"]])
    env["MMGEN_TRACE_INCLUDE"] = os.pathsep.join(str(p) for p in traced.values())
    env["MMGEN_TRACE_DATA"] = str(work / "lines")
    env["MMGEN_TRACE_MAP"] = str(work / "map.json")
    pool = [name for name in pool if (tests_dir / name.split("::")[0]).exists()]
    groups = {}
    for name in pool:
        groups.setdefault(name.split("::")[0], []).append(name)
    # one pytest process per test file: a test that ends its session (a signal test gone wrong ends it as
    # "interrupted") then costs only the rest of its own file, and the files after it are still traced
    started = time.perf_counter()
    maps = []
    for k, (filename, names) in enumerate(groups.items()):
        env["MMGEN_TRACE_MAP"] = str(work / f"map-{k}.json")
        env["MMGEN_TRACE_TAG"] = str(k)
        args = _pytest(tests_dir, scratch) + ["-p", "tracer"] + names + [f"--deselect={located(tests_dir, d)}" for d in DESELECT]
        proc = subprocess.run(args, cwd=tests_dir, env=env, capture_output=True, text=True)
        if not Path(env["MMGEN_TRACE_MAP"]).exists():
            raise SystemExit(f"{label}: the trace run of {filename} left no map (pytest exit {proc.returncode}):\n"
                             f"{proc.stdout[-3000:]}")
        if proc.returncode not in (0, 1, 5):
            print(f"{label}: warning: tracing {filename} ended with pytest exit {proc.returncode} (its tests "
                  f"after that point are not traced): {proc.stdout.strip().splitlines()[-1:]}", flush=True)
        maps.append(json.loads(Path(env["MMGEN_TRACE_MAP"]).read_text()))
    seconds = time.perf_counter() - started
    merged = {"tests": {}, "uses": {}, "build_seconds": {}, "fixture_seconds": {}}
    for record in maps:
        merged["tests"].update(record["tests"])
        merged["fixture_seconds"].update(record["fixture_seconds"])
        for context, used in record["uses"].items():
            merged["uses"][context] = sorted(set(merged["uses"].get(context, [])) | set(used))
        for context, value in record["build_seconds"].items():
            merged["build_seconds"][context] = merged["build_seconds"].get(context, 0.0) + value
    record = _combine_trace(scratch, pkg, tests_dir, merged, traced)
    traced_files = {n.split("::")[0] for n in record["tests"]}
    untraced = [f for f in groups if f not in traced_files]
    if untraced:
        print(f"{label}: warning: no test of {untraced} was traced", flush=True)
    failed = [n for n, e in record["tests"].items() if e["outcome"] == "failed"]
    print(f"{label}: traced {len(record['tests'])} tests of {pool} in {seconds:.0f} s"
          + (f"; failing cleanly, never selected: {failed}" if failed else ""), flush=True)
    cache.mkdir(parents=True, exist_ok=True)
    stored.write_text(json.dumps(record))
    return Trace(record)


def mutated_lines(relative: str, source: bytes, mutant: "Mutant"):
    """The lines a tracer reports when the mutated code runs, or None when it runs on import (any test then)."""
    if relative.endswith(".j2"):
        return None
    tree = ast.parse(source)
    at = Offsets(source)
    best = None
    inside_function = False

    def visit(node, in_function):
        nonlocal best, inside_function
        for child in ast.iter_child_nodes(node):
            if not hasattr(child, "lineno"):
                visit(child, in_function)
                continue
            start = at(child.lineno, child.col_offset)
            end = at(child.end_lineno, child.end_col_offset)
            if not (start <= mutant.start < end):
                continue
            if isinstance(child, ast.stmt):
                best, inside_function = child, in_function
            body = isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if body and isinstance(child, ast.Lambda):
                best, inside_function = child, True
            visit(child, in_function or (body and _in_body(child, mutant.start, at)))
    visit(tree, False)
    if best is None or not inside_function:
        return None
    last = best.end_lineno
    for field in ("body", "orelse", "handlers", "finalbody"):
        block = getattr(best, field, None)
        if isinstance(block, list) and block and hasattr(block[0], "lineno") and not isinstance(best, ast.Lambda):
            last = min(last, block[0].lineno - 1)
    return list(range(best.lineno, max(best.lineno, last) + 1))


def _in_body(function, offset, at) -> bool:
    if isinstance(function, ast.Lambda):
        body = function.body
        return at(body.lineno, body.col_offset) <= offset
    first = function.body[0]
    return at(first.lineno, first.col_offset) <= offset


# ------------------------------------------------------------------ running

def _environment(pkg: Path, tests_dir: Path, scratch: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(pkg) + os.pathsep + str(tests_dir)
    env["MMGEN_CACHE_DIR"] = str(scratch / "cache")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    for name in ("MMGEN_TRACE_CONTEXT", "MMGEN_TRACE_DATA", "MMGEN_TRACE_INCLUDE", "MMGEN_TRACE_MAP", "MMGEN_TRACE_TAG"):
        env.pop(name, None)
    return env


def _pytest(tests_dir: Path, scratch: Path) -> list:
    return [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--no-header", "-o", "addopts=",
            "--basetemp", str(scratch / "pytest"), "--rootdir", str(tests_dir)]


def run_selection(pkg: Path, tests_dir: Path, selection, timeout: float, scratch: Path):
    """Run pytest -x over ``selection`` (node ids or files of tests_dir): (status, seconds, first failing test)."""
    args = _pytest(tests_dir, scratch) + ["-x"]
    args += [s if s.startswith("-") else str(tests_dir / located(tests_dir, s)) for s in selection]
    started = time.perf_counter()
    try:
        proc = subprocess.run(args, cwd=tests_dir, env=_environment(pkg, tests_dir, scratch), capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - started, ""
    seconds = time.perf_counter() - started
    failed = re.findall(r"^(?:FAILED|ERROR) (.+?)(?: - .*)?$", proc.stdout, re.M)
    if proc.returncode == 0:
        return "survived", seconds, ""
    if proc.returncode in (1, 2, 3, 4):
        # 2: collection stopped, 4: the named tests cannot be found (the mutant broke an import: the same
        # node ids collect on the clean code), 3: an internal error the mutant caused
        return "killed", seconds, failed[0] if failed else f"pytest exit {proc.returncode}: " + " ".join(
            proc.stdout.strip().splitlines()[-1:])
    if proc.returncode < 0:
        # the test process died of a signal (SIGFPE, SIGSEGV, SIGABRT): the mutated C crashed under the tests,
        # which fail; a timeout is caught above, and no clean run of the selection dies so
        return "killed", seconds, f"the test process crashed (signal {-proc.returncode})"
    return "error", seconds, f"pytest exit {proc.returncode}: {proc.stdout.strip().splitlines()[-1:]}"


@dataclass
class Stage:
    label: str
    tests_dir: Path
    trace: Trace
    reaching: list          # tests that run the traced file at all


def _by_file(trace: Trace, nodeids: list) -> list:
    """Node ids grouped by test file (module fixtures set up once), the files with the cheapest first."""
    files = {}
    for nodeid in nodeids:
        files.setdefault(nodeid.split("::")[0], []).append(nodeid)
    return [n for group in sorted(files.values(), key=trace.estimate) for n in group]


def run_mutant(m: Mutant, stage: Stage, relative: str, lines, factor: float, pkg: Path, scratch: Path,
               first: str = "", passed=()):
    """(status, seconds, failing test, selection size) of one mutant in one stage.

    ``passed``: tests this mutant already passed in an earlier stage from a byte-identical test file
    (and conftest.py): deterministic tests, so they are not run again.
    """
    selection = stage.reaching if lines is None else stage.trace.reaching(TRACED_AS.get(relative, relative), lines)
    selection = [t for t in selection if t not in passed]
    if not selection:
        return "survived", 0.0, "no test runs this line", 0
    selection = _by_file(stage.trace, selection)
    spent = 0.0
    if first and first in selection and len(selection) > 1:
        # the test that killed it before, if it is still here: one test decides most mutants
        timeout = STARTUP + factor * stage.trace.estimate([first])
        status, seconds, failed = run_selection(pkg, stage.tests_dir, [first], timeout, scratch)
        spent += seconds
        if status == "killed":
            return status, spent, failed, 1
    timeout = STARTUP + factor * stage.trace.estimate(selection)
    status, seconds, failed = run_selection(pkg, stage.tests_dir, selection, timeout, scratch)
    return status, spent + seconds, failed, len(selection)


def _same(a: Path, b: Path, name: str) -> bool:
    return (a / name).exists() and (b / name).exists() and (a / name).read_bytes() == (b / name).read_bytes()


def unchanged_tests(old: Path, new: Path) -> set:
    """'file::test_name' of the test functions that are the same code in both folders.

    The same code: the function (with its decorators: the parameters) is the same statement, and
    so is everything else at the top of its module (imports, helpers, fixtures, constants), and
    the helper modules of the old folder (conftest.py, ...) are byte-identical in the new one.
    """
    # a helper only in the new folder is imported by no unchanged module (their imports are the same)
    helpers = {p.name for p in old.glob("*.py") if not p.name.startswith("test_")}
    if not all(_same(old, new, name) for name in helpers):
        return set()
    same = set()
    for path in old.glob("test_*.py"):
        if not (new / path.name).exists():
            continue
        trees = [ast.parse((folder / path.name).read_bytes()) for folder in (old, new)]
        tests, context = [], []
        for tree in trees:
            found, rest = {}, []
            for node in tree.body:
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name.startswith("test"):
                    found[node.name] = ast.dump(node)
                else:
                    rest.append(ast.dump(node))
            tests.append(found)
            context.append(rest)
        if context[0] != context[1]:
            continue
        same |= {f"{path.name}::{name}" for name, dump in tests[0].items() if tests[1].get(name) == dump}
    return same


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", required=True, choices=sorted(TARGETS))
    parser.add_argument("--sample", type=int, default=40, help="mutants drawn at random (0: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tests-before", type=Path, help="tests/ of the suite before; default: only 'after'")
    parser.add_argument("--timeout-factor", type=float, default=3.0,
                        help="a mutant's timeout: this times its tests' clean time, plus %d s start-up" % STARTUP)
    parser.add_argument("--retry-factor", type=float, default=4.0,
                        help="timed-out mutants are run once more with the timeout factor times this")
    parser.add_argument("--trace-cache", type=Path, default=Path(__file__).resolve().parent / ".traces")
    parser.add_argument("--pool", type=lambda text: text.split(","), default=POOL,
                        help="comma-separated test files (or node ids) to trace instead of the default pool")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--list", action="store_true", help="only list the mutants")
    parser.add_argument("--only", type=lambda text: [int(v) for v in text.split(",")],
                        help="comma-separated mutant ids to run (e.g. after new tests)")
    args = parser.parse_args(argv)

    relative = TARGETS[args.target]
    if not args.list and importlib.util.find_spec("coverage") is None:
        print("mutate.py needs coverage.py to see which tests run a line: pip install '.[mutation]'", file=sys.stderr)
        return 3
    mutants = all_mutants(relative)
    total = len(mutants)
    if args.only:
        mutants = [m for m in mutants if m.ident in set(args.only)]
    elif args.sample and args.sample < total:
        mutants = sorted(random.Random(args.seed).sample(mutants, args.sample), key=lambda m: m.ident)
    if args.list:
        for m in mutants:
            print(f"#{m.ident} line {m.line} {m.operator}: {m.original!r} -> {m.replacement!r}")
        return 0
    with tempfile.TemporaryDirectory(prefix=f"mmgen-mutation-{args.target}-") as scratch_name:
        scratch = Path(scratch_name)
        pkg = shadow_package(scratch)
        target = target_path(pkg, relative)
        original = target.read_bytes()
        stages = []
        for label, tests_dir in (("before", args.tests_before), ("after", REPO / "tests")):
            if tests_dir is None:
                continue
            tests_dir = tests_dir.resolve()
            found = trace(pkg, tests_dir, scratch, args.trace_cache, label, args.pool)
            reaching = found.reaching(TRACED_AS.get(relative, relative))
            reaching += [t for t in found.order if found.tests[t]["outcome"] == "passed" and t not in reaching
                         and t.split("::")[0] in COMPILES_TEMPLATE.get(relative, [])]
            stages.append(Stage(label, tests_dir, found, reaching))
            print(f"{label}: {len(reaching)} tests run {TRACED_AS.get(relative, relative)} "
                  f"({found.estimate(reaching):.0f} s cleanly)", flush=True)
        unchanged = set()
        if len(stages) == 2:
            unchanged = unchanged_tests(stages[0].tests_dir, stages[1].tests_dir)
            print(f"{len(unchanged)} test functions the same before and after (a survivor's passes of them are "
                  f"not rerun)", flush=True)
        for m in mutants:
            lines = mutated_lines(relative, original, m)
            target.write_bytes(m.apply(original))
            try:
                verdicts = []
                first = ""
                passed = set()
                for stage in stages:
                    status, seconds, failed, size = run_mutant(m, stage, relative, lines, args.timeout_factor,
                                                               pkg, scratch, first, passed)
                    if status == "timeout":
                        status, more, failed, size = run_mutant(m, stage, relative, lines,
                                                                args.timeout_factor * args.retry_factor,
                                                                pkg, scratch, first, passed)
                        seconds += more
                        failed = failed or "timed out twice"
                    first = failed if status == "killed" else ""
                    if status == "survived" and len(stages) == 2 and stage is stages[0]:
                        reached = stage.reaching if lines is None else stage.trace.reaching(
                            TRACED_AS.get(relative, relative), lines)
                        passed = {t for t in reached if t.split("[")[0] in unchanged}
                    verdicts.append({"stage": stage.label, "status": status, "seconds": round(seconds, 1),
                                     "failed_test": failed, "tests": size})
                    m.seconds += seconds
                m.status = verdicts[0]["status"]
                m.status_after = verdicts[-1]["status"]
                m.failed_test = verdicts[-1]["failed_test"]
                m.verdicts = verdicts
            finally:
                target.write_bytes(original)
            if args.json:       # after every mutant, so a run stopped early keeps what it decided
                _write_json(args, relative, total, [d for d in mutants if d.verdicts], stages)
            print(f"#{m.ident} line {m.line} {m.operator} {m.original!r}->{m.replacement!r}: "
                  + " / ".join(f"{v['status']} ({v['tests']} tests, {v['seconds']:.0f} s{', ' + v['failed_test'] if v['failed_test'] else ''})"
                               for v in m.verdicts), flush=True)
    print(json.dumps(_write_json(args, relative, total, mutants, stages) if args.json
                     else _summary(args, relative, total, mutants, stages)), flush=True)
    return 0


def _summary(args, relative, total, mutants, stages) -> dict:
    summary = {"target": args.target, "file": relative, "mutants_total": total, "sampled": len(mutants),
               "seed": args.seed, "timeout_factor": args.timeout_factor, "retry_factor": args.retry_factor}
    for k, stage in enumerate(stages):
        statuses = [m.verdicts[k]["status"] for m in mutants]
        summary[stage.label] = {s: statuses.count(s) for s in ("killed", "timeout", "survived", "error")}
        summary[stage.label]["unreached"] = sum(m.verdicts[k]["failed_test"] == "no test runs this line"
                                                for m in mutants)
    return summary


def _write_json(args, relative, total, mutants, stages) -> dict:
    summary = _summary(args, relative, total, mutants, stages)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"summary": summary, "mutants": [asdict(m) for m in mutants]}, indent=1))
    return summary


if __name__ == "__main__":
    sys.exit(main())
