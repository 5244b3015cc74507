"""A small mutation tester for mmgen's model, layout, printed terms, scenario checks, results and the C integrator.

Not part of the default pytest run (nothing here is named test_*).  Usage, from the repository root:

    nice -n 10 python tests/mutation/mutate.py --target model --sample 40 --seed 0 \
        --tests-before BEFORE_TESTS_DIR --json out/model.json

For each target file it lists every mutant its operators can make, draws ``--sample`` of them
(seeded; all with --sample 0), and for each mutant builds a shadow copy of the package
(codegen/ as mmgen, runtime/ as mmgen.runtime, templates/ as mmgen.templates) with the one
change, puts it first on PYTHONPATH and runs the target's test selection with ``pytest -x``
under a per-mutant timeout.  A mutant is killed when the selection fails (or times out, counted
apart), survives when it passes.  ``--tests-before DIR`` runs the selection from another copy of
tests/ (the suite before this work); the mutants that survive it are then run against what is
new or changed in the current tests/ ("after": the target's added tests plus those files of the
selection that differ from the old copy; what did not change cannot kill them a second time).
The unmutated code must pass both selections first.  On a loaded machine a timeout says little:
rerun those mutants with --only and a larger --timeout-factor.

Why a mutator of our own rather than mutmut or cosmic-ray: one of the targets is a jinja2
template of C code, and every mutant has to be regenerated and compiled through the real
toolchain; both tools mutate Python only and drive their own runners.  The operators are the
classic ones: arithmetic (+ -, * /, ** -> *), comparisons (< <=, > >=, == !=, < >), and/or,
dropped `not` and unary minus, constants (n -> n + 1, x -> 2 x, True <-> False, a message
string altered), an if condition negated, a call statement removed; in C, the same on
operators and literals outside jinja tags, comments and preprocessor lines.

tests/test_generated.py is never in a selection: it compares generated/ byte for byte, so it
would kill every change to the model or the templates without saying anything about behaviour.
"""
from __future__ import annotations

import argparse
import ast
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

REPO = Path(__file__).resolve().parents[2]

# a test that sends Ctrl-C after a fixed sleep: on a loaded machine it fails with no mutant at all
UNTIMED = "--deselect=test_simulate.py::test_command_ctrl_c_writes_the_run_so_far"
# target -> (file, test selection before, added after); selections are pytest node ids or files
TARGETS = {
    "model": ("codegen/model.py",
              ["test_derivative.py", "test_verify.py", "test_plots.py::test_bodies_are_drawn_where_the_kinematics_put_them",
               "test_scenario.py"],
              ["test_oracle.py", "test_integrator_rules.py"]),
    "layout": ("codegen/layout.py",
               ["test_derivative.py", "test_generator.py", "test_verify.py", "test_scenario.py"],
               ["test_oracle.py"]),
    "printed": ("codegen/printed.py", ["test_verify.py"],
                ["test_verify.py::test_every_row_verdict_and_cause_on_the_paper_terms",
                 "test_verify.py::test_symbolic_verdicts_pinned_at_two_robots"]),
    "checks": ("runtime/checks.py", ["test_scenario.py"], ["test_scenario_rules.py"]),
    "scenario": ("runtime/scenario.py", ["test_scenario.py"], ["test_scenario_rules.py"]),
    "toml_io": ("runtime/toml_io.py", ["test_scenario.py"], ["test_scenario_rules.py"]),
    "result": ("runtime/result.py", ["test_simulate.py", "test_plots.py", UNTIMED], ["test_result_roundtrip.py"]),
    "integrator": ("templates/integrator.c.j2", ["test_simulate.py", UNTIMED], ["test_integrator_rules.py"]),
}


@dataclass
class Mutant:
    ident: int
    line: int
    operator: str
    original: str
    replacement: str
    start: int          # byte offsets into the file
    end: int
    status: str = "pending"
    status_after: str = ""
    seconds: float = 0.0
    failed_test: str = ""

    def apply(self, source: bytes) -> bytes:
        return source[:self.start] + self.replacement.encode() + source[self.end:]


# ------------------------------------------------------------------ Python operators

