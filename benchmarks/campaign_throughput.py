#!/usr/bin/env python3
"""Campaign runs per second, this checkout against an older revision, side by side in one run.

Both sides run the same campaign: --runs random feasible scenarios of --shape
(default (4,3,7,7)), seeds 0..runs-1, the random builder's default settings, on a
Dask LocalCluster of --workers worker processes (one thread each).  The old side
is --baseline (default 5c5a7ce, before issue 22) checked out with ``git worktree
add`` into --baseline-dir with a venv of its own (made on the first run, kept for
the next: ``pip install -e`` takes minutes); this side is the interpreter running
this script.  Each side has its own solver cache folder (the two generators
write different wrappers), built before any timing.

--rounds rounds alternate old, new, old, new ...; each round is one child process
that starts its cluster, has every worker load the solver, and times
run_campaign alone (cluster start-up is reported apart).  The children print
their rows' timings; the runs' results, without the timing columns, must be the
same on both sides (the same scenarios, the same integration), else MISMATCH and
exit 1.  Reported: medians of runs/s per side, the median of the per-round
ratios new / old (round k's new against round k's old), and per run what the
rows say a run spends: scenario (``build_time``: drawing and checking the random
scenario), integration (``wall_time``) and the rest of ``run_one`` (result,
account, row).  The machine is shared: the load average is printed.

Where the two revisions give random scenarios different defaults (issue 20's
limit floor and detours came after 5c5a7ce), --paper-l sets limit_floor = 0 and
detours = 0 in the campaign on both sides, so that they run the same scenarios
(a changed base is checked again in every run, on both sides).

    python benchmarks/campaign_throughput.py
    python benchmarks/campaign_throughput.py --runs 300 --rounds 5 --json benchmarks/results/campaign_throughput.json
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# Run in a child by either side's interpreter: only API that both revisions have.
CHILD = r"""
import json, os, sys, tempfile, time
from pathlib import Path
from distributed import Client, LocalCluster
from mmgen.runtime.campaign import Store, campaign_from_toml, run_campaign
from mmgen.runtime.campaign.schema import untimed
from mmgen.runtime.solvers import load_solver

runs, workers, N, n, q, z, paper_l = (int(v) for v in sys.argv[1:8])
text = ("name = 'throughput'\n[base]\nrandom = { robots = %d, links = %d, ellipses = %d, rods = %d }\n"
        "[vary]\nseed = { range = [0, %d] }\n" % (N, n, q, z, runs))
if paper_l:     # the paper's L and no detours, set by the campaign on either revision
    text += "limit_floor = [0.0]\n[run]\ndetours = 0\n"
spec = campaign_from_toml(text)
shape = spec.runs()[0].shape
load_solver(shape)
started = time.perf_counter()
cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                       silence_logs=50)
client = Client(cluster)
def warm(shape):                # returns nothing: a Solver does not pickle
    load_solver(shape)


client.run(warm, shape)
startup = time.perf_counter() - started
with tempfile.TemporaryDirectory() as folder:
    store = Store(Path(folder) / "store", spec.columns)
    started = time.perf_counter()
    run_campaign(spec.runs(), store, client)
    elapsed = time.perf_counter() - started
    rows = store.rows()
client.close()
cluster.close()
rows.sort(key=lambda r: r["run_id"])
print(json.dumps({"elapsed": elapsed, "startup": startup, "runs": len(rows),
                  "wall_time": [r["wall_time"] for r in rows], "build_time": [r["build_time"] for r in rows],
                  "run_time": [r["run_time"] for r in rows],
                  "untimed": [untimed(r) for r in rows]}, default=repr))
