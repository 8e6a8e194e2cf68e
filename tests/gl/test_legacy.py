"""The legacy path: GL's fixed-function pipeline as the obvious D3D9 port uses it (app/plan/legacy.py).

What is shown here:
- every shipped scene renders through glLight & co without a GL error, covering the pixels the GLSL
  path covers (the matrices, y mirror, half-pixel shift, z range and culling carry over);
- on scenes that use only what GL can express, the legacy frame agrees with the GLSL frame within
  TOLERANCE: coverage as GL against the reference (at most 0.01% of pixels), at most MAX_LSB per
  channel and a mean under MEAN_LSB (measured on Mesa 22.3.6 llvmpipe: max 1, mean below 0.001);
  wireframe and point fill agree but for lines and points on pixel ties;
- for each thing GL cannot express, the difference it makes, and that it is that thing: the legacy
  frame equals, within TOLERANCE, the GLSL frame of the scene with that one state said the GL way
  (Range gone, Power 128, the material instead of the vertex colour, gouraud, halfway), while it
  differs from the GLSL frame of the scene itself. The spot's inner cone is checked against the spot
  factors worked out here by hand. Run with -s to see the measured differences.

The compatibility-profile context is the legacy path's own; without one (another Mesa) the tests that
need it skip with the reason.
"""
from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from app.compare.agreement import COVERAGE_TOLERANCE
from app.d3d import FVF
from app.diagnostics import explain
from app.diagnostics.legacy import losses
from app.plan import legacy as L
from app.plan.options import DrawOptions
from app.gl.contexts import ContextError, create_compat_context, make_current
from app.resources import ROOT, shipped_scenes
from app.scene import frame_draws, load_scene, parse_scene

MAX_LSB = 2
MEAN_LSB = 0.02
MAX_RANGE = 1.8e19          # sqrt(FLT_MAX) rounded down: a Range that cuts nothing


# --- fixtures and helpers --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def compat():
    try:
        ctx = create_compat_context(device="software")
    except ContextError as e:
        pytest.skip(f"no compatibility-profile context for the legacy path: {e}")
    yield ctx
    ctx.release()


@pytest.fixture(scope="module")
def legacy(compat):
    from app.gl.legacy_renderer import LegacyRenderer
    try:
        r = LegacyRenderer(compat)
    except ContextError as e:
        pytest.skip(str(e))
    yield r
    r.release()


def differences(legacy_frame, glsl_frame) -> dict:
    """Coverage mismatches and the channel differences (rgb) over the pixels both cover."""
    (a, ca), (b, cb) = legacy_frame, glsl_frame
    both = ca & cb
    d = np.abs(a.astype(int) - b.astype(int))[..., :3][both]
    return {"coverage_mismatch": int(np.count_nonzero(ca != cb)), "pixels": int(both.sum()),
            "max": int(d.max(initial=0)), "mean": float(d.mean()) if d.size else 0.0,
            "over_1lsb": int(np.count_nonzero(d.max(axis=1) > 1)) if d.size else 0}


def frames(legacy, glsl, scene, glsl_scene=None):
    """(legacy frame, GLSL frame), each (image, coverage)."""
    return legacy.render_with_coverage(scene)[:2], glsl.render_with_coverage(glsl_scene or scene)[:2]


def assert_close(d: dict, total_pixels: int):
    assert d["pixels"] > 0, "nothing drawn"
    assert d["coverage_mismatch"] <= COVERAGE_TOLERANCE * total_pixels, d
    assert d["max"] <= MAX_LSB and d["mean"] <= MEAN_LSB, d


SUN = {"type": "directional", "diffuse": [0.9, 0.8, 0.6, 1.0], "specular": [0.7, 0.7, 0.7, 1.0],
       "ambient": [0.1, 0.1, 0.15, 1.0], "direction": [0.3, -1.0, 0.6]}
POINT = {"type": "point", "diffuse": [1.0, 0.7, 0.4, 1.0], "specular": [1.0, 1.0, 1.0, 1.0],
         "ambient": [0.05, 0.05, 0.05, 1.0], "position": [220.0, 120.0, 300.0], "range": 260.0,
         "attenuation0": 0.4, "attenuation1": 0.002, "attenuation2": 0.00002}
