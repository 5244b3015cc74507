"""The animation of a run: a GIF of the robots moving, the static scene rendered once."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from mmgen.fileio import atomic_path

from mmgen.runtime.plots.canvas import (ANIMATION_DPI, ANIMATION_FRAME_MS, ANIMATION_SIZE, MAX_FRAMES, sample_indices,
                                        scene_size)
from mmgen.runtime.plots.scene import RobotDrawing, Workspace, draw_environment, end_effector_path, robot_colour, robot_name
from mmgen.runtime.plots.timeline import check_run

class _AnimationFrames:
    """The animation's figure: static scene rendered once, moving artists blitted per frame.

    Redrawing the whole figure per frame (what matplotlib's PillowWriter does
    through savefig) costs ~0.2 s a frame with constrained layout; restoring
    the rendered background and drawing only the robots, paths and clock is
    ~100x cheaper, which keeps a 150-frame GIF of the paper's run in seconds.
    """

    def __init__(self, result, workspace: Workspace):
        self.workspace = workspace
        self.states = np.asarray(result.states)
        self.t = np.asarray(result.t)
        shape = workspace.shape
        self.figure = Figure(figsize=scene_size(ANIMATION_SIZE, workspace.eta, "animation"), dpi=ANIMATION_DPI,
                             layout="constrained")
        self.canvas = FigureCanvasAgg(self.figure)
        ax = self.figure.add_subplot()
        draw_environment(ax, workspace)
        self.name = result.scenario.name
        # the clock lives in the title, clear of the scene; laid out with the longest text
        self.clock = ax.set_title(self._clock_text(len(self.t) - 1), fontsize="medium")
        self.robots = [RobotDrawing(ax, workspace, i, self.states[0]) for i in range(shape.N)]
        self.paths = [ax.plot([], [], color=robot_colour(i, shape.N), linewidth=1.2)[0] for i in range(shape.N)]
        self.labels = [ax.text(0, 0, robot_name(i), fontsize=10, fontweight="bold", ha="center",
                               va="bottom", color=robot_colour(i, shape.N)) for i in range(shape.N)]
        # drawing order of the moving parts (draw_artist ignores zorder)
        self.moving = (self.paths + [c for r in self.robots for c in r.circles]
                       + [r.platform for r in self.robots] + [r.links for r in self.robots]
                       + self.labels + [self.clock])
        for artist in self.moving:
            artist.set_animated(True)
        self.ax = ax
        self.canvas.draw()
        # freeze the layout found for the static scene: blitted frames must not move the axes
        self.figure.set_layout_engine("none")
        self.background = self.canvas.copy_from_bbox(self.figure.bbox)

    def _clock_text(self, k: int) -> str:
        return f"{self.name}:  t = {self.t[k]:.2f}" if self.t.size else self.name

    def render(self, k: int):
        """The RGB image of sample k."""
        self.canvas.restore_region(self.background)
        for i, drawing in enumerate(self.robots):
            pose = drawing.move(self.states[k])
            self.paths[i].set_data(*end_effector_path(self.workspace.shape, self.states[:k + 1], i))
            # the name floats above the platform's protective circle
            self.labels[i].set_position(pose.centres[0] + [0.0, 1.1 * self.workspace.radii[i][0]])
        self.clock.set_text(self._clock_text(k))
        for artist in self.moving:
            self.ax.draw_artist(artist)
        rgba = np.asarray(self.canvas.buffer_rgba())
        return Image.fromarray(rgba[..., :3].copy(), mode="RGB")


def animate_run(result, path, max_frames: int = MAX_FRAMES) -> Path:
    """A GIF of the run: at most `max_frames` frames evenly spaced in time, ANIMATION_FRAME_MS apart.

    Frames share one palette (taken from the first, middle and last frame), so
    static parts do not flicker; the last frame is held for a moment.
    """
    check_run(result)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    scene = _AnimationFrames(result, Workspace.from_scenario(result.scenario))
    frames = sample_indices(scene.t, max(1, max_frames))
    keys = [scene.render(k) for k in (frames[0], frames[len(frames) // 2], frames[-1])]
    montage = Image.new("RGB", (keys[0].width, keys[0].height * len(keys)))
    for row, image in enumerate(keys):
        montage.paste(image, (0, row * image.height))
    palette = montage.quantize(colors=128, method=Image.Quantize.FASTOCTREE)
    images = [scene.render(k).quantize(palette=palette, dither=Image.Dither.NONE) for k in frames]
    durations = [ANIMATION_FRAME_MS] * len(images)
    durations[-1] = 1500
    with atomic_path(path) as temporary:
        images[0].save(temporary, format="GIF", save_all=True, append_images=images[1:], duration=durations,
                       loop=0)
    return path
