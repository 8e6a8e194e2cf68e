"""Frames drawn through the device API: the same pixels as the same frame written as a scene file, each
draw with the state in force at its call (UP data copied at the call), D3D9's defaults, and colours
worked out by hand from docs/d3d9-lighting.md.

Most frames use identity transforms, so a vertex's x, y are its NDC position: x -1..1 spans the
columns, y 1..-1 the rows (the top row first), and a 16x16 back buffer's left half is columns 0..7.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import app.device as d3d9
from app.device import D3DLIGHT9, D3DMATERIAL9, Device
from app.scene import load_scene

XYZ_DIFFUSE = d3d9.D3DFVF_XYZ | d3d9.D3DFVF_DIFFUSE
XYZ_NORMAL = d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL
LEFT, RIGHT, ALL = (-1.0, 0.0), (0.0, 1.0), (-1.0, 1.0)


def quad(fvf, xs=ALL, ys=ALL, z=0.5, diffuse=0xFFFFFFFF):
    """Two triangles covering the NDC rectangle xs x ys at depth z, as a triangle list."""
    (x0, x1), (y0, y1) = xs, ys
    corners = [(x0, y0), (x0, y1), (x1, y1), (x0, y0), (x1, y1), (x1, y0)]
    v = d3d9.vertex_array(fvf, 6)
    v["position"] = [(x, y, z) for x, y in corners]
    if "normal" in v.dtype.names:
        v["normal"] = (0.0, 0.0, -1.0)
    if "diffuse" in v.dtype.names:
        v["diffuse"] = diffuse
    return v


def draw(device, v, fvf=None):
    if fvf is not None:
        device.SetFVF(fvf)
    device.DrawPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 2, v, v.itemsize)


@pytest.fixture
def dev():
    with Device(16, 16, device="software") as device:
        device.SetRenderState(d3d9.D3DRS_CULLMODE, d3d9.D3DCULL_NONE)
        yield device


def saved_renders_the_same(dev, image, tmp_path, renderer):
    """save_scene() of the frame just presented, loaded and rendered: the pixels Present() returned
    (a frame whose state changes between draws writes per-draw tables; it used to be refused)."""
    path = dev.save_scene(tmp_path / "frame.toml")
    np.testing.assert_array_equal(renderer.render(load_scene(path)), image)
    return load_scene(path)


def left_right(img):
    """The colours at the middle row of the left and right halves."""
    return tuple(img[8, 3]), tuple(img[8, 12])


# --- the same frame as a scene file ---------------------------------------------------------------------

SCENE = """
[target]
width = 96
height = 64
clear = 0xFF203040

[camera]
eye = [0.0, 1.5, -4.0]
at = [0.0, 0.0, 0.0]
fov_y = 60.0
near = 0.5
far = 50.0

[render_state]
ambient = 0x00101010
specularenable = true

[material]
diffuse = [0.8, 0.7, 0.6, 1.0]
ambient = [1.0, 1.0, 1.0, 1.0]
specular = [0.5, 0.5, 0.5, 1.0]
power = 12.0

[[light]]
type = "directional"
diffuse = [0.7, 0.7, 0.7, 1.0]
specular = [1.0, 1.0, 1.0, 1.0]
direction = [0.3, -1.0, 0.6]

[[light]]
index = 3
type = "point"
diffuse = [1.0, 0.4, 0.2, 1.0]
position = [-1.0, 1.0, -1.0]
range = 10.0
attenuation0 = 0.5
attenuation1 = 0.2

[[light]]
index = 5
enabled = false
type = "spot"
diffuse = [0.0, 0.0, 1.0, 1.0]
direction = [0.0, -1.0, 0.0]
position = [0.0, 3.0, 0.0]
range = 10.0
attenuation0 = 1.0
theta = 0.3
phi = 0.6

[[draw]]                            # the ground: an indexed, lit, gouraud quad
fvf = "xyz|normal|diffuse"
positions = [[-2.0, 0.0, -2.0], [-2.0, 0.0, 2.0], [2.0, 0.0, 2.0], [2.0, 0.0, -2.0]]
normals = [[0.0, 1.0, 0.0], [0.2, 1.0, 0.0], [0.0, 1.0, 0.3], [-0.1, 1.0, 0.0]]
diffuse = [0xFFFFFFFF, 0xFF80FF80, 0xFFFF8080, 0xFF8080FF]
indices = [0, 1, 2, 0, 2, 3]