SPOT = {"type": "spot", "diffuse": [0.5, 0.8, 1.0, 1.0], "specular": [1.0, 1.0, 1.0, 1.0],
        "position": [256.0, 300.0, 256.0], "direction": [0.0, -1.0, 0.1], "range": MAX_RANGE,
        "attenuation0": 1.0, "theta": 0.5, "phi": 1.0, "falloff": 1.0}
SIZE = (320, 240)


def terrain(lights=(SUN,), state=None, material=None):
    """A 32x32 block over waves, seen from above at an angle, with vertex colours (a gradient)."""
    return parse_scene({
        "target": {"width": SIZE[0], "height": SIZE[1], "clear": 0xFF283040},
        "camera": {"eye": [256.0, 420.0, -260.0], "at": [256.0, 0.0, 256.0], "fov_y": 50.0, "near": 10.0,
                   "far": 3000.0},
        "render_state": {"specularenable": True, "ambient": 0x00101010, **(state or {})},
        "material": {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.6, 0.6, 0.6, 1.0],
                     "specular": [1.0, 1.0, 1.0, 1.0], "power": 20.0, **(material or {})},
        "light": [dict(x) for x in lights],
        "heightfield": {"kind": "waves", "amplitude": 40.0, "wavelength": [260.0, 300.0]},
        "block": [{"cells": 32, "cell_width": 16.0, "origin": [0.0, 0.0, 0.0],
                   "gradient": [0xFF3060A0, 0xFFE0D0B0]}],
    }, "test_legacy.toml")


def with_draw(scene, **changes):
    """The scene with its one block turned into a draw, changed."""
    d = frame_draws(scene)[0]
    return dataclasses.replace(scene, items=(dataclasses.replace(d, **changes),), heightfield=None)


def with_state(scene, **states):
    d = frame_draws(scene)[0]
    return with_draw(scene, render_state=d.render_state.updated(**states))


def with_specular_colors(scene):
    """The block as XYZ|NORMAL|DIFFUSE|SPECULAR: the specular colour is the diffuse's bytes reordered
    (a different colour on every vertex), alpha 0x80."""
    d = frame_draws(scene)[0]
    fvf = FVF(normal=True, diffuse=True, specular=True)
    v = np.zeros(len(d.vertices), fvf.dtype)
    for k in ("position", "normal", "diffuse"):
        v[k] = d.vertices[k]
    b = np.ascontiguousarray(d.vertices["diffuse"]).view(np.uint8).reshape(-1, 4)
    spec = np.stack([b[:, 2], b[:, 0], b[:, 1], np.full(len(b), 0x80, np.uint8)], axis=1)
    v["specular"] = np.ascontiguousarray(spec).view("<u4").ravel()
    return with_draw(scene, fvf=fvf, vertices=v)


# --- the context -----------------------------------------------------------------------------------

def test_the_compat_context_is_its_own_and_leaves_the_core_one_alone(compat, legacy, renderer, gl_context):
    from OpenGL import GL
    scene = terrain()
    before = renderer.render(scene)
    legacy.render(scene)
    make_current(compat)
    assert b"Compatibility Profile" in GL.glGetString(GL.GL_VERSION)
    make_current(gl_context)
    assert b"Core Profile" in GL.glGetString(GL.GL_VERSION)      # the default context is still core
    assert np.array_equal(renderer.render(scene), before)       # and draws as before


IMPORT_ONLY = """
import os, sys
import app.gl.legacy_renderer, app.cli, app.bench.run
print(os.environ.get("PYOPENGL_PLATFORM"), "OpenGL" in sys.modules)
"""


def test_the_legacy_path_refuses_options_it_has_no_way_to_draw(legacy):
    """GL's fixed function has no uber shader and no static path of its own: asked for one, it says so
    rather than drawing its one way and letting a bench row claim otherwise."""
    scene = load_scene(ROOT / "assets/scenes/lights/point.toml").with_size(16, 12)
    for options in (DrawOptions(uber=True), DrawOptions(upload="static")):
        with pytest.raises(ValueError, match="the legacy path uploads per draw and has no uber shader"):
            legacy.render(scene, options)
    assert legacy.render(scene, DrawOptions()).shape == (12, 16, 4)


