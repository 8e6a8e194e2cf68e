"""The smallest exact per-draw variant: lights keyed by count per type, lights that cannot reach a draw left
out, terms a light cannot add left out of per-pixel code, the light loop's clamps left out where the CPU
bounds every product and sum, lights and material through flat varyings. Each must keep the pixels: the
specialised frame is compared bit for bit with the uber one, which evaluates every enabled light with
every term, clamp and uniform read."""
from __future__ import annotations

import math
import os
import re
import tomllib

from dataclasses import replace

import numpy as np
import pytest

from app import d3d
from app.d3d import FVF, RenderState
from app.gl.renderer import Renderer
from app.plan.options import DrawOptions
from app.resources import ROOT
from app.plan.variants import (Drops, VariantKey, light_drops, light_sums_bounded, reaches, scene_variants,
                               slot_order, view_box)
from app.gl.variants import assemble
from app.scene import frame_draws, parse_scene


@pytest.fixture(scope="module")
def rend(gl_context):
    r = Renderer(gl_context)
    yield r
    r.release()


def point(position, range_, a0=1.0, a1=0.0, a2=0.0, ambient=(0.0, 0.0, 0.0, 0.0)):
    return d3d.to_view(d3d.Light(type="point", diffuse=(1.0, 1.0, 1.0, 1.0), position=position, range=range_,
                                 attenuation0=a0, attenuation1=a1, attenuation2=a2, ambient=ambient),
                       np.identity(4))


BOX = (np.array([0.0, 0.0, 10.0]), np.array([4.0, 2.0, 12.0]))


# --- reach: hand-placed lights against a box ------------------------------------------------------------

def test_a_point_light_reaches_exactly_while_its_range_sphere_meets_the_box():
    # The nearest box point to (7, 1, 11) is (4, 1, 11), 3 away.
    assert reaches(point((7.0, 1.0, 11.0), 3.01), BOX)
    assert reaches(point((7.0, 1.0, 11.0), 3.0), BOX)               # touching: a vertex at d == Range is lit
    assert not reaches(point((7.0, 1.0, 11.0), 2.99), BOX)
    # Diagonal: nearest corner (4, 2, 12), distance sqrt(9 + 4 + 4) = sqrt(17).
    assert not reaches(point((7.0, 4.0, 14.0), math.sqrt(17.0) * 0.999), BOX)
    assert reaches(point((7.0, 4.0, 14.0), math.sqrt(17.0) * 1.001), BOX)
    # Inside the box: always.
    assert reaches(point((1.0, 1.0, 11.0), 0.0), BOX)


def spot(position, direction, phi, range_=100.0):
    return d3d.to_view(d3d.Light(type="spot", diffuse=(1.0, 1.0, 1.0, 1.0), position=position, direction=direction,
                                 range=range_, attenuation0=1.0, theta=phi / 2, phi=phi), np.identity(4))


def test_a_spot_reaches_while_its_outer_cone_meets_the_box():
    # From (2, 1, 0) the box spans x 0..4, y 0..2, z 10..12: pointing at it, the spot reaches it; pointing
    # away (-z), even the widest cone (Phi = 179 degrees) misses it.
    assert reaches(spot((2.0, 1.0, 0.0), (0.0, 0.0, 1.0), 0.2), BOX)
    assert not reaches(spot((2.0, 1.0, 0.0), (0.0, 0.0, -1.0), math.radians(179.0)), BOX)
    # Sideways (+x): the box's points with x > 2 lie within 90 degrees of the axis, at least
    # atan(10 / 2) = 78.7 degrees off it. A cone of Phi 160 (80 each side) reaches them, Phi 150 does not.
    assert reaches(spot((2.0, 1.0, 0.0), (1.0, 0.0, 0.0), math.radians(160.0)), BOX)
    assert not reaches(spot((2.0, 1.0, 0.0), (1.0, 0.0, 0.0), math.radians(150.0)), BOX)
    # Range alone can cut a spot too.
    assert not reaches(spot((2.0, 1.0, 0.0), (0.0, 0.0, 1.0), 0.2, range_=9.0), BOX)


def test_directional_lights_and_unknown_boxes_always_reach():
    sun = d3d.to_view(d3d.Light(type="directional", diffuse=(1, 1, 1, 1), direction=(0, 0, 1)), np.identity(4))
    assert reaches(sun, BOX)
    assert reaches(point((1e6, 0.0, 0.0), 1.0), None)


