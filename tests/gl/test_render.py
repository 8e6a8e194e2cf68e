"""Real frames through EGL and OSMesa, the coverage read-back, static buffers, and the lab's terrain
identity. The render and shots commands: tests/cli/test_render_command.py."""
import dataclasses

import numpy as np
import pytest

from app.gl.contexts import ContextError, create_context
from app.gl.renderer import Renderer
from app.scene import load_scene, parse_scene

from app.resources import ROOT
from app.plan.options import DrawOptions
TERRAIN = ROOT / "assets" / "scenes" / "lab" / "terrain_gouraud.toml"

# One lit triangle: directional light straight on, white material, light (1, 0.5, 0.25):
# D3D9 gives colour0 = Cd·Ld·(N·L) = (1, 0.5, 0.25) -> (255, 128, 64) after round-to-nearest.
TRIANGLE = {
    "target": {"width": 32, "height": 24, "clear": 0xFF202020},
    "material": {"diffuse": [1.0, 1.0, 1.0, 1.0]},
    "light": [{"type": "directional", "diffuse": [1.0, 0.5, 0.25, 1.0], "direction": [0.0, 0.0, 1.0]}],
    "draw": [{"fvf": "xyz|normal", "positions": [[-1.0, -1.0, 0.5], [-1.0, 1.0, 0.5], [1.0, -1.0, 0.5]],
              "normals": [[0.0, 0.0, -1.0]] * 3}],
}


def check_triangle(img):
    """The lower-left half is lit, the upper-right half is the clear colour, row 0 is the top."""
    assert img.shape == (24, 32, 4) and img.dtype == np.uint8
    assert tuple(img[20, 2]) == (255, 128, 64, 255)        # bottom-left: inside
    assert tuple(img[2, 29]) == (32, 32, 32, 255)          # top-right: clear colour
    lit = np.all(img == (255, 128, 64, 255), axis=2)
    # the hypotenuse runs from the top-left to the bottom-right corner: about half the pixels
    assert abs(lit.sum() - 32 * 24 / 2) < 32


@pytest.fixture(scope="module")
def egl():
    ctx = create_context("egl")
    yield ctx
    ctx.release()


def test_egl_renders_pixels(egl):
    check_triangle(Renderer(egl).render(parse_scene(TRIANGLE, "tri.toml")))


def test_egl_software_device_is_llvmpipe():
    ctx = create_context("egl", device="software")
    try:
        assert "llvmpipe" in ctx.info["GL_RENDERER"]
        check_triangle(Renderer(ctx).render(parse_scene(TRIANGLE, "tri.toml")))
    finally:
        ctx.release()


def test_osmesa_renders_pixels():
    import ctypes.util
    if ctypes.util.find_library("OSMesa") is None:
        print("libOSMesa is not installed (Debian: libosmesa6; Mesa >= 25.1 no longer ships it)")
        pytest.skip("libOSMesa absent: install libosmesa6")
    ctx = create_context("osmesa")
    try:
        check_triangle(Renderer(ctx).render(parse_scene(TRIANGLE, "tri.toml")))
    finally:
        ctx.release()


def test_unknown_backend_message():
    with pytest.raises(ContextError, match="--backend must be one of auto, egl, osmesa"):
        create_context("vulkan")


def test_bad_device_message():
    with pytest.raises(ContextError, match="--device must be auto, software or a device index"):
        create_context("egl", device="fastest")


def with_shade(scene, mode):
    return dataclasses.replace(scene, items=tuple(
        dataclasses.replace(it, render_state=it.render_state.updated(shademode=mode)) for it in scene.items))


@pytest.mark.parametrize("mode", ["flat", "gouraud", "perpixel"])
def test_2x2_terrain_equals_one_64_block(egl, mode):
    """The lab's claim: four 32x32 blocks over one height field are one continuous 64x64 terrain."""
    scene = with_shade(load_scene(TERRAIN).with_size(320, 240), mode)
    blocks = scene.items
    assert [b.cells for b in blocks] == [32] * 4
    big = dataclasses.replace(scene, items=(dataclasses.replace(blocks[0], cells=64),))
    r = Renderer(egl)
    a, b = r.render(scene), r.render(big)
    assert (a != b).any(axis=2).sum() == 0
    assert len(np.unique(a.reshape(-1, 4), axis=0)) > 100   # a real, shaded frame


def test_static_buffers_equal_per_draw_upload(egl):
    scene = load_scene(TERRAIN).with_size(320, 240)
    r = Renderer(egl)
    up = r.render(scene, DrawOptions(upload="up"))
    from app.scene import frame_draws
    draws = frame_draws(scene)
    static = r.render(scene, DrawOptions(upload="static"), draws=draws)
    assert np.array_equal(up, static)
    assert len(r._static) == 4                                # one cached buffer pair per block
    again = r.render(scene, DrawOptions(upload="static"), draws=draws)     # second frame reuses them
    assert np.array_equal(up, again) and len(r._static) == 4
    r.release_static()
    assert len(r._static) == 0