def test_importing_the_legacy_path_chooses_no_pyopengl_platform():
    """PYOPENGL_PLATFORM is set where the compatibility context is made, not by an import: a program
    that imports app and uses PyOpenGL elsewhere keeps its own platform. Catches the import-time
    setdefault (and an import of OpenGL before any legacy context exists)."""
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    p = subprocess.run([sys.executable, "-c", IMPORT_ONLY], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0 and p.stdout.split() == ["None", "False"], p.stdout + p.stderr


# --- every shipped scene ----------------------------------------------------------------------------

@pytest.mark.parametrize("path", shipped_scenes(),
                         ids=lambda p: p.relative_to(ROOT / "assets" / "scenes").as_posix())
def test_every_shipped_scene_renders_without_a_gl_error(legacy, renderer, path):
    from OpenGL import GL
    scene = load_scene(path)
    (img, cov), (_, glsl_cov) = frames(legacy, renderer, scene)   # PyOpenGL raises on any GL error
    legacy.make_current()
    assert GL.glGetError() == GL.GL_NO_ERROR
    assert cov.any()
    # Same matrices, y mirror, half-pixel shift, z range, culling: the same pixels covered.
    assert np.count_nonzero(cov != glsl_cov) <= COVERAGE_TOLERANCE * cov.size


# --- what GL can express: agreement -------------------------------------------------------------------

def _scaled(scene, normalize):
    d = frame_draws(scene)[0]
    return with_draw(scene, world=np.diag([1.0, 1.6, 1.0, 1.0]) @ d.world,
                     render_state=d.render_state.updated(normalizenormals=normalize))


EXPRESSIBLE = {
    "directional, local viewer": lambda: terrain(),
    # GL's infinite viewer sits at +z of a right-handed eye space: only the flipped z gets this right.
    "directional, infinite viewer": lambda: terrain(state={"localviewer": False}),
    "specularenable off (GL has no switch: Cs is loaded as zero)":
        lambda: terrain(state={"specularenable": False}),
    "flat (first vertex)": lambda: terrain(state={"shademode": "flat"}),
    "ambient+diffuse from color1, emissive": lambda: terrain(state={"ambientmaterialsource": "color1"},
                                                           material={"emissive": [0.1, 0.0, 0.05, 0.0]}),
    "diffuse from color2": lambda: with_state(with_specular_colors(terrain()), diffusematerialsource="color2",
                                              specularmaterialsource="material"),
    "specular from color2": lambda: with_state(with_specular_colors(terrain()),
                                               diffusematerialsource="material"),
    "power 128": lambda: terrain(material={"power": 128.0}),
    "point, range beyond the scene": lambda: terrain([dict(POINT, range=MAX_RANGE)]),
    "spot, theta = phi": lambda: terrain([dict(SPOT, theta=1.0)]),
    "spot, falloff 0": lambda: terrain([dict(SPOT, falloff=0.0)]),
    "eight lights": lambda: terrain([dict(SUN, direction=[math.cos(i), -1.0, math.sin(i)],
                                          diffuse=[0.12, 0.12, 0.12, 1.0]) for i in range(8)]),
    "scaled world, normalizenormals": lambda: _scaled(terrain(), True),
    "scaled world, normals as given": lambda: _scaled(terrain(), False),
    "unlit with the vertex specular added": lambda: with_state(with_specular_colors(terrain()), lighting=False),
    "no culling": lambda: with_state(terrain(), cullmode="none"),
    "zfunc less, no z writes": lambda: with_state(terrain(), zfunc="less", zwriteenable=False),
    "lights/directional.toml": lambda: load_scene(ROOT / "assets/scenes/lights/directional.toml"),
    "states/unlit_strip_fan.toml": lambda: load_scene(ROOT / "assets/scenes/states/unlit_strip_fan.toml"),
    # per-draw state: glLight again before the block the lamp is off for, glMaterial per block (a port
    # that sets them once per frame lights the block with the lamp, or every block in one colour)
    "lights/lamp_off_for_one.toml": lambda: load_scene(ROOT / "assets/scenes/lights/lamp_off_for_one.toml"),
    "lab/blocks_materials.toml, lamp range uncut": lambda: _uncut(load_scene(ROOT / "assets/scenes/lab/blocks_materials.toml")),
}


def _uncut(scene):
    """The scene with every Range at MAX_RANGE (GL has no Range cut)."""
    from dataclasses import replace
    return replace(scene, lights=tuple(replace(s, light=replace(s.light, range=MAX_RANGE)) for s in scene.lights))


@pytest.mark.parametrize("name", EXPRESSIBLE)
def test_what_gl_can_express_agrees_with_the_glsl_path(legacy, renderer, name):
    scene = EXPRESSIBLE[name]()
    assert all(x.verb != "drops" or "specular alpha" in x.state for d in frame_draws(scene)
               for x in losses(scene, d)), "not an expressible scene"
    d = differences(*frames(legacy, renderer, scene))
    assert_close(d, scene.target.width * scene.target.height)


def test_fill_modes_agree_but_where_a_line_or_point_sits_on_a_pixel_tie(legacy, renderer):
    # GL's fixed function transforms with MODELVIEW·PROJECTION multiplied out in float32, the shader
    # with the two in turn: positions differ in the last bit, which moves a line or a point that sits
    # on a pixel tie (triangles, far fewer ties, came out identical). Measured: wireframe 2 of 14515
    # pixels off by up to 4; points 8 of 1055 moved to the neighbouring pixel.
    for mode, moved, off in (("wireframe", 0.0, 0.001), ("point", 0.03, 0.0)):
        scene = with_state(terrain(), fillmode=mode)
        d = differences(*frames(legacy, renderer, scene))
        assert 0 < d["pixels"] < 0.6 * 29733, d                 # lines or points, not the solid block
        assert d["coverage_mismatch"] <= moved * d["pixels"], d
        assert d["over_1lsb"] <= off * d["pixels"] and d["max"] <= 4 and d["mean"] <= MEAN_LSB, d


# --- what GL cannot express: the difference, and that it is that feature ------------------------------

# feature: (its scene, the same scene said the way GL says it)
FEATURES = {
    "range (no cut in GL)": (lambda: terrain([POINT]), lambda: terrain([dict(POINT, range=MAX_RANGE)])),
    "power above 128": (lambda: terrain(material={"power": 400.0}), lambda: terrain(material={"power": 128.0})),
    "specular colour from color2 beside diffuse from color1":
        (lambda: with_specular_colors(terrain()),
         lambda: with_state(with_specular_colors(terrain()), specularmaterialsource="material")),
    "emissive and diffuse both from color1":
        (lambda: with_state(terrain(), emissivematerialsource="color1"), lambda: terrain()),
    "perpixel shading": (lambda: terrain(state={"shademode": "perpixel"}), lambda: terrain()),
    "reflection specular (E·R)^Power": (lambda: terrain(state={"specular_model": "reflect"}), lambda: terrain()),
}


@pytest.mark.parametrize("name", FEATURES)
def test_what_gl_cannot_express_differs_by_exactly_that(legacy, renderer, name):
    scene, as_gl = FEATURES[name][0](), FEATURES[name][1]()
    lost = [x for d in frame_draws(scene) for x in losses(scene, d) if "specular alpha" not in x.state]
    assert lost, "explain --path legacy must name what is lost"
    legacy_frame, glsl_frame = frames(legacy, renderer, scene)
    d = differences(legacy_frame, glsl_frame)
    print(f"\n{name}: legacy against GLSL: max {d['max']}, mean {d['mean']:.2f}, "
          f"{100 * d['over_1lsb'] / d['pixels']:.1f}% of {d['pixels']} pixels over 1 LSB")
    assert d["max"] > 20 and d["over_1lsb"] > 0.02 * d["pixels"], d       # it shows
    total = scene.target.width * scene.target.height
    assert_close(differences(legacy_frame, renderer.render_with_coverage(as_gl)[:2]), total)  # and it is that


def test_the_spot_cone_differs_only_where_the_spot_shines(legacy, renderer):
    scene, sun_only = terrain([SUN, SPOT]), terrain([SUN])
    (a, ca), (b, cb) = frames(legacy, renderer, scene)
    (a0, _), (b0, _) = frames(legacy, renderer, sun_only)
    d = differences((a, ca), (b, cb))
    print(f"\nspot inner cone: legacy against GLSL: max {d['max']}, mean {d['mean']:.2f}, "
          f"{100 * d['over_1lsb'] / d['pixels']:.1f}% of {d['pixels']} pixels over 1 LSB")
    assert d["max"] > 20
    spot_lit = np.any(a != a0, axis=2) | np.any(b != b0, axis=2)
    off = np.abs(a.astype(int) - b.astype(int))[..., :3].max(axis=2) > MAX_LSB
    assert off.any() and not np.any(off & ~spot_lit)


def _spot_scene(angle, theta=0.4, phi=1.0, falloff=1.0):
    """Identity transforms (view space = the positions): a spot at the eye shining along +z, and one
    flat-shaded trianglelist covering the screen whose every triangle starts at a vertex `angle` rad
    off the axis at z = 0.5, facing the eye. Its colour is then cos(angle)·spot(angle)."""
    v0 = [0.5 * math.tan(angle), 0.0, 0.5]
    far = [[-3.0, -3.0, 0.5], [-3.0, 3.0, 0.5], [3.0, 3.0, 0.5], [3.0, -3.0, 0.5]]
    return parse_scene({
        "target": {"width": 8, "height": 8, "clear": 0xFF000000},
        "render_state": {"shademode": "flat", "cullmode": "none"},
        "material": {"diffuse": [1.0, 1.0, 1.0, 1.0]},
        "light": [{"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "position": [0.0, 0.0, 0.0],
                   "direction": [0.0, 0.0, 1.0], "range": 10.0, "attenuation0": 1.0, "theta": theta,
                   "phi": phi, "falloff": falloff}],
        "draw": [{"fvf": "xyz|normal", "positions": [v0, *far], "normals": [[0.0, 0.0, -1.0]] * 5,
                  "indices": [0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1]}],
    }, "spot.toml")


def test_the_spot_inner_cone_becomes_gl_spot_exponent(legacy, renderer):
    theta, phi = 0.4, 1.0
    cos_in, cos_out = math.cos(theta / 2), math.cos(phi / 2)

    def d3d_spot(a):          # the spec: 1 inside theta/2, 0 outside phi/2, ((rho - cos phi/2)/(...))^1 between
        rho = math.cos(a)
        return 1.0 if rho > cos_in else 0.0 if rho <= cos_out else (rho - cos_out) / (cos_in - cos_out)

    # The documented choice: GL's rho^e equals D3D's factor at the middle of the penumbra.
    mid = (theta + phi) / 4
    e = math.log(d3d_spot(mid)) / math.log(math.cos(mid))

    def gl_spot(a):
        return math.cos(a) ** e if a <= phi / 2 else 0.0

    to_byte = lambda x: int(math.floor(x * 255 + 0.5))
    for a in (0.0, 0.15, 0.3, mid, 0.52):
        scene = _spot_scene(a, theta, phi)
        got_legacy = legacy.render(scene)[4, 4, :3].astype(int)
        got_glsl = renderer.render(scene)[4, 4, :3].astype(int)
        assert np.all(np.abs(got_glsl - to_byte(math.cos(a) * d3d_spot(a))) <= 1), (a, got_glsl)
        assert np.all(np.abs(got_legacy - to_byte(math.cos(a) * gl_spot(a))) <= 1), (a, got_legacy)
    # inside theta/2 D3D gives the full light, GL already less: 252 against 230 at 0.15 rad
    assert to_byte(math.cos(0.15) * d3d_spot(0.15)) - to_byte(math.cos(0.15) * gl_spot(0.15)) > 15


def test_the_specular_alpha_never_reaches_a_frame(legacy, renderer):
    # D3D's colour1.a is Cs.a (the spec); GL's secondary colour has no alpha to give it. Neither
    # path's frame can show it, since a pixel's alpha is colour0's: changing Cs.a changes no pixel on
    # either path (a port that fed Cs.a into the primary alpha would), and explain names the loss.
    scene = terrain()
    quarter = terrain(material={"specular": [1.0, 1.0, 1.0, 0.25]})
    assert np.array_equal(legacy.render(quarter), legacy.render(scene))
    assert np.array_equal(renderer.render(quarter), renderer.render(scene))
    assert any("specular alpha" in x.state for x in losses(quarter, frame_draws(quarter)[0]))


# --- the mapping, as numbers ------------------------------------------------------------------------

@pytest.mark.parametrize("theta, phi, falloff", [(0.4, 1.0, 1.0), (0.1, 2.0, 3.0), (0.0, 0.8, 0.5)])
def test_spot_exponent_gives_d3ds_factor_at_the_middle_of_the_penumbra(theta, phi, falloff):
    e = L.spot_exponent(theta, phi, falloff)
    a = (theta + phi) / 4
    cos_in, cos_out = math.cos(theta / 2), math.cos(phi / 2)
    d3d_factor = ((math.cos(a) - cos_out) / (cos_in - cos_out)) ** falloff
    assert 0 < e <= 128
    assert math.cos(a) ** e == pytest.approx(d3d_factor, rel=1e-9)


def test_spot_exponent_edges():
    assert L.spot_exponent(0.7, 0.7, 2.0) == 0.0        # theta = phi: D3D's hard cone, exactly
    assert L.spot_exponent(0.2, 0.9, 0.0) == 0.0        # falloff 0: 1 everywhere inside phi, exactly
    assert L.spot_exponent(0.01, 0.2, 50.0) == 128.0    # steeper than GL allows: clamped


def _state(**kw):
    from app.d3d import RenderState
    return RenderState(specularenable=True).updated(**kw)


ALL = FVF(normal=True, diffuse=True, specular=True)


@pytest.mark.parametrize("states, fvf, mode, field, dropped", [
    ({}, FVF(normal=True), None, None, ()),                                     # no vertex colour: off
    ({}, FVF(normal=True, diffuse=True), L.GL_DIFFUSE, "diffuse", ()),          # D3D9's defaults
    ({"ambientmaterialsource": "color1"}, FVF(normal=True, diffuse=True), L.GL_AMBIENT_AND_DIFFUSE,
     "diffuse", ()),
    ({}, ALL, L.GL_DIFFUSE, "diffuse", (("specular", "color2"),)),              # two colours: one wins
    ({"specularenable": False}, ALL, L.GL_DIFFUSE, "diffuse", ()),              # Cs unused without specular
    ({"diffusematerialsource": "material"}, ALL, L.GL_SPECULAR, "specular", ()),
    ({"emissivematerialsource": "color1"}, FVF(normal=True, diffuse=True), L.GL_DIFFUSE, "diffuse",
     (("emissive", "color1"),)),
    ({"diffusematerialsource": "color2", "ambientmaterialsource": "color2", "emissivematerialsource": "color1"},
     ALL, L.GL_AMBIENT_AND_DIFFUSE, "specular", (("emissive", "color1"), ("specular", "color2"))),
    ({"colorvertex": False}, ALL, None, None, ()),
])
def test_color_material_carries_what_one_glcolormaterial_can(states, fvf, mode, field, dropped):
    cm = L.color_material(_state(**states), fvf)
    assert (cm.mode, cm.field) == (mode, field)
    assert sorted(cm.dropped) == sorted(dropped)


def test_gl_lights_in_gl_eye_space():
    scene = parse_scene({
        "transform": {"view": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [10, 20, 30, 1]]},
        "light": [{"type": "directional", "diffuse": [1, 1, 1, 1], "direction": [1.0, -2.0, 2.0]},
                  {"type": "point", "diffuse": [1, 1, 1, 1], "position": [1.0, 2.0, 3.0], "range": 5.0,
                   "attenuation0": 0.5, "attenuation1": 0.25},
                  {"type": "spot", "diffuse": [1, 1, 1, 1], "position": [0.0, 0.0, 0.0], "range": 5.0,
                   "direction": [0.0, 0.0, 2.0], "attenuation2": 1.0, "theta": 0.5, "phi": 1.2}],
        "draw": [{"fvf": "xyz", "positions": [[0, 0, 1], [0, 1, 1], [1, 0, 1]]}],
    }, "lights.toml")
    sun, lamp, spot = L.gl_lights(scene)
    # directional: towards the light, z flipped, w = 0; the view's translation does not move it
    assert sun.position == pytest.approx((-1 / 3, 2 / 3, 2 / 3, 0.0))
    assert (sun.spot_cutoff, sun.attenuation) == (180.0, (1.0, 0.0, 0.0))
    # point: Position·View = (11, 22, 33), z flipped, w = 1; D3D's attenuations as GL's
    assert lamp.position == pytest.approx((11.0, 22.0, -33.0, 1.0))
    assert lamp.attenuation == (0.5, 0.25, 0.0) and lamp.spot_cutoff == 180.0
    # spot: direction z flipped, cutoff phi/2 in degrees
    assert spot.position == pytest.approx((10.0, 20.0, -30.0, 1.0))
    assert spot.spot_direction == pytest.approx((0.0, 0.0, -1.0))
    assert spot.spot_cutoff == pytest.approx(math.degrees(0.6))


