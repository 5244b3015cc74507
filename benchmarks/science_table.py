#!/usr/bin/env python3
"""The README's science table from the campaign folders of benchmarks/campaigns/science_*.toml.

    python benchmarks/science_table.py science/default science/default16 science/damping science/floor
    python benchmarks/science_table.py science/implementation-period science/implementation-limit \
        science/implementation-noise science/implementation-noise-high --by-setting   # issue 19

Reads every folder's Parquet rows, groups them by setting (damping scale,
limit floor) and cell (N, n), and prints one Markdown table per setting:
runs, success rate with its 95% Wilson interval, failure modes with counts,
median time of the last arrival.  A cell with fewer than --target runs
(default 200) says so.  Rows of the same (setting, N, n, seed) found in two
folders are counted once (science/default's N = 16 rows and science/default16
hold the same runs).
"""
from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path
from collections import Counter, defaultdict

import numpy as np
import pyarrow.parquet as pq

from mmgen.runtime.campaign.report import wilson


def setting_of(row) -> str:
    parts = []
    scale = row.get("scale.delta")
    if scale is not None and scale != 1.0:
        parts.append(f"delta x {scale:g}")
    floor = row.get("limit_floor")
    if floor is not None and floor != 0.0:
        parts.append(f"limit floor {floor:g}")
    detours = row.get("detours")
    if detours is not None and detours == detours and detours > 0:      # NaN: a folder without the column
        parts.append(f"detours {int(detours)}")
    # the implementation model (issue 19; docs/implementation.md): varied or the campaign's fixed values
    period = row.get("control_period")
    if period is not None:
        parts.append("continuous loop" if period == 0 else f"sampled T = {period:g}")
    for key, label in (("accel_limit", "accel limit {:g}"), ("noise_position", "position noise {:g}"),
                       ("noise_angle", "angle noise {:g}"), ("noise_speed", "speed noise {:g}"),
                       ("delay", "delay {:g}")):
        value = row.get(key)
        if value is not None and value == value and value != 0 and value != float("inf"):
            parts.append(label.format(value))
    return ", ".join(parts) or DEFAULT


def failure_mode(row) -> str:
    """The status; a contact with what it touched (the row's event_family, issue 19)."""
    family = row.get("event_family")
    return f"contact ({family})" if row["status"] == "contact" and family else row["status"]


def fixed_settings(folder) -> dict:
    """What every row of a folder shares without a column of its own: the limit floor and detours its random
    layouts got (the manifest's random_defaults, or the paper's L for a folder made before they were recorded,
    then the random table's own values, then [run] detours) and the campaign's [implementation] table."""
    import json
    fixed = {"limit_floor": 0.0, "detours": 0}
    manifest = Path(folder) / "manifest.json"
    if manifest.is_file():
        fixed.update(json.loads(manifest.read_text()).get("random_defaults") or {})
    path = Path(folder) / "campaign.toml"
    if not path.is_file():
        return fixed
    campaign = tomllib.loads(path.read_text())
    random = campaign.get("base", {}).get("random")
    if isinstance(random, dict):
        fixed.update({key: random[key] for key in ("limit_floor", "detours") if key in random})
    if "detours" in campaign.get("run", {}):
        fixed["detours"] = campaign["run"]["detours"]
    fixed.update(campaign.get("implementation", {}))
    return fixed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+")
    parser.add_argument("--target", type=int, default=200)
    parser.add_argument("--by-setting", action="store_true",
                        help="one table: a row per setting, a column per (N, n) (rate [CI] of runs, every failure mode)")
    parser.add_argument("--wide", action="store_true",
                        help="one table: a row per (N, n), a column per setting (rate [CI] of runs, main failure)")
    args = parser.parse_args(argv)
    seen, groups = set(), defaultdict(list)
    for folder in args.folders:
        fixed = fixed_settings(folder)
        for row in pq.read_table(f"{folder}/runs").to_pylist():
            row = {**fixed, **{k: v for k, v in row.items() if v is not None}}
            setting = setting_of(row)
            key = (setting, row["N"], row["n"], row["seed"])
            if key in seen:
                continue
            seen.add(key)
            groups[(setting, row["N"], row["n"])].append(row)
    if args.wide:
        return wide(groups)
    if args.by_setting:
        return by_setting(groups)
    for setting in dict.fromkeys(k[0] for k in sorted(groups)):
        print(f"\n{setting}:\n")
        print("| N | n | q = z | runs | success [95% Wilson] | failure modes | median last arrival |")
        print("|---|---|---|---|---|---|---|")
        for (s, N, n), rows in sorted(groups.items()):
            if s != setting:
                continue
            k, total = sum(bool(r["success"]) for r in rows), len(rows)
            low, high = wilson(k, total)
            modes = Counter(failure_mode(r) for r in rows if not r["success"])
            arrivals = [r["last_arrival"] for r in rows if r["success"]]
            short = f" (of {args.target}: stopped early)" if total < args.target else ""
            print(f"| {N} | {n} | {rows[0]['q']} | {total}{short} | {100 * k / total:.1f}% "
                  f"[{100 * low:.1f}, {100 * high:.1f}] | "
                  f"{', '.join(f'{m} {c}' for m, c in modes.most_common()) or '-'} | "
                  f"{np.median(arrivals):.1f} |" if arrivals else
                  f"| {N} | {n} | {rows[0]['q']} | {total}{short} | {100 * k / total:.1f}% "
                  f"[{100 * low:.1f}, {100 * high:.1f}] | "
                  f"{', '.join(f'{m} {c}' for m, c in modes.most_common()) or '-'} | - |")
    return 0


