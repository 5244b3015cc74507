"""The evidence for the defaults of new scenarios: one row per shape x limit floor x detours cell of the
defaults campaign (benchmarks/campaigns/defaults_floor_detours.toml), saved for pandas.

Per cell: runs, arrived (with the 95% Wilson interval), how the others ended, the median last
arrival of the arrived runs, the smallest clearance over every run (walls, ellipses, rods, other
robots: > 0 is clear) and the median of the per-run smallest, the smallest speed and joint-limit
values (> 0: never at a limit) and the runs that came within 1e-6 of one, median steps and median integration time per run, and the cell's
total integration time.  A layout is compared with itself across cells (the seed is the outer axis).

    MMGEN_CACHE_DIR=/tmp/cache nice -n 10 mmgen campaign benchmarks/campaigns/defaults_floor_detours.toml \\
        --output benchmarks/results/defaults --workers 2
    python benchmarks/defaults_table.py      # -> benchmarks/results/defaults_table.csv and .json
"""
from __future__ import annotations

import argparse
import json
import statistics
from collections import Counter
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
ENDINGS = ("stalled", "step collapse", "time limit", "left the domain", "error")
AT_A_LIMIT = 1e-6           # a speed or joint-limit value this small: the run reached the limit


def read_rows(folder: Path) -> list[dict]:
    import pyarrow.parquet as pq

    files = sorted((folder / "runs").glob("*.parquet"))
    if not files:
        raise SystemExit(f"no runs in {folder}/runs: run the campaign first (see --help)")
    return pq.read_table(files).to_pylist()


def _median(values) -> float:
    values = [v for v in values if v is not None and v == v]
    return statistics.median(values) if values else float("nan")


def cell_rows(rows: list[dict]) -> list[dict]:
    from mmgen.runtime.campaign.report import wilson

    cells = {}
    for row in rows:
        cells.setdefault((row["N"], row["n"], row["q"], row["z"], row["limit_floor"], row["detours"]), []).append(row)
    table = []
    for (N, n, q, z, floor, detours), runs in sorted(cells.items()):
        arrived = [r for r in runs if r["success"]]
        low, high = wilson(len(arrived), len(runs))
        endings = Counter(r["status"] for r in runs if not r["success"])
        table.append({
            "shape": f"({N},{n},{q},{z})", "limit_floor": floor, "detours": detours, "runs": len(runs),
            "arrived": len(arrived), "arrived_pct": 100.0 * len(arrived) / len(runs),
            "wilson_low_pct": 100.0 * low, "wilson_high_pct": 100.0 * high,
            **{ending.replace(" ", "_"): endings.get(ending, 0) for ending in ENDINGS},
            "median_last_arrival": _median(r["last_arrival"] for r in arrived),
            "min_clearance": min(r["min_clearance"] for r in runs),
            "median_min_clearance": _median(r["min_clearance"] for r in runs),
            "min_speed_limit": min(r["min_speed"] for r in runs),
            "min_joint_limit": min(r["min_joint"] for r in runs),
            "at_a_limit": sum(1 for r in runs if min(r["min_speed"], r["min_joint"]) < AT_A_LIMIT),
            "median_steps": _median(r["steps"] for r in runs),
            "median_wall_time_s": _median(r["wall_time"] for r in runs),
            "total_wall_time_s": sum(r["wall_time"] for r in runs),
            "detours_taken": sum(r["detours_taken"] for r in runs),
        })
    return table


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--campaign", type=Path, default=RESULTS / "defaults",
                        help="the campaign's folder (default benchmarks/results/defaults)")
    parser.add_argument("--output", type=Path, default=RESULTS / "defaults_table",
                        help="results path without suffix (default benchmarks/results/defaults_table)")
    args = parser.parse_args(argv)

    from mmgen.fileio import atomic_write_text

    table = cell_rows(read_rows(args.campaign))
    header = list(table[0])
    lines = [",".join(header)] + [",".join(f"{r[k]:.6g}" if isinstance(r[k], float) else str(r[k]) for k in header)
                                  for r in table]
    atomic_write_text(args.output.with_suffix(".csv"), "\n".join(lines) + "\n")
    atomic_write_text(args.output.with_suffix(".json"), json.dumps(table, indent=1) + "\n")
    print("| shape | eps | detours | arrived (95% Wilson) | stalled | step collapse | time limit | median last "
          "arrival | smallest clearance | smallest speed / joint limit value | runs at a limit | median steps | "
          "median run (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in table:
        print(f"| {r['shape']} | {r['limit_floor']:g} | {r['detours']} | {r['arrived']}/{r['runs']} "
              f"({r['wilson_low_pct']:.0f}-{r['wilson_high_pct']:.0f}%) | {r['stalled']} | {r['step_collapse']} | "
              f"{r['time_limit']} | {r['median_last_arrival']:.1f} | {r['min_clearance']:.3g} | "
              f"{r['min_speed_limit']:.2g} / {r['min_joint_limit']:.2g} | {r['at_a_limit']} | {r['median_steps']:.0f} | "
              f"{r['median_wall_time_s']:.2f} |")
    print(f"wrote {args.output.with_suffix('.csv')} and .json ({sum(r['runs'] for r in table)} runs)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