# --- explain and the command line ---------------------------------------------------------------------

def test_explain_legacy_lists_what_each_draw_loses():
    point = explain(load_scene(ROOT / "assets/scenes/lights/point.toml"), path="legacy")
    assert "light[0] -> GL_LIGHT0: point" in point and "shader variants" not in point
    assert "drops light[0] range 260: GL has no cut:" in point
    terrain_text = explain(load_scene(ROOT / "assets/scenes/lab/terrain_gouraud.toml"), path="legacy")
    assert "approximates light[2] theta 0.7 / falloff 1" in terrain_text
    assert "GL_SPOT_CUTOFF 31.5127°" in terrain_text                      # degrees(1.1 / 2)
    huge = explain(load_scene(ROOT / "assets/scenes/hard/power_huge.toml"), path="legacy")
    assert "approximates [material] power 10000: GL_SHININESS is at most 128" in huge
    # a point light on a vertex (d = 0, a0 = 0: Atten = 1/0), and Atten = 1/1e-40 beyond float32
    for hard, count in (("light_at_vertex", "1 of 15 vertices"), ("attenuation_tiny", "4 of 4 vertices")):
        text = explain(load_scene(ROOT / f"assets/scenes/hard/{hard}.toml"), path="legacy")
        assert f"approximates D3D9's arithmetic rules (1/0 = inf, 0·inf = 0, saturate(inf) = 1): {count}" in text
    unlit = explain(load_scene(ROOT / "assets/scenes/states/unlit_strip_fan.toml"), path="legacy")
    assert unlit.count("exact: nothing approximated or dropped") == 3
    assert "legacy path" not in explain(load_scene(ROOT / "assets/scenes/lights/point.toml"))


