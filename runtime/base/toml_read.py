"""Reading a TOML input file, one set of rules for every kind of file.

The scenario file (:mod:`mmgen.runtime.scenario.toml_format`) and the campaign
file (:mod:`mmgen.runtime.campaign.spec_file`) are read through these
functions, so that the same fault gets the same line in both:

- the bytes (:func:`read_bytes`): a readable file of at most
  :data:`MAX_FILE_BYTES`; a missing file, a folder, a name too long, a path
  through a file or a link loop is bad input (exit 2), a file that is there
  but cannot be read (permission, I/O error) is the machine (exit 3);
- the text (:func:`decode`): UTF-8, a UTF-8 byte-order mark dropped; UTF-16,
  UTF-32, binary data and other encodings get one line saying so;
- the document (:func:`document`): TOML, nested no deeper than
  :data:`MAX_NESTING` (tomllib's own RecursionError included);
- the names (:func:`unknown_key`, :func:`table`, :func:`name_value`,
  :func:`description_value`): unknown keys listed with the accepted ones,
  tables that are not tables, the ``name`` and ``description`` strings.

``what`` names the kind of file in the messages ("scenario", "campaign");
``error`` is the exception the caller raises, called as ``error(problems,
source, exit_status=...)``.  Nothing here knows what a scenario or a
campaign holds.
"""
from __future__ import annotations

import codecs
import errno
import os
import tomllib
from pathlib import Path

from mmgen.exits import ENVIRONMENT, USAGE

from mmgen.paths import shown_path as shown
from mmgen.runtime.base.names import kind

MAX_FILE_BYTES = 64 * 2 ** 20     # the largest scenario a solver is built for is a few MiB
MAX_NESTING = 16                  # tables and arrays, the document is 1 (phi in [robot.weights] is at 8)

_BOMS = ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"),
         (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16"))


def _read_error(path: Path, exc: OSError, what: str, error):
    name, code = path.name, exc.errno
    if code == errno.ENOENT:
        line = f"the {what} file does not exist"
    elif code == errno.EISDIR:
        line = f"is a folder, expected a {what} TOML file"
    elif code == errno.ENAMETOOLONG:
        line = (f"the file name is too long for the file system ({len(name)} characters in "
                f"its last part, {len(str(path))} in all)")
    elif code == errno.ENOTDIR:
        line = "a part of the path before the file name is not a folder"
    elif code == errno.ELOOP:
        line = "the path has a symbolic link loop"
    else:
        return error([f"cannot read the {what} file: {exc.strerror or exc}"], shown(path), exit_status=ENVIRONMENT)
    return error([line], shown(path), exit_status=USAGE)


def read_bytes(path, what: str, error) -> bytes:
    """The bytes of a ``what`` file; a one-line ``error`` when it is not a readable file."""
    path = Path(path)
    try:
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR))
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise _read_error(path, exc, what, error) from None
    if len(data) > MAX_FILE_BYTES:
        raise error([f"is larger than {MAX_FILE_BYTES // 2 ** 20} MiB: not a {what} file"], shown(path))
    return data


def decode(data: bytes, source: str | None, what: str, error) -> str:
    """The UTF-8 text of a ``what`` file (a UTF-8 BOM dropped); a one-line ``error`` otherwise."""
    for bom, encoding in _BOMS:
        if data.startswith(bom):
            raise error([f"is {encoding} text (it starts with the byte-order mark "
                         f"{bom.hex(' ').upper()}); save it as UTF-8"], source)
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8):]
    zero = data.find(b"\0")
    if zero >= 0:
        raise error([f"is not a text file (a NUL byte at offset {zero}); a {what} is UTF-8 TOML text"], source)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise error([f"is not UTF-8 text: byte 0x{data[exc.start]:02X} at line {line}, column "
                     f"{column} (Latin-1 or another encoding?); save it as UTF-8"], source) from None


