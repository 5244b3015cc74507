"""The mutants of a file: Python operator and constant mutations, and C template token mutations.

mutate.py decides which tests run each mutant and runs them; this module only says what the
mutants are (a Mutant: where, what is replaced by what).
"""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field
from pathlib import Path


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
    verdicts: list = field(default_factory=list)

    def apply(self, source: bytes) -> bytes:
        return source[:self.start] + self.replacement.encode() + source[self.end:]


# ------------------------------------------------------------------ Python operators

BINOPS = {ast.Add: ("+", "-"), ast.Sub: ("-", "+"), ast.Mult: ("*", "/"), ast.Div: ("/", "*"),
          ast.Pow: ("**", "*"), ast.FloorDiv: ("//", "/")}
CMPOPS = {ast.Lt: ("<", "<="), ast.LtE: ("<=", "<"), ast.Gt: (">", ">="), ast.GtE: (">=", ">"),
          ast.Eq: ("==", "!="), ast.NotEq: ("!=", "==")}
SWAP = {ast.Lt: ">", ast.Gt: "<"}


class Offsets:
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
    at = Offsets(source)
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
