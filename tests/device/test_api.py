"""The device API's names, constants, structs and D3DX helpers, as docs/device-api.md lists
them. Values are typed in from d3d9types.h (via the contract), never read back from the code."""
from __future__ import annotations

import math

import numpy as np
import pytest

import app.device as d3d9

# The contract's constants with their d3d9types.h values.
D3D9TYPES = {
    "D3DRS_ZENABLE": 7, "D3DRS_FILLMODE": 8, "D3DRS_SHADEMODE": 9, "D3DRS_ZWRITEENABLE": 14, "D3DRS_CULLMODE": 22,
    "D3DRS_ZFUNC": 23, "D3DRS_SPECULARENABLE": 29, "D3DRS_LIGHTING": 137, "D3DRS_AMBIENT": 139,
    "D3DRS_COLORVERTEX": 141, "D3DRS_LOCALVIEWER": 142, "D3DRS_NORMALIZENORMALS": 143,
    "D3DRS_DIFFUSEMATERIALSOURCE": 145, "D3DRS_SPECULARMATERIALSOURCE": 146, "D3DRS_AMBIENTMATERIALSOURCE": 147,
    "D3DRS_EMISSIVEMATERIALSOURCE": 148,
    "D3DSHADE_FLAT": 1, "D3DSHADE_GOURAUD": 2, "D3DSHADE_PHONG": 3, "D3DFILL_POINT": 1, "D3DFILL_WIREFRAME": 2,
    "D3DFILL_SOLID": 3, "D3DCULL_NONE": 1, "D3DCULL_CW": 2, "D3DCULL_CCW": 3,
    "D3DCMP_NEVER": 1, "D3DCMP_LESS": 2, "D3DCMP_EQUAL": 3, "D3DCMP_LESSEQUAL": 4, "D3DCMP_GREATER": 5,
    "D3DCMP_NOTEQUAL": 6, "D3DCMP_GREATEREQUAL": 7, "D3DCMP_ALWAYS": 8,
    "D3DMCS_MATERIAL": 0, "D3DMCS_COLOR1": 1, "D3DMCS_COLOR2": 2, "D3DZB_FALSE": 0, "D3DZB_TRUE": 1,
    "D3DLIGHT_POINT": 1, "D3DLIGHT_SPOT": 2, "D3DLIGHT_DIRECTIONAL": 3,
    "D3DTS_VIEW": 2, "D3DTS_PROJECTION": 3, "D3DTS_WORLD": 256,
    "D3DPT_TRIANGLELIST": 4, "D3DPT_TRIANGLESTRIP": 5, "D3DPT_TRIANGLEFAN": 6, "D3DFMT_INDEX16": 101,
    "D3DFVF_XYZ": 0x002, "D3DFVF_XYZRHW": 0x004, "D3DFVF_NORMAL": 0x010, "D3DFVF_DIFFUSE": 0x040,
    "D3DFVF_SPECULAR": 0x080, "D3DCLEAR_TARGET": 1, "D3DCLEAR_ZBUFFER": 2,
    "D3DERR_INVALIDCALL": 0x8876086C, "TRUE": 1, "FALSE": 0,
}
NAMES = {"Device", "D3D9Warning", "D3DLIGHT9", "D3DMATERIAL9", "D3DError", "vertex_array", "D3DXMatrixIdentity",
         "D3DXMatrixTranslation", "D3DXMatrixScaling", "D3DXMatrixRotationX", "D3DXMatrixRotationY",
         "D3DXMatrixRotationZ", "D3DXMatrixLookAtLH", "D3DXMatrixPerspectiveFovLH", "D3DSHADE_PERPIXEL_EXT",
         "D3DRS_SPECULARMODEL_EXT", "D3DSPECULAR_HALFWAY_EXT", "D3DSPECULAR_REFLECT_EXT"}


def test_constants_have_their_d3d9types_values():
    got = {name: getattr(d3d9, name, None) for name in D3D9TYPES}
    assert got == D3D9TYPES


def test_star_import_gives_the_contract_and_only_d3d9_names():
    ns = {}
    exec("from app.device import *", ns)
    names = {k for k in ns if not k.startswith("__")}
    assert NAMES | set(D3D9TYPES) <= names
    # the tables and helpers behind the names stay out of a student's namespace
    assert all(n.startswith("D3D") or n in NAMES or n in ("TRUE", "FALSE", "vertex_array", "Device")
               for n in names), sorted(names)


