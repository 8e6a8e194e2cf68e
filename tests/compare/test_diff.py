"""The fuzzy image comparison and the heat-map picture (app.compare.diff), at their edges.

The rule: a pixel differs when any channel (alpha included) differs by more than max_diff; images match
when at most max_pixels pixels differ. The `diff` command around it: tests/cli/test_diff_command.py.
"""
from __future__ import annotations

import numpy as np
import pytest

from app.compare.diff import compare, diff_image, heat_colors


def base_image(h=24, w=32) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w]
    img = np.empty((h, w, 4), np.uint8)
    img[..., 0], img[..., 1], img[..., 2], img[..., 3] = x * 7, y * 9, 100, 255
    return img


def changed(changes) -> tuple:
    """(actual, expected): the base image, and a copy with ((y, x, channel), delta) changes."""
    exp = base_image()
    act = exp.copy()
    for (y, x, c), delta in changes:
        act[y, x, c] = int(act[y, x, c]) + delta
    return act, exp


def test_identical_images_match():
    r = compare(*changed([]))
    assert (r.max_difference, r.differing_pixels, r.matches()) == (0, 0, True)
    assert r.summary() == "max difference: 0, differing pixels: 0"


def test_one_lsb_fails_the_exact_default():
    r = compare(*changed([((3, 4, 2), 1)]))
    assert (r.max_difference, r.differing_pixels, r.matches()) == (1, 1, False)
    assert r.summary() == "max difference: 1, differing pixels: 1"


def test_max_diff_edge():
    """Off by exactly max_diff does not count; one more does, in any channel, alpha included."""
    assert compare(*changed([((5, 6, 1), 3)]), max_diff=3).differing_pixels == 0
    assert compare(*changed([((5, 6, 1), 4)]), max_diff=3).differing_pixels == 1
    r = compare(*changed([((0, 0, 3), -4)]), max_diff=3)
    assert (r.max_difference, r.differing_pixels) == (4, 1)


def test_max_pixels_edge():
    """Three pixels over the threshold: max_pixels 3 matches, 2 does not; pixels within it don't count."""
    r = compare(*changed([((1, 1, 0), 5), ((2, 2, 1), -6), ((3, 3, 2), 9), ((4, 4, 0), 2), ((5, 5, 1), 2)]),
                max_diff=2)
    assert (r.max_difference, r.differing_pixels) == (9, 3)
    assert r.matches(3) and not r.matches(2)


def test_two_channels_of_one_pixel_are_one_pixel():
    r = compare(*changed([((7, 7, 0), 1), ((7, 7, 2), 1)]))
    assert r.differing_pixels == 1 and r.matches(1)


def test_compare_counts_vectorised():
    """Per-pixel max over channels, threshold strict (> max_diff)."""
    exp = base_image()
    act = exp.copy()
    act[0, :5, 0] += np.arange(1, 6, dtype=np.uint8)    # differences 1..5 in one row
    r = compare(act, exp, max_diff=2)
    assert (r.max_difference, r.differing_pixels) == (5, 3)
    assert list(r.per_pixel[0, :6]) == [1, 2, 3, 4, 5, 0]


def test_bad_arguments():
    with pytest.raises(ValueError, match="sizes differ"):
        compare(base_image(), base_image()[:, :-1])
    with pytest.raises(ValueError, match="max_diff must be >= 0"):
        compare(base_image(), base_image(), max_diff=-1)


def test_diff_image_heat_colours_over_faded_grey():
    """The changed pixels in heat colours (1 LSB already pure red), unchanged ones faded grey."""
    act, exp = changed([((3, 4, 2), 1), ((10, 20, 0), -140)])
    d = diff_image(act, exp)
    assert d.shape == (24, 32, 4) and d.dtype == np.uint8
    assert tuple(d[3, 4]) == (255, 0, 0, 255)
    assert tuple(d[10, 20, :3]) == tuple(heat_colors(140))
    assert d[10, 20, 0] == d[10, 20, 1] == 255 and d[10, 20, 2] > 150   # 140: yellow-white
    grey = np.ones((24, 32), bool)
    grey[3, 4] = grey[10, 20] = False
    assert np.all(d[grey, 0] == d[grey, 1]) and np.all(d[grey, 1] == d[grey, 2])
    assert d[grey, 0].min() >= 40 and d[grey, 0].max() <= 116   # faded: never mistaken for a difference


def test_diff_image_grey_follows_expected():
    """The faded copy is of the expected image: brighter expected pixels give brighter grey."""
    exp = np.zeros((1, 2, 4), np.uint8)
    exp[0, 1] = 255
    d = diff_image(exp, exp)
    assert tuple(d[0, 0]) == (40, 40, 40, 255) and tuple(d[0, 1]) == (116, 116, 116, 255)


def test_heat_colours_run_red_yellow_white():
    assert heat_colors(np.array([1, 16, 255])).tolist() == [[255, 0, 0], [255, 255, 0], [255, 255, 255]]
