#!/usr/bin/env python3
"""Scale and speed of mmgen's generated solver beside the unrolled alternatives.

For each shape (N robots, n links, q ellipses, z rods) this prints

  mmgen   : symbolic build (kernel derivation), emission, C size, compile time
            and peak compiler memory, the cold `mmgen` CLI run, rhs ns/call in
            a pure C loop, through the Python wrapper for one state and for a
            batch;
  casadi  : CasADi's own `Function.generate` of the fully unrolled closed-loop
            rhs (mmgen.reference.full_functions(shape)['rhs']), compiled with
            the same compiler and flags and timed in the same C harness;
  sympy   : the path a user would otherwise take with sympy: L built from the
            model with SympyOps, sympy.diff of the full L, the closed loop
            assembled as in mmgen.reference, `lambdify(..., "numpy", cse=True)`,
            called on one state.

Every baseline step runs in a child process under a time cap (--cap); a step
that does not finish is shown as 'over cap', and shapes that contain such a
shape componentwise are not attempted for that step again.  CasADi's compile
of the large unrolled shapes needs minutes and gigabytes: it is attempted only
with --full, once, under --full-cap.

The C loops of mmgen and CasADi alternate in one harness process, --rounds
bursts of --burst seconds each, so their ratio is measured side by side on a
noisy machine (the median of the per-round ratios is reported); builds and
wrapper timings are medians of --repeat runs.  Before timing, the mmgen and CasADi (and sympy) right-hand sides are
evaluated at the same random feasible states and must agree: the timings
compare the same function.

    python benchmarks/codegen_benchmark.py                     # all five shapes
    python benchmarks/codegen_benchmark.py --shapes 1,1,0,0 4,3,7,7 --repeat 9
    python benchmarks/codegen_benchmark.py --full --json out.json

This is a script, not a test: it prints numbers, it asserts only that the
compared functions agree (exit status 1 otherwise).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import signal
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from codegen_report import dominates, interactions, shape_text, table, targets, unrolled_size

HERE = Path(__file__).resolve().parent
HARNESS_SOURCE = HERE / "c_harness" / "rhs_timing.c"

DEFAULT_SHAPES = [(1, 1, 0, 0), (4, 3, 7, 7), (8, 3, 14, 14), (16, 5, 20, 20), (64, 3, 20, 20)]


# Above this size of the unrolled graph (N^2 n^2 + N n (q + z), the growth law
# of the issue) CasADi's compile of the unrolled rhs takes minutes and several
# GB (measured: 370 s and 8 GB at (16,5,20,20), which has 9600): only with --full.
HEAVY_UNROLLED = 4000

AGREEMENT = 1e-9        # max |a - b|_inf / |b|_inf over the states


# ----------------------------------------------------------------- processes

class Measured:
    """Wall time, peak resident memory and outcome of one child process."""

    def __init__(self, seconds, peak_mib, returncode, stdout, stderr, timed_out):
        self.seconds = seconds
        self.peak_mib = peak_mib
        self.returncode = returncode
        self.stdout = stdout
        self.stderr = stderr
        self.timed_out = timed_out

    @property
    def ok(self) -> bool:
        return not self.timed_out and self.returncode == 0


def run_measured(command, timeout=None, memory_limit_gib=None, cwd=None) -> Measured:
    """Run a command; peak RSS comes from wait4, which on Linux includes every
    descendant the child waited for (gcc's cc1, the Python worker itself).

    The child gets its own process group so that a timeout ends the compiler
    proper too, and optionally an address-space limit so a runaway compile
    fails instead of taking the machine down.
    """
    def limit():
        if memory_limit_gib:
            size = int(memory_limit_gib * 2 ** 30)
            resource.setrlimit(resource.RLIMIT_AS, (size, size))

    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        started = time.perf_counter()
        proc = subprocess.Popen(list(map(str, command)), stdout=out, stderr=err, cwd=cwd,
                                start_new_session=True, preexec_fn=limit)
        timed_out = False
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if timeout is not None and time.perf_counter() - started > timeout:
                timed_out = True
                os.killpg(proc.pid, signal.SIGKILL)
                pid, status, usage = os.wait4(proc.pid, 0)
                break
            time.sleep(0.01)
        seconds = time.perf_counter() - started
        proc.returncode = os.waitstatus_to_exitcode(status)   # reaped here, not by Popen
        out.seek(0)
        err.seek(0)
        # ru_maxrss is KiB on Linux, bytes on macOS.
        scale = 1 / 2 ** 20 if sys.platform == "darwin" else 1 / 1024
        # A killed compile's cc1 was never waited for by its driver: its peak is unknown.
        peak = None if timed_out else usage.ru_maxrss * scale
        return Measured(seconds, peak, proc.returncode,
                        out.read().decode(errors="replace"), err.read().decode(errors="replace"),
                        timed_out)


def worker_command(*args) -> list:
    return [sys.executable, str(Path(__file__).resolve()), "--worker", *map(str, args)]


# ------------------------------------------------------------------- inputs

def write_states(path: Path, p, states):
    """The harness input: int32 nx, np, K, then p, then the K states."""
    states = np.ascontiguousarray(np.array(states, dtype=np.float64))
    p = np.ascontiguousarray(np.asarray(p, dtype=np.float64))
    with open(path, "wb") as f:
        f.write(struct.pack("<3i", states.shape[1], p.shape[0], states.shape[0]))
        f.write(p.tobytes())
        f.write(states.tobytes())


def build_harness(directory: Path, compiler: str) -> Path:
    binary = directory / "rhs_timing"
    command = [compiler, "-O2", "-std=c99", "-o", str(binary), str(HARNESS_SOURCE)]
    if sys.platform.startswith("linux"):
        command.append("-ldl")
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"cannot build the timing harness: {proc.stderr.strip()}")
    return binary


def parse_verify(text: str, nx: int) -> np.ndarray:
    rows = [list(map(float, line.split())) for line in text.strip().splitlines()]
    values = np.array(rows)
    if values.ndim != 2 or values.shape[1] != nx:
        raise RuntimeError(f"harness printed {values.shape}, expected (K, {nx})")
    return values


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max over states of |a - b|_inf / |b|_inf."""
    worst = 0.0
    for ra, rb in zip(np.atleast_2d(a), np.atleast_2d(b)):
        scale = max(np.max(np.abs(rb)), 1e-300)
        worst = max(worst, float(np.max(np.abs(ra - rb)) / scale))
    return worst


# ---------------------------------------------------------------- mmgen side

def compile_command(compiler, flags, library: Path, sources) -> list:
    return [compiler, *flags, "-o", str(library), *map(str, sources), "-lm"]


def bench_mmgen(shape, args, directory: Path, compiler: str) -> dict:
    from mmgen.api import write_files
    from mmgen.build import FLAGS
    from mmgen.emit import CodegenConfig, kernel_calls, render
    from mmgen.shape import Shape

    config = CodegenConfig(Shape(*shape), "casadi", "exact")
    derive, emit, write = [], [], []
    for _ in range(args.repeat):
        solver = render(config)
        derive.append(solver.timings["derive"])
        emit.append(solver.timings["emit"])
        started = time.perf_counter()
        files = write_files(directory / config.prefix, solver.files)
        write.append(time.perf_counter() - started)
    out_dir = directory / config.prefix
    sources = sorted(out_dir / name for name in solver.files if name.endswith(".c"))
    headers = sorted(out_dir / name for name in solver.files if name.endswith(".h"))
    c_bytes = sum(path.stat().st_size for path in sources + headers)
    library = out_dir / f"lib{config.prefix}.so"
    compile_seconds, compile_mib = [], []
    for r in range(args.repeat):
        target = library if r == 0 else out_dir / f"lib{config.prefix}.timing.so"
        m = run_measured(compile_command(compiler, FLAGS, target, sources), timeout=args.cap)
        if not m.ok:
            raise SystemExit(f"mmgen solver {config.prefix} did not compile: {m.stderr.strip()}")
        compile_seconds.append(m.seconds)
        compile_mib.append(m.peak_mib)
    calls = kernel_calls(config.shape)
    operations = solver.operations

    # What the researcher types: a cold `mmgen` run into an empty folder.
    cli_dir = directory / "cli"
    shutil.rmtree(cli_dir, ignore_errors=True)
    N, n, q, z = shape
    cli = run_measured([sys.executable, "-m", "mmgen.runtime.commands", "--robots", N, "--links", n,
                        "--ellipses", q, "--rods", z, "--output", cli_dir],
                       timeout=args.cap)
    if not cli.ok:
        raise SystemExit(f"mmgen CLI failed for {shape_text(shape)}: {cli.stderr.strip()}")
    return {
        "prefix": config.prefix,
        "directory": str(out_dir),
        "library": str(library),
        "build_s": statistics.median(derive),
        "emit_s": statistics.median(emit) + statistics.median(write),
        "c_bytes": c_bytes,
        "compile_s": statistics.median(compile_seconds),
        "compile_mib": max(compile_mib),
        "generate_compile_s": statistics.median(derive) + statistics.median(emit)
        + statistics.median(write) + statistics.median(compile_seconds),
        "cli_s": cli.seconds,
        "cli_mib": cli.peak_mib,
        "operations": operations,
        "kernels": {k.name: {"operations": k.operations, "calls": calls[k.name]}
                    for k in solver.kernels},
        "files": {path.name: size for path, size, _ in files},
    }


def load_solver(mm: dict):
    from mmgen.api import load_wrapper

    module = load_wrapper(Path(mm["directory"]), mm["prefix"])
    return module, module.Solver(mm["library"])


def time_python(function, seconds: float) -> tuple[float, int]:
    """(seconds per call, calls) of a no-argument callable, for at least `seconds`."""
    function()
    calls, batch = 0, 1
    started = time.perf_counter()
    while True:
        for _ in range(batch):
            function()
        calls += batch
        elapsed = time.perf_counter() - started
        if elapsed >= seconds:
            return elapsed / calls, calls
        batch = min(batch * 2, 1 << 16)


# --------------------------------------------------------------- casadi side

def casadi_generate_worker(shape, directory):
    """Child process: build the unrolled graph and let CasADi emit its C."""
    from mmgen.reference import full_functions
    from mmgen.shape import Shape

    directory = Path(directory)
    progress = directory / "casadi_progress.json"
    record = {}
    started = time.perf_counter()
    rhs = full_functions(Shape(*shape))["rhs"]
    record["build_s"] = time.perf_counter() - started
    record["instructions"] = rhs.n_instructions()
    progress.write_text(json.dumps(record))
    started = time.perf_counter()
    # generate() writes into the current directory: run from `directory`.
    os.chdir(directory)
    rhs.generate("casadi_rhs.c")
    record["emit_s"] = time.perf_counter() - started
    record["c_bytes"] = (directory / "casadi_rhs.c").stat().st_size
    progress.write_text(json.dumps(record))


def bench_casadi(shape, args, directory: Path, compiler: str, skip: dict) -> dict:
    from mmgen.build import FLAGS

    result = {"status": "ok"}
    directory.mkdir(parents=True, exist_ok=True)
    blocked = [s for s in skip.get("casadi_generate", []) if dominates(shape, s)]
    if blocked:
        return {"status": f"over cap (as {shape_text(blocked[0])})"}
    progress = directory / "casadi_progress.json"
    progress.unlink(missing_ok=True)
    m = run_measured(worker_command("casadi-generate", *shape, directory), timeout=args.cap,
                     memory_limit_gib=args.memory_limit)
    if progress.exists():
        result.update(json.loads(progress.read_text()))
    result["generate_mib"] = m.peak_mib
    if not m.ok:
        skip.setdefault("casadi_generate", []).append(shape)
        result["status"] = "over cap" if m.timed_out else f"failed: {last_line(m.stderr)}"
        return result
    heavy = unrolled_size(shape) > HEAVY_UNROLLED
    if heavy and not args.full:
        result["status"] = "compile needs --full"
        return result
    blocked = [s for s in skip.get("casadi_compile", []) if dominates(shape, s)]
    if blocked:
        result["status"] = f"compile over cap (as {shape_text(blocked[0])})"
        return result
    library = directory / "libcasadi_rhs.so"
    cap = args.full_cap if heavy else args.cap
    m = run_measured(compile_command(compiler, FLAGS, library, [directory / "casadi_rhs.c"]),
                     timeout=cap, memory_limit_gib=args.memory_limit)
    result["compile_s"] = m.seconds
    result["compile_mib"] = m.peak_mib
    result["compile_cap_s"] = cap
    if not m.ok:
        skip.setdefault("casadi_compile", []).append(shape)
        result["status"] = ("compile over cap" if m.timed_out
                            else f"compile failed: {last_line(m.stderr)}")
        result["compile_stderr"] = m.stderr[-2000:]
        return result
    result["library"] = str(library)
    result["generate_compile_s"] = result["build_s"] + result["emit_s"] + result["compile_s"]
    return result


def last_line(text: str) -> str:
    """A short reason for the table (the JSON keeps the rest of the story)."""
    if "out of memory" in text or "MemoryError" in text or "std::bad_alloc" in text:
        return "out of memory"
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1][:60] if lines else "no message (killed?)"


