"""What a campaign found: a printed summary, DIR/report.md and DIR/figures/.

Success is status "arrived" (every robot home, nothing left the domain).
Rates come with 95% Wilson score intervals, per cell of the grid-varied
values (layout seeds and replicates are the samples of a cell, not cells),
then failure modes and their counts, the distribution of the time the last
robot arrived, and the slowest and closest runs, each with the commands
that reproduce it.  Figures: success rate against each varied value (drawn
values in quantile bins), a map of failures (starts and end positions of
robots that did not arrive, in workspace fractions, since random layouts
differ in size), histograms.
"""
from __future__ import annotations

import math
import shlex
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from mmgen.fileio import atomic_path, atomic_write_text

Z95 = 1.959963984540054


def wilson(successes: int, total: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (0, 1 when nothing was run)."""
    if total == 0:
        return 0.0, 1.0
    p = successes / total
    denominator = 1.0 + z * z / total
    centre = (p + z * z / (2 * total)) / denominator
    half = z * math.sqrt(p * (1 - p) / total + z * z / (4 * total * total)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def cell_axes(spec) -> list:
    """Columns whose grid values define the cells (not seeds, not drawn values)."""
    return [a.column for a in spec.axes if a.values is not None and a.kind != "seed"]


def cells(rows, columns) -> list:
    """[(values, rows)] grouped by the values of ``columns``, in sorted order."""
    groups = defaultdict(list)
    for row in rows:
        groups[tuple(row.get(c) for c in columns)].append(row)
    return sorted(groups.items(), key=lambda item: tuple(_sort_key(v) for v in item[0]))


def _sort_key(value):
    return (0, value) if isinstance(value, (int, float)) and value is not None else (1, str(value))


def _rate(rows) -> str:
    k, n = sum(bool(r["success"]) for r in rows), len(rows)
    low, high = wilson(k, n)
    return f"{k}/{n} = {100 * k / n:.1f}% [{100 * low:.1f}, {100 * high:.1f}]" if n else "no runs"


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _quantiles(values) -> str:
    values = np.asarray([v for v in values if v is not None and np.isfinite(v)], float)
    if not values.size:
        return "none"
    q = np.quantile(values, [0.0, 0.1, 0.5, 0.9, 1.0])
    return "min {:.4g}, 10% {:.4g}, median {:.4g}, 90% {:.4g}, max {:.4g}".format(*q)


def reproduce(directory, run_id: str, flags: str = "") -> str:
    d = shlex.quote(str(directory))
    return f"mmgen campaign show {d} {run_id} -o run{run_id}.toml && mmgen simulate run{run_id}.toml{flags}"


def summary_lines(spec, rows, directory, total: int | None = None) -> list:
    """The summary as lines of Markdown (the printed summary is the same text)."""
    total = len(spec.runs()) if total is None else total
    flags = "" if spec.method == "c" else f" --method scipy --scipy-method {spec.method}"
    lines = [f"# Campaign {spec.name}", ""]
    if spec.description:
        lines += [spec.description.strip(), ""]
    lines += [f"{len(rows)} of {total} runs done" + ("" if len(rows) == total else " (incomplete: "
              "`--resume` runs the rest)") + f"; success (every robot arrived, nothing left the domain): "
              f"{_rate(rows)} (95% Wilson interval).", ""]
    columns = cell_axes(spec)
    if columns and rows:
        lines += ["## Success rate per cell", "",
                  "| " + " | ".join(columns) + " | runs | success [95% CI] | failure modes | median last arrival |",
                  "|" + "---|" * (len(columns) + 4)]
        for values, group in cells(rows, columns):
            modes = Counter(failure_mode(r) for r in group if not r["success"])
            mode_text = ", ".join(f"{m} {c}" for m, c in modes.most_common()) or "-"
            arrivals = [r["last_arrival"] for r in group if r["success"]]
            median = f"{np.median(arrivals):.4g}" if arrivals else "-"
            lines.append("| " + " | ".join(_fmt(v) for v in values) + f" | {len(group)} | {_rate(group)} | "
                         f"{mode_text} | {median} |")
        lines.append("")
    modes = Counter(failure_mode(r) if not r["success"] else r["status"] for r in rows)
    lines += ["## Outcomes", "", "| status | runs | share |", "|---|---|---|"]
    for status, count in modes.most_common():
        lines.append(f"| {status} | {count} | {100 * count / len(rows):.1f}% |")
    lines.append("")
    if modes.get("settling"):
        lines += ["settling: at end_time every robot was inside its target disk, some still faster than "
                  "arrival_speed (creeping in, not stuck): not counted as arrived; a longer end_time or a "
                  "larger arrival_speed tells them apart.", ""]
    errors = [r for r in rows if r["status"] == "error"]
    if errors:
        lines += ["Runs that raised (first 5):", ""]
        lines += [f"- run {r['run_id']}: {r['message']}" for r in errors[:5]]
        lines.append("")
    lines += effort_lines(rows)
    lines += ["## Arrival times", "",
              f"Time the last robot arrived, over the {sum(bool(r['success']) for r in rows)} successful runs: "
              f"{_quantiles(r['last_arrival'] for r in rows if r['success'])}.",
              f"Per robot, over every robot that arrived: "
              f"{_quantiles(t for r in rows for t in (r['arrival_time'] or []))}.", ""]
    ran = [r for r in rows if r["status"] != "error"]
    slowest = sorted((r for r in ran if r["success"]), key=lambda r: -r["last_arrival"])[:5]
    closest = sorted((r for r in ran if r["min_clearance"] is not None and np.isfinite(r["min_clearance"])),
                     key=lambda r: r["min_clearance"])[:5]
    if slowest:
        lines += ["## Slowest runs (last arrival)", ""]
        lines += [f"- run {r['run_id']}: t = {r['last_arrival']:.4g} ({_values(spec, r)}): "
                  f"`{reproduce(directory, r['run_id'], flags)}`" for r in slowest]
        lines.append("")
    if closest:
        lines += ["## Closest runs (smallest avoidance value of walls, ellipses, rods, robots; > 0 is clear)", ""]
        lines += [f"- run {r['run_id']}: {r['min_clearance']:.3g}, status {r['status']} ({_values(spec, r)}): "
                  f"`{reproduce(directory, r['run_id'], flags)}`" for r in closest]
        lines.append("")
    failures = [r for r in ran if not r["success"]]
    if failures:
        lines += ["## Failed runs (first 5)", ""]
        lines += [f"- run {r['run_id']} ({r['status']}): {r['message'][:300]}: "
                  f"`{reproduce(directory, r['run_id'], flags)}`" for r in failures[:5]]
        lines.append("")
    return lines


def failure_mode(row) -> str:
    """The status, a contact with the family of what was touched ("contact (ellipse)")."""
    family = row.get("event_family")
    return f"{row['status']} ({FAMILY_WORDS.get(family, family)})" if row["status"] == "contact" and family \
        else row["status"]


FAMILY_WORDS = {"wall": "wall", "ellipse": "ellipse", "rod": "rod", "robot_pair": "other robot"}


def effort_lines(rows) -> list:
    """Median effort (integral of |u_i|^2) and saturated time per robot, when the rows have them."""
    effort = [e for r in rows if r["status"] != "error" for e in (r.get("effort") or []) if e is not None
              and np.isfinite(e)]
    if not effort:
        return []
    saturated = [s for r in rows if r["status"] != "error" for s in (r.get("saturated_time") or [])
                 if s is not None and np.isfinite(s)]
    return ["## Effort", "",
            f"Integral of |u_i|^2 over the run, per robot: {_quantiles(effort)}.",
            f"Time a robot spent saturated (some control clipped to accel_limit): {_quantiles(saturated)}.", ""]


def _values(spec, row) -> str:
    links = spec.base_shape.get("links") if isinstance(getattr(spec, "base_shape", None), dict) else None
    n = ",".join(map(str, links)) if isinstance(links, tuple) else row["n"]      # a mixed fleet's own counts
    parts = [f"N={row['N']}, n={n}, q={row['q']}, z={row['z']}"]
    if row.get("seed") is not None:
        parts.append(f"seed {row['seed']}")
    parts += [f"{a.column} = {_fmt(row.get(a.column))}" for a in spec.axes
              if a.kind not in ("seed", "shape") and a.column in row]
    return ", ".join(parts)


# ------------------------------------------------------------ figures

def _figure(width=6.0, height=4.0):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(figure)
    return figure


def _save(figure, path: Path) -> Path:
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary)
    return path


def success_figure(rows, column: str, path: Path, drawn: bool) -> Path:
    """Success rate (with Wilson intervals) against one varied value."""
    pairs = [(r.get(column), bool(r["success"])) for r in rows if r.get(column) is not None]
    figure = _figure()
    axes = figure.add_subplot()
    if pairs:
        values = np.array([v for v, _ in pairs], float)
        success = np.array([s for _, s in pairs])
        if drawn:
            edges = np.unique(np.quantile(values, np.linspace(0, 1, 11)))
            index = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, max(len(edges) - 2, 0))
            groups = [(0.5 * (edges[k] + edges[k + 1]) if len(edges) > 1 else edges[0], index == k)
                      for k in range(max(len(edges) - 1, 1))]
        else:
            groups = [(v, values == v) for v in np.unique(values)]
        xs, rates, low, high = [], [], [], []
        for x, mask in groups:
            n, k = int(mask.sum()), int(success[mask].sum())
            if not n:
                continue
            lo, hi = wilson(k, n)
            xs.append(x)
            rates.append(k / n)
            # the interval's ends are rounded: at 0 of n the lower one can sit 1e-17 above 0
            low.append(max(0.0, k / n - lo))
            high.append(max(0.0, hi - k / n))
        # levels of a grid are separate cells: points, not a line through values never run
        # (a drawn value's quantile bins are a sampled curve, joined)
        axes.errorbar(xs, rates, yerr=[low, high], fmt="o-" if drawn else "o", capsize=3)
        if not drawn:
            axes.set_xticks(xs)
            axes.set_xticklabels([_fmt(x) for x in xs])
            if len(xs) > 1:
                pad = 0.15 * (max(xs) - min(xs))
                axes.set_xlim(min(xs) - pad, max(xs) + pad)
    axes.set_title(f"success rate against {column} ({len(pairs)} runs)", fontsize=10)
    axes.set_xlabel(column + (" (quantile bins)" if drawn else ""))
    axes.set_ylabel("success rate (95% Wilson)")
    axes.set_ylim(-0.02, 1.02)
    axes.grid(alpha=0.3)
    return _save(figure, path)


def failure_map(rows, path: Path) -> Path:
    """Starts and end positions of the robots that did not arrive, as fractions of the workspace.

    A robot of a "settling" run ended inside its target disk, only still faster than arrival_speed:
    its end is drawn apart from the others', which did not get there (stalled, time limit, ...)."""
    figure = _figure(5.5, 5.5)
    axes = figure.add_subplot()
    starts, ends = [], {"settling": [], "other": []}
    for r in rows:
        if r["status"] == "error" or r["success"]:
            continue
        W, H = r["workspace_x"], r["workspace_y"]
        for i, t in enumerate(r["arrival_time"]):
            if t is None or not np.isfinite(t):
                starts.append((r["start_x"][i] / W, r["start_y"][i] / H))
                ends["settling" if r["status"] == "settling" else "other"].append(
                    (r["final_x"][i] / W, r["final_y"][i] / H))
    if starts:
        s = np.array(starts)
        axes.scatter(s[:, 0], s[:, 1], s=12, marker="o", facecolors="none", edgecolors="tab:blue",
                     label="start of a robot that did not arrive")
        for which, marker, color, label in (
                ("other", "x", "tab:red", "where it ended, short of its target"),
                ("settling", "+", "tab:green", "where it ended, inside its target (settling)")):
            if ends[which]:
                e = np.array(ends[which])
                axes.scatter(e[:, 0], e[:, 1], s=14, marker=marker, color=color, label=label)
        axes.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1, fontsize=8)
    axes.set_xlim(0, 1)
    axes.set_ylim(0, 1)
    axes.set_aspect("equal")
    axes.set_xlabel("x / workspace width")
    axes.set_ylabel("y / workspace height")
    axes.set_title(f"failures: {len(starts)} robots")
    return _save(figure, path)


