"""`diff A.png B.png`: exit codes, the printed line, the options reaching the rule, the -o picture, and
one 'error:' line for every input it cannot use. The rule itself: tests/compare/test_diff.py."""
from __future__ import annotations

import numpy as np
import pytest

from app.files import read_png, write_png


def base_image(h=24, w=32) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w]
    img = np.empty((h, w, 4), np.uint8)
    img[..., 0], img[..., 1], img[..., 2], img[..., 3] = x * 7, y * 9, 100, 255
    return img


@pytest.fixture
def pair(tmp_path):
    """pair(changes) -> (actual, expected) PNG paths; changes are ((y, x, channel), delta)."""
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


def test_match_exits_0_mismatch_1(cli, pair):
    assert cli("diff", *pair()) == (0, "max difference: 0, differing pixels: 0\n", "")
    assert cli("diff", *pair([((3, 4, 2), 1)], "b")) == (1, "max difference: 1, differing pixels: 1\n", "")


def test_options_reach_the_rule(cli, pair):
    a, b = pair([((1, 1, 0), 5), ((2, 2, 1), -6), ((3, 3, 2), 9), ((4, 4, 0), 2)])
    assert cli("diff", a, b, "--max-diff", 2, "--max-pixels", 3) == (0, "max difference: 9, differing pixels: 3\n", "")
    assert cli("diff", a, b, "--max-diff", 2, "--max-pixels", 2)[0] == 1
    assert cli("diff", a, b, "--max-diff", 9, "--max-pixels", 0)[0] == 0


def test_diff_image_written_atomically_on_mismatch_and_match(cli, pair, tmp_path):
    a, b = pair([((3, 4, 2), 1)])
    out = tmp_path / "d.png"
    assert cli("diff", a, b, "-o", out)[0] == 1
    d = read_png(out)
    assert d.shape == (24, 32, 4) and tuple(d[3, 4]) == (255, 0, 0, 255)
    assert not list(tmp_path.glob(".d.png.*"))                   # no temporary file left
    out.unlink()
    assert cli("diff", *pair(name="same"), "-o", out)[0] == 0
    d = read_png(out)
    assert np.all(d[..., 0] == d[..., 1])


def test_different_sizes_exit_2(cli, tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    write_png(a, base_image(24, 32))
    write_png(b, base_image(24, 31))
    assert cli("diff", a, b) == (2, "", f"error: {a} is 32x24 but {b} is 31x24: sizes differ\n")


def test_missing_file_exit_2(cli, pair, tmp_path):
    a, _ = pair()
    missing = tmp_path / "nope.png"
    assert cli("diff", a, missing) == (2, "", f"error: {missing}: no such file\n")
    assert cli("diff", tmp_path, a) == (2, "", f"error: {tmp_path}: is a directory, not an image\n")


def test_unreadable_file_exit_2(cli, pair, tmp_path):
    """Not a PNG, and a truncated PNG: one 'error:' line naming the file."""
    a, _ = pair()
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"this is not an image\n")
    truncated = tmp_path / "truncated.png"
    truncated.write_bytes(a.read_bytes()[:60])
    for args, bad in (((junk, a), junk), ((a, truncated), truncated)):
        rc, out, err = cli("diff", *args)
        assert (rc, out) == (2, "")
        assert err.startswith(f"error: {bad}: cannot read image") and err.count("\n") == 1


def test_bad_option_value_exit_2(cli, pair):
    rc, _, err = cli("diff", *pair(), "--max-diff", "-1")
    assert rc == 2 and err.count("\n") == 1 and "argument --max-diff: must be >= 0" in err


def test_unwritable_diff_output_exit_2(cli, pair, tmp_path):
    """Refused before the comparison, naming the folder (bug: only after it, as 'No such file')."""
    out = tmp_path / "no-such-folder" / "d.png"
    assert cli("diff", *pair(), "-o", out) == (2, "", f"error: {out}: output folder {out.parent} does not exist\n")


def test_diff_says_where_it_wrote_the_heat_map(cli, pair, tmp_path):
    """Bug caught: -o wrote the picture without a word, so a wrong path went unnoticed."""
    out = tmp_path / "d.png"
    assert cli("diff", *pair(), "-o", out) == (0, f"max difference: 0, differing pixels: 0\nheat map -> {out} (32x24)\n",
                                               "")
