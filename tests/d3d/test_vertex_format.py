"""FVF vertices are D3D's bytes: the layout of every format, and the D3DCOLOR DWORDs in them.

D3D9 lays an FVF vertex out in D3DFVF bit order with no padding: XYZ (3 floats), NORMAL (3 floats),
DIFFUSE (DWORD), SPECULAR (DWORD). A D3DCOLOR 0xAARRGGBB is a little-endian DWORD, so its bytes in
memory are B, G, R, A; the GPU reads them as they are and the shader swizzles (that the colours
reach the screen in the right order is a case of tests/backends: lighting-off-*, sources-*).
"""
from __future__ import annotations

import numpy as np
import pytest

from app.d3d import FVF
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
