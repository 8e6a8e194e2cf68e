"""`python -m app diff`: exit codes, the fuzzy rule at its edges, the printed line and the diff image.

Run as a real subprocess, so what CI scripts see (exit status, stdout, one stderr line, no traceback) is
what is tested.
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from app.compare.diff import compare, diff_image, heat_colors
from app.files import read_png, write_png

from app.resources import ROOT
CLI = [sys.executable, "-m", "app", "diff"]


def diff_cli(*args, cwd=None):
    p = subprocess.run([*CLI, *map(str, args)], cwd=cwd or ROOT, capture_output=True, text=True, timeout=60)
    return p.returncode, p.stdout, p.stderr


def base_image(h=24, w=32) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w]
    img = np.empty((h, w, 4), np.uint8)
    img[..., 0], img[..., 1], img[..., 2], img[..., 3] = x * 7, y * 9, 100, 255
    return img


@pytest.fixture
def pair(tmp_path):
    """Write expected + an actual with chosen pixels changed; returns a function giving both paths."""
    def make(changes=(), name="a"):
        exp = base_image()
        act = exp.copy()
        for (y, x, c), delta in changes:
            act[y, x, c] = int(act[y, x, c]) + delta
        a, b = tmp_path / f"{name}-actual.png", tmp_path / f"{name}-expected.png"
        write_png(a, act)
        write_png(b, exp)
        return a, b
    return make


def test_identical_images_exit_0(pair):
    a, b = pair()
    assert diff_cli(a, b) == (0, "max difference: 0, differing pixels: 0\n", "")


def test_one_pixel_off_by_one_fails_by_default(pair):
    a, b = pair([((3, 4, 2), 1)])
    rc, out, err = diff_cli(a, b)
    assert (rc, out, err) == (1, "max difference: 1, differing pixels: 1\n", "")


def test_max_diff_edge(pair):
    """Off by exactly --max-diff passes; off by one more fails (any channel, alpha included)."""
    a, b = pair([((5, 6, 1), 3)], name="g")
    assert diff_cli(a, b, "--max-diff", 3) == (0, "max difference: 3, differing pixels: 0\n", "")
    a, b = pair([((5, 6, 1), 4)], name="g4")
    assert diff_cli(a, b, "--max-diff", 3) == (1, "max difference: 4, differing pixels: 1\n", "")
    a, b = pair([((0, 0, 3), -4)], name="alpha")
    assert diff_cli(a, b, "--max-diff", 3)[0] == 1


def test_max_pixels(pair):
    """Three pixels over the threshold: --max-pixels 3 matches, 2 does not; pixels within N don't count."""
    changes = [((1, 1, 0), 5), ((2, 2, 1), -6), ((3, 3, 2), 9), ((4, 4, 0), 2), ((5, 5, 1), 2)]
    a, b = pair(changes)
    assert diff_cli(a, b, "--max-diff", 2, "--max-pixels", 3) == (0, "max difference: 9, differing pixels: 3\n", "")
    assert diff_cli(a, b, "--max-diff", 2, "--max-pixels", 2) == (1, "max difference: 9, differing pixels: 3\n", "")
    # Two channels of one pixel off count as one pixel.
    a, b = pair([((7, 7, 0), 1), ((7, 7, 2), 1)], name="one")
    assert diff_cli(a, b, "--max-pixels", 1) == (0, "max difference: 1, differing pixels: 1\n", "")


