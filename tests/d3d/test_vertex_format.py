"""FVF vertices are D3D's bytes, and D3DCOLORs reach the screen in the right channel order.

D3D9 lays an FVF vertex out in D3DFVF bit order with no padding: XYZ (3 floats), NORMAL (3 floats),
DIFFUSE (DWORD), SPECULAR (DWORD). A D3DCOLOR 0xAARRGGBB is a little-endian DWORD, so its bytes in
memory are B, G, R, A; the GPU reads them as they are and the shader swizzles.
"""
from __future__ import annotations

import numpy as np
import pytest

from app import d3d
from app.d3d import FVF
from app.gl.renderer import Renderer
from app.scene import parse_scene

# name -> (size in bytes, {field: offset})
LAYOUTS = {
    "xyz": (12, {"position": 0}),
    "xyz|normal": (24, {"position": 0, "normal": 12}),
    "xyz|diffuse": (16, {"position": 0, "diffuse": 12}),
    "xyz|specular": (16, {"position": 0, "specular": 12}),
    "xyz|diffuse|specular": (20, {"position": 0, "diffuse": 12, "specular": 16}),
    "xyz|normal|diffuse": (28, {"position": 0, "normal": 12, "diffuse": 24}),
    "xyz|normal|specular": (28, {"position": 0, "normal": 12, "specular": 24}),
    "xyz|normal|diffuse|specular": (32, {"position": 0, "normal": 12, "diffuse": 24, "specular": 28}),
}


@pytest.mark.parametrize("name", list(LAYOUTS))
def test_fvf_dtype_is_d3d_layout(name):
    size, offsets = LAYOUTS[name]
    dt = FVF.parse(name).dtype
    assert dt.itemsize == size
    assert {f: dt.fields[f][1] for f in dt.names} == offsets
    assert list(dt.names) == sorted(offsets, key=offsets.get)
    for f in dt.names:
        want = np.dtype(("<f4", (3,))) if f in ("position", "normal") else np.dtype("<u4")
        assert dt.fields[f][0] == want, f


def test_fvf_text_order_does_not_change_the_layout():
    # the memory order is D3D's bit order, whatever order the scene names the parts in
    assert FVF.parse("diffuse|normal|xyz").dtype == FVF.parse("xyz|normal|diffuse").dtype
    assert FVF.parse("specular | XYZ | diffuse").name == "xyz|diffuse|specular"


def test_d3dcolor_bytes_are_bgra():
    assert d3d.d3dcolor_bytes([0xFF102030]).tolist() == [[0x30, 0x20, 0x10, 0xFF]]
    np.testing.assert_allclose(d3d.d3dcolor_to_rgba([0x80102030])[0], np.array([0x10, 0x20, 0x30, 0x80]) / 255)


@pytest.mark.parametrize("fvf", ["xyz|diffuse", "xyz|normal|diffuse", "xyz|diffuse|specular",
                                 "xyz|normal|diffuse|specular"])
def test_scene_vertices_hold_the_dword_bytes(fvf):
    parts = fvf.split("|")
    d = {"fvf": fvf, "positions": [[1.0, 2.0, 3.0]] * 3, "diffuse": [0xFF102030] * 3}
    if "normal" in parts:
        d["normals"] = [[0.0, 0.0, -1.0]] * 3
    if "specular" in parts:
        d["specular"] = [0x01020304] * 3
    s = parse_scene({"draw": [d]}, "fmt.toml")
    v = s.items[0].vertices
    size, offsets = LAYOUTS[fvf]
    raw = np.frombuffer(v.tobytes(), dtype=np.uint8).reshape(3, size)
    assert raw[0, offsets["diffuse"]: offsets["diffuse"] + 4].tolist() == [0x30, 0x20, 0x10, 0xFF]
    if "specular" in parts:
        assert raw[0, offsets["specular"]: offsets["specular"] + 4].tolist() == [0x04, 0x03, 0x02, 0x01]
    assert np.frombuffer(raw[0, 0:12].tobytes(), "<f4").tolist() == [1.0, 2.0, 3.0]
    if "normal" in parts:
        assert np.frombuffer(raw[0, 12:24].tobytes(), "<f4").tolist() == [0.0, 0.0, -1.0]


