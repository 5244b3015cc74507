"""The compile cache shared by processes: races, damage, odd compilers, read-only use.

Every scenario runs in real child processes (as campaign workers and a
user's shells do), so a crash while loading a library (SIGBUS on a
truncated file) shows up as a signal in the exit status, not as a dead
test run.
"""
from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from support import run_mmgen

SHAPE = (1, 1, 1, 0)
NAME = "mm_N1_n1_q1_z0"

# Build (or reuse) the solver in argv[1], evaluate rhs at one state, print a
# JSON line: whether it was rebuilt, the compiler, xdot.  With argv[2] ==
# "together" it first prints "ready" and waits for a line on stdin, so that
# the test can start every builder at once, whenever the last one is ready.
LOAD = textwrap.dedent("""
    import json, sys
    import mmgen
    from mmgen import sampling
    shape = mmgen.Shape(*%r)
    p, (x,) = sampling.random_problem(shape, seed=0)
    if sys.argv[2] == "together":
        print("ready", flush=True)
        sys.stdin.readline()
    solver = mmgen.solver(*shape.as_tuple(), output=sys.argv[1])
    print(json.dumps({"rebuilt": solver.report.rebuilt, "compiler": solver.report.timings["compiler"],
                      "xdot": solver.rhs(x, p).tolist()}))
""" % (SHAPE,))


def start_load(output: Path, together: bool = False, env=None, prefix=(), **kwargs) -> subprocess.Popen:
    return subprocess.Popen([*prefix, sys.executable, "-c", LOAD, str(output), "together" if together else "now"],
                            stdin=subprocess.PIPE if together else subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, **kwargs)


def load(output: Path, env=None, **kwargs) -> dict:
    proc = start_load(output, env=env, **kwargs)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, f"exit {proc.returncode}:\n{err}"
    return json.loads(out.strip().splitlines()[-1])


def folder(output: Path) -> Path:
    return output / NAME


def library(output: Path) -> Path:
    return folder(output) / f"lib{NAME}.so"


def listing(directory: Path) -> dict:
    """name -> (size, mtime_ns) of everything in a solver folder."""
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(directory.iterdir())}


def temporaries(directory: Path) -> list:
    return [p.name for p in directory.iterdir()
            if p.name.startswith(".") and not p.name.endswith((".hash", ".lock"))]


def without_compiler(tmp_path: Path) -> dict:
    """An environment in which no C compiler can be found ($CC unset, empty PATH)."""
    empty = tmp_path / "empty-bin"
    empty.mkdir(exist_ok=True)
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env["PATH"] = str(empty)
    return env


def fake_compiler(tmp_path: Path, body: str) -> Path:
    """A 'compiler' script; $out is the file after -o."""
    script = tmp_path / "fake-cc"
    script.write_text("#!/bin/sh\nout=\nwhile [ $# -gt 0 ]; do\n"
                      "  if [ \"$1\" = -o ]; then out=$2; shift; fi; shift\ndone\n" + body + "\n")
    script.chmod(0o755)
    return script


@pytest.fixture
def built(tmp_path) -> Path:
    """A warm cache: the solver built once into tmp_path/cache."""
    output = tmp_path / "cache"
    assert load(output)["rebuilt"] is True
    return output


def test_eight_processes_building_one_fresh_solver_build_it_once(tmp_path):
    output = tmp_path / "cache"
    procs = [start_load(output, together=True) for _ in range(8)]
    for proc in procs:                                   # every builder imported and waiting
        assert proc.stdout.readline() == "ready\n", proc.communicate()[1]
    for proc in procs:
        proc.stdin.write("go\n")
        proc.stdin.flush()
    results = []
    for proc in procs:
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"a builder failed (exit {proc.returncode}):\n{err}"
        results.append(json.loads(out.strip().splitlines()[-1]))
    assert sum(r["rebuilt"] for r in results) == 1, [r["rebuilt"] for r in results]
    assert all(r["xdot"] == results[0]["xdot"] for r in results)
    assert temporaries(folder(output)) == []
    assert (folder(output) / f".{NAME}.lock").exists()     # lock files stay after release