def test_extensions_do_not_collide_with_d3d9_values():
    """The project's extras must not mean something else to a D3D9 program: no D3DRS_* and no
    D3DSHADE_* of D3D9 has their values (D3D9's render states end at 209, shade modes at 3)."""
    assert d3d9.D3DRS_SPECULARMODEL_EXT > 209 and d3d9.D3DSHADE_PERPIXEL_EXT > 3
    assert d3d9.D3DSPECULAR_HALFWAY_EXT == 0                   # a zeroed value is D3D9's own model


def test_structs_are_zeroed_like_zeromemory_and_mutable():
    light, mat = d3d9.D3DLIGHT9(), d3d9.D3DMATERIAL9()
    assert light.Type == 0 and light.Diffuse == (0, 0, 0, 0) and light.Position == (0, 0, 0)
    assert light.Range == light.Falloff == light.Attenuation0 == light.Theta == light.Phi == 0
    assert mat.Diffuse == mat.Ambient == mat.Specular == mat.Emissive == (0, 0, 0, 0) and mat.Power == 0
    light.Type, light.Diffuse = d3d9.D3DLIGHT_POINT, (1.0, 0.5, 0.25, 1.0)
    assert (light.Type, light.Diffuse[1]) == (1, 0.5)
    assert d3d9.D3DLIGHT9().Diffuse == (0, 0, 0, 0)            # no default shared between structs


def test_structs_have_d3d9s_fields_in_d3d9s_order():
    """The contract's D3DLIGHT9 and D3DMATERIAL9, written out here by hand from d3d9types.h (bug: the
    struct made from the scene model under the wrong names, or a model field the C struct lacks)."""
    from dataclasses import fields
    assert [f.name for f in fields(d3d9.D3DLIGHT9)] == [
        "Type", "Diffuse", "Specular", "Ambient", "Position", "Direction", "Range", "Falloff", "Attenuation0",
        "Attenuation1", "Attenuation2", "Theta", "Phi"]
    assert [f.name for f in fields(d3d9.D3DMATERIAL9)] == ["Diffuse", "Ambient", "Specular", "Emissive", "Power"]
    # positional, as a C aggregate initialiser reads: D3DLIGHT9 light = {D3DLIGHT_POINT, {1, 1, 1, 1}, ...}
    light = d3d9.D3DLIGHT9(d3d9.D3DLIGHT_POINT, (1.0, 1.0, 1.0, 1.0))
    assert light.Type == d3d9.D3DLIGHT_POINT and light.Diffuse == (1.0, 1.0, 1.0, 1.0) and light.Specular == (0, 0, 0, 0)


def test_get_light_and_material_give_back_the_struct_as_d3d9_holds_it():
    """GetLight returns every field of the light SetLight took, as float32 (bug: a field lost or swapped
    in the move between the struct and the model, e.g. Ambient read from Specular)."""
    with d3d9.Device(8, 8, device="software") as dev:
        given = d3d9.D3DLIGHT9(Type=d3d9.D3DLIGHT_SPOT, Diffuse=(0.1, 0.2, 0.3, 0.4), Specular=(0.5, 0.6, 0.7, 0.8),
                               Ambient=(0.9, 1.0, 1.1, 1.2), Position=(1.0, 2.0, 3.0), Direction=(0.0, -1.0, 0.5),
                               Range=100.0, Falloff=1.5, Attenuation0=0.25, Attenuation1=0.125, Attenuation2=0.0625,
                               Theta=0.3, Phi=0.6)
        dev.SetLight(2, given)
        got = dev.GetLight(2)
        assert got.Type == d3d9.D3DLIGHT_SPOT
        for name in ("Diffuse", "Specular", "Ambient", "Position", "Direction"):
            assert getattr(got, name) == tuple(float(np.float32(x)) for x in getattr(given, name)), name
        for name in ("Range", "Falloff", "Attenuation0", "Attenuation1", "Attenuation2", "Theta", "Phi"):
            assert getattr(got, name) == float(np.float32(getattr(given, name))), name
        mat = d3d9.D3DMATERIAL9(Diffuse=(0.1, 0.2, 0.3, 1.0), Ambient=(0.4, 0.5, 0.6, 1.0), Specular=(0.7, 0.8, 0.9, 1.0),
                                Emissive=(0.01, 0.02, 0.03, 0.0), Power=12.5)
        dev.SetMaterial(mat)
        back = dev.GetMaterial()
        for name in ("Diffuse", "Ambient", "Specular", "Emissive"):
            assert getattr(back, name) == tuple(float(np.float32(x)) for x in getattr(mat, name)), name
        assert back.Power == 12.5


