"""Every figure of a run into one folder, in order (:func:`plot_run`)."""
from __future__ import annotations

from pathlib import Path

from mmgen.runtime.plots.canvas import FORMAT
from mmgen.runtime.plots.figures import plot_clearances, plot_lyapunov, plot_workspace
from mmgen.runtime.plots.overview import plot_overview
from mmgen.runtime.plots.robots import plot_robot
from mmgen.runtime.plots.timeline import check_run

FIGURE_GROUPS = ("workspace", "lyapunov", "clearances", "overview", "robots")


def plot_run(result, directory, fmt: str = FORMAT, dpi: float | None = None, progress=None) -> list[Path]:
    """Write every figure of a run into `directory` (created); return the paths in order.

    workspace (Fig. 2), lyapunov, clearances, overview, then per robot r = 1..N
    robot<r>_platform_velocities (Figs. 3, 5), robot<r>_link_velocities
    (Figs. 4, 6), robot<r>_orientations (Fig. 7), robot<r>_platform_controls
    (Fig. 8), robot<r>_link_controls (Fig. 9); each ``.<fmt>`` (png, pdf,
    svg, ...) at ``dpi``.  ``progress(group, paths)`` is called after each
    group of FIGURE_GROUPS is written.
    """
    check_run(result)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    writers = {"workspace": lambda: [plot_workspace(result, directory / f"workspace.{fmt}", dpi)],
               "lyapunov": lambda: [plot_lyapunov(result, directory / f"lyapunov.{fmt}", dpi)],
               "clearances": lambda: [plot_clearances(result, directory / f"clearances.{fmt}", dpi)],
               "overview": lambda: [plot_overview(result, directory / f"overview.{fmt}", dpi)],
               "robots": lambda: [path for i in range(result.scenario.shape.N)
                                  for path in plot_robot(result, i, directory, fmt, dpi)]}
    for group in FIGURE_GROUPS:
        written = writers[group]()
        paths.extend(written)
        if progress is not None:
            progress(group, written)
    return paths
