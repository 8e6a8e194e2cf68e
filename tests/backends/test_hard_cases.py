"""The hard cases of assets/scenes/hard/ on every backend: no NaN or Inf anywhere, and D3D9's values.

The expected colours are worked out by hand in hard_cases.py from each scene's comment and the spec;
every vertex of every draw is compared (transform feedback for GL). Draws whose vertices share one
colour must paint exactly that colour inside. terrain_far, a precision case, must render like the
same terrain at the origin, and its vertex colours must match the independent reference.
"""
from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
import pytest

from app.resources import ROOT
from app.scene import Block, HeightField, block_draw, frame_draws, load_scene, parse_scene
from app.plan.options import DrawOptions
from hard_cases import HARD

HARD_DIR = ROOT / "assets" / "scenes" / "hard"
SCENES = sorted(HARD_DIR.glob("*.toml"))
IDS = [p.stem for p in SCENES]
PRECISION_CASES = {"terrain_far"}


@pytest.fixture(scope="module")
def loaded():
    return {p.stem: load_scene(p) for p in SCENES}


def test_every_hard_scene_has_its_expectations(loaded):
    assert set(IDS) == set(HARD) | PRECISION_CASES
    for name, hard in HARD.items():
        assert len(hard.draws) == len(frame_draws(loaded[name])), name


@pytest.mark.parametrize("path", SCENES, ids=IDS)
def test_scene_is_documented_and_small(path):
    text = path.read_text()
    assert text.startswith("#"), "each hard scene starts with a comment: what it stresses, what D3D9 does"
    assert "D3D9" in text.split("[target]")[0]
    s = load_scene(path)
    assert s.target.width * s.target.height <= 96 * 96


@pytest.mark.parametrize("name", sorted(HARD))
def test_vertex_colours(backend, loaded, name):
    scene, hard = loaded[name], HARD[name]
    for k, (draw, expected) in enumerate(zip(frame_draws(scene), hard.draws)):
        c0, c1 = backend.colors(scene, k)
        assert np.all(np.isfinite(c0)) and np.all(np.isfinite(c1)), f"{name} draw {k}: NaN/Inf"
        e0, e1 = expected(draw.vertices["position"].astype(np.float64))
        bad = (np.abs(c0 - e0).max(axis=1) > hard.atol) | (np.abs(c1[:, :3] - e1).max(axis=1) > hard.atol)
        if bad.any():
            i = int(np.argmax(bad))
            pytest.fail(f"{name} draw {k} vertex {i} at {draw.vertices['position'][i]}: colour0 {c0[i]} "
                        f"colour1 {c1[i]}, D3D9 {e0[i]} {e1[i]}", pytrace=False)


def inside_pixels(scene, draw, margin: float = 1.0):
    """(rows, cols) of pixels whose centres lie at least `margin` pixels inside some non-degenerate
    triangle of the draw (D3D9 pixel centres sit on integer window coordinates)."""
    p = np.c_[draw.vertices["position"].astype(np.float64), np.ones(draw.vertex_count)]
    clip = p @ draw.world @ scene.view @ scene.projection
    X = (clip[:, 0] / clip[:, 3] + 1.0) * scene.target.width / 2.0
    Y = (1.0 - clip[:, 1] / clip[:, 3]) * scene.target.height / 2.0
    yy, xx = np.mgrid[0:scene.target.height, 0:scene.target.width].astype(np.float64)
    mask = np.zeros(yy.shape, bool)
    for tri in draw.triangles():
        x, y = X[tri], Y[tri]
        area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
        if abs(area) < 1e-9:
            continue
        ok = np.ones(yy.shape, bool)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            ex, ey = x[b] - x[a], y[b] - y[a]
            ok &= ((xx - x[a]) * ey - (yy - y[a]) * ex) / math.hypot(ex, ey) * np.sign(area) <= -margin
        mask |= ok
    return np.nonzero(mask)


@pytest.mark.parametrize("name", sorted(n for n in HARD if HARD[n].uniform))
def test_uniform_draws_paint_their_colour(backend, loaded, name):
    """rgb = sat(colour0 + colour1 under SPECULARENABLE), alpha = colour0's, rounded to nearest."""
    scene, hard = loaded[name], HARD[name]
    img = backend.render(scene)
    draws = frame_draws(scene)
    for k in hard.uniform:
        e0, e1 = hard.draws[k](draws[k].vertices["position"][:1].astype(np.float64))
        rgb = np.clip(e0[0, :3] + (e1[0] if draws[k].render_state.specularenable else 0.0), 0.0, 1.0)
        want = np.floor(np.append(rgb, np.clip(e0[0, 3], 0, 1)) * 255.0 + 0.5).astype(int)
        rows, cols = inside_pixels(scene, draws[k])
        got = img[rows, cols].astype(int)
        assert len(got) > 4, f"{name} draw {k}: no pixel inside"
        worst = np.abs(got - want).max(axis=1)
        assert worst.max() <= 1, f"{name} draw {k}: expected {want}, got e.g. {got[np.argmax(worst)]}"


