"""What D3D9 refuses with D3DERR_INVALIDCALL raises D3DError: hresult, one line naming the call and the
argument, and the device state exactly as it was. The light, material, state and clear rules are the
scene loader's own (the same messages), so a frame the device accepts is a file the loader accepts."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import app.device as d3d9
from app.device import D3DLIGHT9, D3DMATERIAL9, D3DError, Device
from app.scene import SceneError, parse_scene

FVF = d3d9.D3DFVF_XYZ | d3d9.D3DFVF_NORMAL | d3d9.D3DFVF_DIFFUSE
SPOT = dict(Type=d3d9.D3DLIGHT_SPOT, Diffuse=(1, 1, 1, 1), Direction=(0, 0, 1), Range=10.0, Attenuation0=1.0,
            Theta=0.5, Phi=1.0)
INVALIDCALL = 0x8876086C


@pytest.fixture
def dev():
    with Device(32, 32, device="software") as device:
        device.SetFVF(FVF)
        device.SetLight(0, D3DLIGHT9(**SPOT))
        device.LightEnable(0, d3d9.TRUE)
        device.SetMaterial(D3DMATERIAL9(Diffuse=(1, 1, 1, 1)))
        yield device


def triangle(n=3):
    v = d3d9.vertex_array(FVF, n)
    v["position"] = [(-1.0 + i % 3, -1.0 + (i % 3 == 1) * 2, 0.5) for i in range(n)]
    v["normal"] = (0, 0, -1)
    v["diffuse"] = 0xFFFFFFFF
    return v


def snapshot(device: Device):
    """Everything the Get* calls show, plus the lights at indices 0..9 (GetLight refuses unset ones)."""
    lights = []
    for i in range(10):
        try:
            lights.append((i, device.GetLight(i), device.GetLightEnable(i)))
        except D3DError:
            pass
    return ([device.GetRenderState(s) for s in d3d9.constants.RENDER_STATES],
            [device.GetTransform(t).tolist() for t in (d3d9.D3DTS_WORLD, d3d9.D3DTS_VIEW, d3d9.D3DTS_PROJECTION)],
            lights, device.GetMaterial(), device.GetFVF())


def in_scene(draw):
    def call(device):
        device.BeginScene()
        try:
            draw(device)
        finally:
            device.EndScene()
    return call


def dip(primitive_count=1, indices=(0, 1, 2), min_index=0, num=3, fmt=d3d9.D3DFMT_INDEX16, vertices=None,
        stride=28, kind=d3d9.D3DPT_TRIANGLELIST):
    return lambda d: d.DrawIndexedPrimitiveUP(kind, min_index, num, primitive_count, indices, fmt,
                                              triangle() if vertices is None else vertices, stride)


def dp(primitive_count=1, vertices=None, stride=28, kind=d3d9.D3DPT_TRIANGLELIST):
    return lambda d: d.DrawPrimitiveUP(kind, primitive_count, triangle() if vertices is None else vertices, stride)


def nan_position():
    v = triangle()
    v["position"][2, 1] = np.nan
    return v


def nan_vertex(k, n=4):
    v = triangle(n)
    v["position"][k, 1] = np.nan
    return v


def with_nan_at_1_2():
    m = np.identity(4)
    m[1, 2] = math.nan
    return m


def eight_lights(device):
    for i in range(1, 8):
        device.LightEnable(i, True)


def scaled_world_and_view(scale):
    def prepare(device):
        device.SetTransform(d3d9.D3DTS_WORLD, d3d9.D3DXMatrixScaling(scale, scale, scale))
        device.SetTransform(d3d9.D3DTS_VIEW, d3d9.D3DXMatrixScaling(scale, scale, scale))
    return prepare


# Draws that D3D9 refuses inside BeginScene/EndScene: (id, draw, what the message starts with).
DRAW_CASES = [
    ("stride_smaller_than_the_vertex", dp(stride=24), "DrawPrimitiveUP: stride: must be the FVF's vertex size, 28"),
    ("stride_larger_than_the_vertex", dip(stride=32), "DrawIndexedPrimitiveUP: stride: "),
    # a wrong primitive_count is named, with its arithmetic (bug: the message blamed vertex_data/index_data
    # and said only "the draw reads 6", leaving the student to guess which argument was wrong)
    ("too_few_vertices_list", dp(primitive_count=2), "DrawPrimitiveUP: primitive_count: 2 triangles of a "
     "trianglelist read 6 vertices; vertex_data holds 3 vertices of 28 bytes"),
    ("too_few_vertices_strip", dp(primitive_count=3, vertices=triangle(4), kind=d3d9.D3DPT_TRIANGLESTRIP),
     "DrawPrimitiveUP: primitive_count: 3 triangles of a trianglestrip read 5 vertices; vertex_data holds 4 "
     "vertices of 28 bytes"),
    ("too_few_indices", dip(primitive_count=2),
     "DrawIndexedPrimitiveUP: primitive_count: 2 triangles of a trianglelist read 6 indices; index_data holds 3"),
    ("index_past_num_vertices", dip(indices=(0, 1, 3)),
     "DrawIndexedPrimitiveUP: index_data: index_data[2] = 3 is outside [min_vertex_index, min_vertex_index + "
     "num_vertices) = [0, 3)"),
    ("index_below_min_vertex_index", dip(indices=(0, 1, 2), min_index=1, num=2),
     "DrawIndexedPrimitiveUP: index_data: index_data[0] = 0 is outside"),
    ("vertices_short_of_min_plus_num", dip(indices=(1, 2, 3), min_index=1, num=3),
     "DrawIndexedPrimitiveUP: vertex_data: vertex_data holds 3 vertices of 28 bytes; min_vertex_index + "
     "num_vertices = 4"),
    ("index32", dip(fmt=102), "DrawIndexedPrimitiveUP: index_format: must be D3DFMT_INDEX16 (101)"),
    ("line_list_is_not_modelled", dp(kind=2), "DrawPrimitiveUP: type: "),
    ("zero_primitives", dp(primitive_count=0), "DrawPrimitiveUP: primitive_count: "),
    ("index_beyond_16_bits", dip(indices=(0, 1, 70000), num=3),
     "DrawIndexedPrimitiveUP: index_data: index_data[2] = 70000"),
    ("float_indices", dip(indices=(0.0, 1.0, 2.0)), "DrawIndexedPrimitiveUP: index_data: must hold integers"),
    ("nan_vertex_position", dp(vertices=nan_position()),
     'DrawPrimitiveUP: vertex_data["position"][2][1]: must be a finite 32-bit float, got nan'),
    # the vertex is named as the caller counts it, from 0 of vertex_data, not of min_vertex_index
    ("nan_vertex_after_min_vertex_index", dip(indices=(1, 2, 3), min_index=1, num=3, vertices=nan_vertex(3)),
     'DrawIndexedPrimitiveUP: vertex_data["position"][3][1]: must be a finite 32-bit float, got nan'),
    ("vertices_as_a_list", dp(vertices=[(0, 0, 0)] * 3), "DrawPrimitiveUP: vertex_data: must be a vertex_array"),
]

# (id, accepted calls first or None, the refused call, what the message starts with).
CASES = [
    ("light_negative_range", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Range": -1.0})),
     "SetLight: light.Range: "),
    ("light_range_above_sqrt_flt_max", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Range": 2e19})),
     "SetLight: light.Range: "),
    ("attenuation_that_float32_makes_zero", None,
     lambda d: d.SetLight(1, D3DLIGHT9(Type=d3d9.D3DLIGHT_POINT, Range=5.0, Attenuation0=1e-46)),
     "SetLight: light.Attenuation0: attenuation0, attenuation1 and attenuation2 are all zero"),
    ("point_light_all_attenuations_zero", None,
     lambda d: d.SetLight(1, D3DLIGHT9(Type=d3d9.D3DLIGHT_POINT, Range=5.0)),
     "SetLight: light.Attenuation0: attenuation0, attenuation1 and attenuation2 are all zero"),
    ("negative_attenuation", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Attenuation1": -0.5})),
     "SetLight: light.Attenuation1: "),
    ("spot_phi_below_theta", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Theta": 0.8, "Phi": 0.5})),
     "SetLight: light.Phi: must be >= theta"),
    ("spot_phi_above_pi", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Phi": math.pi + 1e-6})),
     "SetLight: light.Phi: "),
    ("spot_negative_theta", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Theta": -0.1})),
     "SetLight: light.Theta: "),
    ("directional_zero_direction", None, lambda d: d.SetLight(1, D3DLIGHT9(Type=d3d9.D3DLIGHT_DIRECTIONAL)),
     "SetLight: light.Direction: "),
    ("spot_zero_direction", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Direction": (0, 0, 0)})),
     "SetLight: light.Direction: "),
    ("nan_colour", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Diffuse": (1, math.nan, 1, 1)})),
     "SetLight: light.Diffuse[1]: "),
    ("infinite_position", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Position": (0, math.inf, 0)})),
     "SetLight: light.Position[1]: "),
    ("zeroed_struct_has_no_type", None, lambda d: d.SetLight(1, D3DLIGHT9()), "SetLight: light.Type: "),
    ("unknown_light_type", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Type": 4})), "SetLight: light.Type: "),
    ("three_component_colour", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Diffuse": (1, 1, 1)})),
     "SetLight: light.Diffuse: must be an array of 4 numbers"),
    ("light_not_a_struct", None, lambda d: d.SetLight(1, SPOT), "SetLight: light: must be a D3DLIGHT9"),
    # the device's own type checks, before the shared rules (bug: a string reaching float() as a
    # ValueError with no call or field named, or "5" taken as 5)
    ("range_as_a_string", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Range": "5"})),
     "SetLight: light.Range: must be a number, got str"),
    ("colour_as_a_0d_array", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Diffuse": np.float32(1.0)})),
     "SetLight: light.Diffuse: must be an array of 4 numbers"),
    ("position_as_a_column", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Position": np.zeros((3, 1))})),
     "SetLight: light.Position: must be an array of 3 numbers"),
    ("colour_component_as_a_string", None, lambda d: d.SetLight(1, D3DLIGHT9(**{**SPOT, "Diffuse": (1, "x", 1, 1)})),
     "SetLight: light.Diffuse[1]: must be a number, got str"),
    ("material_power_as_a_bool", None, lambda d: d.SetMaterial(D3DMATERIAL9(Power=True)),
     "SetMaterial: material.Power: must be a number, got bool"),
    ("matrix_of_strings", None, lambda d: d.SetTransform(d3d9.D3DTS_WORLD, [["1"] * 4] * 4),
     "SetTransform: matrix: must be 4 rows"),
    ("clear_z_as_a_string", None, lambda d: d.Clear(0, None, d3d9.D3DCLEAR_ZBUFFER, 0, "1", 0),
     "Clear: z: must be a number, got str"),
    ("negative_light_index", None, lambda d: d.SetLight(-1, D3DLIGHT9(**SPOT)), "SetLight: index: "),
    ("ninth_enabled_light", eight_lights, lambda d: d.LightEnable(8, True),
     "LightEnable: index: would enable a ninth light (8; lights 0 1 2 3 4 5 6 7 are on)"),
    ("enable_not_a_bool", None, lambda d: d.LightEnable(0, 2), "LightEnable: enable: "),
    ("get_unset_light", None, lambda d: d.GetLight(5), "GetLight: index: no light at index 5"),
    ("get_unset_light_enable", None, lambda d: d.GetLightEnable(5), "GetLightEnable: index: "),
    ("material_nan_power", None, lambda d: d.SetMaterial(D3DMATERIAL9(Power=math.nan)),
     "SetMaterial: material.Power: "),
    ("material_infinite_colour", None, lambda d: d.SetMaterial(D3DMATERIAL9(Emissive=(0, 0, math.inf, 1))),
     "SetMaterial: material.Emissive[2]: "),
    ("material_not_a_struct", None, lambda d: d.SetMaterial((1, 1, 1, 1)), "SetMaterial: material: "),
    ("unknown_render_state", None, lambda d: d.SetRenderState(27, 1),
     "SetRenderState: state: unknown render state 27"),
    ("unknown_shade_mode", None, lambda d: d.SetRenderState(d3d9.D3DRS_SHADEMODE, 7),
     "SetRenderState: D3DRS_SHADEMODE: must be D3DSHADE_FLAT (1), D3DSHADE_GOURAUD (2), D3DSHADE_PHONG (3)"),
    ("bool_state_given_2", None, lambda d: d.SetRenderState(d3d9.D3DRS_LIGHTING, 2),
     "SetRenderState: D3DRS_LIGHTING: "),
    ("zbuffer_usew_is_not_modelled", None, lambda d: d.SetRenderState(d3d9.D3DRS_ZENABLE, 2),
     "SetRenderState: D3DRS_ZENABLE: "),
    ("ambient_beyond_a_dword", None, lambda d: d.SetRenderState(d3d9.D3DRS_AMBIENT, 0x1_0000_0000),
     "SetRenderState: D3DRS_AMBIENT: must be a D3DCOLOR"),
    ("float_state_value", None, lambda d: d.SetRenderState(d3d9.D3DRS_CULLMODE, 1.0),
     "SetRenderState: D3DRS_CULLMODE: "),
    ("get_unknown_render_state", None, lambda d: d.GetRenderState(27), "GetRenderState: state: "),
    ("unknown_transform", None, lambda d: d.SetTransform(16, np.identity(4)), "SetTransform: state: "),
    ("nan_in_matrix", None, lambda d: d.SetTransform(d3d9.D3DTS_VIEW, with_nan_at_1_2()),
     "SetTransform: matrix[1][2]: "),
    ("3x3_matrix", None, lambda d: d.SetTransform(d3d9.D3DTS_WORLD, np.identity(3)),
     "SetTransform: matrix: must be 4 rows"),
    ("fvf_with_textures", None, lambda d: d.SetFVF(d3d9.D3DFVF_XYZ | 0x100), "SetFVF: fvf: "),
    ("fvf_without_position", None, lambda d: d.SetFVF(d3d9.D3DFVF_NORMAL | d3d9.D3DFVF_DIFFUSE), "SetFVF: fvf: "),
    ("clear_rects", None, lambda d: d.Clear(1, [(0, 0, 4, 4)], d3d9.D3DCLEAR_TARGET, 0, 1.0, 0), "Clear: rects: "),
    ("clear_count_without_rects", None, lambda d: d.Clear(1, None, d3d9.D3DCLEAR_TARGET, 0, 1.0, 0),
     "Clear: count: "),
    ("clear_no_flags", None, lambda d: d.Clear(0, None, 0, 0, 1.0, 0), "Clear: flags: "),
    ("clear_stencil_without_stencil_buffer", None, lambda d: d.Clear(0, None, 4, 0, 1.0, 0), "Clear: flags: "),
    ("clear_z_above_1", None, lambda d: d.Clear(0, None, d3d9.D3DCLEAR_ZBUFFER, 0, 1.5, 0), "Clear: z: "),
    # a NumPy array where a number belongs: its repr has newlines, the message none
    ("clear_colour_as_a_column", None, lambda d: d.Clear(0, None, d3d9.D3DCLEAR_TARGET, np.ones((2, 1), int), 1.0, 0),
     "Clear: color: must be a D3DCOLOR integer 0x00000000..0xFFFFFFFF, got array([[1], [1]])"),
    ("light_enable_with_an_array", None, lambda d: d.LightEnable(0, np.ones((2, 2))), "LightEnable: enable: "),
    ("clear_colour_negative", None, lambda d: d.Clear(0, None, d3d9.D3DCLEAR_TARGET, -1, 1.0, 0), "Clear: color: "),
    ("partial_clear_after_draws", lambda d: (d.BeginScene(), dp()(d)),
     lambda d: d.Clear(0, None, d3d9.D3DCLEAR_TARGET, 0, 1.0, 0), "Clear: flags: after draws"),
    ("begin_scene_twice", lambda d: d.BeginScene(), lambda d: d.BeginScene(), "BeginScene: already inside"),
    ("end_scene_without_begin", None, lambda d: d.EndScene(), "EndScene: without BeginScene"),
    ("present_inside_scene", lambda d: d.BeginScene(), lambda d: d.Present(), "Present: inside BeginScene/EndScene"),
    ("draw_outside_scene", None, dp(), "DrawPrimitiveUP: outside BeginScene/EndScene"),
    ("indexed_draw_outside_scene", None, dip(), "DrawIndexedPrimitiveUP: outside BeginScene/EndScene"),
    ("world_view_overflows_float32", scaled_world_and_view(1e30), in_scene(dp()),
     "DrawPrimitiveUP: D3DTS_WORLD·D3DTS_VIEW: World·View overflows 32-bit floats"),
    *[(name, None, in_scene(draw), message) for name, draw, message in DRAW_CASES],
]


@pytest.mark.parametrize("prepare, call, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_refused_call_raises_d3derror_and_changes_nothing(dev, prepare, call, message):
    if prepare is not None:
        prepare(dev)
    before = snapshot(dev)
    with pytest.raises(D3DError) as exc:
        call(dev)
    e = exc.value
    assert e.hresult == INVALIDCALL
    assert str(e).startswith(message) and "\n" not in str(e), str(e)
    assert snapshot(dev) == before


def test_refused_draws_record_nothing(dev):
    """A draw that raises is not in the frame: only the accepted one is presented."""
    dev.BeginScene()
    for _, draw, _ in DRAW_CASES:
        with pytest.raises(D3DError):
            draw(dev)
    dp()(dev)
    dev.EndScene()
    dev.Present()
    assert len(dev.scene().items) == 1


def test_draw_without_a_vertex_format():
    with Device(8, 8, device="software") as device:
        assert device.GetFVF() == 0
        device.BeginScene()
        with pytest.raises(D3DError, match="^DrawPrimitiveUP: no vertex format: call SetFVF first$"):
            dp()(device)


def test_state_survives_a_refused_light_at_an_enabled_index(dev):
    dev.SetLight(0, D3DLIGHT9(**{**SPOT, "Range": 99.0}))
    with pytest.raises(D3DError):
        dev.SetLight(0, D3DLIGHT9(**{**SPOT, "Phi": 0.1}))
    assert dev.GetLight(0).Range == 99.0 and dev.GetLightEnable(0) is True


def test_device_size_is_checked_like_a_scene_target():
    with pytest.raises(D3DError, match=r"^Device: width: must be an integer in 1\.\.16384, got 0$"):
        Device(0, 32)


# --- one rule, one home: the loader and the device refuse the same lights, with the same words --------

FIELD = st.sampled_from([0.0, 1.0, -1.0, 0.5, 2.0, math.pi, math.pi + 0.01, 1e19, 1e39, math.nan, math.inf, -0.0])
VEC = st.sampled_from([(0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, -2.0, 0.5), (0.0, math.nan, 0.0)])
COLOUR = st.sampled_from([(1.0, 1.0, 1.0, 1.0), (0.0, 0.0, 0.0, 0.0), (1.0, math.inf, 0.0, 1.0)])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from([1, 2, 3]), diffuse=COLOUR, position=VEC, direction=VEC, rng=FIELD, falloff=FIELD,
       a0=FIELD, a1=FIELD, a2=FIELD, theta=FIELD, phi=FIELD)
def test_device_and_loader_refuse_the_same_lights(dev, kind, diffuse, position, direction, rng, falloff, a0, a1,
                                                  a2, theta, phi):
    light = D3DLIGHT9(Type=kind, Diffuse=diffuse, Position=position, Direction=direction, Range=rng,
                      Falloff=falloff, Attenuation0=a0, Attenuation1=a1, Attenuation2=a2, Theta=theta, Phi=phi)
    table = {"type": {1: "point", 2: "spot", 3: "directional"}[kind], "diffuse": list(diffuse),
             "position": list(position), "direction": list(direction), "range": rng, "falloff": falloff,
             "attenuation0": a0, "attenuation1": a1, "attenuation2": a2, "theta": theta, "phi": phi,
             "enabled": False}
    try:
        parse_scene({"light": [table]}, "s.toml")
        loader = None
    except SceneError as e:
        loader = e.message
    try:
        dev.SetLight(3, light)
        device = None
    except D3DError as e:
        device = e.message
    assert device == loader