# --- through GL --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def rend(gl_context):
    r = Renderer(gl_context)
    yield r
    r.release()


QUAD = [[-1.0, -1.0, 0.5], [-1.0, 1.0, 0.5], [1.0, 1.0, 0.5], [1.0, -1.0, 0.5]]


def quad_scene(fvf, diffuse, specular=0x00000000, state=None, **top):
    parts = fvf.split("|")
    d = {"fvf": fvf, "positions": QUAD, "indices": [0, 1, 2, 0, 2, 3]}
    if "normal" in parts:
        d["normals"] = [[0.0, 0.0, -1.0]] * 4
    if "diffuse" in parts:
        d["diffuse"] = [diffuse] * 4
    if "specular" in parts:
        d["specular"] = [specular] * 4
    return parse_scene({"target": {"width": 8, "height": 8}, "render_state": state or {}, "draw": [d], **top},
                       "fmt.toml")


@pytest.mark.parametrize("uber", [False, True], ids=["specialised", "uber"])
@pytest.mark.parametrize("fvf", ["xyz|diffuse", "xyz|normal|diffuse", "xyz|diffuse|specular",
                                 "xyz|normal|diffuse|specular"])
def test_d3dcolor_reaches_the_screen_as_rgb(rend, fvf, uber):
    # 0xFF102030 is R=0x10, G=0x20, B=0x30; 0x80... carries alpha 0x80
    for dword, rgba in ((0xFF102030, (0x10, 0x20, 0x30, 0xFF)), (0x80C08040, (0xC0, 0x80, 0x40, 0x80))):
        s = quad_scene(fvf, dword, state={"lighting": False})
        img = rend.render(s, uber=uber)
        assert np.all(img == rgba), (img[0, 0], rgba)
        c0, c1 = rend.vertex_colors(s, s.items[0], uber=uber)
        np.testing.assert_allclose(c0, [np.array(rgba) / 255.0] * 4, atol=1e-6)


@pytest.mark.parametrize("uber", [False, True], ids=["specialised", "uber"])
@pytest.mark.parametrize("fvf", ["xyz|specular", "xyz|diffuse|specular", "xyz|normal|diffuse|specular"])
def test_specular_dword_is_read_at_its_own_offset(rend, fvf, uber):
    # LIGHTING FALSE, SPECULARENABLE TRUE: pixel = diffuse + specular (rgb), alpha the diffuse's
    s = quad_scene(fvf, 0x80102030, 0x7F010203, state={"lighting": False, "specularenable": True})
    c0, c1 = rend.vertex_colors(s, s.items[0], uber=uber)
    d = np.array([0x10, 0x20, 0x30, 0x80]) / 255 if "diffuse" in fvf else np.ones(4)
    np.testing.assert_allclose(c0, [d] * 4, atol=1e-6)
    np.testing.assert_allclose(c1, [np.array([0x01, 0x02, 0x03, 0x7F]) / 255] * 4, atol=1e-6)
    want = (0x11, 0x22, 0x33, 0x80) if "diffuse" in fvf else (255, 255, 255, 255)
    assert np.all(rend.render(s, uber=uber) == want)


@pytest.mark.parametrize("uber", [False, True], ids=["specialised", "uber"])
def test_lit_vertex_colour_sources_use_the_same_byte_order(rend, uber):
    # DIFFUSEMATERIALSOURCE COLOR1 (default): Cd = vertex diffuse 0xFF336699 = (0.2, 0.4, 0.6);
    # one light straight on with diffuse 1 -> colour0 = Cd
    light = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
    s = quad_scene("xyz|normal|diffuse", 0xFF336699, light=[light])
    c0, _ = rend.vertex_colors(s, s.items[0], uber=uber)
    np.testing.assert_allclose(c0, [[0.2, 0.4, 0.6, 1.0]] * 4, atol=1e-6)
    assert np.all(rend.render(s, uber=uber) == (0x33, 0x66, 0x99, 0xFF))
