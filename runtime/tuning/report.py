"""The tuning report: trials.csv, objective.png and report.md in the report folder.

Every number comes from the journal's trials (the costs the search saw) or
from the final run of the tuned scenario, simulated again after the search.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from mmgen.fileio import atomic_path, atomic_write_text

from mmgen.runtime.tuning.space import MEANING

OBJECTIVE_DPI = 110
TIER_WORDS = {0: "arrived", 1: "arrived, closer than the reference (or above --accel-limit)", 2: "did not arrive"}


def rounds(trials) -> list[dict]:
    """Per generation: its trials, its best cost, the best so far and that trial."""
    out, best = [], None
    by_generation: dict = {}
    for trial in sorted(trials, key=lambda t: t.number):
        by_generation.setdefault(trial.generation, []).append(trial)
    for generation in sorted(by_generation):
        group = by_generation[generation]
        here = min(group, key=lambda t: (t.cost, t.number))
        if best is None or (here.cost, here.number) < (best.cost, best.number):
            best = here
        out.append({"generation": generation, "restart": group[0].restart, "trials": len(group),
                    "first": group[0].number, "best_cost": here.cost, "best_so_far": best.cost,
                    "best_trial": best.number, "best_record": best.record})
    return out


def _csv_text(trials, names) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    extra = ["status", "arrival", "arrived", "runs"]
    # given: the trial ran the layouts' own values (its family columns are empty: nothing was set)
    writer.writerow(["number", "generation", "restart", "given", "cost", "tier"] + names + extra)
    for t in sorted(trials, key=lambda t: t.number):
        settings = t.record.get("settings", {})
        writer.writerow([t.number, t.generation, t.restart, int(t.given), repr(t.cost), t.record.get("tier", "")]
                        + [repr(float(settings[n])) if n in settings else "" for n in names]
                        + [t.record.get(k, "") if t.record.get(k) is not None else "" for k in extra])
    return buffer.getvalue()


def objective_figure(trials, title: str):
    """Cost of every trial (one scatter per tier) and the best so far (a step line), over the budget."""
    from matplotlib.figure import Figure

    trials = sorted(trials, key=lambda t: t.number)
    number = np.array([t.number for t in trials])
    cost = np.array([t.cost for t in trials])
    best = np.minimum.accumulate(cost) if len(cost) else cost
    fig = Figure(figsize=(7.5, 4.2), layout="constrained")
    ax = fig.add_subplot()
    tiers = np.array([int(t.record.get("tier", 2)) for t in trials])
    for tier, colour in ((0, "tab:green"), (1, "tab:orange"), (2, "tab:red")):
        mask = tiers == tier
        if mask.any():
            ax.scatter(number[mask], cost[mask], s=12, color=colour, alpha=0.7, label=TIER_WORDS[tier])
    ax.step(number, best, where="post", color="black", lw=1.5, label="best so far")
    for level in (1.0, 2.0):
        ax.axhline(level, color="0.8", lw=0.8, zorder=0)
    ax.set_xlabel("trial (evaluation order)")
    ax.set_ylabel("cost (lower is better; tiers 0-1, 1-2, 2-3)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    return fig


def plot_objective(trials, path: Path, title: str) -> Path:
    """:func:`objective_figure` saved as a PNG, atomically."""
    fig = objective_figure(trials, title)
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=OBJECTIVE_DPI)
    return path


def _fmt(value, digits=4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}g}" if isinstance(value, float) else str(value)


def write_report(directory, *, title: str, run, space, command: str, tuned_settings: dict,
                 baseline: list[str], final: list[str], figure_title: str) -> list[Path]:
    """trials.csv, objective.png, report.md in ``directory``; returns their paths.

    ``baseline``/``final``: markdown lines describing the given weights' run(s) and the tuned one(s).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    names = [d.name for d in space.dimensions]
    trials_csv = directory / "trials.csv"
    atomic_write_text(trials_csv, _csv_text(run.trials, names))
    figure = plot_objective(run.trials, directory / "objective.png", figure_title)
    best = run.best
    lines = [f"# {title}", "", f"Reproduce: `{command}`", "",
             f"Search: CMA-ES (cma) over {len(space)} families in log space, seed {run.settings.seed}, "
             f"population {run.settings.population(0)}, budget {run.budget} candidates; "
             f"{len(run.trials)} evaluated" + (" (interrupted: the best so far is kept)" if run.interrupted else "")
             + ".", "", "Search space:", ""]
    lines += [f"- {line}" for line in space.describe()]
    lines += ["", "## Given weights", ""] + baseline
    lines += ["", "## Tuned setting", "", "| family | meaning | factor on the given values (limit_floor: value) |",
              "|---|---|---|"]
    lines += [f"| {name} | {MEANING[name]} | {_fmt(float(value), 6)} |" for name, value in tuned_settings.items()]
    warnings = space.at_bounds(best.point) if best is not None else []
    if warnings:
        lines += ["", "**At the edge of the search box:**", ""] + [f"- {line}" for line in warnings]
    if best is not None:
        lines += ["", f"Best trial {best.number} (generation {best.generation}), cost {best.cost:.6g} "
                  f"({TIER_WORDS.get(best.record.get('tier'), '?')})"
                  + (": the given setting itself (candidate 0); no candidate did better, so the searched "
                     "families keep their own values." if best.given else ".")]
    lines += ["", "## Tuned run", ""] + final
    lines += ["", "## Best per round", "", "| round | restart | trials | best of round | best so far | "
              "best trial |", "|---|---|---|---|---|---|"]
    for r in rounds(run.trials):
        lines.append(f"| {r['generation']} | {r['restart']} | {r['trials']} | {r['best_cost']:.5g} | "
                     f"{r['best_so_far']:.5g} | {r['best_trial']} |")
    lines += ["", "## Objective over the budget", "", "![objective](objective.png)", "",
              "Every trial is in `trials.csv` (pandas.read_csv) and `journal.jsonl` (pandas.read_json(lines=True)).",
              ""]
    report = directory / "report.md"
    atomic_write_text(report, "\n".join(lines))
    return [report, figure, trials_csv]
