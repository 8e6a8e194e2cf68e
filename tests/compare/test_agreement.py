"""Issue 5's bar on every shipped scene (the hard cases of assets/scenes/hard/ included): GL and the NumPy reference agree on coverage (at most 0.01% of
pixels, and only on edges) and on colour (at least 99.9% of covered pixels within 1 LSB)."""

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
