#!/usr/bin/env python3
"""Wall time of a whole run of a scenario (default: the paper's) by four paths.

  c        : mmgen.runtime.run.simulate(method="c"), the generated Dormand-Prince
             5(4) integrator in C next to the generated rhs, with every domain
             and L check, samples and arrival test;
  scipy    : simulate(method="scipy"), solve_ivp's RK45 stepped on the compiled
             rhs with the same checks;
  plain    : scipy.integrate.solve_ivp(RK45) on the compiled rhs (ctypes), no
             checks, samples by t_eval: the compiled rhs without mmgen's
             integrator;
  lambdify : solve_ivp(RK45) on a sympy `lambdify` rhs of the full L (the path a
             user would otherwise take: L from the model with SympyOps,
             sympy.diff of the full L, the closed loop, lambdify(..., "numpy",
             cse=True); benchmarks/codegen_benchmark.sympy_rhs builds it).

Every path integrates from the scenario's initial state over [0, T], with T the
time at which the C run ended (its arrival time when it arrived), at the
scenario's rtol/atol and output interval.  The c, scipy and plain paths run
--repeat rounds, one after the other in each round; the lambdify path runs
--lambdify-repeat times (each call of its rhs takes milliseconds).  Medians
are reported with the ratios to the C path; the final states of all paths are
compared with the C run's, so the timings are of the same trajectory.

Building the lambdify rhs takes minutes (sympy.diff of the full L); its
generated source is cached under the solver cache folder, keyed by the model
source, the sympy version and the shape.

Post-processing: for every C run, everything after the integration (building
the result and its account, the summary, saving the .npz) is timed and
reported as a ratio to the integration time (the target is <= 0.1), and the
C integration without its accounting (no step rows, no extrema: the
integrator's NULL arguments) shows what the exact accounting costs inside it.
--post-only runs just that (for shapes where the scipy paths take minutes):

    python benchmarks/simulation_benchmark.py big.toml --post-only --end-time 10

    python benchmarks/simulation_benchmark.py                 # the paper's scenario
    python benchmarks/simulation_benchmark.py my.toml --repeat 9 --json out.json
    python benchmarks/simulation_benchmark.py --no-lambdify

A script, not a test: it prints numbers and exits 1 only if the paths disagree.
"""
from __future__ import annotations

import argparse
import hashlib
import inspect
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def load_scenario(path):
    if path is None:
        from mmgen.runtime.scenario.paper import paper_scenario

        return paper_scenario()
    from mmgen.runtime.scenario import load_scenario as load

    return load(Path(path))


# ---------------------------------------------------------------- the lambdify rhs

def lambdify_rhs(shape, cache_dir: Path, say):
    """f(x, p) -> xdot from sympy; built once, then loaded from its cached source."""
    import sympy as sp

    import mmgen.model

    key = hashlib.sha256("\0".join([inspect.getsource(mmgen.model), sp.__version__, shape.name,
                                    inspect.getsource(_sympy_rhs_builder())]).encode()).hexdigest()[:16]
    path = cache_dir / f"lambdify_{shape.name}_{key}.py"
    build = {"cached": path.exists()}
    if not path.exists():
        say(f"building the sympy rhs of {shape.name} (sympy.diff of the full L: minutes; cached afterwards)")
        started = time.perf_counter()
        x, p, xdot, build["model_s"], build["diff_s"] = _sympy_rhs_builder()(shape.as_tuple())
        t0 = time.perf_counter()
        function = sp.lambdify([x, p], xdot, "numpy", cse=True)
        build["lambdify_s"] = time.perf_counter() - t0
        build["total_s"] = time.perf_counter() - started
        cache_dir.mkdir(parents=True, exist_ok=True)
        path.write_text(inspect.getsource(function))
    namespace = dict(sp.lambdify([], 0, "numpy").__globals__)
    source = path.read_text()
    exec(compile(source, str(path), "exec"), namespace)
    name = source.split("def ", 1)[1].split("(", 1)[0]
    return namespace[name], path, build


def _sympy_rhs_builder():
    sys.path.insert(0, str(HERE))
    from codegen_benchmark import sympy_rhs

    return sympy_rhs


# ---------------------------------------------------------------- the paths

def compiled_rhs(solver, p):
    """f(t, x) over the compiled rhs through ctypes, as a scipy user would bind it."""
    import ctypes

    lib = ctypes.CDLL(solver.library_path)
    rhs = getattr(lib, f"{solver.name}_rhs")
    rhs.restype = ctypes.c_int
    rhs.argtypes = [ctypes.c_void_p] * 4
    work = np.zeros(solver.module.WORK_SIZE)
    p = np.ascontiguousarray(p, dtype=float)
    counter = {"calls": 0}

    def fun(t, x):
        x = np.ascontiguousarray(x, dtype=float)
        out = np.empty_like(x)
        rhs(x.ctypes.data, p.ctypes.data, out.ctypes.data, work.ctypes.data)
        counter["calls"] += 1
        return out

    return fun, counter


