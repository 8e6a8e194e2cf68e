"""The lighting and rasterization tables on every backend: GL specialised, GL uber, NumPy reference.

Each case (lighting_cases.py, raster_cases.py) carries what D3D9 makes of its scene, worked out by hand;
all three implementations must produce it. Vertex colours come back through transform feedback (GL,
float32) or the reference's vertex pipeline (float64); pixels from tiny render targets.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import lighting_cases
import raster_cases
from cases import unit
from lighting_cases import SPEC_L, SPEC_POSITIONS, halfway_factor, phong_scene, reflect_factor

CASES = lighting_cases.CASES + raster_cases.CASES


def test_case_names_are_unique():
    names = [c.name for c in CASES]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)


def check_vertices(backend, case):
    for v in case.vertices:
        c0, c1 = backend.colors(case.scene, v.item)
        assert np.all(np.isfinite(c0)) and np.all(np.isfinite(c1)), f"draw {v.item}: NaN/Inf in the colours"
        rows = list(v.rows) if v.rows is not None else slice(None)
        if v.colour0 is not None:
            np.testing.assert_allclose(c0[rows], v.colour0, atol=case.atol, err_msg=f"draw {v.item} colour0")
        if v.colour1 is not None:
            k = v.colour1.shape[1]
            np.testing.assert_allclose(c1[rows, :k], v.colour1, atol=case.atol, err_msg=f"draw {v.item} colour1")


def check_pixels(img, want, mask=None, tol=0, channels=(0, 1, 2, 3)):
    want = np.broadcast_to(np.asarray(want, dtype=int), img.shape)
    diff = np.abs(img.astype(int) - want)[..., list(channels)]
    if mask is not None:
        diff = diff[mask]
    worst = np.unravel_index(np.argmax(diff), diff.shape) if diff.size else ()
    assert diff.size and diff.max() <= tol, (f"pixels off by up to {diff.max()} (tolerance {tol}) at {worst}:\n"
                                             f"got\n{img[..., list(channels)].transpose(2, 0, 1)}\n"
                                             f"want\n{want[..., list(channels)].transpose(2, 0, 1)}")


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case(backend, case):
    check_vertices(backend, case)
    if case.pixels is not None:
        img = backend.render(case.scene)
        assert img.shape == (case.scene.target.height, case.scene.target.width, 4) and img.dtype == np.uint8
        check_pixels(img, case.pixels, case.mask, case.pixel_tol, case.channels)


def test_phong_renders_exactly_like_gouraud(backend):
    """D3DSHADE_PHONG is GOURAUD in D3D9 itself: the same frame, bit for bit."""
    gouraud = backend.render(phong_scene("gouraud"))
    assert np.array_equal(gouraud, backend.render(phong_scene("phong")))
    assert len({tuple(p) for p in gouraud.reshape(-1, 4)}) > 20   # a real gradient, not a flat colour


def test_specular_positions_tell_the_models_apart():
    """The specular-model cases can tell the halfway and reflection forms, local and not, apart."""
    f = {(m, lv): np.array([fn([0, 0, -1.0], SPEC_L, P, 3, lv) for P in SPEC_POSITIONS])
         for m, fn in (("halfway", halfway_factor), ("reflect", reflect_factor)) for lv in (True, False)}
    keys = list(f)
    for i, a in enumerate(keys):
        for b in keys[i + 1:]:
            assert np.abs(f[a] - f[b]).max() > 0.1, (a, b)


def test_a_cone_of_zero_width_lights_nothing_on_its_axis(backend):
    """Theta = Phi = 0 and a vertex on the spot's axis: rho = 1 = cos(Phi/2) exactly, in float32 as in
    float64 (L = (0, 0, -1) exactly), so D3D9's Spot is 0 there (rho <= cos(Phi/2)): black, never the 0/0 of
    the falloff formula. Since inputs are float32, this is the one edge a test can hit exactly (the case
    below no longer is: float32(Phi) moves cos(Phi/2) off 4/5). Catches rho == cos(Phi/2) taking the
    falloff branch."""
    light = {"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.25, 0.25, 0.25, 1.0],
             "position": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0], "range": 100.0, "attenuation0": 1.0,
             "theta": 0.0, "phi": 0.0, "falloff": 1.0}
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]}
    sc = lighting_cases.scene(lighting_cases.points([[0.0, 0.0, 4.0]], [[0.0, 0.0, -1.0]]), [light], mat)
    c0, _ = backend.colors(sc)
    assert np.all(np.isfinite(c0))
    np.testing.assert_allclose(c0[:1], [[0, 0, 0, 1]], atol=2e-6)


def test_spot_theta_equal_phi_exactly_on_the_edge(backend):
    """Theta = Phi and a vertex exactly on the cone (rho = 4/5 = cos(Phi/2), exact in float32 and
    float64): D3D9's Spot is 0 there (rho <= cos(Phi/2)), never the 0/0 of the falloff formula."""
    phi = 2 * math.acos(0.8)                        # cos(phi/2) == 0.8 exactly
    light = {"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.25, 0.25, 0.25, 1.0],
             "position": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0], "range": 100.0, "attenuation0": 1.0,
             "theta": phi, "phi": phi, "falloff": 1.0}
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]}
    # on the edge (3, 0, 4); just inside (2.9, 0, 4), lit fully: La + Ld·N·L with N·L = 1
    sc = lighting_cases.scene(lighting_cases.points([[3.0, 0.0, 4.0], [2.9, 0.0, 4.0]],
                                                    [[-0.6, 0.0, -0.8], unit([-2.9, 0.0, -4.0])]), [light], mat)
    c0, _ = backend.colors(sc)
    assert np.all(np.isfinite(c0))
    np.testing.assert_allclose(c0[:2], [[0, 0, 0, 1], [1.0, 1.0, 1.0, 1]], atol=2e-6)