def _draw(positions, world=None):
    data = {"draw": [{"fvf": "xyz|normal", "positions": positions, "normals": [[0.0, 0.0, -1.0]] * len(positions)}]}
    if world is not None:
        data["transform"] = {"world": world}
    s = parse_scene(data, "box.toml")
    return s, frame_draws(s)[0]


def test_the_view_box_holds_every_vertex_of_an_affine_draw():
    s, d = _draw([[0.0, 0.0, 5.0], [1.0, 2.0, 6.0], [3.0, -1.0, 5.5]],
                 world=[[0, 1, 0, 0], [-2, 0, 0, 0], [0, 0, 1, 0], [10, 0, 0, 1]])
    lo, hi = view_box(d, d.world @ s.view)
    # x' = -2y + 10, y' = x, z' = z, by hand: x' in [6, 12], y' in [0, 3], z' in [5, 6]
    np.testing.assert_allclose(lo, [6.0, 0.0, 5.0])
    np.testing.assert_allclose(hi, [12.0, 3.0, 6.0])


def test_no_view_box_for_a_projective_world():
    s, d = _draw([[0.0, 0.0, 5.0], [1.0, 2.0, 6.0], [3.0, -1.0, 5.5]],
                 world=[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.5], [0, 0, 0, 1]])
    assert view_box(d, d.world @ s.view) is None


# --- what a per-pixel light may leave out ------------------------------------------------------------------

def test_light_drops_name_the_terms_that_add_nothing():
    assert light_drops(point((7.0, 1.0, 11.0), 3.0, a1=0.5), BOX) == Drops(ambient=True, attenuation2=True)
    assert light_drops(point((7.0, 1.0, 11.0), 3.0, a2=0.5, ambient=(0.1, 0, 0, 1)), BOX) == Drops(attenuation1=True)
    # The farthest corner of the box from (2, 1, 11) is (0 or 4, 0 or 2, 10 or 12): sqrt(4 + 1 + 1).
    assert light_drops(point((2.0, 1.0, 11.0), math.sqrt(6.0) * 1.001), BOX).letters == "a12r"
    assert light_drops(point((2.0, 1.0, 11.0), math.sqrt(6.0) * 0.999), BOX).letters == "a12"
    assert light_drops(point((2.0, 1.0, 11.0), 100.0), None).letters == "a12"    # no box: the cut may happen
    sun = d3d.to_view(d3d.Light(type="directional", diffuse=(1, 1, 1, 1), direction=(0, 0, 1),
                                attenuation2=0.0), np.identity(4))
    assert light_drops(sun, BOX) == Drops(ambient=True)


# --- when the clamps of the light loop can go ------------------------------------------------------------

def _bounded(lights, positions=((0.0, 0.0, 10.0), (4.0, 2.0, 12.0), (4.0, 0.0, 10.0)), normals=None,
             material=d3d.Material(diffuse=(1, 1, 1, 1), specular=(1, 1, 1, 1), power=20.0),
             state=RenderState(specularenable=True), world=None):
    data = {"draw": [{"fvf": "xyz|normal", "positions": [list(p) for p in positions],
                      "normals": normals or [[0.0, 0.0, -1.0]] * len(positions)}]}
    if world is not None:
        data["transform"] = {"world": world}
    s = parse_scene(data, "b.toml")
    d = frame_draws(s)[0]
    d = replace(d, render_state=state)
    wv = d.world @ s.view
    return light_sums_bounded(lights, d, wv, material, view_box(d, wv))


def test_ordinary_lights_are_bounded_and_overflowing_ones_are_not():
    assert _bounded([point((2.0, 1.0, 0.0), 50.0, a1=0.1)])
    # Attenuation0 = 0 and the light on the draw's box: Atten reaches 1/0.
    assert not _bounded([point((2.0, 1.0, 11.0), 50.0, a0=0.0, a1=1.0)])
    # ... away from the box it is bounded by 1/(a1·dmin).
    assert _bounded([point((2.0, 1.0, 0.0), 50.0, a0=0.0, a1=1.0)])
    # A colour of 1e38 times Atten 10 would overflow.
    hot = d3d.to_view(d3d.Light(type="point", diffuse=(1e38, 0, 0, 1), position=(2, 1, 0), range=50.0,
                                attenuation0=0.1), np.identity(4))
    assert not _bounded([hot])
    # Normals of length 10 to the power 40 (the specular factor's bound): 1e40.
    long = [[0.0, 0.0, -10.0]] * 3
    assert not _bounded([point((2.0, 1.0, 0.0), 50.0)], normals=long,
                        material=d3d.Material(specular=(1, 1, 1, 1), power=40.0))
    assert _bounded([point((2.0, 1.0, 0.0), 50.0)], normals=long,
                    material=d3d.Material(specular=(1, 1, 1, 1), power=4.0))