def plain_run(fun, counter, scenario, end):
    from scipy.integrate import solve_ivp

    s = scenario.settings
    grid = np.arange(0.0, end, s.output_interval)
    counter["calls"] = 0
    started = time.perf_counter()
    sol = solve_ivp(fun, (0.0, end), scenario.initial_state, method="RK45", rtol=s.rtol, atol=s.atol,
                    t_eval=np.append(grid, end))
    return time.perf_counter() - started, sol, counter["calls"]


def outcome_of(solver, p, sol) -> str:
    """solve_ivp's status and the first sample outside the domain of L, if any."""
    outside = np.asarray(solver.outside_count(sol.y.T, p)) > 0
    text = f"solve_ivp status {sol.status}"
    if outside.any():
        text += f"; OUTSIDE the domain of L from t = {sol.t[np.argmax(outside)]:.3g}"
    return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=None, help="scenario TOML (default: the paper's)")
    parser.add_argument("--repeat", type=int, default=7, help="rounds of the c, scipy and plain paths (default 7)")
    parser.add_argument("--lambdify-repeat", type=int, default=1, help="runs of the lambdify path (default 1)")
    parser.add_argument("--no-lambdify", action="store_true", help="skip the lambdify path")
    parser.add_argument("--solver-dir", default=None, help="compiled solvers (default: the user cache)")
    parser.add_argument("--json", default=None, metavar="FILE", help="write every number to FILE")
    parser.add_argument("--post-only", action="store_true",
                        help="only the C path: integration, its accounting, post-processing")
    parser.add_argument("--end-time", type=float, default=None, help="override the scenario's end_time")
    args = parser.parse_args(argv)

    from mmgen.runtime.run.simulate import simulate

    from mmgen.runtime.solvers import default_solver_dir, load_solver

    def say(text):
        print(text, file=sys.stderr, flush=True)

    scenario = load_scenario(args.scenario)
    if args.end_time:
        import dataclasses

        scenario = dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings,
                                                                             end_time=args.end_time))
    shape = scenario.shape
    solver_dir = Path(args.solver_dir) if args.solver_dir else default_solver_dir()
    solver = load_solver(shape, solver_dir)
    p = np.asarray(scenario.parameters, float)

    first = simulate(scenario, "c", solver_output=solver_dir)
    end = float(first.t[-1])
    say(f"{scenario.name}: C run {first.status} at t = {end:.4g} "
        f"({first.statistics['accepted']} steps, {first.statistics['evaluations']} rhs evaluations)")
    bounded = scenario
    if end < scenario.settings.end_time:
        import dataclasses

        bounded = dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings, end_time=end))
    fun, counter = compiled_rhs(solver, p)
    times = {"c": [], "scipy": [], "plain": [], "lambdify": []}
    post = {"c unaccounted": [], "result": [], "summary": [], "save": [], "ratio": []}
    finals, evaluations, statuses = {}, {}, {}
    from mmgen.runtime.run.c_stretch import CIntegrator
    from mmgen.runtime.run.restarts import run_in_stretches

    bare = CIntegrator(solver, shape)
    for round_ in range(args.repeat):
        started = time.perf_counter()
        c = simulate(scenario, "c", solver_output=solver_dir)
        total = time.perf_counter() - started
        times["c"].append(c.wall_time)
        finals["c"], evaluations["c"], statuses["c"] = c.states[-1], c.statistics["evaluations"], c.status
        post["result"].append(total - c.wall_time - c.statistics["setup_time"])
        started = time.perf_counter()
        c.summary()
        post["summary"].append(time.perf_counter() - started)
        import tempfile

        with tempfile.TemporaryDirectory() as folder:
            started = time.perf_counter()
            c.save_npz(Path(folder) / "run.npz")
            post["save"].append(time.perf_counter() - started)
        post["ratio"].append((post["result"][-1] + post["summary"][-1] + post["save"][-1]) / c.wall_time)
        started = time.perf_counter()
        run_in_stretches(bare, scenario, account=False, keep_dense=False)
        post["c unaccounted"].append(time.perf_counter() - started)
        if args.post_only:
            say(f"round {round_ + 1}/{args.repeat}: c {times['c'][-1]:.4f} s (without accounting "
                f"{post['c unaccounted'][-1]:.4f} s), post-processing {post['ratio'][-1]:.3f} of it")
            continue
        s = simulate(bounded, "scipy", solver_output=solver_dir)
        times["scipy"].append(s.wall_time)
        finals["scipy"], evaluations["scipy"], statuses["scipy"] = s.states[-1], s.statistics["evaluations"], s.status
        seconds, sol, calls = plain_run(fun, counter, bounded, end)
        times["plain"].append(seconds)
        finals["plain"], evaluations["plain"] = sol.y[:, -1], calls
        statuses["plain"] = outcome_of(solver, p, sol)
        say(f"round {round_ + 1}/{args.repeat}: c {times['c'][-1]:.4f} s, scipy {times['scipy'][-1]:.3f} s, "
            f"plain {times['plain'][-1]:.3f} s")
    build = None
    if not args.no_lambdify and not args.post_only:
        f, cache_path, build = lambdify_rhs(shape, solver_dir.parent / "benchmark", say)
        x0 = np.asarray(scenario.initial_state, float)
        agreement = np.abs(np.asarray(f(x0, p), float) - solver.rhs(x0, p)).max()
        say(f"lambdify rhs from {cache_path} agrees with the compiled rhs at x0 to {agreement:.2g}")
        counter_l = {"calls": 0}

        def fun_l(t, x):
            counter_l["calls"] += 1
            return np.asarray(f(x, p), dtype=float)

        for k in range(args.lambdify_repeat):
            seconds, sol, calls = plain_run(fun_l, counter_l, bounded, end)
            times["lambdify"].append(seconds)
            finals["lambdify"], evaluations["lambdify"] = sol.y[:, -1], calls
            statuses["lambdify"] = outcome_of(solver, p, sol)
            say(f"lambdify run {k + 1}/{args.lambdify_repeat}: {seconds:.2f} s")

    median = {k: statistics.median(v) for k, v in times.items() if v}
    post_median = {k: statistics.median(v) for k, v in post.items()}
    print(f"scenario {scenario.name} (N={shape.N}, n={shape.n}, q={shape.q}, z={shape.z}), "
          f"t = 0 .. {end:.4g}, rtol {scenario.settings.rtol:g}, atol {scenario.settings.atol:g}; "
          f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print(f"C integration {median['c']:.4f} s with the exact accounting ({first.statistics['located_evaluations']} "
          f"extra evaluations, {first.statistics['searches']} extremum searches), "
          f"{post_median['c unaccounted']:.4f} s without it: x{median['c'] / post_median['c unaccounted']:.2f}")
    print(f"post-processing (medians): result and account {post_median['result']:.4f} s, summary "
          f"{post_median['summary']:.4f} s, save .npz {post_median['save']:.4f} s; "
          f"ratio to the integration {post_median['ratio']:.3f} (target <= 0.1: "
          f"{'yes' if post_median['ratio'] <= 0.1 else 'NO'})")
    if args.post_only:
        if args.json:
            Path(args.json).write_text(json.dumps({"scenario": scenario.name, "end": end, "times": times,
                                                   "post": post}, indent=1))
        return 0
    print(f"{'path':<10} {'median s':>10} {'runs':>5} {'rhs evals':>10} {'x C time':>10} "
          f"{'final state vs C':>17}  outcome")
    disagree = False
    for path in ("c", "scipy", "plain", "lambdify"):
        if path not in median:
            continue
        deviation = float(np.abs(finals[path] - finals["c"]).max())
        # only the checked paths must agree: an unchecked run may have left the domain
        disagree |= path == "scipy" and deviation > 1e-2
        print(f"{path:<10} {median[path]:>10.4f} {len(times[path]):>5} {evaluations[path]:>10} "
              f"{median[path] / median['c']:>10.1f} {deviation:>17.2g}  {statuses[path]}")
    if build:
        print("lambdify rhs: " + ("loaded from the cache" if build["cached"] else
              f"built in {build['total_s']:.0f} s (sympy.diff {build['diff_s']:.0f} s, "
              f"lambdify {build['lambdify_s']:.0f} s)") + "; the C solver: derived and emitted in "
              f"{solver.report.timings['derive'] + solver.report.timings['emit']:.2f} s, compiled in "
              f"{solver.report.timings.get('compile', 0.0):.2f} s (0: the library was up to date)")
    print(f"targets: C integration {median['c']:.4f} s (< 0.2 s: {'yes' if median['c'] < 0.2 else 'NO'})"
          + (f"; lambdify / C = {median['lambdify'] / median['c']:.0f} (>= 100: "
             f"{'yes' if median['lambdify'] / median['c'] >= 100 else 'NO'})" if "lambdify" in median else ""))
    if args.json:
        Path(args.json).write_text(json.dumps({
            "scenario": scenario.name, "end": end, "times": times, "median": median,
            "evaluations": evaluations, "statuses": statuses, "lambdify_build": build, "post": post,
            "ratios": {k: v / median["c"] for k, v in median.items()}}, indent=1))
    return 1 if disagree else 0


if __name__ == "__main__":
    sys.exit(main())