# ---------------------------------------------------------------- sympy side

def sympy_rhs(shape):
    """The closed-loop rhs the way a sympy user would write it.

    Mirrors mmgen.reference.full_functions: L(q, e) from the model with
    independent kinetic symbols e, sympy.diff of the full L in every q and e,
    G = J^T grad_q L, u of Theorem 1, then e = nu^2/2 substituted.
    Returns (x symbols, p symbols, xdot expressions, seconds for L, for diff).
    """
    import sympy as sp

    from mmgen import model
    from mmgen.layout import parameter_layout
    from mmgen.mathops import SympyOps
    from mmgen.shape import Shape

    shape = Shape(*shape)
    ops = SympyOps()
    N, n = shape.N, shape.n
    x = sp.symbols(f"x0:{shape.state_size}", real=True)
    p = sp.symbols(f"p0:{parameter_layout(shape).size}", real=True)
    e = sp.symbols(f"e0:{N * (n + 2)}", real=True)
    q_state, nu = model.split_state(shape, list(x))
    kinetic = [[e[i * (n + 2) + r] for r in range(n + 2)] for i in range(N)]
    started = time.perf_counter()
    L, _ = model.lyapunov_parts(ops, shape, q_state, kinetic, list(p))
    sc = model.ParameterView(shape, list(p))
    built = time.perf_counter()
    xdot = []
    for i in range(N):
        theta = q_state[i][2:]
        J = model.velocity_map(ops, sc.robot(i).link_length, theta)
        grad_q = [sp.diff(L, v) for v in q_state[i]]
        g = [sp.diff(L, e[i * (n + 2) + c]) for c in range(n + 2)]
        G = [model.sum_list([J[r][c] * grad_q[r] for r in range(n + 3)]) for c in range(n + 2)]
        delta = sc.delta(i)
        u = [-(delta[c] * nu[i][c] + G[c]) / g[c] for c in range(n + 2)]
        qdot = [model.sum_list([J[r][c] * nu[i][c] for c in range(n + 2)]) for r in range(n + 3)]
        xdot += qdot + u
    substitution = {e[i * (n + 2) + c]: model.kinetic_variables(nu[i])[c]
                    for i in range(N) for c in range(n + 2)}
    xdot = [sp.sympify(v).xreplace(substitution) for v in xdot]
    return x, p, xdot, built - started, time.perf_counter() - built