def test_the_bound_follows_the_normal_matrix_the_specular_model_and_the_material():
    """Each factor of the bound, by hand against BOUND_LIMIT = FLT_MAX/1024 = 3.3e35:
    - World = 0.1·I: the normal matrix (inverse-transpose) is 10·I, so unit normals become |N| = 10 and the
      specular factor's bound is 10^40 = 1e40: not bounded; under the identity it is 1: bounded.
    - |N| = 10, Power 16: halfway bounds the factor by 10^16 (bounded), reflect by (2|N|² + 1)^16 =
      201^16 = 7e36 (not bounded).
    - A light Diffuse of 1e30 is bounded alone (|N| = 1, Atten <= 1), but times a material Diffuse of
      1e10 the colour reaches 1e40: not bounded.
    Catches a bound that leaves out the normal matrix, takes reflect's E·R for N·H, or forgets the
    material colours: each would drop the clamps where a product can overflow."""
    lamp = point((2.0, 1.0, 0.0), 50.0)
    shiny = d3d.Material(specular=(1, 1, 1, 1), power=40.0)
    tenth = [[0.1, 0, 0, 0], [0, 0.1, 0, 0], [0, 0, 0.1, 0], [0, 0, 0, 1]]
    assert _bounded([lamp], material=shiny)
    assert not _bounded([lamp], material=shiny, world=tenth)
    long = [[0.0, 0.0, -10.0]] * 3
    power16 = d3d.Material(specular=(1, 1, 1, 1), power=16.0)
    assert _bounded([lamp], normals=long, material=power16)
    assert not _bounded([lamp], normals=long, material=power16,
                        state=RenderState(specularenable=True, specular_model="reflect"))
    hot = d3d.to_view(d3d.Light(type="point", diffuse=(1e30, 0, 0, 1), position=(2, 1, 0), range=50.0,
                                attenuation0=1.0), np.identity(4))
    plain = RenderState(specularenable=False)
    assert _bounded([hot], material=d3d.Material(diffuse=(1, 1, 1, 1)), state=plain)
    assert not _bounded([hot], material=d3d.Material(diffuse=(1e10, 1, 1, 1)), state=plain)


# --- GL: every leaving-out keeps the pixels --------------------------------------------------------------

QUADS = """
[target]
width = 48
height = 24
clear = 0xFF102030
[camera]
eye = [0.0, 0.0, 0.0]
at = [0.0, 0.0, 1.0]
fov_y = 90.0
near = 1.0
far = 100.0
[render_state]
ambient = 0x00101010
specularenable = true
cullmode = "none"
shademode = "{shade}"
[material]
diffuse = [1.0, 1.0, 1.0, 1.0]
ambient = [1.0, 1.0, 1.0, 1.0]
specular = [0.8, 0.8, 0.8, 1.0]
power = 16.0
{lights}
[[draw]]                     # left quad, x in [-9, -1]
primitive = "trianglestrip"
fvf = "xyz|normal"
positions = [[-9.0, -4.0, 10.0], [-9.0, 4.0, 10.0], [-1.0, -4.0, 10.0], [-1.0, 4.0, 10.0]]
normals = [[0.0, 0.0, -1.0], [-0.3, 0.2, -1.0], [0.2, -0.3, -1.0], [0.0, 0.0, -1.0]]
[[draw]]                     # right quad, x in [1, 9]
primitive = "trianglestrip"
fvf = "xyz|normal"
positions = [[1.0, -4.0, 10.0], [1.0, 4.0, 10.0], [9.0, -4.0, 10.0], [9.0, 4.0, 10.0]]
normals = [[0.0, 0.0, -1.0], [-0.3, 0.2, -1.0], [0.2, -0.3, -1.0], [0.0, 0.0, -1.0]]
"""


def lamp(x, range_, **extra):
    fields = {"type": '"point"', "diffuse": "[1.0, 0.6, 0.3, 1.0]", "specular": "[1.0, 1.0, 1.0, 1.0]",
              "position": f"[{x}, 0.0, 8.0]", "range": range_, "attenuation0": 0.5, "attenuation1": 0.05}
    fields.update(extra)
    return "[[light]]\n" + "\n".join(f"{k} = {v}" for k, v in fields.items())


def quads(shade, *lights):
    return parse_scene(tomllib.loads(QUADS.format(shade=shade, lights="\n".join(lights))), "quads.toml")


