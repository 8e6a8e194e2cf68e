"""Device.scene() and save_scene(): the last presented frame as the scene model and as a scene file that
the loader, and `python -m app render`, turn into the same pixels: a recorded frame is a golden in one
call."""
from __future__ import annotations

import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest

import app.device as d3d9
from app.device import D3DLIGHT9, D3DMATERIAL9, Device
from app.files import PathError, read_png
from app.resources import ROOT
from app.scene import load_scene

ALL = d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL | d3d9.D3DFVF_DIFFUSE | d3d9.D3DFVF_SPECULAR
# float32 values that a short decimal would not give back bit for bit
AWKWARD = np.array([0.123456789, 1e-30, -0.0, 3.4028235e38 / 1e30, 1 / 3], dtype=np.float32)


def record(device: Device) -> np.ndarray:
    """A frame that uses every kind of state a scene file holds: per-draw world and states, the three
    primitives, all four FVF parts, lights on and off and D3D9's default light."""
    device.SetTransform(d3d9.D3DTS_VIEW, d3d9.D3DXMatrixLookAtLH((0.3, 2.0, -5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)))
    device.SetTransform(d3d9.D3DTS_PROJECTION, d3d9.D3DXMatrixPerspectiveFovLH(0.9, 80 / 60, 0.1, 100.0))
    device.SetRenderState(d3d9.D3DRS_AMBIENT, 0x00202020)
    device.SetRenderState(d3d9.D3DRS_SPECULARENABLE, d3d9.TRUE)
    device.SetRenderState(d3d9.D3DRS_SPECULARMODEL_EXT, d3d9.D3DSPECULAR_REFLECT_EXT)
    device.SetMaterial(D3DMATERIAL9(Diffuse=(0.9, 0.8, 0.7, 1.0), Ambient=(0.5, 0.5, 0.5, 1.0),
                                    Specular=(1.0, 1.0, 1.0, 1.0), Emissive=(0.05, 0.0, 0.0, 0.0), Power=8.0))
    device.SetLight(2, D3DLIGHT9(Type=d3d9.D3DLIGHT_SPOT, Diffuse=(0.2, 0.4, 1.0, 1.0), Specular=(1, 1, 1, 1),
                                 Position=(0.0, 3.0, 0.0), Direction=(0.1, -1.0, 0.0), Range=20.0,
                                 Attenuation0=1.0, Theta=0.4, Phi=0.9, Falloff=2.0))
    device.LightEnable(2, True)
    device.LightEnable(4, True)                                       # D3D9's default light
    device.SetLight(7, D3DLIGHT9(Type=d3d9.D3DLIGHT_POINT, Diffuse=(1, 0, 0, 1), Range=5.0, Attenuation2=1.0))
    device.SetFVF(ALL)
    v = d3d9.vertex_array(ALL, 5)
    v["position"] = [(-2, 0, -2), (-2, 0, 2), (2, 0, 2), (2, 0, -2), (0, 0.5, 0)]
    v["position"][4] = AWKWARD[:3]
    v["normal"] = [(0, 1, 0), (0.3, 1, 0), (0, 1, -0.2), AWKWARD[2:], (0, 1, 0)]
    v["diffuse"] = [0xFFFFFFFF, 0xFF80FF80, 0xFFFF8080, 0xFF8080FF, 0x80FFFFFF]
    v["specular"] = [0xFF000000, 0xFF101010, 0xFF202020, 0xFF303030, 0xFF404040]
    device.Clear(0, None, d3d9.D3DCLEAR_TARGET | d3d9.D3DCLEAR_ZBUFFER, 0xFF102030, 1.0, 0)
    device.BeginScene()
    device.DrawIndexedPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 0, 5, 4, [0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4],
                                  d3d9.D3DFMT_INDEX16, v, v.itemsize)
    device.SetTransform(d3d9.D3DTS_WORLD, d3d9.D3DXMatrixRotationY(0.7) @ d3d9.D3DXMatrixTranslation(0, 1, 0))
    device.SetRenderState(d3d9.D3DRS_SHADEMODE, d3d9.D3DSHADE_FLAT)
    device.SetRenderState(d3d9.D3DRS_CULLMODE, d3d9.D3DCULL_NONE)
    device.DrawPrimitiveUP(d3d9.D3DPT_TRIANGLESTRIP, 3, v, v.itemsize)
    device.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.FALSE)
    device.SetRenderState(d3d9.D3DRS_FILLMODE, d3d9.D3DFILL_WIREFRAME)
    device.SetRenderState(d3d9.D3DRS_ZFUNC, d3d9.D3DCMP_ALWAYS)
    device.SetTransform(d3d9.D3DTS_WORLD, d3d9.D3DXMatrixScaling(0.5, 0.5, 0.5))
    device.DrawPrimitiveUP(d3d9.D3DPT_TRIANGLEFAN, 3, v, v.itemsize)
    device.EndScene()
    return device.Present()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("saved") / "frame.toml"
    with Device(80, 60, device="software", title="frame") as device:
        image = record(device)
        scene = device.scene()
        assert device.save_scene(path) == path.resolve()
    return image, scene, path


