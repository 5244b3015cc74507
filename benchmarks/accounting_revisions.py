#!/usr/bin/env python3
"""What the exact accounting costs, at two revisions, side by side.

Runs benchmarks/simulation_benchmark.py --post-only (the C integration with
its accounting, as simulate runs it, and without it) in alternation under
two interpreters, each with mmgen installed from one revision, for
--alternations rounds of --repeat runs each, and reports for each revision
the median integration time with and without the accounting and the median
of the per-round ratios (a ratio measured in the same round is what carries
over on a loaded machine).  Results: --out (json with every run) and a csv
beside it.

An interpreter for an older revision, without touching the repository:

    git archive 5c5a7ce | tar -x -C /tmp/old && python3 -m venv /tmp/venv-old \\
        && /tmp/venv-old/bin/pip install -e /tmp/old
    python benchmarks/accounting_revisions.py --before /tmp/venv-old/bin/python [SCENARIO.toml --end-time 10]

The same revision with and without the accounting's screen (may_search), only the C differs:

    python benchmarks/accounting_revisions.py --before python --before-cc "gcc -DMMGEN_ACCOUNTING_NO_SCREEN"
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def one_round(python: str, cache: str, args, scenario_args: list, cc: str | None = None) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "round.json"
        env = dict(os.environ, MMGEN_CACHE_DIR=cache, **({"CC": cc} if cc else {}))
        subprocess.run([python, str(HERE / "simulation_benchmark.py"), *scenario_args, "--post-only",
                        "--repeat", str(args.repeat), "--json", str(out)],
                       check=True, env=env, stdout=subprocess.DEVNULL)
        data = json.loads(out.read_text())
    accounted, bare = data["times"]["c"], data["post"]["c unaccounted"]
    return {"accounted_s": accounted, "unaccounted_s": bare,
            "ratios": [a / b for a, b in zip(accounted, bare)], "scenario": data["scenario"]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default=None, help="scenario TOML (default: the paper's)")
    parser.add_argument("--end-time", type=float, default=None)
    parser.add_argument("--before", required=True, help="python with mmgen of the earlier revision")
    parser.add_argument("--after", default=sys.executable, help="python with mmgen of the later (default: this)")
    parser.add_argument("--before-cc", default=None,
                        help="$CC for the earlier side's builds, e.g. 'gcc -DMMGEN_ACCOUNTING_NO_SCREEN' with "
                             "--before this python: the same revision without the accounting's screen")
    parser.add_argument("--alternations", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=3, help="runs per revision per alternation")
    parser.add_argument("--out", default=str(HERE / "results" / "accounting.json"))
    args = parser.parse_args(argv)
    scenario_args = ([args.scenario] if args.scenario else []) + (
        ["--end-time", str(args.end_time)] if args.end_time is not None else [])
    revisions = {"before": (args.before, "/tmp/mmgen-accounting-before" + ("-cc" if args.before_cc else "")),
                 "after": (args.after, "/tmp/mmgen-accounting-after")}
    runs = {name: [] for name in revisions}
    for turn in range(args.alternations):
        order = list(revisions) if turn % 2 == 0 else list(reversed(revisions))
        for name in order:
            python, cache = revisions[name]
            runs[name].append(one_round(python, cache, args, scenario_args,
                                        args.before_cc if name == "before" else None))
            print(f"alternation {turn + 1}: {name} ratios "
                  + " ".join(f"{r:.2f}" for r in runs[name][-1]["ratios"]), flush=True)
    summary = {}
    for name, rounds in runs.items():
        summary[name] = {"accounted_s": statistics.median(s for r in rounds for s in r["accounted_s"]),
                         "unaccounted_s": statistics.median(s for r in rounds for s in r["unaccounted_s"]),
                         "ratio": statistics.median(x for r in rounds for x in r["ratios"]),
                         "python": revisions[name][0]}
        s = summary[name]
        print(f"{name:>6}: accounted {s['accounted_s']:.4f} s, without {s['unaccounted_s']:.4f} s, "
              f"median ratio x{s['ratio']:.2f}")
    # the accounted integration, after over before, per alternation (both sides measured in it)
    speedups = [statistics.median(b["accounted_s"]) / statistics.median(a["accounted_s"])
                for b, a in zip(runs["before"], runs["after"])]
    speedup = statistics.median(speedups)
    print(f"accounted integration, before / after: x{speedup:.3f} "
          f"(alternations: {' '.join(f'{x:.3f}' for x in speedups)})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    record = {"command": " ".join(sys.argv), "scenario": runs["after"][0]["scenario"], "summary": summary,
              "accounted_before_over_after": speedup, "alternation_speedups": speedups,
              "load_average": os.getloadavg(), "runs": runs}
    for target, text in ((out, json.dumps(record, indent=1)), (out.with_suffix(".csv"), _csv(summary, record))):
        temporary = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        temporary.write_text(text)
        os.replace(temporary, target)
    print(f"wrote {out} and {out.with_suffix('.csv')}")
    return 0


def _csv(summary: dict, record: dict) -> str:
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["scenario", "revision", "accounted_s", "unaccounted_s", "ratio"])
    for name, s in summary.items():
        writer.writerow([record["scenario"], name, s["accounted_s"], s["unaccounted_s"], s["ratio"]])
    return buffer.getvalue()


if __name__ == "__main__":
    sys.exit(main())