def histograms(rows, path: Path) -> Path:
    figure = _figure(9.0, 6.0)
    panels = [("last_arrival", "time the last robot arrived (successful runs)", lambda r: r["success"]),
              ("min_clearance", "smallest obstacle/robot avoidance value", lambda r: True),
              ("steps", "accepted steps", lambda r: True),
              ("wall_time", "integration wall time (s)", lambda r: True)]
    for k, (column, title, keep) in enumerate(panels):
        axes = figure.add_subplot(2, 2, k + 1)
        values = np.array([r[column] for r in rows if r["status"] != "error" and keep(r)
                           and r.get(column) is not None], float)
        values = values[np.isfinite(values)]
        if values.size:
            axes.hist(values, bins=min(40, max(5, int(math.sqrt(values.size)))))
        axes.set_title(title, fontsize=9)
        axes.set_ylabel("runs")
    return _save(figure, path)


def write_report(spec, rows, directory, total: int | None = None) -> list:
    """DIR/report.md and DIR/figures/*.png; returns the paths written."""
    directory = Path(directory)
    figures = directory / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    written = []
    lines = summary_lines(spec, rows, directory, total)
    if rows:
        for axis in spec.axes:
            if axis.kind == "seed":
                continue
            name = axis.column.replace(".", "_")
            written.append(success_figure(rows, axis.column, figures / f"success_vs_{name}.png",
                                          drawn=axis.distribution is not None))
        written.append(failure_map(rows, figures / "failure_map.png"))
        written.append(histograms(rows, figures / "histograms.png"))
        lines += ["## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in written] + [""]
    report = directory / "report.md"
    atomic_write_text(report, "\n".join(lines))
    return [report] + written
