"""What a student's device program is told: the lecture's cautions as D3D9Warnings at Present() (the words
`explain` prints for the same frame, once per device, under Python's warning filters), lights that View
takes out of float range lit as D3D9 lights them instead of an error at Present(), and structs that
refuse a field name D3D9 does not have."""
from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

import app.device as d3d9
from app.device import D3D9Warning, D3DLIGHT9, D3DMATERIAL9, Device
from app.diagnostics import explain
from app.resources import ROOT

WHITE = (1.0, 1.0, 1.0, 1.0)


def triangle(fvf=d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL):
    v = d3d9.vertex_array(fvf, 3)
    v["position"] = [(-1.0, -1.0, 0.5), (-1.0, 3.0, 0.5), (3.0, -1.0, 0.5)]   # covers the whole target
    if "normal" in v.dtype.names:
        v["normal"] = (0.0, 0.0, -1.0)
    return v


def frame(device, v=None, clear=0xFF303848):
    v = triangle() if v is None else v
    device.Clear(0, None, d3d9.D3DCLEAR_TARGET | d3d9.D3DCLEAR_ZBUFFER, clear, 1.0, 0)
    device.SetFVF(d3d9.D3DFVF_XYZ | (d3d9.D3DFVF_NORMAL if "normal" in v.dtype.names else 0))
    device.BeginScene()
    device.DrawPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 1, v, v.itemsize)
    device.EndScene()
    return device.Present()


@pytest.fixture
def dev():
    with Device(8, 8, device="software") as device:
        device.SetRenderState(d3d9.D3DRS_CULLMODE, d3d9.D3DCULL_NONE)
        yield device


def presented(device, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        image = frame(device, **kw)
    return image, [w for w in caught if issubclass(w.category, D3D9Warning)]


def test_a_frame_without_normals_or_material_warns_in_explains_words(dev):
    """The lecture's first mistakes (bug: the device drew a silent black frame): no normal in the FVF, no
    SetMaterial, a black clear colour, no light. Each is one warning, in the words explain prints."""
    image, caught = presented(dev, v=triangle(d3d9.D3DFVF_XYZ), clear=0xFF000000)
    assert not image[..., :3].any()
    words = [str(w.message) for w in caught]
    assert len(words) == 4 and all("\n" not in w for w in words), words
    assert "draw[0]: lighting is on but the vertex format xyz has no normal" in words[0]
    assert any("the draw renders black" in w for w in words)            # zero material
    assert any("no enabled light" in w for w in words)
    assert any(w.startswith("[target] clear: the clear colour 0xFF000000 is black") for w in words)
    text = explain(dev.scene())
    assert all(f"warning: {w}" in text for w in words)                   # one home for the words
    assert all(w.filename == __file__ for w in caught)                   # the student's line, not ours


def test_each_diagnostic_is_issued_once_per_device(dev):
    """Bug caught: a warning every frame (60 a second in a window), or only once per program (Python's
    default registry would hide it from a second device)."""
    assert len(presented(dev, v=triangle(d3d9.D3DFVF_XYZ))[1]) == 3
    assert presented(dev, v=triangle(d3d9.D3DFVF_XYZ))[1] == []
    dev.SetRenderState(d3d9.D3DRS_AMBIENT, 0x00404040)                   # no longer black: no new words
    assert presented(dev, v=triangle(d3d9.D3DFVF_XYZ))[1] == []
    with Device(8, 8, device="software") as other:
        assert len(presented(other, v=triangle(d3d9.D3DFVF_XYZ))[1]) == 3


def test_a_sound_frame_warns_nothing(dev):
    dev.SetMaterial(D3DMATERIAL9(Diffuse=WHITE, Ambient=WHITE))
    dev.SetLight(0, D3DLIGHT9(Type=d3d9.D3DLIGHT_DIRECTIONAL, Diffuse=WHITE, Direction=(0.0, 0.0, 1.0)))
    dev.LightEnable(0, True)
    image, caught = presented(dev)
    assert caught == [] and tuple(image[4, 4]) == (255, 255, 255, 255)


def test_warning_filters_raise_and_silence_them(dev):
    with warnings.catch_warnings():
        warnings.simplefilter("error", D3D9Warning)
        with pytest.raises(D3D9Warning, match="has no normal"):
            frame(dev, v=triangle(d3d9.D3DFVF_XYZ))
    assert issubclass(D3D9Warning, UserWarning)
    dev.scene()                                                          # the frame was presented all the same
    with Device(8, 8, device="software") as other, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("ignore", D3D9Warning)
        frame(other, v=triangle(d3d9.D3DFVF_XYZ))
    assert caught == []


# --- lights that View takes out of float range: Present() never fails ---------------------------------

def lit_by(dev, light, view):
    """The pixel of a frame lit by `light` alone under `view`, material white (diffuse and ambient)."""
    dev.SetMaterial(D3DMATERIAL9(Diffuse=WHITE, Ambient=WHITE))
    dev.SetLight(0, light)
    dev.LightEnable(0, True)
    dev.SetTransform(d3d9.D3DTS_VIEW, view)
    image, caught = presented(dev)
    return tuple(int(c) for c in image[4, 4]), [str(w.message) for w in caught]


# A View that sends z to w and w to z: invertible, but a direction along z has nothing left in view space.
SWAP_ZW = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0], [0, 0, 1.0, 0]])