def wide(groups) -> int:
    settings = list(dict.fromkeys(k[0] for k in sorted(groups, key=lambda k: (k[0] != DEFAULT, k[0]))))
    cells = sorted({(N, n) for _, N, n in groups})
    print("| N | n | q = z | " + " | ".join(settings) + " |")
    print("|---|---|---|" + "---|" * len(settings))
    for N, n in cells:
        entries = []
        q = None
        for setting in settings:
            rows = groups.get((setting, N, n))
            if not rows:
                entries.append("not run")
                continue
            q = rows[0]["q"]
            k, total = sum(bool(r["success"]) for r in rows), len(rows)
            low, high = wilson(k, total)
            modes = Counter(failure_mode(r) for r in rows if not r["success"]).most_common(1)
            main = f"; {modes[0][0]} {modes[0][1]}" if modes else ""
            entries.append(f"{100 * k / total:.0f}% [{100 * low:.0f}, {100 * high:.0f}] of {total}{main}")
        print(f"| {N} | {n} | {q} | " + " | ".join(entries) + " |")
    return 0


def by_setting(groups) -> int:
    settings = list(dict.fromkeys(k[0] for k in groups))          # in the order the folders hold them
    cells = sorted({(N, n) for _, N, n in groups})
    q = {(N, n): rows[0]["q"] for (_, N, n), rows in groups.items()}
    print("| setting | " + " | ".join(f"({N},{n},{q[N, n]},{q[N, n]})" for N, n in cells) + " |")
    print("|---|" + "---|" * len(cells))
    for setting in settings:
        entries = []
        for N, n in cells:
            rows = groups.get((setting, N, n))
            if not rows:
                entries.append("not run")
                continue
            k, total = sum(bool(r["success"]) for r in rows), len(rows)
            low, high = wilson(k, total)
            modes = Counter(failure_mode(r) for r in rows if not r["success"]).most_common()
            text = ", ".join(f"{m} {c}" for m, c in modes)
            entries.append(f"{100 * k / total:.0f}% [{100 * low:.0f}, {100 * high:.0f}] of {total}"
                           + (f"; {text}" if text else ""))
        print(f"| {setting} | " + " | ".join(entries) + " |")
    return 0


DEFAULT = "default weights (delta from each robot's distance, limit floor 0)"

if __name__ == "__main__":
    sys.exit(main())