def sympy_worker(shape, input_path, reference_path, out_path, seconds, repeat):
    """Child process: sympy build, diff, lambdify, check, time; progress to out_path."""
    import sympy as sp

    record = {}
    out = Path(out_path)

    def save():
        out.write_text(json.dumps(record))

    x, p, xdot, build_s, diff_s = sympy_rhs(shape)
    record.update(build_s=build_s + diff_s, model_s=build_s, diff_s=diff_s, stage="lambdify")
    save()
    started = time.perf_counter()
    function = sp.lambdify([x, p], xdot, "numpy", cse=True)
    record["emit_s"] = time.perf_counter() - started
    record["stage"] = "call"
    save()
    data = np.load(input_path)
    states, params = data["states"], data["p"]
    reference = np.load(reference_path)
    values = np.array([np.asarray(function(s, params), dtype=float) for s in states])
    record["difference"] = relative_difference(values, reference)
    timings = []
    for _ in range(repeat):
        k = [0]

        def call():
            function(states[k[0] % len(states)], params)
            k[0] += 1

        timings.append(time_python(call, seconds)[0])
    record["py_single_ns"] = 1e9 * statistics.median(timings)
    record["stage"] = "done"
    save()


def bench_sympy(shape, args, directory: Path, skip: dict, npz: Path, reference: Path) -> dict:
    if args.no_sympy:
        return {"status": "not run (--no-sympy)"}
    blocked = [s for s in skip.get("sympy", []) if dominates(shape, s)]
    if blocked:
        return {"status": f"over cap (as {shape_text(blocked[0])})"}
    out = directory / "sympy_progress.json"
    out.unlink(missing_ok=True)
    m = run_measured(worker_command("sympy", *shape, npz, reference, out, args.seconds,
                                    args.repeat),
                     timeout=args.cap, memory_limit_gib=args.memory_limit)
    result = json.loads(out.read_text()) if out.exists() else {}
    result["peak_mib"] = m.peak_mib
    if m.ok:
        result["status"] = "ok"
    else:
        skip.setdefault("sympy", []).append(shape)
        stage = {None: "diff", "lambdify": "lambdify", "call": "calls"}.get(result.get("stage"))
        result["status"] = (f"over cap in {stage}" if m.timed_out
                            else f"failed in {stage}: {last_line(m.stderr)}")
    return result