def test_directional_light_whose_direction_view_zeroes_adds_only_its_ambient(dev):
    """Bug caught: Present() raised D3DError after every Set* call was accepted (random call sequences
    found it 7 times in 200). D3D9 lights it with L = 0: ambient 0x40/255 -> 64, no diffuse (0.9 would
    give 230 more), no specular."""
    light = D3DLIGHT9(Type=d3d9.D3DLIGHT_DIRECTIONAL, Diffuse=(0.9, 0.9, 0.9, 1.0), Specular=WHITE,
                      Ambient=(64 / 255, 64 / 255, 64 / 255, 1.0), Direction=(0.0, 0.0, 1.0))
    dev.SetRenderState(d3d9.D3DRS_SPECULARENABLE, True)
    dev.SetTransform(d3d9.D3DTS_WORLD, d3d9.D3DXMatrixTranslation(0.0, 0.0, 1.5))   # z = 2: P.z = 1/2
    pixel, words = lit_by(dev, light, SWAP_ZW)
    assert pixel == (64, 64, 64, 255)
    assert [w for w in words if w.startswith("light[0]: the directional light's direction (0, 0, 1) becomes "
                                             "zero or overflows 32-bit floats")], words


def test_spot_light_whose_direction_view_zeroes_adds_nothing(dev):
    light = D3DLIGHT9(Type=d3d9.D3DLIGHT_SPOT, Diffuse=WHITE, Ambient=WHITE, Position=(0.0, 0.0, 0.0),
                      Direction=(0.0, 0.0, 1.0), Range=100.0, Attenuation0=1.0, Theta=1.0, Phi=2.0)
    dev.SetTransform(d3d9.D3DTS_WORLD, d3d9.D3DXMatrixTranslation(0.0, 0.0, 1.5))
    pixel, words = lit_by(dev, light, SWAP_ZW)
    assert pixel == (0, 0, 0, 255)
    assert any(w.startswith("light[0]: the spot light's direction") and "adds nothing" in w for w in words)


@pytest.mark.parametrize("kind", (d3d9.D3DLIGHT_POINT, d3d9.D3DLIGHT_SPOT), ids=("point", "spot"))
def test_light_whose_position_view_overflows_adds_nothing(dev, kind):
    """Position 3e38 scaled by 2 is 6e38, past FLT_MAX: beyond any Range. (Without the fix: D3DError at
    the draw; with half a fix, an inf in the GPU's lights block.)"""
    light = D3DLIGHT9(Type=kind, Diffuse=WHITE, Ambient=WHITE, Position=(3e38, 0.0, 0.0), Direction=(-1.0, 0, 0),
                      Range=1000.0, Attenuation0=1.0, Theta=1.0, Phi=2.0)
    dev.SetRenderState(d3d9.D3DRS_AMBIENT, 0xFF404040)                  # Ca·Ga = 64: the frame is drawn
    with np.errstate(over="raise"):
        pixel, words = lit_by(dev, light, d3d9.D3DXMatrixScaling(2.0, 2.0, 2.0))
    assert pixel == (64, 64, 64, 255)
    assert any("position (3e+38, 0, 0) overflows 32-bit floats once moved into view space by View, so it is "
               "beyond any range and adds nothing" in w for w in words), words


# --- strict structs ------------------------------------------------------------------------------------

@pytest.mark.parametrize("make", [lambda: setattr(D3DLIGHT9(), "range", 500.0), lambda: D3DLIGHT9(range=500.0),
                                  lambda: D3DLIGHT9().range], ids=("set", "constructor", "get"))
def test_a_lower_case_light_field_names_the_field_meant(make):
    """Bug caught: `light.range = 500` was accepted and left Range at 0 (a point light that reaches
    nothing, a black frame and no word)."""
    with pytest.raises(AttributeError, match=r"^D3DLIGHT9 has no field 'range'; did you mean Range\? "):
        make()


def test_a_material_typo_names_the_field_meant():
    m = D3DMATERIAL9()
    with pytest.raises(AttributeError, match=r"no field 'Diffus'; did you mean Diffuse\?"):
        m.Diffus = WHITE
    with pytest.raises(TypeError, match="no field 'power'; did you mean Power"):   # a keyword: TypeError too
        D3DMATERIAL9(power=8.0)
    m.Power = 8.0                                                        # the real fields stay writable
    assert m == D3DMATERIAL9(Power=8.0)


def test_an_unchanged_frame_is_not_diagnosed_again(dev, monkeypatch):
    """The diagnostics cost a terrain frame about 15 ms on llvmpipe's CPU: a window loop redrawing the
    same frame must not pay them every frame (bug caught: diagnose() on every Present). A frame that
    changes (here D3DRS_AMBIENT) is looked at again."""
    import app.device.device as device_module
    calls = []
    real = device_module.diagnose
    monkeypatch.setattr(device_module, "diagnose", lambda *a: calls.append(1) or real(*a))
    for _ in range(3):
        presented(dev)
    assert len(calls) == 1
    dev.SetRenderState(d3d9.D3DRS_AMBIENT, 0x00202020)
    presented(dev)
    assert len(calls) == 2
