"""Issue 5's bar on every shipped scene (the hard cases of assets/scenes/hard/ included): GL and the
NumPy reference agree on coverage (at most 0.01% of pixels, and only on edges) and on colour (at least
99.9% of covered pixels within 1 LSB); and that tolerance at its edges."""

import numpy as np
import pytest

from app.compare.agreement import agreement
from app.resources import shipped_scenes
from app.reference import render as reference_render
from app.scene import load_scene

SCENES = shipped_scenes()


def test_every_kind_of_scene_is_shipped():
    names = {p.parent.name for p in SCENES}
    assert {"lab", "lights", "states", "hard"} <= names


def near_an_edge(mask: np.ndarray, coverage: np.ndarray) -> bool:
    """Every True pixel of `mask` has a pixel of the other coverage state within one pixel."""
    pad = np.pad(coverage, 1, mode="edge")
    h, w = coverage.shape
    neighbours = [pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    boundary = np.any([n != coverage for n in neighbours], axis=0)
    return bool(np.all(boundary[mask]))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_gl_agrees_with_the_reference(renderer, path):
    scene = load_scene(path)
    gl, gl_cov, _ = renderer.render_with_coverage(scene)
    with np.errstate(invalid="raise"):          # the reference must not make a NaN silently either
        ref, ref_cov = reference_render(scene)
    result = agreement(gl, gl_cov, ref, ref_cov)
    assert result["ok"], result
    assert result["coverage_mismatch"] <= 1e-4 * gl_cov.size
    assert result["over_1lsb"] <= 1e-3 * result["pixels"]
    mismatch = gl_cov != ref_cov
    assert near_an_edge(mismatch, ref_cov), np.argwhere(mismatch)[:10]


# --- the tolerance ------------------------------------------------------------------------------------

def frames(h=100, w=100):
    img = np.full((h, w, 4), 100, np.uint8)
    cov = np.ones((h, w), bool)
    return img, cov, img.copy(), cov.copy()


def test_agreement_limits():
    gl, gcov, ref, rcov = frames()            # 10000 pixels: coverage limit 1, LSB limit 10
    assert agreement(gl, gcov, ref, rcov)["ok"]
    ref[0, :20, 0] += 1                         # 1 LSB is always fine
    r = agreement(gl, gcov, ref, rcov)
    assert r["ok"] and r["max_diff"] == 1 and r["over_1lsb"] == 0
    ref[1, :10, 2] += 2                         # 10 pixels over 1 LSB: at the limit
    r = agreement(gl, gcov, ref, rcov)
    assert r["ok"] and r["over_1lsb"] == 10 and r["max_diff"] == 2
    ref[2, 0, 1] = 0                            # the 11th
    r = agreement(gl, gcov, ref, rcov)
    assert not r["ok"] and r["over_1lsb"] == 11 and r["max_diff"] == 100


def test_coverage_limit():
    gl, gcov, ref, rcov = frames()
    rcov[5, 5] = False
    r = agreement(gl, gcov, ref, rcov)
    assert r["ok"] and r["coverage_mismatch"] == 1 and r["pixels"] == 9999
    gcov[6, 6] = False
    r = agreement(gl, gcov, ref, rcov)
    assert not r["ok"] and r["coverage_mismatch"] == 2