# ---------------------------------------------------------------- one shape

def harness_target(kind, library, symbol, work=None) -> str:
    return f"{kind}:{library}:{symbol}" + (f":{work}" if kind == "mmgen" else "")


def harness_rounds(harness, input_path, targets, seconds, rounds) -> list:
    """Per round, ns per call of each target; the targets alternate in one process."""
    command = [str(harness), str(input_path), "time", str(seconds), str(rounds), *targets]
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"harness failed: {proc.stderr.strip()}")
    return [list(map(float, line.split())) for line in proc.stdout.strip().splitlines()]


def harness_verify(harness, input_path, target, nx) -> np.ndarray:
    proc = subprocess.run([str(harness), str(input_path), "verify", target],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"harness failed: {proc.stderr.strip()}")
    return parse_verify(proc.stdout, nx)


def bench_shape(shape, args, root: Path, harness: Path, compiler: str, skip: dict) -> dict:
    from mmgen.sampling import random_problem
    from mmgen.shape import Shape

    directory = root / ("shape_" + "_".join(map(str, shape)))
    directory.mkdir(parents=True, exist_ok=True)
    say(f"{shape_text(shape)}: random feasible states")
    p, states = random_problem(Shape(*shape), seed=args.seed, states=args.states)
    states = np.array(states)
    input_path = directory / "states.bin"
    write_states(input_path, p, states)
    npz = directory / "states.npz"
    np.savez(npz, states=states, p=p)
    nx = states.shape[1]

    say(f"{shape_text(shape)}: mmgen generate and compile x{args.repeat}")
    mm = bench_mmgen(shape, args, directory / "mmgen", compiler)
    module, solver = load_solver(mm)
    symbol = f"{mm['prefix']}_rhs"
    work = module.WORK_SIZE
    mm_target = harness_target("mmgen", mm["library"], symbol, work)
    mm_values = harness_verify(harness, input_path, mm_target, nx)
    wrapper_values = solver.rhs(states, p)
    mm["wrapper_difference"] = relative_difference(wrapper_values, mm_values)
    reference = directory / "mmgen_xdot.npy"
    np.save(reference, mm_values)

    say(f"{shape_text(shape)}: CasADi unrolled rhs")
    cas = bench_casadi(shape, args, directory / "casadi", compiler, skip)
    if "library" in cas:
        cas_target = harness_target("casadi", cas["library"], "rhs")
        cas_values = harness_verify(harness, input_path, cas_target, nx)
        cas["difference"] = relative_difference(mm_values, cas_values)

    say(f"{shape_text(shape)}: sympy lambdify (cap {args.cap:g} s)")
    sym = bench_sympy(shape, args, directory, skip, npz, reference)

    say(f"{shape_text(shape)}: C timing, {args.rounds} alternating rounds of {args.burst:g} s")
    targets = [mm_target] + ([cas_target] if "library" in cas else [])
    rounds = harness_rounds(harness, input_path, targets, args.burst, args.rounds)
    mm["c_ns"] = statistics.median(r[0] for r in rounds)
    mm["c_ns_rounds"] = [r[0] for r in rounds]
    if "library" in cas:
        cas["c_ns"] = statistics.median(r[1] for r in rounds)
        cas["c_ns_rounds"] = [r[1] for r in rounds]
        # Ratio per round (side by side), then the median of the ratios.
        cas["ratio"] = statistics.median(r[0] / r[1] for r in rounds)

    say(f"{shape_text(shape)}: wrapper timing, {args.repeat} rounds")
    single_ns, batch_ns = [], []
    batch = np.ascontiguousarray(np.resize(states, (args.batch, nx)))
    for _ in range(args.repeat):
        k = [0]

        def single():
            solver.rhs(states[k[0] % len(states)], p)
            k[0] += 1

        single_ns.append(1e9 * time_python(single, args.seconds)[0])
        batch_ns.append(1e9 * time_python(lambda: solver.rhs(batch, p), args.seconds)[0]
                        / args.batch)
    mm["py_single_ns"] = statistics.median(single_ns)
    mm["py_batch_ns"] = statistics.median(batch_ns)
    return {"shape": list(shape), "interactions": interactions(shape),
            "unrolled_size": unrolled_size(shape), "state_size": nx,
            "mmgen": mm, "casadi": cas, "sympy": sym}