@pytest.mark.parametrize("fvf, size, offsets", [
    (d3d9.D3DFVF_XYZ, 12, {"position": 0}),
    (d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL | d3d9.D3DFVF_DIFFUSE, 28, {"position": 0, "normal": 12, "diffuse": 24}),
    (d3d9.D3DFVF_XYZ | d3d9.D3DFVF_DIFFUSE | d3d9.D3DFVF_SPECULAR, 20, {"position": 0, "diffuse": 12, "specular": 16}),
    (d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL | d3d9.D3DFVF_DIFFUSE | d3d9.D3DFVF_SPECULAR, 32,
     {"position": 0, "normal": 12, "diffuse": 24, "specular": 28}),
], ids=["xyz", "xyz_normal_diffuse", "xyz_diffuse_specular", "all"])
def test_vertex_array_is_the_fvf_in_memory(fvf, size, offsets):
    """The D3D vertex size and field offsets (FVF order, no padding): a stride the C++ would pass."""
    v = d3d9.vertex_array(fvf, 5)
    assert v.itemsize == size and len(v) == 5 and not v.tobytes().strip(b"\0")
    assert {name: v.dtype.fields[name][1] for name in v.dtype.names} == offsets
    for colour in ("diffuse", "specular"):
        if colour in offsets:
            assert v.dtype[colour] == np.dtype("<u4")
    v["position"][1] = (1.0, 2.0, 3.0)
    assert np.frombuffer(v.tobytes(), "<f4", count=3, offset=size).tolist() == [1.0, 2.0, 3.0]


def test_vertex_array_refuses_what_it_cannot_lay_out():
    with pytest.raises(d3d9.D3DError, match="vertex_array: fvf: .*no position"):
        d3d9.vertex_array(d3d9.D3DFVF_NORMAL, 3)
    with pytest.raises(d3d9.D3DError, match="0x100"):
        d3d9.vertex_array(d3d9.D3DFVF_XYZ | 0x100, 3)          # D3DFVF_TEX1: no textures here
    with pytest.raises(ValueError):
        d3d9.vertex_array(d3d9.D3DFVF_XYZ, -1)


def test_d3dx_matrices_by_hand():
    """D3DX's matrices for row vectors (v' = v·M), values worked out from their definitions."""
    row = lambda v, m: (np.append(v, 1.0) @ m)[:3]
    half = math.pi / 2
    np.testing.assert_allclose(row((0, 1, 0), d3d9.D3DXMatrixRotationX(half)), (0, 0, 1), atol=1e-15)
    np.testing.assert_allclose(row((0, 0, 1), d3d9.D3DXMatrixRotationY(half)), (1, 0, 0), atol=1e-15)
    np.testing.assert_allclose(row((1, 0, 0), d3d9.D3DXMatrixRotationZ(half)), (0, 1, 0), atol=1e-15)
    np.testing.assert_array_equal(row((1, 2, 3), d3d9.D3DXMatrixScaling(2, 3, 4)), (2, 6, 12))
    np.testing.assert_array_equal(row((1, 2, 3), d3d9.D3DXMatrixTranslation(10, 20, 30)), (11, 22, 33))
    np.testing.assert_array_equal(d3d9.D3DXMatrixIdentity(), np.identity(4))
    # eye 5 units behind the origin looking along +z: the view just moves everything 5 forward
    np.testing.assert_array_equal(row((1, 2, 3), d3d9.D3DXMatrixLookAtLH((0, 0, -5), (0, 0, 0), (0, 1, 0))), (1, 2, 8))
    # fov 90° (cot 45° = 1), aspect 2, near 1, far 3: x/2, y, z -> (z·3/2 - 3/2) with w = z
    p = d3d9.D3DXMatrixPerspectiveFovLH(half, 2.0, 1.0, 3.0)
    np.testing.assert_allclose(p, [[0.5, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1.5, 1], [0, 0, -1.5, 0]], atol=1e-15)
    for m in (d3d9.D3DXMatrixRotationX(0.3), p, d3d9.D3DXMatrixScaling(1, 1, 1)):
        assert m.shape == (4, 4) and m.dtype == np.float64