"""


def baseline_python(revision: str, folder: Path) -> Path:
    """The interpreter of ``revision`` installed in ``folder`` (checked out and installed once)."""
    python = folder / "venv" / "bin" / "python"
    if python.exists():
        return python
    folder.mkdir(parents=True, exist_ok=True)
    source = folder / "src"
    if not source.exists():
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(source), revision], check=True)
    subprocess.run([sys.executable, "-m", "venv", str(folder / "venv")], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "-q", "-e", str(source)], check=True)
    return python


def revision_of(python: Path) -> str:
    """The git commit the mmgen that ``python`` imports comes from."""
    out = subprocess.run([str(python), "-c", "import mmgen, os; print(os.path.dirname(mmgen.__file__))"],
                         capture_output=True, text=True, check=True).stdout.strip()
    return subprocess.run(["git", "-C", out, "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()


def one_round(python: Path, cache: Path, args) -> dict:
    env = dict(os.environ, MMGEN_CACHE_DIR=str(cache), PYTHONHASHSEED="0")
    out = subprocess.run([str(python), "-c", CHILD, str(args.runs), str(args.workers), *map(str, args.shape),
                          str(int(args.paper_l))],
                         capture_output=True, text=True, env=env)
    if out.returncode != 0:
        raise SystemExit(f"a campaign child of {python} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--shape", default="4,3,7,7")
    parser.add_argument("--baseline", default="5c5a7ce", help="git revision of the old side")
    parser.add_argument("--baseline-dir", type=Path, default=Path(tempfile.gettempdir()) / "mmgen-baseline-5c5a7ce",
                        help="where the old side is checked out and installed (kept between runs)")
    parser.add_argument("--baseline-python", type=Path, default=None,
                        help="an interpreter that has the old side installed already (instead of --baseline-dir)")
    parser.add_argument("--cache", type=Path, default=None,
                        help="solver cache folders <cache>/old and <cache>/new (default: a temporary folder)")
    parser.add_argument("--paper-l", action="store_true",
                        help="set limit_floor = 0 and detours = 0 in the campaign (both sides then run the same "
                             "scenarios when the new side's random scenarios have other defaults)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    args.shape = tuple(int(v) for v in args.shape.split(","))

    old = args.baseline_python or baseline_python(args.baseline, args.baseline_dir)
    pythons = {"old": old, "new": Path(sys.executable)}
    revisions = {side: revision_of(python) for side, python in pythons.items()}
    with tempfile.TemporaryDirectory() as scratch:
        cache_root = args.cache or Path(scratch)
        caches = {side: cache_root / side for side in pythons}
        load_before = os.getloadavg()
        rounds = {"old": [], "new": []}
        for _ in range(args.rounds):
            for side in ("old", "new"):
                rounds[side].append(one_round(pythons[side], caches[side], args))
        load_after = os.getloadavg()

    # a later results schema only adds columns (effort, saturated_time, event_*: schema 3): the sides
    # must agree on every column both have
    old_rows, new_rows = rounds["old"][0]["untimed"], rounds["new"][0]["untimed"]
    common = sorted(set(old_rows[0]) & set(new_rows[0])) if old_rows and new_rows else []
    added = sorted(set(new_rows[0]) - set(old_rows[0])) if old_rows and new_rows else []
    def same(a, b):              # NaN (a run with no arrival) equals NaN
        return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))

    differ = [a["run_id"] for a, b in zip(old_rows, new_rows) if not all(same(a[k], b[k]) for k in common)]
    if differ or len(old_rows) != len(new_rows):
        first = next((a, b) for a, b in zip(old_rows, new_rows) if a["run_id"] == differ[0]) if differ else None
        keys = [k for k in common if first and not same(first[0][k], first[1][k])]
        print(f"MISMATCH: {len(differ)} runs differ between the sides (first: {differ[:5]}; in {keys}: "
              f"{[(first[0][k], first[1][k]) for k in keys][:3] if first else ''})")
        return 1
    if added:
        print(f"the same rows on both sides in the {len(common)} columns they share; the new side adds "
              f"{', '.join(added)}")
    rate = {side: [r["runs"] / r["elapsed"] for r in rs] for side, rs in rounds.items()}
    ratios = [n / o for n, o in zip(rate["new"], rate["old"])]
    statuses: dict = {}
    for row in rounds["new"][0]["untimed"]:
        statuses[row["status"]] = statuses.get(row["status"], 0) + 1

    def per_run(side, column):       # ms per run, median over rounds of the mean over runs
        return 1e3 * statistics.median(statistics.mean(r[column]) for r in rounds[side])

    summary = {}
    print(f"campaign: {args.runs} random {args.shape} runs on {args.workers} workers "
          f"({', '.join(f'{k} {v}' for k, v in statuses.items())}); results identical on both sides")
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f} ({os.cpu_count()} cores)")
    print(f"{'side':<5} {'revision':<9} {'runs/s':>7}   per run (ms): {'scenario':>8} {'integrate':>9} "
          f"{'rest':>6} {'run_one':>8}   runs/s of each round")
    for side in ("old", "new"):
        scenario, wall, total = per_run(side, "build_time"), per_run(side, "wall_time"), per_run(side, "run_time")
        summary[side] = {"revision": revisions[side], "runs_per_second": statistics.median(rate[side]),
                         "scenario_ms": scenario, "integration_ms": wall, "run_one_ms": total,
                         "rest_ms": total - scenario - wall,
                         "startup_s": statistics.median(r["startup"] for r in rounds[side])}
        print(f"{side:<5} {revisions[side]:<9} {summary[side]['runs_per_second']:>7.2f}   {'':13} {scenario:>8.2f} "
              f"{wall:>9.2f} {total - scenario - wall:>6.2f} {total:>8.2f}   "
              f"({', '.join(f'{v:.2f}' for v in rate[side])})")
    print(f"new / old runs per second, median of per-round ratios: {statistics.median(ratios):.2f}x "
          f"(rounds: {', '.join(f'{v:.2f}' for v in ratios)})")
    if args.json:
        args.json.write_text(json.dumps({
            "runs": args.runs, "workers": args.workers, "shape": args.shape, "summary": summary,
            "runs_per_second": rate, "ratios": ratios, "median_ratio": statistics.median(ratios),
            "load_before": load_before, "load_after": load_after}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