@pytest.mark.parametrize("make, error", [
    (lambda: DrawOptions(upload="dynamic"), "upload must be one of"),      # a typo'd path: no silent default
    (lambda: DrawOptions(uber=1), "uber must be True or False"),             # 1 is not a flag's value here
])
def test_draw_options_refuse_what_no_path_draws(make, error):
    with pytest.raises(ValueError, match=error):
        make()


def test_the_renderer_takes_one_options_value_not_the_old_flags(egl):
    """A caller of the old render(scene, "static") is told what to pass (bug: the string reached the plan
    and failed far from the call, or compared unequal to every cached plan and replanned every frame)."""
    scene = load_scene(TERRAIN).with_size(32, 24)
    r = Renderer(egl)
    with pytest.raises(TypeError, match="options must be a DrawOptions"):
        r.render(scene, "static")
    with pytest.raises(TypeError):
        r.render(scene, upload="static")                 # the keyword is gone, not ignored


def test_coverage_from_two_clears(egl):
    """render_with_coverage: the pixels a draw wrote are exactly the lit half; the rest is the clear."""
    img, cov, ms = Renderer(egl).render_with_coverage(parse_scene(TRIANGLE, "tri.toml"))
    check_triangle(img)
    assert ms > 0 and np.array_equal(cov, np.all(img == (255, 128, 64, 255), axis=2))
    assert np.all(img[~cov] == (32, 32, 32, 255))


def test_render_size_flags_follow_camera_aspect(egl):
    scene = load_scene(TERRAIN)
    small = scene.with_size(200, 100)
    assert small.projection[0, 0] == pytest.approx(scene.projection[1, 1] / 2.0)


@pytest.mark.parametrize("cull, expect", [
    ("ccw", {(4, 4), (12, 4), (12, 12)}),             # the clockwise (front) triangle's three corners
    ("none", {(4, 4), (12, 4), (12, 12), (4, 12)}),   # both triangles: all four corners
])
def test_point_fill_mode_culls_first(egl, cull, expect):
    """D3DFILL_POINT draws the vertices of the triangles that survive culling, as D3D9 does."""
    quad = {"target": {"width": 16, "height": 16},
            "render_state": {"lighting": False, "fillmode": "point", "cullmode": cull},
            "draw": [{"positions": [[-0.5, -0.5, 0.5], [-0.5, 0.5, 0.5], [0.5, -0.5, 0.5],     # clockwise
                                    [0.5, 0.5, 0.5], [-0.5, 0.5, 0.5], [0.5, -0.5, 0.5]]}]}   # counter-cw
    img = Renderer(egl).render(parse_scene(quad, "points.toml"))
    # NDC +-0.5 on a 16-pixel target lands on pixel centres 4 and 12 (D3D: integer centres)
    lit = {(int(r), int(c)) for r, c in np.argwhere(img[..., 0] == 255)}   # (row, col)
    assert lit == expect


def test_renderer_sets_its_state_on_its_own_context():
    """Context state (first-vertex provoking) lands on the renderer's context even when another one
    was current when the renderer was made."""
    from app.scene import load_scene as load
    a, b = create_context("egl"), create_context("egl")     # b is current now
    try:
        scene = load(ROOT / "assets" / "scenes" / "states" / "unlit_strip_fan.toml")
        flat_a = Renderer(a).render(scene)
        flat_b = Renderer(b).render(scene)
        assert np.array_equal(flat_a, flat_b)
        # strip triangle 0 takes its FIRST vertex's colour (red), not the last one's (blue)
        assert tuple(flat_a[48, 12]) == (255, 0, 0, 255)
    finally:
        a.release()
        b.release()


def test_device_index_out_of_range_is_named(egl):
    with pytest.raises(ContextError, match=r"--device 7: there are \d+ EGL devices"):
        create_context("auto", device="7")


def test_colour1_alpha_is_the_specular_source_alpha(egl):
    """colour1.rgb = Cs.rgb·S.rgb and colour1.a = Cs.a (spec, as Windows' ProcessVertices shows): Cs.a
    0.5 whatever the light's Specular.a 0.8 (Cs·S would give 0.4). The alpha never reaches a pixel, but
    the read-back and `process` give D3D9's whole colour."""
    sc = {"render_state": {"specularenable": True, "localviewer": False},
          "material": {"specular": [1.0, 1.0, 1.0, 0.5], "power": 1.0},
          "light": [{"type": "directional", "specular": [1.0, 0.5, 0.5, 0.8], "direction": [0.0, 0.0, 1.0]}],
          "draw": [{"fvf": "xyz|normal", "positions": [[-1.0, -1.0, 1.0], [-1.0, 1.0, 1.0], [1.0, -1.0, 1.0]],
                    "normals": [[0.0, 0.0, -1.0]] * 3}]}
    s = parse_scene(sc, "c1.toml")
    _, c1 = Renderer(egl).vertex_colors(s, s.items[0])
    np.testing.assert_allclose(c1, [[1.0, 0.5, 0.5, 0.5]] * 3, atol=1e-6)