def _nesting_problem(data: dict, deepest: str) -> str | None:
    """Where the document nests deeper than MAX_NESTING, or None (walked without recursion)."""
    stack = [(data, 1, "")]
    while stack:
        value, depth, where = stack.pop()
        if depth > MAX_NESTING:
            return f"{where or 'top level'}: nested more than {MAX_NESTING} levels deep ({deepest})"
        if isinstance(value, dict):
            stack += [(v, depth + 1, f"{where}.{k}" if where else str(k)) for k, v in value.items()]
        elif isinstance(value, list):
            stack += [(v, depth + 1, f"{where}[{k}]") for k, v in enumerate(value)]
    return None


def document(text: str | bytes, source: str | None, what: str, error, deepest: str) -> dict:
    """The TOML document of a ``what`` file, nested no deeper than MAX_NESTING; a one-line ``error`` otherwise.

    ``text`` may be the file's bytes (decoded by :func:`decode`); a UTF-8 BOM
    is dropped.  ``deepest`` says, in the nesting message, how deep the
    deepest value of such a file is.
    """
    if isinstance(text, (bytes, bytearray)):
        text = decode(bytes(text), source, what, error)
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error([f"not valid TOML: {exc}"], source) from None
    except RecursionError:
        raise error([f"not valid TOML here: arrays or inline tables nested too deeply (a {what} "
                     f"nests at most {MAX_NESTING} levels)"], source) from None
    problem = _nesting_problem(data, deepest)
    if problem:
        raise error([problem], source)
    return data


# ------------------------------------------------------------ the names in a document

def nearest_key(key: str, allowed) -> str | None:
    """The accepted key a mistyped ``key`` most likely meant ('weigths' -> 'weights'), or None."""
    import difflib

    close = difflib.get_close_matches(key, [str(a) for a in allowed], n=1, cutoff=0.6)
    return close[0] if close else None


def unknown_key(key: str, allowed, where: str) -> str:
    """The line for a key of table ``where`` that is not one of ``allowed`` (listed in the order given),
    with the nearest accepted key as a suggestion."""
    allowed = list(allowed)
    guess = nearest_key(key, allowed)
    hint = f"did you mean {guess!r}? " if guess is not None else ""
    return f"{where}: unknown key {key!r} ({hint}expected one of: {', '.join(allowed)})"


def misspelled_keys(table: dict, allowed) -> set[str]:
    """The accepted keys that ``table`` lacks but has a near miss of: what its unknown keys stand for,
    so that a reader can leave out the "missing" lines that would only repeat the typo."""
    return {guess for key in table if key not in allowed
            for guess in [nearest_key(key, allowed)] if guess is not None and guess not in table}


def unknown_keys(table: dict, allowed, where: str) -> list[str]:
    """One :func:`unknown_key` line per key of ``table`` not in ``allowed``."""
    return [unknown_key(key, allowed, where) for key in table if key not in allowed]


def table(data: dict, key: str, problems: list, required: bool = False) -> dict | None:
    """``data[key]`` when it is a table; None (and a problem when it is there or required) otherwise."""
    if key not in data:
        if required:
            problems.append(f"missing table [{key}]")
        return None
    value = data[key]
    if not isinstance(value, dict):
        problems.append(f"{key}: expected a table [{key}], got {kind(value)}")
        return None
    return value


def name_value(data: dict, source: str | None, fallback: str, problems: list, folder: bool = False) -> str:
    """The document's ``name``: a non-empty string, by default the file's stem (``fallback`` for no file).

    ``folder``: the name also names a folder and files, so it has no slash,
    backslash or newline.
    """
    default = Path(source).stem if source and not source.startswith("<") else fallback
    name = data.get("name", default)
    if (not isinstance(name, str) or not name.strip()
            or (folder and any(c in name for c in "/\\\n"))):
        problems.append(f"name: expected a non-empty string{' without slashes' if folder else ''}, "
                        f"got {kind(name)}")
        return fallback
    return name


def description_value(data: dict, problems: list) -> str:
    """The document's ``description``: a string, empty by default."""
    description = data.get("description", "")
    if not isinstance(description, str):
        problems.append(f"description: expected a string, got {kind(description)}")
        return ""
    return description
