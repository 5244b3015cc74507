"""The tuning report's figure draws the trials it is given: costs by tier and the best so far."""
from __future__ import annotations

import numpy as np
from PIL import Image

from mmgen.runtime.tuning.report import OBJECTIVE_DPI, TIER_WORDS, objective_figure, plot_objective
from mmgen.runtime.tuning.study import Trial

# evaluation order deliberately not the list order; tiers of each kind; a later worse trial
COSTS = {0: 2.7, 3: 0.4, 1: 1.6, 2: 2.2, 5: 1.9, 4: 1.3, 6: 0.9}
TIERS = {0: 2, 1: 1, 2: 2, 3: 0, 4: 1, 5: 1, 6: 0}


def trials():
    return [Trial(number=k, generation=k // 3, restart=0, x=(0.5,), cost=c, record={"tier": TIERS[k]})
            for k, c in COSTS.items()]


def best_so_far():
    """Worked by hand from COSTS in evaluation order 0..6: 2.7, 1.6, 2.2, 0.4, 1.3, 1.9, 0.9."""
    return [2.7, 1.6, 1.6, 0.4, 0.4, 0.4, 0.4]


def test_the_best_so_far_line_is_the_running_minimum_in_evaluation_order():
    ax = objective_figure(trials(), "t").axes[0]
    (line,) = [l for l in ax.get_lines() if l.get_label() == "best so far"]
    np.testing.assert_array_equal(line.get_xdata(), np.arange(7))
    np.testing.assert_array_equal(line.get_ydata(), best_so_far())
    assert line.get_drawstyle() == "steps-post"      # the best holds until the next improvement


def test_each_tier_is_one_scatter_with_exactly_its_trials():
    ax = objective_figure(trials(), "t").axes[0]
    drawn = {c.get_label(): sorted(map(tuple, np.asarray(c.get_offsets()))) for c in ax.collections}
    expected = {TIER_WORDS[tier]: sorted((float(k), COSTS[k]) for k in COSTS if TIERS[k] == tier)
                for tier in (0, 1, 2)}
    assert drawn == expected


def test_the_png_is_the_figure_at_its_size(tmp_path):
    path = plot_objective(trials(), tmp_path / "objective.png", "t")
    width, height = objective_figure(trials(), "t").get_size_inches()
    with Image.open(path) as image:
        assert image.format == "PNG"
        assert image.size == (round(width * OBJECTIVE_DPI), round(height * OBJECTIVE_DPI))
        # not a blank canvas: the black best-so-far line is there
        pixels = np.asarray(image.convert("RGB")).reshape(-1, 3).astype(int)
    assert np.sum(np.all(pixels < 40, axis=1)) > 100