def test_saved_scene_loads_to_the_same_model_and_pixels(renderer, recorded):
    image, scene, path = recorded
    loaded = load_scene(path)
    np.testing.assert_array_equal(renderer.render(loaded), image)
    np.testing.assert_array_equal(renderer.render(scene), image)      # scene() is the frame too
    assert loaded.lights == scene.lights and loaded.material == scene.material
    assert loaded.target == scene.target and loaded.render_state == scene.render_state
    for a, b in zip(loaded.items, scene.items, strict=True):
        assert (a.primitive, a.fvf, a.render_state, a.where) == (b.primitive, b.fvf, b.render_state, b.where)
        assert a.vertices.tobytes() == b.vertices.tobytes()          # bit for bit, -0.0 included
        assert (a.indices is None) == (b.indices is None) and (a.indices is None or (a.indices == b.indices).all())
        np.testing.assert_array_equal(a.world, b.world)
    assert {s.index: s.enabled for s in scene.lights} == {2: True, 4: True, 7: False}


def test_saved_scene_renders_the_same_with_the_command(recorded, tmp_path):
    image, _, path = recorded
    out = tmp_path / "out.png"
    r = subprocess.run([sys.executable, "-m", "app", "render", str(path), "-o", str(out), "--device", "software",
                        "-q"], cwd=ROOT, capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stderr
    np.testing.assert_array_equal(read_png(out), image)


def test_saved_file_writes_what_differs_once(recorded):
    """States and worlds at the top, per draw only what that draw changes, as a person would write it."""
    _, _, path = recorded
    text = path.read_text()
    assert text.startswith("# One frame recorded from D3D9 device calls")
    t = tomllib.loads(text)
    assert t["render_state"] == {"ambient": 0x00202020, "specularenable": True, "specular_model": "reflect"}
    assert "world" not in t["draw"][0] and "render_state" not in t["draw"][0]
    assert t["draw"][1]["render_state"] == {"shademode": "flat", "cullmode": "none"}
    assert t["draw"][2]["render_state"] == {"shademode": "flat", "cullmode": "none", "lighting": False,
                                            "fillmode": "wireframe", "zfunc": "always"}
    assert [d["primitive"] for d in t["draw"]] == ["trianglelist", "trianglestrip", "trianglefan"]
    assert t["draw"][0]["fvf"] == "xyz|normal|diffuse|specular" and "indices" not in t["draw"][1]


def test_scene_before_any_present_is_refused():
    with Device(4, 4, device="software") as device:
        with pytest.raises(ValueError, match="no frame has been presented yet"):
            device.scene()


def test_save_scene_refuses_a_folder_and_leaves_nothing_behind(tmp_path):
    with Device(4, 4, device="software") as device:
        device.Present()
        with pytest.raises(PathError, match="is a folder"):
            device.save_scene(tmp_path)
        with pytest.raises(FileNotFoundError):
            device.save_scene(tmp_path / "missing" / "x.toml")
        device.save_scene(tmp_path / "empty.toml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.toml"]
    assert load_scene(tmp_path / "empty.toml").items == ()


def test_device_api_example_runs_and_its_saved_scene_gives_its_pixels(renderer, tmp_path, monkeypatch, d3d9gl_path):
    """The example of docs/device-api.md ("An example: one block of the lab"), run as written (it imports
    d3d9gl.device, the installed name: d3d9gl_path provides it)."""
    monkeypatch.syspath_prepend(str(d3d9gl_path))
    import re
    text = (ROOT / "docs" / "device-api.md").read_text(encoding="utf-8")
    section = text[text.index("## An example: one block of the lab"):text.index("## From the lecture's C++")]
    example = re.findall(r"```python\n(.*?)```", section, re.S)[0]
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(example, "docs/device-api.md", "exec"), ns)
    ns["device"].close()
    assert ns["image"].shape == (480, 640, 4)
    np.testing.assert_array_equal(renderer.render(load_scene(tmp_path / "frame.toml")), ns["image"])