@pytest.mark.parametrize("shade", ["gouraud", "perpixel"])
def test_a_lamp_out_of_range_of_a_draw_is_left_out_and_the_frame_is_the_uber_one(rend, shade):
    """The lamp at (-5, 0, 8) with Range 6.2 reaches the left quad's corners (sqrt(16 + 16 + 4) = 6 away)
    but misses the right quad, whose nearest point (1, 0, 10) is sqrt(36 + 4) = 6.32 away: the right
    quad's variant has no lamp. A sun keeps the right quad lit. Catches a cull that drops a light which does reach (pixels differ from
    the uber frame, which evaluates every light everywhere) and a cull that never happens (the label)."""
    sun = ('[[light]]\ntype = "directional"\ndiffuse = [0.3, 0.3, 0.3, 1.0]\nspecular = [0.3, 0.3, 0.3, 1.0]\n'
           'direction = [0.2, -0.3, 1.0]')
    s = quads(shade, sun, lamp(-5.0, 6.2))
    keys = [k for k, _ in scene_variants(s, frame_draws(s))]
    assert keys[0].light_types == ("directional", "point") and keys[1].light_types == ("directional",)
    special, uber = rend.render(s), rend.render(s, DrawOptions(uber=True))
    assert np.array_equal(special, uber)
    # the lamp does light the left quad: without it, the left half changes
    alone = rend.render(quads(shade, sun))
    assert not np.array_equal(alone[:, :24], special[:, :24]) and np.array_equal(alone[:, 24:], special[:, 24:])


def test_a_lamp_that_just_misses_is_left_out_and_adds_nothing(rend):
    """Range 6.32 against the right quad's nearest point at sqrt(40) = 6.3246: left out by a margin of
    about 1e-3 relative, and the right half is still exactly the uber frame's."""
    s = quads("perpixel", lamp(-5.0, 6.32))
    keys = [k for k, _ in scene_variants(s, frame_draws(s))]
    assert keys[1].light_types == ()
    assert np.array_equal(rend.render(s), rend.render(s, DrawOptions(uber=True)))


def test_the_same_lights_in_another_order_are_one_program_and_the_same_pixels(gl_context):
    """Keyed by count per type and slotted by type, then index: a point light before or after a sun is the
    same variant, and the same sums in the same order. Catches keys that still follow file order."""
    sun = ('[[light]]\ntype = "directional"\ndiffuse = [0.3, 0.3, 0.3, 1.0]\ndirection = [0.2, -0.3, 1.0]')
    r = Renderer(gl_context)
    a = r.render(quads("gouraud", lamp(-5.0, 50.0), sun))
    n = r.compiles
    b = r.render(quads("gouraud", sun, lamp(-5.0, 50.0)))
    assert r.compiles == n and np.array_equal(a, b)
    r.release()
    lights = [d3d.to_view(d3d.Light(type=t, direction=(0, 0, 1), phi=1.0, theta=0.5, range=1.0,
                                    attenuation0=1.0), np.identity(4), i)
              for i, t in enumerate(("spot", "point", "directional", "point", "spot"))]
    assert [(v.type, v.index) for v in slot_order(lights)] == [("directional", 2), ("point", 1), ("point", 3),
                                                               ("spot", 0), ("spot", 4)]


EIGHT = [lamp(-7.0 + 2.0 * i, 40.0, ambient="[0.02, 0.01, 0.0, 1.0]" if i % 2 else "[0.0, 0.0, 0.0, 0.0]",
              attenuation2=0.001 * (i % 3)) for i in range(6)]
EIGHT.append('[[light]]\ntype = "spot"\ndiffuse = [0.4, 0.8, 0.4, 1.0]\nspecular = [1.0, 1.0, 1.0, 1.0]\n'
             'position = [0.0, 2.0, 5.0]\ndirection = [0.1, -0.2, 1.0]\nrange = 30.0\nattenuation0 = 1.0\n'
             'theta = 0.6\nphi = 1.4\nfalloff = 2.0')
EIGHT.append('[[light]]\ntype = "directional"\ndiffuse = [0.2, 0.2, 0.3, 1.0]\nspecular = [0.5, 0.5, 0.5, 1.0]\n'
             'ambient = [0.05, 0.05, 0.05, 1.0]\ndirection = [0.3, 0.4, 1.0]')