def test_a_truncated_library_with_an_intact_stamp_is_rebuilt_not_loaded(built, tmp_path):
    lib = library(built)
    good = lib.read_bytes()
    stamp = (folder(built) / f".lib{NAME}.so.hash").read_text()
    with open(lib, "r+b") as handle:              # damage in place, as a full disk would
        handle.truncate(len(good) // 2)
    result = load(built)                          # a SIGBUS would be a negative exit status
    assert result["rebuilt"] is True
    assert lib.read_bytes() == good               # same compiler, same bytes
    assert (folder(built) / f".lib{NAME}.so.hash").read_text() == stamp


def test_a_truncated_library_without_a_compiler_is_reported_not_loaded(built, tmp_path):
    lib = library(built)
    with open(lib, "r+b") as handle:
        handle.truncate(lib.stat().st_size // 3)
    proc = run_cli_in(built, without_compiler(tmp_path))
    assert proc.returncode == 3, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no C compiler found" in lines[0], proc.stderr


def run_cli_in(output: Path, env: dict) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "mmgen.runtime.commands", "--robots", SHAPE[0], "--links", SHAPE[1],
               "--ellipses", SHAPE[2], "--rods", SHAPE[3], "--output", output]
    return subprocess.run([str(c) for c in command], capture_output=True, text=True, env=env,
                          timeout=300)


def test_a_warm_cache_loads_without_a_compiler(built, tmp_path):
    before = listing(folder(built))
    result = load(built, env=without_compiler(tmp_path))
    assert result["rebuilt"] is False
    assert listing(folder(built)) == before


def read_only_prefix() -> list:
    """A command prefix under which a 0555 folder cannot be written.

    Root writes anywhere; root without the capabilities that override file
    permissions (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER) is held
    to the mode bits like any user.
    """
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        pytest.skip("running as root without setpriv: cannot make a folder read-only")
    return ["setpriv", "--bounding-set", "-dac_override,-dac_read_search,-fowner", "--"]


def test_a_warm_cache_loads_from_a_read_only_folder(built):
    prefix = read_only_prefix()
    before = listing(folder(built))
    for directory in (folder(built), built):
        directory.chmod(0o555)
    try:
        probe = subprocess.run([*prefix, sys.executable, "-c",
                                f"open({str(folder(built) / 'probe')!r}, 'w')"], capture_output=True)
        assert probe.returncode != 0, "the folder is writable: the test would prove nothing"
        result = load(built, env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"), prefix=prefix)
        assert result["rebuilt"] is False
        assert listing(folder(built)) == before
    finally:
        for directory in (built, folder(built)):
            directory.chmod(0o755)


def test_a_damaged_cache_in_a_read_only_folder_is_reported(built):
    prefix = read_only_prefix()
    library(built).write_bytes(b"not a library")
    folder(built).chmod(0o555)
    try:
        proc = start_load(built, env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"), prefix=prefix)
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 1 and "OutputError" in err and "must be writable" in err, err
    finally:
        folder(built).chmod(0o755)


@pytest.mark.parametrize("body, needle", [
    ('printf "garbage" > "$out"', "not a usable library"),
    (": > \"$out\"", "not a usable library"),
    ('printf "int unrelated(void) { return 0; }\\n" > "$out.c" && '
     'cc -shared -fPIC -o "$out" "$out.c" && rm -f "$out.c"', "does not export"),
])
def test_a_compiler_that_exits_0_without_a_usable_library_is_an_error(tmp_path, body, needle):
    env = dict(os.environ, CC=str(fake_compiler(tmp_path, body)))
    output = tmp_path / "cache"
    proc = run_cli_in(output, env)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert not library(output).exists()
    assert temporaries(folder(output)) == []


def test_cc_naming_no_compiler_is_an_error_naming_cc(tmp_path):
    env = dict(os.environ, CC="/nonexistent/cc")
    proc = run_cli_in(tmp_path / "cache", env)
    assert proc.returncode == 3
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "$CC is '/nonexistent/cc'" in lines[0], proc.stderr
    assert not library(tmp_path / "cache").exists()


def test_cc_other_than_the_recorded_compiler_rebuilds(built, tmp_path):
    recorded = json.loads((folder(built) / f".lib{NAME}.so.hash").read_text())["compiler"]
    other = "gcc" if recorded != "gcc" else "cc"
    result = load(built, env=dict(os.environ, CC=other))
    assert result["rebuilt"] is True and result["compiler"] == other
    assert load(built, env=dict(os.environ, CC=other))["rebuilt"] is False


def test_generated_sources_are_replaced_not_rewritten_in_place(tmp_path):
    """A reader holding an old file keeps reading the old bytes whole."""
    import mmgen

    mmgen.generate(1, 1, 0, 0, output=tmp_path, compile=False)
    source = tmp_path / "mm_N1_n1_q0_z0" / "mm_N1_n1_q0_z0.c"
    old = source.read_bytes()
    source.write_bytes(old + b"/* edited */\n")
    edited = source.read_bytes()
    with open(source, "rb") as reader:
        report = mmgen.generate(1, 1, 0, 0, output=tmp_path, compile=False)
        assert reader.read() == edited
    assert source.read_bytes() == old
    assert [changed for path, _, changed in report.files if path == source] == [True]
    assert not [p.name for p in source.parent.iterdir() if p.name.startswith(".")]
    assert stat.S_IMODE(source.stat().st_mode) == 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_build_removes_temporaries_of_killed_builds(built):
    dead = folder(built) / f".lib{NAME}.so.k1ll3d.so"
    dead.write_bytes(b"half a library")
    assert load(built)["rebuilt"] is False          # a warm load touches nothing
    assert dead.exists()
    library(built).write_bytes(b"stale")
    assert load(built)["rebuilt"] is True
    assert not dead.exists() and temporaries(folder(built)) == []


def test_a_killed_build_leaves_no_lock_behind(tmp_path):
    """The lock is the kernel's (flock): a builder killed while holding it does not block the next."""
    import fcntl
    import signal

    from support import wait_until

    output = tmp_path / "cache"
    compiling = tmp_path / "compiling"
    # the 'compiler' says it runs (the build calls it under the lock), then hangs
    slow = fake_compiler(tmp_path, f'[ -n "$out" ] && touch {compiling}\nsleep 60')
    proc = subprocess.Popen([sys.executable, "-m", "mmgen.runtime.commands", "--robots", "1", "--links", "1",
                             "--ellipses", "1", "--rods", "0", "--output", str(output)],
                            env=dict(os.environ, CC=str(slow)), stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        wait_until(compiling.exists, proc, "the compiler started")
        lock = folder(output) / f".{NAME}.lock"
        with open(lock) as handle:               # held by the builder now
            with pytest.raises(BlockingIOError):
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.killpg(proc.pid, signal.SIGKILL)      # the builder and its 'compiler'
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    with open(lock) as handle:                   # free at once, not after some stale-lock timeout
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        fcntl.flock(handle, fcntl.LOCK_UN)
    assert load(output)["rebuilt"] is True


def has_avx2() -> bool:
    try:
        return any(line.startswith("flags") and " avx2" in line for line in open("/proc/cpuinfo"))
    except OSError:
        return False


@pytest.mark.skipif(not has_avx2(), reason="needs an AVX2 machine (Linux /proc/cpuinfo)")
def test_mmgen_simd_avx2_builds_with_mavx2_as_its_own_cache_key(built):
    """The flag reaches the compiler and the key: switching rebuilds, the same choice reuses, xdot is the same."""
    portable = load(built)
    assert portable["rebuilt"] is False
    stamp = folder(built) / f".lib{NAME}.so.hash"
    wide = load(built, env=dict(os.environ, MMGEN_SIMD="avx2"))
    assert wide["rebuilt"] is True and "-mavx2" in json.loads(stamp.read_text())["flags"]
    assert wide["xdot"] == portable["xdot"]
    assert load(built, env=dict(os.environ, MMGEN_SIMD="auto"))["rebuilt"] is False
    back = load(built, env={k: v for k, v in os.environ.items() if k != "MMGEN_SIMD"})
    assert back["rebuilt"] is True and "-mavx2" not in json.loads(stamp.read_text())["flags"]


def test_an_unknown_mmgen_simd_is_one_line_naming_it(tmp_path):
    proc = run_cli_in(tmp_path / "cache", dict(os.environ, MMGEN_SIMD="sse9"))
    assert proc.returncode == 3
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "MMGEN_SIMD='sse9'" in lines[0] and "avx2" in lines[0], proc.stderr
    assert not library(tmp_path / "cache").exists()
