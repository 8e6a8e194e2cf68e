"""The reference's D3D9 vertex lighting against numbers worked out by hand from the D3D9 formulas
(../shared/spec/d3d9-lighting.md). View = identity unless said, so view space = world space: the eye
at the origin looking along +z, and a surface at z > 0 facing the eye has N = (0, 0, -1)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from app.d3d import FVF, Light, Material, RenderState
from app.reference.lighting import shade, vertex_colors, view_lights, view_space
from app.scene import parse_scene

I4 = np.identity(4)
FACING = np.array([[0.0, 0.0, -1.0]])          # normal toward the eye
AT5 = np.array([[0.0, 0.0, 5.0]])              # a point 5 units in front of the eye
NO_COLOURS = FVF(normal=True)
WHITE_MAT = Material(diffuse=(1.0, 1.0, 1.0, 1.0))


def lit(lights, material=WHITE_MAT, P=AT5, N=FACING, c1=None, c2=None, fvf=NO_COLOURS, **state):
    """(colour0, colour1) of one point, lights given as D3DLIGHT9 in view space."""
    st = RenderState(**state)
    c0, c1_out = shade(P, N, c1, c2, fvf, st, material, view_lights(lights, I4))
    return c0[0], c1_out[0]


def sun(**kw):
    """A directional light shining along +z (into the screen): straight onto a facing surface."""
    base = dict(type="directional", direction=(0.0, 0.0, 1.0), diffuse=(1.0, 1.0, 1.0, 1.0))
    base.update(kw)
    return Light(**base)


def lamp(**kw):
    base = dict(type="point", position=(0.0, 0.0, 1.0), diffuse=(1.0, 1.0, 1.0, 1.0), range=100.0,
                attenuation0=1.0)
    base.update(kw)
    return Light(**base)


# --- diffuse, directional -----------------------------------------------------------------------------

def test_directional_straight_on_gives_cd_times_ld():
    mat = Material(diffuse=(0.5, 0.6, 0.8, 0.7))
    c0, _ = lit([sun(diffuse=(0.8, 0.5, 1.0, 1.0))], mat)
    np.testing.assert_allclose(c0, [0.4, 0.3, 0.8, 0.7])   # alpha = Cd.a


def test_directional_at_sixty_degrees_gives_half():
    # Light travelling along (sin60, 0, cos60): L = -dir, N·L = cos60 = 0.5.
    d = (math.sin(math.radians(60)), 0.0, math.cos(math.radians(60)))
    c0, _ = lit([sun(direction=d)])
    np.testing.assert_allclose(c0[:3], [0.5, 0.5, 0.5])


def test_direction_is_normalised_and_back_faces_get_no_diffuse():
    c0, _ = lit([sun(direction=(0.0, 0.0, 7.0))])
    np.testing.assert_allclose(c0[:3], [1.0, 1.0, 1.0])
    back, _ = lit([sun(direction=(0.0, 0.0, -1.0))])
    np.testing.assert_allclose(back[:3], [0.0, 0.0, 0.0])


def test_light_ambient_is_not_multiplied_by_n_dot_l():
    mat = Material(ambient=(0.5, 0.5, 0.5, 1.0))
    c0, _ = lit([sun(direction=(0.0, 0.0, -1.0), ambient=(0.4, 0.2, 0.6, 1.0))], mat)   # back-lit
    np.testing.assert_allclose(c0[:3], [0.2, 0.1, 0.3])


def test_global_ambient_and_emissive():
    mat = Material(ambient=(0.5, 1.0, 0.25, 1.0), emissive=(0.1, 0.2, 0.3, 0.0))
    c0, _ = lit([], mat, ambient=0x00402010)
    ga = np.array([0x40, 0x20, 0x10]) / 255.0
    np.testing.assert_allclose(c0[:3], [0.1 + 0.5 * ga[0], 0.2 + 1.0 * ga[1], 0.3 + 0.25 * ga[2]])


# --- point and spot -----------------------------------------------------------------------------------

def test_point_light_attenuation():
    # Lamp at z=1, point at z=5: d = 4, L = (0,0,-1), N·L = 1; Atten = 1/(1 + 0.5*4 + 0.25*16) = 1/7.
    c0, _ = lit([lamp(attenuation0=1.0, attenuation1=0.5, attenuation2=0.25)])
    np.testing.assert_allclose(c0[:3], [1 / 7] * 3)


def test_range_is_a_hard_cut_without_fade():
    kw = dict(attenuation0=1.0, attenuation1=0.5, attenuation2=0.25, ambient=(0.3, 0.3, 0.3, 1.0))
    mat = Material(diffuse=(1.0, 1.0, 1.0, 1.0), ambient=(1.0, 1.0, 1.0, 1.0))
    inside, _ = lit([lamp(range=4.01, **kw)], mat)
    outside, _ = lit([lamp(range=3.99, **kw)], mat)
    np.testing.assert_allclose(inside[:3], [(1.0 + 0.3) / 7] * 3)      # no fade just inside
    np.testing.assert_allclose(outside[:3], [0.0, 0.0, 0.0])             # ambient is cut too


def spot(angle_off_axis, theta=0.5, phi=1.0, falloff=1.0):
    """A spot at the origin pointing at (0, 0, 5); the lit point sits `angle_off_axis` radians off
    its axis at distance 5, facing the light (N = -L) so N·L = 1."""
    P = np.array([[5 * math.sin(angle_off_axis), 0.0, 5 * math.cos(angle_off_axis)]])
    N = -P / 5.0
    lt = Light(type="spot", position=(0.0, 0.0, 0.0), direction=(0.0, 0.0, 1.0),
               diffuse=(1.0, 1.0, 1.0, 1.0), range=100.0, attenuation0=1.0, theta=theta, phi=phi,
               falloff=falloff)
    c0, _ = lit([lt], P=P, N=N)
    return c0[0]


def test_spot_inside_outside_and_between_cones():
    # theta = 0.5 and phi = 1.0 are FULL angles: inner cone edge at 0.25 rad, outer at 0.5 rad.
    assert spot(0.0) == pytest.approx(1.0)
    assert spot(0.2) == pytest.approx(1.0)
    assert spot(0.55) == 0.0
    rho, ct, cp = math.cos(0.375), math.cos(0.25), math.cos(0.5)
    assert spot(0.375, falloff=1.0) == pytest.approx((rho - cp) / (ct - cp))
    assert spot(0.375, falloff=2.0) == pytest.approx(((rho - cp) / (ct - cp)) ** 2)
    assert 0.0 < spot(0.375, falloff=2.0) < spot(0.375, falloff=1.0) < 1.0


def test_spot_with_theta_equal_phi_has_a_hard_edge():
    assert spot(0.29, theta=0.6, phi=0.6) == pytest.approx(1.0)
    assert spot(0.31, theta=0.6, phi=0.6) == 0.0
    assert np.isfinite(spot(0.3, theta=0.6, phi=0.6))


# --- specular -----------------------------------------------------------------------------------------

SPEC_MAT = Material(specular=(1.0, 1.0, 1.0, 1.0), power=4.0)
L45 = (-math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4))   # direction; L = -dir = (s, 0, -c)


def test_halfway_specular_non_local_viewer():
    # E = (0,0,-1), L 45 degrees off it: H bisects them at 22.5 degrees, N·H = cos(22.5°).
    _, c1 = lit([sun(direction=L45, specular=(1.0, 1.0, 1.0, 1.0))], SPEC_MAT,
                specularenable=True, localviewer=False)
    np.testing.assert_allclose(c1[:3], [math.cos(math.pi / 8) ** 4] * 3)


def test_reflect_specular_model_uses_e_dot_r():
    # R = 2(N·L)N - L = (-s, 0, -c): E·R = cos 45°, so the factor is cos(45°)^4 = 1/4.
    _, c1 = lit([sun(direction=L45, specular=(1.0, 1.0, 1.0, 1.0))], SPEC_MAT,
                specularenable=True, localviewer=False, specular_model="reflect")
    np.testing.assert_allclose(c1[:3], [0.25] * 3)


def test_local_viewer_uses_the_direction_to_the_eye():
    # P = (5, 0, 5): E = normalize(-P) is 45 degrees from the light's L = (0,0,-1); N·H = cos(22.5°).
    P = np.array([[5.0, 0.0, 5.0]])
    mat = Material(specular=(1.0, 1.0, 1.0, 1.0), power=10.0)
    light = [sun(specular=(1.0, 1.0, 1.0, 1.0))]
    _, local = lit(light, mat, P=P, specularenable=True, localviewer=True)
    _, infinite = lit(light, mat, P=P, specularenable=True, localviewer=False)
    np.testing.assert_allclose(local[:3], [math.cos(math.pi / 8) ** 10] * 3)
    np.testing.assert_allclose(infinite[:3], [1.0] * 3)


def test_specular_needs_n_dot_l_positive_and_power_zero_gives_one():
    mat = Material(specular=(0.5, 0.5, 0.5, 1.0), power=0.0)
    _, front = lit([sun(direction=L45, specular=(1.0, 1.0, 1.0, 1.0))], mat, specularenable=True)
    _, back = lit([sun(direction=(0.0, 0.0, -1.0), specular=(1.0, 1.0, 1.0, 1.0))], mat,
                  specularenable=True)
    np.testing.assert_allclose(front[:3], [0.5] * 3)
    np.testing.assert_allclose(back[:3], [0.0] * 3)


def test_specular_is_attenuated():
    mat = Material(specular=(1.0, 1.0, 1.0, 1.0), power=8.0)
    _, c1 = lit([lamp(attenuation0=2.0, specular=(1.0, 1.0, 1.0, 1.0))], mat, specularenable=True)
    np.testing.assert_allclose(c1[:3], [0.5] * 3)   # N·H = 1 on the axis, Atten = 1/2


# --- normals ------------------------------------------------------------------------------------------

def test_normals_use_the_inverse_transpose_and_normalise_only_on_request():
    world = np.diag([2.0, 1.0, 1.0, 1.0])
    n = np.array([[1.0, 1.0, 0.0]]) / math.sqrt(2.0)
    _, N = view_space(np.zeros((1, 3)), n, world, I4, normalizenormals=False)
    np.testing.assert_allclose(N, [[0.5 / math.sqrt(2.0), 1.0 / math.sqrt(2.0), 0.0]])
    _, Nn = view_space(np.zeros((1, 3)), n, world, I4, normalizenormals=True)
    np.testing.assert_allclose(Nn, [[1.0 / math.sqrt(5.0), 2.0 / math.sqrt(5.0), 0.0]])


def test_unnormalised_normal_scales_diffuse():
    long_n = np.array([[0.0, 0.0, -2.0]])
    c0, _ = lit([sun(diffuse=(0.3, 0.3, 0.3, 1.0))], N=long_n)
    np.testing.assert_allclose(c0[:3], [0.6] * 3)
    _, n = view_space(np.zeros((1, 3)), long_n, I4, I4, normalizenormals=True)
    c0n, _ = lit([sun(diffuse=(0.3, 0.3, 0.3, 1.0))], N=n)
    np.testing.assert_allclose(c0n[:3], [0.3] * 3)


def test_zero_normal_stays_zero_and_keeps_ambient():
    _, N = view_space(np.zeros((1, 3)), np.zeros((1, 3)), I4, I4, normalizenormals=True)
    assert np.all(N == 0.0)
    mat = Material(diffuse=(1.0, 1.0, 1.0, 1.0), ambient=(1.0, 1.0, 1.0, 1.0),
                   specular=(1.0, 1.0, 1.0, 1.0), power=0.0)
    c0, c1 = lit([sun(ambient=(0.25, 0.25, 0.25, 1.0), specular=(1.0, 1.0, 1.0, 1.0))], mat, N=N,
                 specularenable=True)
    np.testing.assert_allclose(c0[:3], [0.25] * 3)
    np.testing.assert_allclose(c1[:3], [0.0] * 3)


def scene_with(fvf, extra_state="", normals=True, diffuse=None, specular=None, material=None, lights=None):
    """A one-triangle scene as a parsed TOML table (positions at z = 5, facing the eye)."""
    draw = {"fvf": fvf, "positions": [[-1.0, -1.0, 5.0], [-1.0, 1.0, 5.0], [1.0, -1.0, 5.0]]}
    if normals:
        draw["normals"] = [[0.0, 0.0, -1.0]] * 3
    if diffuse is not None:
        draw["diffuse"] = [diffuse] * 3
    if specular is not None:
        draw["specular"] = [specular] * 3
    data = {"render_state": dict(extra_state or {}), "draw": [draw],
            "material": material or {"diffuse": [1.0, 1.0, 1.0, 1.0]},
            "light": lights if lights is not None else [{"type": "directional", "direction": [0.0, 0.0, 1.0],
                                                         "diffuse": [1.0, 1.0, 1.0, 1.0]}]}
    return parse_scene(data, "test.toml")


def colors(scene):
    return vertex_colors(scene, scene.items[0])


def test_no_normal_in_the_format_means_no_diffuse_but_ambient():
    sc = scene_with("xyz", normals=False, material={"diffuse": [1.0, 1.0, 1.0, 1.0],
                                                    "ambient": [1.0, 1.0, 1.0, 1.0]},
                    lights=[{"type": "directional", "direction": [0.0, 0.0, 1.0],
                             "diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.2, 0.2, 0.2, 1.0]}])
    c0, _ = colors(sc)
    np.testing.assert_allclose(c0[:, :3], 0.2)


# --- colour sources -----------------------------------------------------------------------------------

def test_diffuse_from_color1_by_default_as_d3dcolor_bytes():
    c0, _ = colors(scene_with("xyz|normal|diffuse", diffuse=0x80336699))
    np.testing.assert_allclose(c0[0], [0x33 / 255, 0x66 / 255, 0x99 / 255, 0x80 / 255])


def test_missing_vertex_colour_falls_back_to_the_material():
    mat = {"diffuse": [0.25, 0.5, 0.75, 1.0]}
    c0, _ = colors(scene_with("xyz|normal", material=mat))                       # no COLOR1
    np.testing.assert_allclose(c0[0], [0.25, 0.5, 0.75, 1.0])
    c0, _ = colors(scene_with("xyz|normal|diffuse", diffuse=0xFFFFFFFF, material=mat,
                              extra_state={"colorvertex": False}))              # COLORVERTEX off
    np.testing.assert_allclose(c0[0], [0.25, 0.5, 0.75, 1.0])
    c0, _ = colors(scene_with("xyz|normal|diffuse", diffuse=0xFF000000, material=mat,
                              extra_state={"diffusematerialsource": "color2"}))  # no COLOR2
    np.testing.assert_allclose(c0[0], [0.25, 0.5, 0.75, 1.0])


def test_ambient_emissive_and_specular_sources():
    lights = [{"type": "directional", "direction": [0.0, 0.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0],
               "specular": [1.0, 1.0, 1.0, 1.0]}]
    mat = {"power": 0.0}
    sc = scene_with("xyz|normal|diffuse|specular", diffuse=0xFF400000, specular=0xFF002000,
                    material=mat, lights=lights,
                    extra_state={"ambientmaterialsource": "color1", "emissivematerialsource": "color2",
                                 "specularmaterialsource": "color1", "specularenable": True})
    c0, c1 = colors(sc)
    # colour0 = Ce (COLOR2) + Ca (COLOR1) * La; Cd = COLOR1 but the light has no diffuse.
    np.testing.assert_allclose(c0[0, :3], [0x40 / 255, 0x20 / 255, 0.0])
    np.testing.assert_allclose(c1[0, :3], [0x40 / 255, 0.0, 0.0])         # Cs = COLOR1, factor 1


# --- states -------------------------------------------------------------------------------------------

def test_lighting_off_passes_vertex_colours_or_white():
    c0, c1 = colors(scene_with("xyz|diffuse|specular", normals=False, diffuse=0xFF102030,
                               specular=0xFF405060, extra_state={"lighting": False}))
    np.testing.assert_allclose(c0[0], [0x10 / 255, 0x20 / 255, 0x30 / 255, 1.0])
    np.testing.assert_allclose(c1[0], [0x40 / 255, 0x50 / 255, 0x60 / 255, 1.0])
    c0, c1 = colors(scene_with("xyz", normals=False, extra_state={"lighting": False}))
    np.testing.assert_allclose(c0[0], [1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(c1[0], [0.0, 0.0, 0.0, 0.0])


def test_specular_enable_off_gives_the_unlit_vertex_specular():
    lights = [{"type": "directional", "direction": [0.0, 0.0, 1.0], "specular": [1.0, 1.0, 1.0, 1.0]}]
    mat = {"specular": [1.0, 1.0, 1.0, 1.0]}
    _, c1 = colors(scene_with("xyz|normal|specular", specular=0xFF204060, material=mat, lights=lights,
                              extra_state={"specularmaterialsource": "material"}))
    np.testing.assert_allclose(c1[0, :3], [0x20 / 255, 0x40 / 255, 0x60 / 255])
    _, c1 = colors(scene_with("xyz|normal", material=mat, lights=lights))
    np.testing.assert_allclose(c1[0], [0.0, 0.0, 0.0, 0.0])
    _, c1 = colors(scene_with("xyz|normal", material=mat, lights=lights,
                              extra_state={"specularenable": True}))
    np.testing.assert_allclose(c1[0, :3], [1.0, 1.0, 1.0])


def test_lights_combine_once_then_saturate():
    # +1.0 and -0.6 diffuse: the sum 0.4 is saturated once (per-light clamping would give 1.0).
    c0, _ = lit([sun(diffuse=(1.0, 1.0, 1.0, 1.0)), sun(diffuse=(-0.6, -0.6, -0.6, 1.0))])
    np.testing.assert_allclose(c0[:3], [0.4] * 3)
    c0, _ = lit([sun(diffuse=(0.8, 0.8, 0.8, 1.0)), sun(diffuse=(0.8, 0.8, 0.8, 1.0))])
    np.testing.assert_allclose(c0[:3], [1.0] * 3)
    mat = Material(diffuse=(1.0, 1.0, 1.0, 1.0), emissive=(0.6, 0.6, 0.6, 0.0))
    c0, _ = lit([sun(diffuse=(0.6, 0.6, 0.6, 1.0))], mat)
    np.testing.assert_allclose(c0[:3], [1.0] * 3)


def test_lights_move_to_view_space_by_view_only():
    # View translates by +10 in z: a lamp at world z=-9 is at view z=1, 4 units from a point at 5.
    view = np.identity(4)
    view[3, 2] = 10.0
    vl = view_lights([lamp(position=(0.0, 0.0, -9.0), attenuation0=0.0, attenuation1=1.0)], view)
    np.testing.assert_allclose(vl[0].position, [0.0, 0.0, 1.0])
    c0, _ = shade(AT5, FACING, None, None, NO_COLOURS, RenderState(), WHITE_MAT, vl)
    np.testing.assert_allclose(c0[0, :3], [0.25] * 3)


def test_light_exactly_at_a_vertex_with_attenuation0_zero_never_gives_nan():
    # d = 0: Atten = 1/(0 + 0.125·0) = +inf and L = 0. D3D9 multiplies 0·inf as 0, so only the
    # channels where Ca·La > 0 saturate: colour0 = (1, Ce.g, 1); N·L = 0 gives no diffuse or specular.
    mat = Material(diffuse=(1.0, 1.0, 1.0, 1.0), ambient=(1.0, 1.0, 1.0, 1.0),
                   specular=(1.0, 1.0, 1.0, 1.0), emissive=(0.0, 0.1, 0.0, 0.0), power=10.0)
    light = lamp(position=(0.0, 0.0, 5.0), attenuation0=0.0, attenuation1=0.125,
                 ambient=(0.1, 0.0, 0.05, 1.0), specular=(1.0, 1.0, 1.0, 1.0))
    c0, c1 = lit([light], mat, specularenable=True)
    np.testing.assert_allclose(c0, [1.0, 0.1, 1.0, 1.0])
    np.testing.assert_allclose(c1, [0.0, 0.0, 0.0, 1.0])      # colour1.a is Cs.a
