"""Real frames through EGL and OSMesa, the render/shots commands, and the lab's terrain identity."""
import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from app.gl.contexts import ContextError, create_context
from app.gl.renderer import Renderer
from app.scene import load_scene, parse_scene

from app.resources import ROOT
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
    up = r.render(scene, upload="up")
    from app.scene import frame_draws
    draws = frame_draws(scene)
    static = r.render(scene, upload="static", draws=draws)
    assert np.array_equal(up, static)
    assert len(r._static) == 4                                # one cached buffer pair per block
    again = r.render(scene, upload="static", draws=draws)     # second frame reuses them
    assert np.array_equal(up, again) and len(r._static) == 4
    r.release_static()
    assert len(r._static) == 0


def run_app(*args, **kw):
    return subprocess.run([sys.executable, "-m", "app", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, **kw)


def test_render_command_writes_rgba_png(tmp_path):
    out = tmp_path / "t.png"
    p = run_app("render", TERRAIN, "-o", out, "--width", 160, "--height", 120, "--backend", "egl")
    assert p.returncode == 0, p.stderr
    with Image.open(out) as im:
        assert im.mode == "RGBA" and im.size == (160, 120)
        img = np.asarray(im)
    # top row is sky (the clear colour 0xFF303848), bottom row is lit terrain
    assert tuple(img[0, 80]) == (0x30, 0x38, 0x48, 0xFF)
    assert tuple(img[-1, 80]) != (0x30, 0x38, 0x48, 0xFF)
    assert not list(tmp_path.glob(".*.tmp"))                 # the temporary file was renamed away


def test_render_size_flags_follow_camera_aspect(egl):
    scene = load_scene(TERRAIN)
    small = scene.with_size(200, 100)
    assert small.projection[0, 0] == pytest.approx(scene.projection[1, 1] / 2.0)


def test_shots_renders_each_scene_and_skips_bad_ones(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[material]\npower = 'high'\n")
    good = ROOT / "assets" / "scenes" / "lab" / "terrain_flat.toml"
    p = run_app("shots", good, bad, TERRAIN, "-o", tmp_path / "out", "--width", 64, "--height", 48)
    assert p.returncode == 1
    assert "[1/3]" in p.stdout and "[3/3]" in p.stdout
    assert "[2/3] error:" in p.stderr and "[material] power: must be a number" in p.stderr
    assert "Traceback" not in p.stderr
    assert sorted(f.name for f in (tmp_path / "out" / "lab").iterdir()) == ["terrain_flat.png",
                                                                          "terrain_gouraud.png"]


def test_help_lists_every_command():
    p = run_app("--help")
    assert p.returncode == 0
    for cmd in ("render", "shots", "diff"):
        assert cmd in p.stdout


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


@pytest.mark.parametrize("args, fragment", [
    (("render", TERRAIN, "-o", "out.png", "--device", "fastest"), "argument --device: must be auto, software"),
    (("render", TERRAIN), "the following arguments are required: -o/--output"),
    (("render", TERRAIN, "-o", "out.png", "--width", "0"), "argument --width: must be in 1..16384"),
    (("diff", "a.png", "b.png", "--max-diff", "-1"), "argument --max-diff: must be >= 0"),
])
def test_argument_errors_are_one_line_exit_2(tmp_path, args, fragment):
    p = run_app(*args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], p.stderr


def test_render_refuses_a_folder_as_output_before_rendering(tmp_path):
    p = run_app("render", TERRAIN, "-o", tmp_path)
    assert p.returncode == 2 and p.stderr.strip() == f"error: {tmp_path}: is a folder; give a file name for the PNG"


def test_device_index_out_of_range_is_named(egl):
    with pytest.raises(ContextError, match=r"--device 7: there are \d+ EGL devices"):
        create_context("auto", device="7")


def test_shots_refuses_two_scenes_with_one_output(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for d in "ab":
        (tmp_path / d / "x.toml").write_text("[target]\nwidth = 8\nheight = 8\n")
    p = run_app("shots", tmp_path / "a" / "x.toml", tmp_path / "b" / "x.toml", "-o", tmp_path / "out")
    assert p.returncode == 2 and "would overwrite the output of" in p.stderr
    assert not (tmp_path / "out").exists()      # refused before anything, the folder included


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