# ------------------------------------------------------------------ report


def say(message: str):
    print(f"# {message}", file=sys.stderr, flush=True)


def parse_shape(text: str) -> tuple:
    values = text.strip("()").split(",")
    if len(values) != 4 or not all(v.strip().isdigit() for v in values):
        raise argparse.ArgumentTypeError(f"shape {text!r}: expected N,n,q,z (four integers)")
    shape = tuple(int(v) for v in values)
    if shape[0] < 1 or shape[1] < 1:
        raise argparse.ArgumentTypeError(f"shape {text!r}: N and n must be >= 1")
    return shape


def positive(kind):
    def check(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
        if value <= 0:
            raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
        return value
    return check


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="mmgen generated solver vs CasADi's own codegen and sympy lambdify.")
    parser.add_argument("--shapes", type=parse_shape, nargs="+", default=DEFAULT_SHAPES,
                        metavar="N,n,q,z",
                        help="shapes to measure (default: "
                             + " ".join(",".join(map(str, s)) for s in DEFAULT_SHAPES) + ")")
    parser.add_argument("--cap", type=positive(float), default=300.0,
                        help="seconds allowed per baseline step (default 300)")
    parser.add_argument("--full", action="store_true",
                        help="also compile CasADi's unrolled C for the large shapes (minutes, GBs)")
    parser.add_argument("--full-cap", type=positive(float), default=1800.0,
                        help="seconds allowed for one such compile with --full (default 1800)")
    parser.add_argument("--memory-limit", type=positive(float), default=16.0,
                        help="address-space limit in GiB for baseline children (default 16)")
    parser.add_argument("--repeat", type=positive(int), default=5,
                        help="rounds per measurement; medians are reported (default 5)")
    parser.add_argument("--rounds", type=positive(int), default=21,
                        help="alternating rounds of the C timing loops (default 21)")
    parser.add_argument("--burst", type=positive(float), default=0.05,
                        help="seconds of one C timing loop per target and round (default 0.05)")
    parser.add_argument("--seconds", type=positive(float), default=0.2,
                        help="minimum duration of one Python timing loop (default 0.2)")
    parser.add_argument("--states", type=positive(int), default=16,
                        help="random feasible states cycled through (default 16)")
    parser.add_argument("--batch", type=positive(int), default=256,
                        help="states per batched wrapper call (default 256)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-sympy", action="store_true", help="skip the sympy baseline")
    parser.add_argument("--json", type=Path, help="also write every number to this file")
    parser.add_argument("--workdir", type=Path,
                        help="keep generated files here (default: a temporary folder)")
    args = parser.parse_args(argv)

    from mmgen.build import FLAGS, find_compiler

    compiler = find_compiler()
    version = subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout
    root = args.workdir or Path(tempfile.mkdtemp(prefix="mmgen_bench_"))
    root.mkdir(parents=True, exist_ok=True)
    harness = build_harness(root, compiler)
    skip: dict = {}
    rows = []
    try:
        for shape in args.shapes:
            rows.append(bench_shape(shape, args, root, harness, compiler, skip))
    finally:
        if args.workdir is None:
            shutil.rmtree(root, ignore_errors=True)

    import casadi
    import sympy

    environment = {
        "python": platform.python_version(), "machine": platform.machine(),
        "cpus": os.cpu_count(), "compiler": compiler,
        "compiler_version": version.splitlines()[0] if version else "?",
        "flags": FLAGS, "casadi": casadi.__version__, "sympy": sympy.__version__,
        "numpy": np.__version__, "repeat": args.repeat, "cap_s": args.cap, "full": args.full,
    }
    print(f"mmgen codegen benchmark: {environment['compiler_version']} {' '.join(FLAGS)}, "
          f"casadi {casadi.__version__}, sympy {sympy.__version__}, {os.cpu_count()} cpus, "
          f"builds: medians of {args.repeat}; C loops: medians of {args.rounds} alternating rounds; "
          f"cap {args.cap:g} s per baseline step")
    print(table(rows))
    print()
    print("columns: build = symbolic build (mmgen: kernel derivation; casadi: unrolled graph and\n"
          "  gradient; sympy: model + diff of the full L), emit = C emission (sympy: lambdify),\n"
          "  C KiB = emitted C and headers, compile = cc wall time, cc MiB = peak compiler RSS,\n"
          "  rhs C ns = one rhs call in a C loop, py 1 = wrapper call with one state, py batch =\n"
          "  per state of a batched wrapper call, ns/inter = rhs C ns per interaction (kernel calls\n"
          "  body-wall, body-obstacle, body-body), max rel diff = max |xdot - xdot_mmgen| /\n"
          "  |xdot_mmgen| over the states")
    summary, verdicts = targets(rows)
    print()
    print("targets (issue 2, section 9):")
    print(summary)
    bad = []
    for row in rows:
        for name, diff in (("casadi", row["casadi"].get("difference")),
                           ("sympy", row["sympy"].get("difference")),
                           ("wrapper", row["mmgen"]["wrapper_difference"])):
            if diff is not None and not diff <= AGREEMENT:
                bad.append(f"{shape_text(row['shape'])} {name} differs from mmgen by {diff:.2e}")
    for line in bad:
        print("MISMATCH: " + line)
    if args.json:
        args.json.write_text(json.dumps({"environment": environment, "rows": rows,
                                         "targets": summary, "mismatches": bad}, indent=1))
        print(f"wrote {args.json}")
    return 1 if bad else 0


def worker(argv) -> int:
    kind, rest = argv[0], argv[1:]
    shape = tuple(int(v) for v in rest[:4])
    if kind == "casadi-generate":
        casadi_generate_worker(shape, rest[4])
    elif kind == "sympy":
        sympy_worker(shape, rest[4], rest[5], rest[6], float(rest[7]), int(rest[8]))
    else:
        raise SystemExit(f"unknown worker {kind}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        sys.exit(worker(sys.argv[2:]))
    sys.exit(main())
