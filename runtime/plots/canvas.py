"""Figures on an Agg canvas: their sizes, labels, and how they are written (atomically, without metadata).

matplotlib is used without pyplot: every figure is a ``Figure`` on an Agg
canvas, so nothing here needs a display or changes the caller's backend.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mmgen.fileio import atomic_path

from mmgen.runtime.base.names import AVOIDANCE_UNITS

# Figure sizes in inches and the resolution: a PNG of kind k is
# FIGURE_SIZE[k] * DPI pixels (no tight bounding box, so sizes are fixed).
DPI = 110
FORMAT = "png"
FIGURE_SIZE = {
    "workspace": (8.0, 8.0),
    "series": (7.0, 6.0),
    "clearances": (11.0, 6.5),
    "lyapunov": (7.0, 4.2),
}
OVERVIEW_COLUMNS = 4
OVERVIEW_TILE = (3.4, 3.6)   # inches per robot: controls above, clearances below
ANIMATION_SIZE = (6.0, 6.0)
ANIMATION_DPI = 80
# A GIF stores each frame's delay in hundredths of a second, so 15 frames/s (66.7 ms) cannot be
# written (it was rounded to 60 ms, 16.7 frames/s): 70 ms a frame, 14.3 frames/s, is what plays.
ANIMATION_FRAME_MS = 70
ANIMATION_FPS = 1000.0 / ANIMATION_FRAME_MS
MAX_FRAMES = 150
SNAPSHOTS = 5            # robots drawn at this many evenly spaced times in the workspace figure

# The paper gives no units: lengths are "units", times "time units".
TIME_LABEL = "t (time units)"
LENGTH_UNIT = "units"

FAMILY_TITLES = {
    "wall": "walls: min $W_{is}$",
    "ellipse": "ellipses: min $EO_{iml}$",
    "rod": "rods: min $RO_{imk}$",
    "robot_pair": "other robots: min $MO_{muij}$",
    "speed": "speed limits: min $U_{ir}$",
    "joint": "joint limits: min $S_{ip}$",
}
FAMILY_UNITS = {
    **{family: unit.replace("^2", "$^2$") for family, unit in AVOIDANCE_UNITS.items()},
    "speed": "(units or rad / time unit)$^2$",
    "joint": "rad or rad$^2$",
}


# Inches a workspace figure spends beside the scene: the y label and ticks at the side; the title,
# x label and (workspace.png) legend above and below.  SCENE_CHROME[kind] = (side, above + below).
SCENE_CHROME = {"workspace": (1.0, 2.2), "animation": (0.9, 1.0)}


def scene_size(base, eta, kind: str) -> tuple[float, float]:
    """(width, height) in inches of a figure that draws the eta1 x eta2 workspace to scale: ``base``'s
    width and the height the scene needs at that width, so a non-square workspace leaves no blank
    bands (a square canvas did).  Kept within 0.5 to 2 times the width for extreme workspaces."""
    side, chrome = SCENE_CHROME[kind]
    width = float(base[0])
    height = (width - side) * float(eta[1]) / float(eta[0]) + chrome
    # whole half inches: exact in binary, so height x DPI is a whole number of pixels at any DPI
    return width, round(2.0 * min(max(height, 0.5 * width), 2.0 * width)) / 2.0


def new_figure(size) -> Figure:
    figure = Figure(figsize=size, dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def save_figure(figure: Figure, path: Path, dpi: float | None = None) -> Path:
    """Writes the figure atomically in the format its suffix names (.png, .pdf, .svg, ...).

    Fixed size (no tight bbox) so the pixel size is FIGURE_SIZE * dpi; no
    software/version metadata, so the same run gives the same bytes.
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or FORMAT
    metadata = {"Software": None} if fmt == "png" else ({"Creator": None} if fmt in ("svg", "pdf") else None)
    if fmt == "pdf":
        metadata["CreationDate"] = None
    if fmt == "svg":
        metadata["Date"] = None
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=dpi or DPI, format=fmt, metadata=metadata)
    return path


def sample_indices(t: np.ndarray, count: int) -> np.ndarray:
    """Indices of the samples closest to `count` evenly spaced times over the run."""
    if t.size <= count:
        return np.arange(t.size)
    wanted = np.linspace(t[0], t[-1], count)
    idx = np.clip(np.searchsorted(t, wanted), 0, t.size - 1)
    previous = np.clip(idx - 1, 0, t.size - 1)
    closer = np.abs(t[previous] - wanted) < np.abs(t[idx] - wanted)
    return np.unique(np.where(closer, previous, idx))


def use_log_scale(ax, values) -> bool:
    """Log scale when every value is positive and they span more than a decade."""
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    if finite.size and finite.min() > 0 and finite.max() > 10 * finite.min():
        ax.set_yscale("log")
        return True
    return False


def subscript(robot: int, index: int) -> str:
    """The paper's double subscript (omega_10 = robot 1, body 0); a comma once robots reach 10."""
    return f"{robot}{index}" if robot < 10 else f"{robot},{index}"
