"""Compiling a generated solver into a shared library with the system C compiler."""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

FLAGS = ["-O2", "-fPIC", "-shared", "-std=c99"]


class CompilerError(RuntimeError):
    """No C compiler, or the compiler rejected the generated code."""


@dataclass
class BuildResult:
    library: Path
    rebuilt: bool
    seconds: float
    compiler: str


def find_compiler() -> str:
    """$CC, else clang where present, else cc, else gcc."""
    candidates = [os.environ.get("CC"), "clang", "cc", "gcc"]
    for candidate in candidates:
        if candidate and shutil.which(candidate):
            return candidate
    raise CompilerError(
        "no C compiler found (tried $CC, clang, cc, gcc): install one, for example "
        "'apt-get install gcc' on Debian/Ubuntu or 'xcode-select --install' on macOS")


def library_name(prefix: str) -> str:
    if sys.platform == "darwin":
        return f"lib{prefix}.dylib"
    return f"lib{prefix}.so"


def compile_solver(directory: Path, prefix: str, compiler: str | None = None,
                   sources: list | None = None) -> BuildResult:
    """Build lib<prefix>.so from <prefix>.c unless an identical build exists.

    The stamp holds a hash of the sources, the compiler and the flags, so a
    regenerated but unchanged solver is not rebuilt.
    """
    import time

    directory = Path(directory)
    compiler = compiler or find_compiler()
    if sources is None:
        sources = [p.name for p in directory.glob(f"{prefix}*.c")]
    sources = [directory / name for name in sorted(sources)]
    headers = sorted(directory.glob(f"{prefix}*.h"))
    if not sources:
        raise CompilerError(f"no C sources for {prefix} in {directory}")
    library = directory / library_name(prefix)
    stamp = directory / f".{library.name}.hash"
    digest = hashlib.sha256()
    parts = [path.name.encode() + b"\0" + path.read_bytes() for path in sources + headers]
    for part in (*parts, compiler.encode(), " ".join(FLAGS).encode()):
        digest.update(part)
        digest.update(b"\0")
    key = digest.hexdigest()
    if library.exists() and stamp.exists() and stamp.read_text().strip() == key:
        return BuildResult(library, False, 0.0, compiler)
    started = time.perf_counter()
    temporary = library.with_name(library.name + ".tmp")
    command = [compiler, *FLAGS, "-o", str(temporary), *map(str, sources), "-lm"]
    try:
        proc = subprocess.run(command, capture_output=True, text=True)
    except OSError as exc:
        raise CompilerError(f"cannot run {compiler}: {exc}") from None
    if proc.returncode != 0:
        raise CompilerError(f"{compiler} failed on {', '.join(p.name for p in sources)} in "
                            f"{directory}:\n{proc.stderr.strip()}")
    # Replace atomically: a process that has the old library loaded keeps it.
    os.replace(temporary, library)
    stamp.write_text(key + "\n")
    return BuildResult(library, True, time.perf_counter() - started, compiler)