def test_degenerate_triangles_draw_nothing(backend, loaded):
    s = loaded["degenerate_triangles"]
    img = backend.render(s)
    W, H = s.target.width, s.target.height
    background = np.all(img == (0x20, 0x20, 0x20, 0xFF), axis=2)       # the clear colour 0xFF202020
    # The degenerate triangles lie in y in [-6, -2] (the first draw) and x in [-3, 3] between the strips.
    assert background[int((1 + 2.2 / 10) * H / 2):int((1 + 4.8 / 10) * H / 2)].all()     # y from -2.2 to -4.8
    assert background[int((1 + 5.2 / 10) * H / 2):int((1 + 8.8 / 10) * H / 2),
                      int((1 - 2.8 / 10) * W / 2):int((1 + 2.8 / 10) * W / 2)].all()
    # and the real quads are there
    assert not background[int(0.25 * H), W // 2]
    assert not background[int(0.85 * H), int(0.3 * W)] and not background[int(0.85 * H), int(0.7 * W)]


# --- terrain far from the origin ---------------------------------------------------------------------

@pytest.mark.parametrize("uber", [False, True], ids=["gl", "gl-uber"])
def test_terrain_far_vertex_colours_match_the_reference(renderer, loaded, uber):
    from app.reference import vertex_colors
    s = loaded["terrain_far"]
    for draw in frame_draws(s):
        c0, c1 = renderer.vertex_colors(s, draw, DrawOptions(uber=uber))
        r0, r1 = vertex_colors(s, draw)
        assert np.all(np.isfinite(c0)) and np.all(np.isfinite(c1))
        np.testing.assert_allclose(c0, r0, atol=5e-5)
        np.testing.assert_allclose(c1[:, :3], r1[:, :3], atol=5e-5)
        assert np.ptp(r0[:, :3]) > 0.1 and r1[:, :3].max() > 0.05      # lit and with a highlight


def _shifted(offset: float) -> dict:
    """terrain_far moved by `offset` along x and z: blocks, camera and lights."""
    data = copy.deepcopy(tomllib.loads((HARD_DIR / "terrain_far.toml").read_text()))
    for b in data["block"]:
        b["origin"] = [b["origin"][0] + offset, b["origin"][1], b["origin"][2] + offset]
    for k in ("eye", "at"):
        v = data["camera"][k]
        data["camera"][k] = [v[0] + offset, v[1], v[2] + offset]
    for lt in data["light"]:
        if "position" in lt:
            p = lt["position"]
            lt["position"] = [p[0] + offset, p[1], p[2] + offset]
    return data


def test_terrain_far_from_origin_keeps_float32_precision(renderer):
    """1e5 units out, the terrain renders like the same terrain at the origin; 1e7 out, its vertices
    still land where float64 puts them.

    The vertex data is relative to the block anchor and World·View is formed in float64, so the GPU never
    sees large coordinates. At 1e7 the View itself is a float32 (as D3D9 holds every matrix), which moves
    the camera by up to half a unit, so there the frames differ for D3D9 too; the vertex positions still
    must not: blocks stored in world coordinates (a float32 step of 1 at 1e7) are off by thousands of
    times more.
    """
    path = HARD_DIR / "terrain_far.toml"
    near = renderer.render(parse_scene(_shifted(-1e5), path))
    assert np.count_nonzero(np.any(near != near[0, 0], axis=2)) > near.shape[0] * near.shape[1] // 5
    scene = parse_scene(_shifted(0.0), path)
    diff = np.abs(renderer.render(scene).astype(int) - near.astype(int)).max(axis=2)
    # float64 rounding of World·View (and the float32 View) moves a few pixels by one step, never more
    assert diff.max() <= 1 and np.count_nonzero(diff) <= 0.005 * diff.size, (diff.max(), np.count_nonzero(diff))
    scene = parse_scene(_shifted(1e7 - 1e5), path)
    blocks = [it for it in scene.items if isinstance(it, Block)]
    field = HeightField(scene.heightfield)
    for draw, block in zip(frame_draws(scene), blocks, strict=True):
        world = draw.vertices["position"].astype(np.float64) + draw.world[3, :3]    # anchor + relative
        exact = np.c_[world, np.ones(len(world))] @ block.world @ scene.view @ scene.projection
        ndc = lambda clip: clip[:, :2] / clip[:, 3:]
        err = [np.abs(ndc(renderer.process_vertices(scene, d)[0]) - ndc(exact)).max()
               for d in (draw, block_draw(block, field, (0.0, 0.0, 0.0)))]
        assert err[0] < 1e-5 < 1e-4 < err[1], err     # measured: 1e-7 anchored, 7e-4 in world coordinates


def test_terrain_far_vertex_data_is_small(loaded):
    s = loaded["terrain_far"]
    assert s.camera.far / s.camera.near == pytest.approx(1e6)
    for d in frame_draws(s):
        assert np.abs(d.vertices["position"]).max() < 1000.0       # relative to the anchor, not 1e5
        wv = (d.world @ s.view).astype(np.float32)
        assert np.abs(wv[3, :3]).max() < 2000.0                     # camera-relative translation