[[draw]]                            # an unlit, flat fan moved by its own world
primitive = "trianglefan"
fvf = "xyz|diffuse|specular"
positions = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
diffuse = [0xFFFF0000, 0xFF00FF00, 0xFF0000FF, 0xFFFFFF00]
specular = [0xFF101010, 0xFF000000, 0xFF202020, 0xFF000000]
world = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [-0.5, 0.2, 0.5, 1.0]]

[draw.render_state]
lighting = false
shademode = "flat"
cullmode = "none"
"""


def scene_file_frame_by_calls(device: Device) -> np.ndarray:
    """SCENE, call by call."""
    device.SetTransform(d3d9.D3DTS_VIEW, d3d9.D3DXMatrixLookAtLH((0.0, 1.5, -4.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)))
    device.SetTransform(d3d9.D3DTS_PROJECTION, d3d9.D3DXMatrixPerspectiveFovLH(math.radians(60.0), 96 / 64, 0.5, 50.0))
    device.SetRenderState(d3d9.D3DRS_AMBIENT, 0x00101010)
    device.SetRenderState(d3d9.D3DRS_SPECULARENABLE, d3d9.TRUE)
    device.SetMaterial(D3DMATERIAL9(Diffuse=(0.8, 0.7, 0.6, 1.0), Ambient=(1.0, 1.0, 1.0, 1.0),
                                    Specular=(0.5, 0.5, 0.5, 1.0), Power=12.0))
    device.SetLight(0, D3DLIGHT9(Type=d3d9.D3DLIGHT_DIRECTIONAL, Diffuse=(0.7, 0.7, 0.7, 1.0),
                                 Specular=(1.0, 1.0, 1.0, 1.0), Direction=(0.3, -1.0, 0.6)))
    device.LightEnable(0, d3d9.TRUE)
    device.SetLight(3, D3DLIGHT9(Type=d3d9.D3DLIGHT_POINT, Diffuse=(1.0, 0.4, 0.2, 1.0), Position=(-1.0, 1.0, -1.0),
                                 Range=10.0, Attenuation0=0.5, Attenuation1=0.2))
    device.LightEnable(3, d3d9.TRUE)
    device.SetLight(5, D3DLIGHT9(Type=d3d9.D3DLIGHT_SPOT, Diffuse=(0.0, 0.0, 1.0, 1.0), Direction=(0.0, -1.0, 0.0),
                                 Position=(0.0, 3.0, 0.0), Range=10.0, Attenuation0=1.0, Theta=0.3, Phi=0.6))
    device.Clear(0, None, d3d9.D3DCLEAR_TARGET | d3d9.D3DCLEAR_ZBUFFER, 0xFF203040, 1.0, 0)
    device.BeginScene()
    ground = d3d9.vertex_array(d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL | d3d9.D3DFVF_DIFFUSE, 4)
    ground["position"] = [(-2, 0, -2), (-2, 0, 2), (2, 0, 2), (2, 0, -2)]
    ground["normal"] = [(0, 1, 0), (0.2, 1, 0), (0, 1, 0.3), (-0.1, 1, 0)]
    ground["diffuse"] = [0xFFFFFFFF, 0xFF80FF80, 0xFFFF8080, 0xFF8080FF]
    device.SetFVF(d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL | d3d9.D3DFVF_DIFFUSE)
    device.DrawIndexedPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 0, 4, 2, [0, 1, 2, 0, 2, 3], d3d9.D3DFMT_INDEX16,
                                  ground, ground.itemsize)
    fan = d3d9.vertex_array(d3d9.D3DFVF_XYZ | d3d9.D3DFVF_DIFFUSE | d3d9.D3DFVF_SPECULAR, 4)
    fan["position"] = [(0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0)]
    fan["diffuse"] = [0xFFFF0000, 0xFF00FF00, 0xFF0000FF, 0xFFFFFF00]
    fan["specular"] = [0xFF101010, 0xFF000000, 0xFF202020, 0xFF000000]
    device.SetTransform(d3d9.D3DTS_WORLD, d3d9.D3DXMatrixTranslation(-0.5, 0.2, 0.5))
    device.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.FALSE)
    device.SetRenderState(d3d9.D3DRS_SHADEMODE, d3d9.D3DSHADE_FLAT)
    device.SetRenderState(d3d9.D3DRS_CULLMODE, d3d9.D3DCULL_NONE)
    device.SetFVF(d3d9.D3DFVF_XYZ | d3d9.D3DFVF_DIFFUSE | d3d9.D3DFVF_SPECULAR)
    device.DrawPrimitiveUP(d3d9.D3DPT_TRIANGLEFAN, 2, fan, fan.itemsize)
    device.EndScene()
    return device.Present()


def test_api_frame_equals_the_scene_file(renderer, tmp_path):
    path = tmp_path / "frame.toml"
    path.write_text(SCENE)
    expected = renderer.render(load_scene(path))
    with Device(96, 64, device="software") as device:
        image = scene_file_frame_by_calls(device)
    assert image.shape == (64, 96, 4) and image.dtype == np.uint8
    assert len(np.unique(image.reshape(-1, 4), axis=0)) > 20        # lit, smooth and flat: not a blank frame
    np.testing.assert_array_equal(image, expected)


# --- colours by hand ------------------------------------------------------------------------------------

def test_each_draw_keeps_the_states_at_its_call_and_colours_are_d3d9s(dev):
    """Left: LIGHTING off, colour0 = the vertex diffuse 0xFF336699 -> (0x33, 0x66, 0x99, 0xFF).
    Right, after the states change: lit by one directional light with N·L = 1, no vertex colour, so
    colour0 = Ca·Ga + Cd·Ld = 16/255 + (0.4, 0.2, 0.8) -> (16 + 102, 16 + 51, 16 + 204), alpha Cd.a."""
    dev.SetMaterial(D3DMATERIAL9(Diffuse=(0.4, 0.2, 0.8, 1.0), Ambient=(1.0, 1.0, 1.0, 1.0)))
    dev.SetLight(0, D3DLIGHT9(Type=d3d9.D3DLIGHT_DIRECTIONAL, Diffuse=(1, 1, 1, 1), Direction=(0, 0, 1)))
    dev.LightEnable(0, True)
    dev.SetRenderState(d3d9.D3DRS_AMBIENT, 0x00101010)
    dev.BeginScene()
    dev.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.FALSE)
    draw(dev, quad(XYZ_DIFFUSE, LEFT, diffuse=0xFF336699), XYZ_DIFFUSE)
    dev.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.TRUE)
    draw(dev, quad(XYZ_NORMAL, RIGHT), XYZ_NORMAL)
    dev.EndScene()
    img = dev.Present()
    assert left_right(img) == ((0x33, 0x66, 0x99, 0xFF), (118, 67, 220, 255))
    assert len(np.unique(img[:, :8].reshape(-1, 4), axis=0)) == 1 == len(np.unique(img[:, 8:].reshape(-1, 4), axis=0))


def test_present_returns_the_top_row_first(dev):
    dev.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.FALSE)
    dev.Clear(0, None, d3d9.D3DCLEAR_TARGET | d3d9.D3DCLEAR_ZBUFFER, 0xFF000000, 1.0, 0)
    dev.BeginScene()
    draw(dev, quad(XYZ_DIFFUSE, ys=(0.0, 1.0), diffuse=0xFFFFFFFF), XYZ_DIFFUSE)     # NDC y > 0: the top
    dev.EndScene()
    img = dev.Present()
    assert (img[:8] == 255).all() and (img[8:, :, :3] == 0).all()


def test_up_data_is_copied_at_the_call(dev):
    """Changing the vertex and index arrays after the draw changes nothing (DrawIndexedPrimitiveUP)."""
    dev.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.FALSE)
    dev.SetFVF(XYZ_DIFFUSE)
    v, idx = quad(XYZ_DIFFUSE, LEFT, diffuse=0xFF336699), np.arange(6, dtype=np.uint16)
    dev.BeginScene()
    dev.DrawIndexedPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 0, 6, 2, idx, d3d9.D3DFMT_INDEX16, v, v.itemsize)
    v["diffuse"] = 0xFFFF0000
    v["position"][:, 0] += 1.0                                  # would move it to the right half
    idx[:] = 0                                                  # would make it degenerate
    dev.EndScene()
    assert left_right(dev.Present()) == ((0x33, 0x66, 0x99, 0xFF), (0, 0, 0, 255))


@pytest.mark.parametrize("transform", [d3d9.D3DTS_WORLD, d3d9.D3DTS_VIEW], ids=["world", "view"])
def test_each_draw_keeps_the_transform_at_its_call(dev, tmp_path, renderer, transform):
    """The same quad drawn twice, World (or View) moving it right in between: it shows in both halves,
    and the saved scene file renders the same pixels, with a View of its own only for the draw whose
    View changed. Catches a draw that takes the transform in force at EndScene or Present."""
    dev.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.FALSE)
    v = quad(XYZ_DIFFUSE, LEFT, diffuse=0xFF00FF00)
    dev.BeginScene()
    draw(dev, v, XYZ_DIFFUSE)
    dev.SetTransform(transform, d3d9.D3DXMatrixTranslation(1.0, 0.0, 0.0))
    draw(dev, v)
    dev.EndScene()
    image = dev.Present()
    assert left_right(image) == ((0, 255, 0, 255), (0, 255, 0, 255))
    loaded = saved_renders_the_same(dev, image, tmp_path, renderer)
    if transform == d3d9.D3DTS_VIEW:
        assert loaded.items[0].view is None and loaded.items[1].view is not None


def emissive(r, g, b):
    """A material that shows Ce exactly: with no light, colour0 = Ce; alpha is Cd.a."""
    return D3DMATERIAL9(Diffuse=(0.0, 0.0, 0.0, 1.0), Emissive=(r, g, b, 1.0))


def test_material_changing_between_draws_keeps_depth(dev, tmp_path, renderer):
    """A near red quad on the left, then another material and a far blue quad everywhere: the red one
    stays (the second scene drawn into the same back buffer keeps its depth), the right turns blue."""
    dev.SetFVF(d3d9.D3DFVF_XYZ)
    dev.BeginScene()
    dev.SetMaterial(emissive(1.0, 0.0, 0.0))
    draw(dev, quad(d3d9.D3DFVF_XYZ, LEFT, z=0.25))
    dev.SetMaterial(emissive(0.0, 0.0, 1.0))
    draw(dev, quad(d3d9.D3DFVF_XYZ, ALL, z=0.75))
    dev.EndScene()
    image = dev.Present()
    assert left_right(image) == ((255, 0, 0, 255), (0, 0, 255, 255))
    loaded = saved_renders_the_same(dev, image, tmp_path, renderer)
    # the first material is the frame's (tie: the first), the second draw carries its own
    assert loaded.items[0].material is None and loaded.items[1].material.emissive[:3] == (0.0, 0.0, 1.0)


def test_lights_changing_between_draws(dev, tmp_path, renderer):
    dev.SetMaterial(D3DMATERIAL9(Diffuse=(1.0, 1.0, 1.0, 1.0)))
    dev.SetLight(0, D3DLIGHT9(Type=d3d9.D3DLIGHT_DIRECTIONAL, Diffuse=(0, 1, 0, 1), Direction=(0, 0, 1)))
    dev.SetFVF(XYZ_NORMAL)
    dev.BeginScene()
    dev.LightEnable(0, True)
    draw(dev, quad(XYZ_NORMAL, LEFT))
    dev.LightEnable(0, False)
    draw(dev, quad(XYZ_NORMAL, RIGHT))
    dev.EndScene()
    image = dev.Present()
    assert left_right(image) == ((0, 255, 0, 255), (0, 0, 0, 255))
    loaded = saved_renders_the_same(dev, image, tmp_path, renderer)
    assert [s.enabled for s in loaded.state_at(loaded.items[1]).lights] != [s.enabled for s in loaded.lights]


def test_clear_after_draws_replaces_them(dev):
    dev.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.FALSE)
    dev.BeginScene()
    draw(dev, quad(XYZ_DIFFUSE, LEFT), XYZ_DIFFUSE)
    dev.EndScene()
    dev.Clear(0, None, d3d9.D3DCLEAR_TARGET | d3d9.D3DCLEAR_ZBUFFER, 0xFF00FF00, 1.0, 0)
    img = dev.Present()
    assert (img == (0, 255, 0, 255)).all() and dev.scene().items == ()


def test_clear_colour_is_black_until_cleared_and_then_kept():
    with Device(4, 4, device="software") as device:
        assert (device.Present() == (0, 0, 0, 255)).all()
        device.Clear(0, None, d3d9.D3DCLEAR_TARGET, 0x800000FF, 1.0, 0)
        assert (device.Present() == (0, 0, 255, 128)).all()         # 0xAARRGGBB, RGBA out
        assert (device.Present() == (0, 0, 255, 128)).all()         # the next frame starts with it too


def test_indexed_draw_reads_from_min_vertex_index(dev):
    """DrawIndexedPrimitiveUP(min 6, 6 vertices, indices 6..11) draws the second quad of the stream and
    never reads the first; bytes, lists and uint16 arrays are the same index and vertex data."""
    dev.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.FALSE)
    dev.SetFVF(XYZ_DIFFUSE)
    v = np.concatenate([quad(XYZ_DIFFUSE, LEFT, diffuse=0xFFFF0000), quad(XYZ_DIFFUSE, RIGHT, diffuse=0xFF0000FF)])
    images = []
    for idx, data in ((list(range(6, 12)), v), (np.arange(6, 12, dtype=np.uint16).tobytes(), v.tobytes()),
                      (np.arange(6, 12, dtype=np.uint16), bytearray(v.tobytes()))):
        dev.BeginScene()
        dev.DrawIndexedPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 6, 6, 2, idx, d3d9.D3DFMT_INDEX16, data, v.itemsize)
        dev.EndScene()
        images.append(dev.Present())
    assert left_right(images[0]) == ((0, 0, 0, 255), (0, 0, 255, 255))
    assert all(np.array_equal(images[0], im) for im in images[1:])
    assert dev.scene().items[0].vertex_count == 6


# --- D3D9's defaults ------------------------------------------------------------------------------------

DEFAULTS = {  # d3d9-lighting.md's default states (and D3D9's for the rest)
    d3d9.D3DRS_LIGHTING: d3d9.TRUE, d3d9.D3DRS_AMBIENT: 0, d3d9.D3DRS_SHADEMODE: d3d9.D3DSHADE_GOURAUD,
    d3d9.D3DRS_SPECULARENABLE: d3d9.FALSE, d3d9.D3DRS_LOCALVIEWER: d3d9.TRUE, d3d9.D3DRS_NORMALIZENORMALS: d3d9.FALSE,
    d3d9.D3DRS_COLORVERTEX: d3d9.TRUE, d3d9.D3DRS_DIFFUSEMATERIALSOURCE: d3d9.D3DMCS_COLOR1,
    d3d9.D3DRS_SPECULARMATERIALSOURCE: d3d9.D3DMCS_COLOR2, d3d9.D3DRS_AMBIENTMATERIALSOURCE: d3d9.D3DMCS_MATERIAL,
    d3d9.D3DRS_EMISSIVEMATERIALSOURCE: d3d9.D3DMCS_MATERIAL, d3d9.D3DRS_CULLMODE: d3d9.D3DCULL_CCW,
    d3d9.D3DRS_FILLMODE: d3d9.D3DFILL_SOLID, d3d9.D3DRS_ZENABLE: d3d9.D3DZB_TRUE, d3d9.D3DRS_ZWRITEENABLE: d3d9.TRUE,
    d3d9.D3DRS_ZFUNC: d3d9.D3DCMP_LESSEQUAL, d3d9.D3DRS_SPECULARMODEL_EXT: d3d9.D3DSPECULAR_HALFWAY_EXT,
}


def test_a_new_device_has_d3d9s_default_state():
    with Device(4, 4, device="software") as device:
        assert {s: device.GetRenderState(s) for s in DEFAULTS} == DEFAULTS
        for t in (d3d9.D3DTS_WORLD, d3d9.D3DTS_VIEW, d3d9.D3DTS_PROJECTION):
            np.testing.assert_array_equal(device.GetTransform(t), np.identity(4))
        assert device.GetMaterial() == D3DMATERIAL9() and device.GetFVF() == 0


def test_light_enable_on_an_unset_index_creates_d3d9s_default_light(dev):
    dev.LightEnable(6, d3d9.TRUE)
    assert dev.GetLightEnable(6) is True
    assert dev.GetLight(6) == D3DLIGHT9(Type=d3d9.D3DLIGHT_DIRECTIONAL, Diffuse=(1.0, 1.0, 1.0, 0.0),
                                        Direction=(0.0, 0.0, 1.0))


def test_every_render_state_value_reads_back(dev):
    from app.device.constants import RENDER_STATES
    for number, state in RENDER_STATES.items():
        for value in (state.values or {0x00000000: None, 0xFF80C0FF: None, 0xFFFFFFFF: None}):
            dev.SetRenderState(number, value)
            assert dev.GetRenderState(number) == value, state.name
    dev.SetRenderState(d3d9.D3DRS_LIGHTING, True)                 # Python booleans are TRUE / FALSE
    assert dev.GetRenderState(d3d9.D3DRS_LIGHTING) == d3d9.TRUE


# --- pre-transformed vertices (D3DFVF_XYZRHW) --------------------------------------------------------------

def test_xyzrhw_draws_in_pixels_unlit_and_saves_as_a_scene_file(dev, tmp_path, renderer):
    # [x, y, z, rhw] in back-buffer pixels: the triangle (0, 0), (16, 0), (0, 16) covers the pixels with
    # x + y < 16 (the hypotenuse is a right edge). LIGHTING is on and the material is black: ignored,
    # the vertex diffuse 0x3366CC shows as is. The saved scene file renders the same pixels.
    fvf = d3d9.D3DFVF_XYZRHW | d3d9.D3DFVF_DIFFUSE
    v = d3d9.vertex_array(fvf, 3)
    assert v.itemsize == 20
    v["position"] = [(0.0, 0.0, 0.5, 1.0), (16.0, 0.0, 0.5, 1.0), (0.0, 16.0, 0.5, 1.0)]
    v["diffuse"] = 0xFF3366CC
    dev.Clear(0, None, d3d9.D3DCLEAR_TARGET | d3d9.D3DCLEAR_ZBUFFER, 0xFF000000, 1.0, 0)
    dev.BeginScene()
    dev.SetFVF(fvf)
    dev.DrawPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 1, v, v.itemsize)
    dev.EndScene()
    img = dev.Present()
    inside = np.add.outer(np.arange(16), np.arange(16)) < 16
    assert np.all(img[inside] == [0x33, 0x66, 0xCC, 0xFF]) and np.all(img[~inside][:, :3] == 0)
    path = tmp_path / "rhw.toml"
    dev.save_scene(path)
    assert np.array_equal(renderer.render(load_scene(path)), img)


@pytest.mark.parametrize("fvf, words", [
    (d3d9.D3DFVF_XYZRHW | d3d9.D3DFVF_NORMAL, "never lit: no D3DFVF_NORMAL"),
    (d3d9.D3DFVF_XYZRHW | d3d9.D3DFVF_XYZ, "does not model (0x6)"),     # 0x6 is D3DFVF_XYZB1, not both
])
def test_xyzrhw_formats_d3d9_refuses(dev, fvf, words):
    with pytest.raises(d3d9.D3DError) as e:
        dev.SetFVF(fvf)
    assert str(e.value).startswith("SetFVF: fvf: ") and words in str(e.value)


def test_an_rhw_of_zero_is_refused_and_records_nothing(dev):
    fvf = d3d9.D3DFVF_XYZRHW
    v = d3d9.vertex_array(fvf, 3)
    v["position"] = [(0.0, 0.0, 0.5, 1.0), (16.0, 0.0, 0.5, 0.0), (0.0, 16.0, 0.5, 1.0)]
    dev.BeginScene()
    dev.SetFVF(fvf)
    with pytest.raises(d3d9.D3DError) as e:
        dev.DrawPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 1, v, v.itemsize)
    assert str(e.value).startswith('DrawPrimitiveUP: vertex_data["position"][1][3]: rhw'), str(e.value)
    dev.EndScene()
    assert not dev.Present()[..., :3].any()          # nothing drawn: the refused draw left no trace
