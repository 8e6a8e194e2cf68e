"""The legacy picture of docs/porting.md (app.bench.legacy_picture): three panels shown 1:1 and the numbers in
its title. NumPy and matplotlib only: the frames are made up here, so no GL is needed."""
from __future__ import annotations

import numpy as np
import pytest

from app.bench.legacy_picture import BOTTOM, GAP, MARGIN, TOP, difference, picture
from app.bench.report import figure_rgba
from app.compare.diff import diff_image

H, W = 30, 40


def frames():
    """A GLSL frame, and a legacy frame 50 levels redder on a 5x15 patch and 200 off in a column
    that no draw covered (the clear colour's pixels: they must not count)."""
    rng = np.random.default_rng(0)
    glsl = rng.integers(0, 101, (H, W, 4), dtype=np.uint8)
    glsl[..., 3] = 255
    legacy = glsl.copy()
    legacy[5:10, 5:20, 0] += 50
    legacy[:, 39, 1] += 150
    covered = np.ones((H, W), bool)
    covered[:, 39] = False
    return (glsl, covered), (legacy, covered)


def test_difference_counts_only_the_pixels_both_frames_drew():
    """Catches the mean taken over the whole frame, clear colour included (it dilutes the loss: the lab
    terrain's 1.82 read as 1.25), and the max taken over pixels no draw wrote."""
    glsl, legacy = frames()
    d = difference(legacy, glsl)
    drawn = H * (W - 1)
    assert d["max"] == 50
    assert d["mean"] == pytest.approx(5 * 15 * 50 / (3 * drawn))
    assert d["over_1lsb"] == pytest.approx(5 * 15 / drawn)


@pytest.mark.slow
def test_the_three_panels_are_the_frames_and_their_heat_map_one_to_one():
    """Catches a resampled or shifted panel (imshow scaled to a figure of another size), the panels in
    another order, and a heat map of other images."""
    glsl, legacy = frames()
    fig = picture(glsl, legacy, "test", "llvmpipe")
    img = figure_rgba(fig)
    assert img.shape[:2] == (TOP + H + BOTTOM, 2 * MARGIN + 3 * W + 2 * GAP)
    expected = (glsl[0], legacy[0], diff_image(legacy[0], glsl[0]))
    for i, ref in enumerate(expected):
        x0 = MARGIN + i * (W + GAP)
        np.testing.assert_array_equal(img[TOP:TOP + H, x0:x0 + W, :3], ref[..., :3], err_msg=f"panel {i}")
    titles = [ax.get_title() for ax in fig.axes if ax.get_gid().startswith("panel")]
    assert titles[0].startswith("D3D9-exact") and "legacy" in titles[1]
    assert titles[2] == "difference: max 50, mean 1.07, 6.4% over 1 LSB"