def test_diff_image_written(pair, tmp_path):
    """-o writes a heat map: the changed pixel in colour, unchanged pixels grey (R == G == B)."""
    a, b = pair([((3, 4, 2), 1), ((10, 20, 0), -140)])
    out = tmp_path / "d.png"
    rc, _, _ = diff_cli(a, b, "-o", out)
    assert rc == 1
    d = read_png(out)
    assert d.shape == (24, 32, 4)
    assert tuple(d[3, 4]) == (255, 0, 0, 255)            # 1 LSB: pure red, clearly visible
    assert tuple(d[10, 20, :3]) == tuple(heat_colors(140))
    assert d[10, 20, 0] == d[10, 20, 1] == 255 and d[10, 20, 2] > 150   # 140: yellow-white
    grey = np.ones((24, 32), bool)
    grey[3, 4] = grey[10, 20] = False
    assert np.all(d[grey, 0] == d[grey, 1]) and np.all(d[grey, 1] == d[grey, 2])
    assert d[grey, 0].min() >= 40 and d[grey, 0].max() <= 116   # faded: never mistaken for a difference
    assert not list(tmp_path.glob(".d.png.*"))                   # written atomically, no temp left


def test_diff_image_also_written_on_match(pair, tmp_path):
    a, b = pair()
    out = tmp_path / "same.png"
    assert diff_cli(a, b, "-o", out)[0] == 0
    d = read_png(out)
    assert np.all(d[..., 0] == d[..., 1])


def test_different_sizes_exit_2(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    write_png(a, base_image(24, 32))
    write_png(b, base_image(24, 31))
    rc, out, err = diff_cli(a, b)
    assert (rc, out) == (2, "")
    assert err == f"error: {a} is 32x24 but {b} is 31x24: sizes differ\n"


def test_missing_file_exit_2(pair, tmp_path):
    a, _ = pair()
    missing = tmp_path / "nope.png"
    rc, out, err = diff_cli(a, missing)
    assert (rc, out, err) == (2, "", f"error: {missing}: no such file\n")


def test_unreadable_file_exit_2(pair, tmp_path):
    """Not a PNG, and a truncated PNG: one 'error:' line naming the file, no traceback."""
    a, _ = pair()
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"this is not an image\n")
    rc, out, err = diff_cli(junk, a)
    assert (rc, out) == (2, "")
    assert err.startswith(f"error: {junk}: cannot read image") and err.count("\n") == 1
    truncated = tmp_path / "truncated.png"
    truncated.write_bytes(a.read_bytes()[:60])
    rc, out, err = diff_cli(a, truncated)
    assert (rc, out) == (2, "")
    assert err.startswith(f"error: {truncated}: cannot read image") and err.count("\n") == 1
    assert "Traceback" not in err


def test_bad_option_value_exit_2(pair):
    a, b = pair()
    rc, _, err = diff_cli(a, b, "--max-diff", "-1")
    assert rc == 2 and "--max-diff" in err and "Traceback" not in err


def test_compare_counts_vectorised():
    """The library call: per-pixel max over channels, threshold is strict (> max_diff)."""
    exp = base_image()
    act = exp.copy()
    act[0, :5, 0] += np.arange(1, 6, dtype=np.uint8)    # differences 1..5 in one row
    r = compare(act, exp, max_diff=2)
    assert (r.max_difference, r.differing_pixels) == (5, 3)
    assert list(r.per_pixel[0, :6]) == [1, 2, 3, 4, 5, 0]
    assert r.matches(3) and not r.matches(2)
    with pytest.raises(ValueError, match="sizes differ"):
        compare(act, exp[:, :-1])


def test_diff_image_grey_follows_expected():
    """The faded copy is of the expected image: brighter expected pixels give brighter grey."""
    exp = np.zeros((1, 2, 4), np.uint8)
    exp[0, 1] = 255
    d = diff_image(exp, exp)
    assert tuple(d[0, 0]) == (40, 40, 40, 255) and tuple(d[0, 1]) == (116, 116, 116, 255)


def test_unwritable_diff_output_exit_2(pair, tmp_path):
    a, b = pair()
    out = tmp_path / "no-such-folder" / "d.png"
    rc, stdout, err = diff_cli(a, b, "-o", out)
    assert (rc, stdout) == (2, "")
    assert err == f"error: {out}: cannot write diff image (No such file or directory)\n"