BINOPS = {ast.Add: ("+", "-"), ast.Sub: ("-", "+"), ast.Mult: ("*", "/"), ast.Div: ("/", "*"),
          ast.Pow: ("**", "*"), ast.FloorDiv: ("//", "/")}
CMPOPS = {ast.Lt: ("<", "<="), ast.LtE: ("<=", "<"), ast.Gt: (">", ">="), ast.GtE: (">=", ">"),
          ast.Eq: ("==", "!="), ast.NotEq: ("!=", "==")}
SWAP = {ast.Lt: ">", ast.Gt: "<"}


class _Offsets:
    def __init__(self, source: bytes):
        self.starts = [0]
        for k, byte in enumerate(source):
            if byte == 10:
                self.starts.append(k + 1)

    def __call__(self, line, col):
        return self.starts[line - 1] + col


def _docstring_nodes(tree):
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            body = getattr(node, "body", [])
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                out.add(id(body[0].value))
    return out


def python_mutants(path: Path, strings: bool):
    source = path.read_bytes()
    tree = ast.parse(source)
    at = _Offsets(source)
    docstrings = _docstring_nodes(tree)
    in_fstring = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr):
            for sub in ast.walk(node):
                in_fstring.add(id(sub))
    found = []

    def add(line, op, start, end, replacement):
        original = source[start:end].decode()
        if original != replacement:
            found.append((line, op, original, replacement, start, end))

    def token_between(a_end, b_start, symbol, line, op, replacement):
        segment = source[a_end:b_start].decode()
        for match in re.finditer(re.escape(symbol), segment):
            k = match.start()
            before = segment[k - 1] if k > 0 else " "
            after = segment[k + len(symbol)] if k + len(symbol) < len(segment) else " "
            if symbol in ("*", "/") and (before == symbol or after == symbol):
                continue
            if symbol in ("<", ">") and after == "=":
                continue
            start = a_end + len(segment[:k].encode())
            add(line, op, start, start + len(symbol.encode()), replacement)
            return

    for node in ast.walk(tree):
        if id(node) in in_fstring and not isinstance(node, ast.JoinedStr):
            continue
        if isinstance(node, ast.BinOp) and type(node.op) in BINOPS:
            symbol, repl = BINOPS[type(node.op)]
            token_between(at(node.left.end_lineno, node.left.end_col_offset),
                          at(node.right.lineno, node.right.col_offset), symbol, node.lineno, "arithmetic", repl)
        elif isinstance(node, ast.AugAssign) and type(node.op) in (ast.Add, ast.Sub):
            symbol, repl = BINOPS[type(node.op)]
            token_between(at(node.target.end_lineno, node.target.end_col_offset),
                          at(node.value.lineno, node.value.col_offset), symbol + "=", node.lineno, "arithmetic",
                          repl + "=")
        elif isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in CMPOPS:
            symbol, repl = CMPOPS[type(node.ops[0])]
            a, b = at(node.left.end_lineno, node.left.end_col_offset), at(node.comparators[0].lineno,
                                                                          node.comparators[0].col_offset)
            token_between(a, b, symbol, node.lineno, "comparison", repl)
            if type(node.ops[0]) in SWAP:
                token_between(a, b, symbol, node.lineno, "comparison", SWAP[type(node.ops[0])])
        elif isinstance(node, ast.BoolOp) and len(node.values) >= 2:
            symbol, repl = ("and", "or") if isinstance(node.op, ast.And) else ("or", "and")
            token_between(at(node.values[0].end_lineno, node.values[0].end_col_offset),
                          at(node.values[1].lineno, node.values[1].col_offset), symbol, node.lineno, "boolean",
                          repl)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.Not, ast.USub)):
            start = at(node.lineno, node.col_offset)
            operand = at(node.operand.lineno, node.operand.col_offset)
            add(node.lineno, "unary", start, operand, "")
        elif isinstance(node, ast.Constant) and id(node) not in docstrings:
            start, end = at(node.lineno, node.col_offset), at(node.end_lineno, node.end_col_offset)
            value = node.value
            if isinstance(value, bool):
                add(node.lineno, "constant", start, end, str(not value))
            elif isinstance(value, int):
                add(node.lineno, "constant", start, end, str(value + 1))
            elif isinstance(value, float):
                add(node.lineno, "constant", start, end, repr(value * 2 if value else 1.0))
            elif isinstance(value, str) and strings and len(value) >= 3 and node.lineno == node.end_lineno:
                text = source[start:end].decode()
                quote = text[0] if text[0] in "'\"" else None
                if quote:
                    add(node.lineno, "string", start, end, quote + "XX" + text[1:])
        elif isinstance(node, (ast.If, ast.While)) and not isinstance(node.test, ast.Constant):
            start, end = at(node.test.lineno, node.test.col_offset), at(node.test.end_lineno, node.test.end_col_offset)
            add(node.lineno, "negate", start, end, "not (" + source[start:end].decode() + ")")
        elif isinstance(node, ast.Expr) and isinstance(node.value, ast.Call):
            start, end = at(node.lineno, node.col_offset), at(node.end_lineno, node.end_col_offset)
            add(node.lineno, "statement", start, end, "pass")
    found.sort(key=lambda m: (m[4], m[1], m[3]))
    return found