def run_app(*args, **kw):
    return subprocess.run([sys.executable, "-m", "app", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, **kw)


@pytest.mark.slow
def test_render_path_legacy_writes_the_legacy_frame(legacy, tmp_path):
    from app.files import read_png
    scene_path = ROOT / "assets/scenes/lights/point.toml"
    out = tmp_path / "p.png"
    p = run_app("render", scene_path, "-o", out, "--path", "legacy", "-q")
    assert p.returncode == 0, p.stderr
    assert np.array_equal(read_png(out), legacy.render(load_scene(scene_path)))


@pytest.mark.slow
def test_check_path_legacy_measures_the_port(legacy):
    import json
    ok = run_app("check", ROOT / "assets/scenes/lights/directional.toml", "--path", "legacy", "--json")
    assert ok.returncode == 0 and json.loads(ok.stdout)["path"] == "legacy", ok.stderr
    bad = run_app("check", ROOT / "assets/scenes/lights/point.toml", "--path", "legacy", "--json")
    assert bad.returncode == 1 and json.loads(bad.stdout)["max_diff"] > 20


@pytest.mark.slow
def test_path_legacy_refusals_are_one_line(tmp_path):
    scene = ROOT / "assets/scenes/lights/point.toml"
    out = tmp_path / "p.png"
    p = run_app("render", scene, "-o", out, "--path", "legacy", "--backend", "osmesa")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "--path legacy" in p.stderr
    # No EGL vendor at all (as on a machine without Mesa's EGL): no context, exit 3, one line.
    import os
    env = dict(os.environ, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"))
    p = run_app("render", scene, "-o", out, "--path", "legacy", "-q", env=env)
    assert p.returncode == 3 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
    assert not out.exists()
