"""Compiling a generated solver into a shared library with the system C compiler.

The solver folder is a cache shared by processes and threads (campaign
workers, test runs, a user's shell).  Its rules:

- The stamp ``.lib<prefix>.so.hash`` records a key (the sources, headers and
  flags), the compiler and the SHA-256 of the library it describes.  A
  library is used as built only if its bytes have that hash: a truncated or
  replaced library is rebuilt, or, where that is impossible, reported; it is
  never loaded.
- A warm cache (sources, stamp and library agree) is used as it is: no
  compiler, no lock and no write are needed, so it loads from a read-only
  folder and on a machine without a compiler.
- A build takes the folder's lock ``.<prefix>.lock`` (filelock; the lock file
  stays after release, so every waiter locks the same inode), checks again
  whether another process built it meanwhile, compiles into a uniquely named
  temporary file beside the library, checks in a separate process that the
  output loads and exports the expected functions (a compiler that exits 0
  with garbage is not a build), and renames it into place.  A process that
  has the old library loaded keeps its mapping.
"""
from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from filelock import FileLock

from .fileio import atomic_path, atomic_write_text

FLAGS = ["-O2", "-fPIC", "-shared", "-std=c99"]
STAMP_VERSION = 2

# What MMGEN_SIMD adds to FLAGS.  The generated C is the same portable C99
# either way; the flag decides what the compiler makes of the batch's lane
# loops (templates/solver_batch.c.j2): SSE2, the x86-64 baseline, without
# one, 4-wide AVX2 with "avx2" (benchmarks/README.md: about 0.45x the single
# call per state instead of 0.66x).  "auto" picks avx2 where this machine
# has it and falls back to the portable build elsewhere.  Not the default:
# an AVX2 library in a cache folder shared with an older machine would die
# there with SIGILL, and the portable one runs everywhere.
SIMD_FLAGS = {"portable": [], "avx2": ["-mavx2"]}
SIMD_CHOICES = ("portable", "avx2", "auto")


class CompilerError(RuntimeError):
    """No C compiler, or the compiler rejected the generated code or produced no library."""


class OutputError(RuntimeError):
    """The output folder cannot be created or written."""


@dataclass
class BuildResult:
    library: Path
    rebuilt: bool
    seconds: float
    compiler: str


def _has_avx2() -> bool:
    try:
        with open("/proc/cpuinfo") as handle:
            return any(line.startswith("flags") and " avx2" in line for line in handle)
    except OSError:
        return False


def build_flags() -> list:
    """FLAGS and what $MMGEN_SIMD (portable, avx2 or auto; default portable) adds to them."""
    choice = os.environ.get("MMGEN_SIMD", "").strip().lower() or "portable"
    if choice not in SIMD_CHOICES:
        raise CompilerError(f"MMGEN_SIMD={os.environ['MMGEN_SIMD']!r}: expected one of "
                            + ", ".join(SIMD_CHOICES))
    if choice == "auto":
        choice = "avx2" if _has_avx2() else "portable"
    elif choice == "avx2" and not _has_avx2():
        raise CompilerError("MMGEN_SIMD=avx2, but this machine's processor has no AVX2 (/proc/cpuinfo): "
                            "unset it, or use auto to build the portable library here")
    return FLAGS + SIMD_FLAGS[choice]


def find_compiler() -> str:
    """$CC if set (it must name an executable), else clang, cc or gcc, the first present."""
    chosen = os.environ.get("CC", "").strip()
    if chosen:
        try:
            program = shlex.split(chosen)[0]
        except (ValueError, IndexError):
            program = ""
        if not program or not shutil.which(program):
            raise CompilerError(f"$CC is {chosen!r}, which is not an executable C compiler: "
                                "set CC to one (for example CC=gcc) or unset it to use clang, cc or gcc")
        return chosen
    for candidate in ("clang", "cc", "gcc"):
        if shutil.which(candidate):
            return candidate
    raise CompilerError(
        "no C compiler found (tried $CC, clang, cc, gcc): install one, for example "
        "'apt-get install gcc' on Debian/Ubuntu or 'xcode-select --install' on macOS")


def library_name(prefix: str) -> str:
    if sys.platform == "darwin":
        return f"lib{prefix}.dylib"
    return f"lib{prefix}.so"


def solver_lock(directory: Path, prefix: str) -> FileLock:
    """The lock that serializes writing and building one solver in ``directory``.

    One instance per path in a process (reentrant within a thread, exclusive
    between threads and processes).
    """
    return FileLock(Path(directory) / f".{prefix}.lock", is_singleton=True, preserve_lock_file=True)


def acquire(lock: FileLock, directory: Path):
    """``lock`` acquired, or OutputError naming the folder that cannot take it."""
    try:
        return lock.acquire()
    except OSError as exc:
        raise OutputError(f"cannot lock the solver folder {directory} for a build "
                          f"({exc.strerror or exc}): the folder must be writable to build a "
                          "missing, stale or damaged library") from None


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _source_key(sources: list, headers: list, flags: list) -> str:
    digest = hashlib.sha256()
    for path in sources + headers:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(" ".join(flags).encode())
    return digest.hexdigest()