# ------------------------------------------------------------------ C template operators

C_TOKENS = [(r"<=", ["<"]), (r">=", [">"]), (r"==", ["!="]), (r"!=", ["=="]),
            (r"(?<![<-])<(?![<=])", ["<=", ">"]), (r"(?<![>-])>(?![>=])", [">=", "<"]),
            (r"&&", ["||"]), (r"\|\|", ["&&"]), (r" \+ ", [" - "]), (r" - ", [" + "]), (r" \* ", [" / "]),
            (r" / ", [" * "]), (r"(?<![\w.])\d+\.\d+(?:e[+-]?\d+)?(?![\w.])", None), (r"(?<![\w.])\d+(?![\w.])", None),
            (r"!\(", ["("]), (r"\+\+", ["--"])]


def _literal_mutation(text):
    if "." in text or "e" in text:
        value = float(text)
        return [repr(value * 2 if value else 1.0)]
    value = int(text)
    return [str(value + 1)] + ([str(value - 1)] if value > 0 else [])


def c_template_mutants(path: Path):
    source = path.read_bytes()
    text = source.decode()
    found = []
    offset = 0
    in_comment = False
    for number, line in enumerate(text.splitlines(keepends=True), start=1):
        start_of_line = offset
        offset += len(line.encode())
        stripped = line.strip()
        masked = line
        if in_comment:
            if "*/" not in line:
                continue
            in_comment = False
            masked = " " * (line.index("*/") + 2) + line[line.index("*/") + 2:]
        if stripped.startswith("#") or stripped.startswith("{%") or stripped.startswith("{#"):
            continue
        # blank out comments and jinja expressions so their contents are never mutated
        masked = re.sub(r"/\*.*?\*/", lambda m: " " * len(m.group()), masked)
        if "/*" in masked:
            masked = masked[:masked.index("/*")] + " " * (len(masked) - masked.index("/*"))
            in_comment = True
        masked = re.sub(r"\{\{.*?\}\}|\{%.*?%\}", lambda m: " " * len(m.group()), masked)
        masked = re.sub(r"\"[^\"]*\"", lambda m: " " * len(m.group()), masked)
        for pattern, replacements in C_TOKENS:
            for match in re.finditer(pattern, masked):
                token = match.group()
                options = replacements if replacements is not None else _literal_mutation(token)
                begin = start_of_line + len(line[:match.start()].encode())
                for replacement in options:
                    found.append((number, "c-operator" if replacements else "c-literal", token, replacement,
                                  begin, begin + len(token.encode())))
    found.sort(key=lambda m: (m[4], m[3]))
    return found


def all_mutants(relative: str):
    path = REPO / relative
    raw = c_template_mutants(path) if relative.endswith(".j2") else python_mutants(
        path, strings=relative.startswith("runtime/"))
    return [Mutant(k, *m) for k, m in enumerate(raw)]


# ------------------------------------------------------------------ running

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


