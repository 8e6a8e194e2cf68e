"""Random frames whose material, lights, View, Projection, World and render states change between draws,
driven through the device: save_scene() must write a file that renders the same pixels (the bug: any
per-draw state the file drops, merges into the frame's defaults or writes for the wrong draw), and the
NumPy reference must draw the same frames within its agreement tolerance (the bug: a renderer that
resolves the state of a draw differently from the other)."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import app.device as d3d9
from app.compare.agreement import agreement
from app.device import D3DLIGHT9, D3DMATERIAL9, Device
from app.reference import render as reference_render
from app.scene import load_scene

SIZE = 48
FVF = d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL | d3d9.D3DFVF_DIFFUSE
MATERIALS = [D3DMATERIAL9(Diffuse=(1.0, 1.0, 1.0, 1.0), Ambient=(0.3, 0.3, 0.3, 1.0)),
             D3DMATERIAL9(Diffuse=(0.9, 0.2, 0.1, 1.0), Specular=(1, 1, 1, 1), Power=8.0),
             D3DMATERIAL9(Diffuse=(0.1, 0.4, 0.9, 1.0), Emissive=(0.0, 0.2, 0.0, 0.0))]
LIGHTS = [D3DLIGHT9(Type=d3d9.D3DLIGHT_DIRECTIONAL, Diffuse=(0.8, 0.8, 0.6, 1), Specular=(1, 1, 1, 1),
                    Direction=(0.3, -0.2, 1.0)),
          D3DLIGHT9(Type=d3d9.D3DLIGHT_POINT, Diffuse=(0.2, 1.0, 0.3, 1), Ambient=(0.1, 0.0, 0.1, 1),
                    Position=(0.3, 0.2, 0.1), Range=3.0, Attenuation0=0.5, Attenuation1=0.5),
          D3DLIGHT9(Type=d3d9.D3DLIGHT_SPOT, Diffuse=(1.0, 0.3, 0.3, 1), Position=(-0.2, 0.0, 0.0),
                    Direction=(0.1, 0.0, 1.0), Range=5.0, Attenuation0=1.0, Theta=0.4, Phi=1.2, Falloff=1.0)]
VIEWS = [d3d9.D3DXMatrixIdentity(), d3d9.D3DXMatrixTranslation(0.25, 0.0, 0.0),
         d3d9.D3DXMatrixRotationY(0.3) @ d3d9.D3DXMatrixTranslation(0.0, 0.125, 0.25)]
PROJECTIONS = [d3d9.D3DXMatrixIdentity(), d3d9.D3DXMatrixScaling(0.75, 0.75, 1.0)]
WORLDS = [d3d9.D3DXMatrixIdentity(), d3d9.D3DXMatrixTranslation(-0.25, 0.125, 0.0)]
RECTS = [(-0.75, 0.25, -0.5, 0.5), (-0.25, 0.75, -0.75, 0.25), (-0.5, 0.5, 0.0, 0.875)]

draw_calls = st.fixed_dictionaries({
    "material": st.none() | st.sampled_from(range(len(MATERIALS))),
    "set_light": st.none() | st.tuples(st.integers(0, 3), st.sampled_from(range(len(LIGHTS)))),
    "enable": st.none() | st.tuples(st.integers(0, 4), st.booleans()),
    "view": st.none() | st.sampled_from(range(len(VIEWS))),
    "projection": st.none() | st.sampled_from(range(len(PROJECTIONS))),
    "world": st.none() | st.sampled_from(range(len(WORLDS))),
    "lighting": st.none() | st.booleans(),
    "flat": st.booleans(),
    "rect": st.sampled_from(range(len(RECTS))),
    "z": st.sampled_from([0.25, 0.5, 0.75]),
})
frames = st.lists(draw_calls, min_size=1, max_size=5)


def quad(rect, z) -> np.ndarray:
    x0, x1, y0, y1 = rect
    v = d3d9.vertex_array(FVF, 4)
    v["position"] = [(x0, y0, z), (x0, y1, z), (x1, y1, z), (x1, y0, z)]
    v["normal"] = [(0.0, 0.0, -1.0), (0.3, 0.0, -1.0), (0.0, 0.3, -1.0), (-0.2, -0.2, -1.0)]
    v["diffuse"] = [0xFFFFFFFF, 0xFF80FF80, 0xFFFF8080, 0xFF8080FF]
    return v


def present(device: Device, calls: list) -> np.ndarray:
    device.SetRenderState(d3d9.D3DRS_CULLMODE, d3d9.D3DCULL_NONE)
    # Draw order decides overlaps: coplanar or crossing quads would otherwise leave depth ties, where
    # float32 (GL) and float64 (reference) may pick differently; that is not what these tests are about.
    device.SetRenderState(d3d9.D3DRS_ZENABLE, d3d9.D3DZB_FALSE)
    device.SetRenderState(d3d9.D3DRS_SPECULARENABLE, d3d9.TRUE)
    device.SetRenderState(d3d9.D3DRS_AMBIENT, 0x00202020)
    device.SetLight(0, LIGHTS[0])
    device.LightEnable(0, True)
    device.SetFVF(FVF)
    device.Clear(0, None, d3d9.D3DCLEAR_TARGET | d3d9.D3DCLEAR_ZBUFFER, 0xFF102030, 1.0, 0)
    device.BeginScene()
    for c in calls:
        if c["material"] is not None:
            device.SetMaterial(MATERIALS[c["material"]])
        if c["set_light"] is not None:
            device.SetLight(c["set_light"][0], LIGHTS[c["set_light"][1]])
        if c["enable"] is not None:
            device.LightEnable(*c["enable"])
        for state, key, table in ((d3d9.D3DTS_VIEW, "view", VIEWS), (d3d9.D3DTS_PROJECTION, "projection", PROJECTIONS),
                                  (d3d9.D3DTS_WORLD, "world", WORLDS)):
            if c[key] is not None:
                device.SetTransform(state, table[c[key]])
        if c["lighting"] is not None:
            device.SetRenderState(d3d9.D3DRS_LIGHTING, c["lighting"])
        device.SetRenderState(d3d9.D3DRS_SHADEMODE, d3d9.D3DSHADE_FLAT if c["flat"] else d3d9.D3DSHADE_GOURAUD)
        v = quad(RECTS[c["rect"]], c["z"])
        device.DrawIndexedPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 0, 4, 2, [0, 1, 2, 0, 2, 3], d3d9.D3DFMT_INDEX16,
                                      v, v.itemsize)
    device.EndScene()
    return device.Present()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(calls=frames)
def test_saved_random_per_draw_frames_render_the_same_pixels(renderer, calls):
    with Device(SIZE, SIZE, device="software") as device, tempfile.TemporaryDirectory() as tmp:
        image = present(device, calls)
        path = device.save_scene(Path(tmp) / "frame.toml")
        loaded = load_scene(path)
        np.testing.assert_array_equal(renderer.render(loaded), image)
        assert len(loaded.items) == len(calls)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(calls=frames)
def test_random_per_draw_frames_agree_with_the_reference(calls):
    with Device(SIZE, SIZE, device="software") as device:
        image = present(device, calls)
        scene = device.scene()
    ref, _ = reference_render(scene)
    # The whole frame, clear colour included (both clear alike): a pixel one drew and the other did not
    # shows as a colour difference, so coverage is held to the colour tolerance too.
    every = np.ones(ref.shape[:2], bool)
    result = agreement(image, every, ref, every)
    assert result["ok"], result