def _read_stamp(stamp: Path) -> dict | None:
    try:
        record = json.loads(stamp.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(record, dict) or record.get("version") != STAMP_VERSION:
        return None
    return record


def _warm(library: Path, stamp: Path, key: str, requested: str | None) -> str | None:
    """The compiler of a usable existing build, or None (stale, damaged or missing)."""
    record = _read_stamp(stamp)
    if record is None or record.get("key") != key:
        return None
    if requested is not None and record.get("compiler") != requested:
        return None
    try:
        if _sha256(library) != record.get("library_sha256"):
            return None
    except OSError:
        return None
    return str(record.get("compiler"))


# Run in a child process: loading a damaged library can crash the loader, and
# the caller must survive that.
_LOAD_CHECK = """
import ctypes, sys
lib = ctypes.CDLL(sys.argv[1])
missing = [name for name in sys.argv[2:] if not hasattr(lib, name)]
if missing:
    sys.exit("does not export " + ", ".join(missing))
"""


def check_library(path: Path, symbols: list) -> str | None:
    """Why ``path`` is not a loadable library exporting ``symbols`` (None if it is)."""
    try:
        proc = subprocess.run([sys.executable, "-c", _LOAD_CHECK, str(path), *symbols],
                              capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"cannot check it: {exc}"
    if proc.returncode == 0:
        return None
    lines = proc.stderr.strip().splitlines()
    return lines[-1] if lines else f"loading it exits with status {proc.returncode}"


def compile_solver(directory: Path, prefix: str, compiler: str | None = None,
                   sources: list | None = None, symbols: list | None = None) -> BuildResult:
    """Build lib<prefix>.so from the solver's sources unless an identical build exists.

    ``compiler`` (else $CC, else the first of clang, cc, gcc) is used only if
    something must be built; an explicit compiler or $CC that differs from
    the one recorded in the stamp forces a rebuild.  ``symbols`` (default:
    ``<prefix>_evaluate`` and ``<prefix>_layout_digest``) must be exported by
    the result.
    """
    directory = Path(directory)
    if sources is None:
        sources = [p.name for p in directory.glob(f"{prefix}*.c")]
    sources = [directory / name for name in sorted(sources)]
    headers = sorted(directory.glob(f"{prefix}*.h"))
    if not sources:
        raise CompilerError(f"no C sources for {prefix} in {directory}")
    symbols = symbols or [f"{prefix}_evaluate", f"{prefix}_layout_digest"]
    library = directory / library_name(prefix)
    stamp = directory / f".{library.name}.hash"
    requested = compiler or (os.environ.get("CC", "").strip() or None)
    flags = build_flags()
    key = _source_key(sources, headers, flags)
    built_with = _warm(library, stamp, key, requested)
    if built_with is not None:
        return BuildResult(library, False, 0.0, built_with)

    if compiler is None and requested is not None:
        find_compiler()          # a $CC that names no compiler is the problem to report
    with acquire(solver_lock(directory, prefix), directory):
        # Another process may have built it while this one waited (or was
        # between installing the library and its stamp when this one looked).
        key = _source_key(sources, headers, flags)
        built_with = _warm(library, stamp, key, requested)
        if built_with is not None:
            return BuildResult(library, False, 0.0, built_with)
        compiler = compiler or find_compiler()
        started = time.perf_counter()
        _remove_dead_temporaries(library)
        try:
            with atomic_path(library) as temporary:
                _compile(compiler, flags, sources, temporary, directory)
                problem = check_library(temporary, symbols)
                if problem:
                    raise CompilerError(f"{compiler} exited 0 but its output for {prefix} is not a "
                                        f"usable library ({problem}): check $CC and the compiler")
                library_hash = _sha256(temporary)
            record = {"version": STAMP_VERSION, "key": key, "compiler": compiler,
                      "flags": flags, "library_sha256": library_hash}
            atomic_write_text(stamp, json.dumps(record, indent=1) + "\n")
        except OSError as exc:
            raise OutputError(f"cannot write the library for {prefix} in {directory} "
                              f"({exc.strerror or exc}): the folder must be writable to rebuild a "
                              "missing, stale or damaged library") from None
    return BuildResult(library, True, time.perf_counter() - started, compiler)


def _remove_dead_temporaries(library: Path) -> None:
    """Temporaries of builds that were killed (SIGKILL, power loss) before they cleaned up.

    Called under the folder's lock, so no live build of this library owns one.
    """
    for leftover in library.parent.glob(f".{library.name}.*{library.suffix}"):
        try:
            leftover.unlink()
        except OSError:
            pass


def _compile(compiler: str, flags: list, sources: list, output: Path, directory: Path) -> None:
    command = [*shlex.split(compiler), *flags, "-o", str(output), *map(str, sources), "-lm"]
    try:
        proc = subprocess.run(command, capture_output=True, text=True)
    except OSError as exc:
        raise CompilerError(f"cannot run {compiler}: {exc.strerror or exc}") from None
    if proc.returncode != 0:
        lines = proc.stderr.strip().splitlines()
        if len(lines) > 30:           # the first diagnostics say what is wrong
            lines = lines[:30] + [f"... ({len(lines) - 30} more lines)"]
        raise CompilerError(f"{compiler} failed on {', '.join(p.name for p in sources)} in "
                            f"{directory}" + (":\n" + "\n".join(lines) if lines else
                                              f" (exit status {proc.returncode}, no message)"))