def run_selection(pkg: Path, tests_dir: Path, selection, timeout: float, scratch: Path):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(pkg) + os.pathsep + str(tests_dir)
    env["MMGEN_CACHE_DIR"] = str(scratch / "cache")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    args = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--no-header",
            "-o", "addopts=", "--basetemp", str(scratch / "pytest"), "--rootdir", str(tests_dir)]
    args += [s if s.startswith("-") else str(tests_dir / s) for s in selection]
    started = time.perf_counter()
    try:
        proc = subprocess.run(args, cwd=tests_dir, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - started, ""
    seconds = time.perf_counter() - started
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, re.M)
    if proc.returncode == 0:
        return "survived", seconds, ""
    if proc.returncode in (1, 3) or failed:
        return "killed", seconds, failed[0] if failed else proc.stdout.strip().splitlines()[-1:]
    return "killed", seconds, f"pytest exit {proc.returncode}"


def existing(tests_dir: Path, selection):
    return [s for s in selection if s.startswith("-") or (tests_dir / s.split("::")[0]).exists()]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", required=True, choices=sorted(TARGETS))
    parser.add_argument("--sample", type=int, default=40, help="mutants drawn at random (0: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tests-before", type=Path, help="tests/ of the suite before; default: only 'after'")
    parser.add_argument("--timeout-factor", type=float, default=3.0)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--list", action="store_true", help="only list the mutants")
    parser.add_argument("--only", type=lambda text: [int(v) for v in text.split(",")],
                        help="comma-separated mutant ids to run (e.g. the timeouts of a loaded machine, again)")
    args = parser.parse_args(argv)

    relative, before_selection, added = TARGETS[args.target]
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
    after_dir = REPO / "tests"
    stages = []
    if args.tests_before:
        stages.append(("before", args.tests_before, existing(args.tests_before, before_selection)))
    if args.tests_before:
        # the mutants that reach "after" passed the before selection: only what is new or changed can kill them
        changed = [s for s in before_selection if s.startswith("-") or (after_dir / s.split("::")[0]).read_bytes()
                   != (args.tests_before / s.split("::")[0]).read_bytes()]
        stages.append(("after", after_dir, existing(after_dir, added + changed)))
    else:
        stages.append(("after", after_dir, existing(after_dir, added + before_selection)))
    with tempfile.TemporaryDirectory(prefix=f"mmgen-mutation-{args.target}-") as scratch_name:
        scratch = Path(scratch_name)
        pkg = shadow_package(scratch)
        target = target_path(pkg, relative)
        original = target.read_bytes()
        timeouts = {}
        for stage, tests_dir, selection in stages:
            status, seconds, failed = run_selection(pkg, tests_dir, selection, 1800, scratch)
            if status != "survived":
                print(f"{stage}: the unmutated code fails its selection ({failed}); fix that first", file=sys.stderr)
                return 2
            timeouts[stage] = max(60.0, args.timeout_factor * seconds)
            print(f"{stage}: baseline {seconds:.1f} s over {selection}", flush=True)
        for m in mutants:
            target.write_bytes(m.apply(original))
            try:
                for stage, tests_dir, selection in stages:
                    if stage == "after" and m.status in ("killed", "timeout"):
                        m.status_after = m.status      # the after selection contains the before one
                        continue
                    status, seconds, failed = run_selection(pkg, tests_dir, selection, timeouts[stage], scratch)
                    m.seconds += seconds
                    if stage == "before":
                        m.status = status
                    else:
                        m.status_after = status
                    if failed:
                        m.failed_test = str(failed)
                if not args.tests_before:
                    m.status = m.status_after
            finally:
                target.write_bytes(original)
            print(f"#{m.ident} line {m.line} {m.operator} {m.original!r}->{m.replacement!r}: "
                  f"{m.status}{' / ' + m.status_after if args.tests_before else ''} ({m.seconds:.0f} s) "
                  f"{m.failed_test}", flush=True)
    summary = {"target": args.target, "file": relative, "mutants_total": total, "sampled": len(mutants),
               "seed": args.seed}
    for stage in ("before", "after"):
        key = "status" if stage == "before" else "status_after"
        if stage == "before" and not args.tests_before:
            continue
        statuses = [getattr(m, key) for m in mutants]
        summary[stage] = {s: statuses.count(s) for s in ("killed", "timeout", "survived")}
    print(json.dumps(summary))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"summary": summary, "mutants": [asdict(m) for m in mutants]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