@pytest.mark.parametrize("varyings", [0, 12, 32, None])
def test_eight_per_pixel_lights_through_flat_varyings_are_the_uber_frame(gl_context, varyings):
    """Eight lights of all three types per pixel, some with terms left out (no ambient, no Attenuation2),
    carried as flat varyings as far as the budget goes (32 vec4: all the context allows, 12: two or three
    lights, 0: none, every value from the blocks; None: what this driver gets, see
    renderer.fragment_uniforms_gathered). Catches a packing that puts a value in the wrong component or
    leaves out a term that is not zero: any of them changes pixels against the uber frame."""
    bits = re.search(r"(\d+) bits", gl_context.info.get("GL_RENDERER", ""))
    if varyings and bits is not None and int(bits.group(1)) < 256:
        pytest.skip(f"{bits.group(0)} llvmpipe: Mesa 22's draw code overruns its vertex buffer with {varyings} "
                    "flat varyings (the renderer never asks for that here)")
    r = Renderer(gl_context)
    if varyings is not None:
        r._varying_vec4s = varyings
    s = quads("perpixel", *EIGHT)
    (key, _), _ = scene_variants(s, frame_draws(s))
    assert len(key.light_types) == 8 and any(key.light_drops)
    src = assemble(key, "frag", varying_vec4s=r._varying_vec4s)
    flat = re.search(r"flat in vec4 v_light\[(\d+)\];", src)
    assert (flat is None) == (r._varying_vec4s == 0)
    assert np.array_equal(r.render(s), r.render(s, DrawOptions(uber=True)))
    r.release()


def test_flat_varyings_only_where_fragment_uniforms_are_gathered():
    from app.gl.renderer import fragment_uniforms_gathered
    assert fragment_uniforms_gathered({"GL_RENDERER": "llvmpipe (LLVM 15.0.6, 256 bits)",
                                       "GL_VERSION": "4.5 (Core Profile) Mesa 22.3.6"})
    assert not fragment_uniforms_gathered({"GL_RENDERER": "llvmpipe (LLVM 15.0.6, 256 bits)",
                                           "GL_VERSION": "4.5 (Core Profile) Mesa 25.0.7-2~bpo12+1"})
    assert not fragment_uniforms_gathered({"GL_RENDERER": "NVIDIA GeForce", "GL_VERSION": "4.6.0 NVIDIA 550"})
    # 128-bit vectors (no AVX): Mesa 22 corrupts its heap with that many vertex outputs
    assert not fragment_uniforms_gathered({"GL_RENDERER": "llvmpipe (LLVM 15.0.6, 128 bits)",
                                           "GL_VERSION": "4.5 (Core Profile) Mesa 22.3.6"})


PERPIXEL_EIGHT_LIGHTS = """
import sys
from app.bench.configs import base_scene, lights_scene
from app.gl.contexts import create_context
from app.gl.renderer import Renderer
from app.resources import ROOT
r = Renderer(create_context("egl", "software"))
for _ in range(3):
    r.render(lights_scene(base_scene(64, 36), "points8", "perpixel"))
print(r.ctx.info["GL_RENDERER"])
"""


@pytest.mark.slow
@pytest.mark.parametrize("width", ["128", "256"])
def test_eight_per_pixel_lights_render_at_every_vector_width(width):
    """At 128-bit vectors Mesa 22's draw code wrote past its vertex buffer when a per-pixel variant
    carried its lights in flat varyings: the process aborted ("malloc(): invalid size"). Catches the
    flat-varying path switched on where llvmpipe cannot take it."""
    import subprocess
    import sys
    p = subprocess.run([sys.executable, "-c", PERPIXEL_EIGHT_LIGHTS], cwd=ROOT, capture_output=True, text=True,
                       timeout=300, env={**os.environ, "LP_NATIVE_VECTOR_WIDTH": width})
    assert p.returncode == 0, p.stderr[-500:]
    assert f"{width} bits" in p.stdout


def test_unlit_perpixel_is_drawn_as_gouraud():
    key = VariantKey.for_draw(FVF(normal=True, diffuse=True), RenderState(shademode="perpixel", lighting=False),
                              ("point",))
    assert key.shade == "gouraud"


def test_only_process_writes_colour1(gl_context):
    """The frame's vertex stage has no colour1 output (only the sum the output merge needs); the transform
    feedback variant of ProcessVertices has it. Asked for as a feedback varying, GL refuses a program
    whose vertex stage does not write it."""
    key = VariantKey.for_draw(FVF(normal=True, diffuse=True), RenderState(specularenable=True), ("point",))
    with pytest.raises(Exception):
        gl_context.program(vertex_shader=assemble(key, "vert"), varyings=["v_color1"])
    gl_context.program(vertex_shader=assemble(key, "vert", feedback=True), varyings=["v_color1"]).release()