def test_saved_file_takes_the_most_common_state_as_the_frames_and_writes_only_what_differs(tmp_path, renderer):
    """Three draws: materials A, B, A; the light off for the last one only; the View changed for the middle
    one. The file's [material], [[light]] and transform.view are the ones most draws use (A, light on, the
    first View), and only the draws that differ carry [draw.material], [[draw.light]] (a LightEnable, not a
    whole SetLight) or view. Catches a save that writes the first or last draw's state as the frame's
    (more per-draw tables than needed) or a SetLight where a LightEnable says it."""
    A = D3DMATERIAL9(Diffuse=(1.0, 1.0, 1.0, 1.0))
    B = D3DMATERIAL9(Diffuse=(1.0, 0.0, 0.0, 1.0))
    fvf = d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL
    v = d3d9.vertex_array(fvf, 3)
    v["position"] = [(-0.5, -0.5, 0.5), (-0.5, 0.5, 0.5), (0.5, -0.5, 0.5)]
    v["normal"] = (0.0, 0.0, -1.0)
    with Device(16, 16, device="software") as device:
        device.SetRenderState(d3d9.D3DRS_CULLMODE, d3d9.D3DCULL_NONE)
        device.SetLight(0, D3DLIGHT9(Type=d3d9.D3DLIGHT_DIRECTIONAL, Diffuse=(1, 1, 1, 1), Direction=(0, 0, 1)))
        device.LightEnable(0, True)
        device.SetFVF(fvf)
        device.BeginScene()
        for material, view, light_on in ((A, None, True), (B, d3d9.D3DXMatrixTranslation(0.2, 0, 0), True),
                                         (A, d3d9.D3DXMatrixIdentity(), False)):
            device.SetMaterial(material)
            if view is not None:
                device.SetTransform(d3d9.D3DTS_VIEW, view)
            device.LightEnable(0, light_on)
            device.DrawPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 1, v, v.itemsize)
        device.EndScene()
        image = device.Present()
        path = device.save_scene(tmp_path / "frame.toml")
    t = tomllib.loads(path.read_text())
    assert t["material"]["diffuse"] == [1.0, 1.0, 1.0, 1.0]
    assert [("material" in d, "view" in d, d.get("light")) for d in t["draw"]] == [
        (False, False, None), (True, True, None), (False, False, [{"index": 0, "enabled": False}])]
    assert t["draw"][1]["material"]["diffuse"] == [1.0, 0.0, 0.0, 1.0]
    np.testing.assert_array_equal(renderer.render(load_scene(path)), image)
