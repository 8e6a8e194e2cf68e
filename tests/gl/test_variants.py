"""Shader variants: specialised and uber programs agree bit for bit, and the cache compiles per key.

A specialised variant bakes a draw's shader-shaping state into #defines and unrolls its light list; the
uber variant reads the same state from uniforms and loops over eight lights. Both evaluate the same
source (shaders/d3d9_lighting.glsl), so their frames must be identical, not merely close.
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from app.d3d import FVF, RenderState
from app.gl.raster import render_with_coverage
from app.gl.renderer import Renderer
from app.scene import load_scene, parse_scene
from app.plan.variants import VariantKey
from app.gl.variants import assemble

from app.resources import ROOT
from app.plan.options import DrawOptions
SHIPPED = sorted((ROOT / "assets" / "scenes").rglob("*.toml"))


@pytest.fixture(scope="module")
def rend(gl_context):
    r = Renderer(gl_context)
    yield r
    r.release()


# --- specialised == uber -------------------------------------------------------------------------------

def test_there_are_shipped_scenes():
    assert len(SHIPPED) >= 6, SHIPPED


@pytest.mark.parametrize("path", SHIPPED, ids=[p.relative_to(ROOT / "assets" / "scenes").as_posix()
                                                for p in SHIPPED])
def test_specialised_and_uber_frames_are_identical(rend, path):
    scene = load_scene(path)
    special = rend.render(scene, DrawOptions(uber=False))
    uber = rend.render(scene, DrawOptions(uber=True))
    assert special.shape == (scene.target.height, scene.target.width, 4)
    diff = np.argwhere(np.any(special != uber, axis=-1))
    assert np.array_equal(special, uber), f"{len(diff)} pixels differ, first at {diff[:5].tolist()}"
    # a frame that is all clear colour would make the comparison vacuous
    assert len(np.unique(np.ascontiguousarray(special).view(np.uint32))) >= 2


def _synthetic(state, lights, fvf="xyz|normal|diffuse|specular"):
    """A 24x24 frame of a bent, lit triangle fan covering most of the target."""
    parts = fvf.split("|")
    pos = [[0.0, 0.0, 0.45], [-0.9, -0.9, 0.6], [-0.9, 0.9, 0.5], [0.9, 0.9, 0.4], [0.9, -0.9, 0.55],
           [-0.9, -0.9, 0.6]]
    d = {"fvf": fvf, "primitive": "trianglefan", "positions": pos}
    if "normal" in parts:
        d["normals"] = [[0.0, 0.0, -1.0], [-0.4, -0.3, -1.0], [-0.3, 0.5, -1.0], [0.4, 0.4, -0.8],
                        [0.5, -0.2, -1.2], [-0.4, -0.3, -1.0]]
    if "diffuse" in parts:
        d["diffuse"] = [0xFFFF8040, 0xC040FF80, 0xFF8040FF, 0x80FFFFFF, 0xFF204060, 0xFFFF8040]
    if "specular" in parts:
        d["specular"] = [0x00402010, 0x00102040, 0x00204010, 0x00000000, 0x00404040, 0x00402010]
    data = {"target": {"width": 24, "height": 24, "clear": 0xFF102030},
            "render_state": dict(state, cullmode="none"),
            "material": {"diffuse": [0.8, 0.7, 0.6, 1.0], "ambient": [0.3, 0.3, 0.4, 1.0],
                         "specular": [0.9, 0.9, 0.9, 1.0], "emissive": [0.05, 0.0, 0.02, 1.0], "power": 12.0},
            "light": lights, "draw": [d]}
    return parse_scene(data, "synthetic.toml")


LIGHT_SET = [
    {"type": "directional", "diffuse": [0.4, 0.4, 0.35, 1.0], "specular": [0.5, 0.5, 0.5, 1.0],
     "ambient": [0.05, 0.05, 0.05, 1.0], "direction": [0.3, -0.5, 1.0]},
    {"type": "point", "diffuse": [0.8, 0.5, 0.2, 1.0], "specular": [1.0, 0.8, 0.6, 1.0],
     "position": [-0.3, 0.2, 0.1], "range": 1.2, "attenuation0": 0.5, "attenuation1": 0.8},
    {"type": "spot", "diffuse": [0.3, 0.6, 1.0, 1.0], "specular": [0.6, 0.7, 1.0, 1.0],
     "ambient": [0.0, 0.05, 0.1, 1.0], "position": [0.4, -0.3, 0.0], "direction": [0.0, 0.0, 1.0],
     "range": 5.0, "attenuation0": 1.0, "theta": 0.6, "phi": 1.2, "falloff": 2.0},
    {},
]

STATE_CASES = {
    "gouraud-default": {},
    "gouraud-spec": {"specularenable": True, "ambient": 0x00202020},
    "flat-spec": {"shademode": "flat", "specularenable": True},
    "perpixel-spec": {"shademode": "perpixel", "specularenable": True},
    "perpixel-reflect-nonlocal": {"shademode": "perpixel", "specularenable": True, "specular_model": "reflect",
                                  "localviewer": False},
    "reflect-normalize": {"specularenable": True, "specular_model": "reflect", "normalizenormals": True},
    "sources-crossed": {"specularenable": True, "diffusematerialsource": "color2",
                        "specularmaterialsource": "color1", "ambientmaterialsource": "color1",
                        "emissivematerialsource": "color2"},
    "no-colorvertex": {"specularenable": True, "colorvertex": False},
    "unlit": {"lighting": False, "specularenable": True},
}


@pytest.mark.parametrize("case", list(STATE_CASES))
def test_specialised_and_uber_identical_across_states(rend, case):
    scene = _synthetic(STATE_CASES[case], LIGHT_SET)
    a, b = rend.render(scene, DrawOptions(uber=False)), rend.render(scene, DrawOptions(uber=True))
    assert np.array_equal(a, b), f"{np.count_nonzero(np.any(a != b, axis=-1))} pixels differ"
    ca, cb = rend.vertex_colors(scene, scene.items[0]), rend.vertex_colors(scene, scene.items[0], DrawOptions(uber=True))
    np.testing.assert_array_equal(ca[0], cb[0])
    np.testing.assert_array_equal(ca[1], cb[1])


@pytest.mark.parametrize("fvf", ["xyz", "xyz|normal", "xyz|diffuse", "xyz|normal|specular"])
def test_specialised_and_uber_identical_across_formats(rend, fvf):
    scene = _synthetic({"specularenable": True}, LIGHT_SET, fvf=fvf)
    assert np.array_equal(rend.render(scene), rend.render(scene, DrawOptions(uber=True)))


# --- the program cache ---------------------------------------------------------------------------------

BASE = {
    "target": {"width": 8, "height": 8},
    "material": {"diffuse": [1.0, 1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0, 1.0], "power": 8.0},
    "light": [{"type": "directional", "diffuse": [1.0, 0.5, 0.25, 1.0], "direction": [0.0, 0.0, 1.0]}],
    "draw": [{"fvf": "xyz|normal", "positions": [[-1.0, -1.0, 0.5], [-1.0, 1.0, 0.5], [1.0, -1.0, 0.5]],
              "normals": [[0.0, 0.0, -1.0]] * 3}],
}


def variant(**changes):
    data = {k: (v.copy() if isinstance(v, dict) else [dict(x) for x in v] if isinstance(v, list) else v)
            for k, v in BASE.items()}
    for k, v in changes.items():
        data[k] = v
    return parse_scene(data, "cache.toml")


def test_cache_compiles_once_per_distinct_key(fresh):
    r = fresh
    r.render(variant())
    after_first = r.compiles
    assert after_first == 1
    r.render(variant())                                       # same scene again
    assert r.compiles == after_first

    # values are uniforms: light colour and direction, material, global ambient -> no recompile
    light = dict(BASE["light"][0], diffuse=[0.2, 0.9, 0.1, 1.0], direction=[0.3, -0.2, 1.0])
    r.render(variant(light=[light]))
    r.render(variant(material={"diffuse": [0.1, 0.2, 0.3, 0.4], "ambient": [1.0, 1.0, 1.0, 1.0],
                               "emissive": [0.1, 0.0, 0.0, 0.0], "power": 3.0}))
    r.render(variant(render_state={"ambient": 0x00404040}))
    assert r.compiles == after_first

    # transforms are uniforms too
    r.render(variant(transform={"world": [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0.1, 0, 0, 1]],
                                "view": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0.2, 1]]}))
    assert r.compiles == after_first

    # SPECULARENABLE changes the shader: exactly one more program, then cached
    r.render(variant(render_state={"specularenable": True}))
    assert r.compiles == after_first + 1
    r.render(variant(render_state={"specularenable": True}))
    assert r.compiles == after_first + 1

    # a light of a new type: one more
    point = {"type": "point", "diffuse": [1.0, 1.0, 1.0, 1.0], "position": [0.0, 0.0, 0.0], "range": 10.0,
             "attenuation0": 1.0}
    r.render(variant(light=[BASE["light"][0], point]))
    assert r.compiles == after_first + 2
    # ...whose position and colour are again only uniforms
    r.render(variant(light=[BASE["light"][0], dict(point, position=[1.0, 2.0, 3.0], diffuse=[0, 1, 0, 1])]))
    assert r.compiles == after_first + 2
    assert len(r.programs) == r.compiles


def test_uber_program_is_shared_by_every_light_set(fresh):
    r = fresh
    r.render(variant(), DrawOptions(uber=True))
    n = r.compiles
    spot = {"type": "spot", "diffuse": [1, 1, 1, 1], "position": [0, 0, 0], "direction": [0, 0, 1],
            "range": 10.0, "attenuation0": 1.0, "theta": 0.5, "phi": 1.0}
    r.render(variant(light=[spot, {}, {}]), DrawOptions(uber=True))
    r.render(variant(render_state={"specularenable": True, "localviewer": False}), DrawOptions(uber=True))
    assert r.compiles == n


def test_phong_shares_the_gouraud_program(fresh):
    r = fresh
    r.render(variant(render_state={"shademode": "gouraud"}))
    n = r.compiles
    r.render(variant(render_state={"shademode": "phong"}))
    assert r.compiles == n


def test_keys_ignore_transforms_and_fixed_function_raster_state(rend):
    a = variant()
    b = variant(transform={"world": [[0, 1, 0, 0], [-3, 0, 0, 0], [0, 0, 2, 0], [5, 6, 7, 1]],
                           "projection": [[2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 1, 1], [0, 0, -0.5, 0]]})
    c = parse_scene({**{k: v for k, v in BASE.items()},
                     "camera": {"eye": [0.0, 3.0, -4.0], "at": [0.0, 0.0, 0.0], "fov_y": 60.0}}, "cam.toml")
    d = variant(render_state={"cullmode": "cw", "zfunc": "greater", "zwriteenable": False, "zenable": False})
    keys = {rend.variant_key(s, s.items[0]) for s in (a, b, c, d)}
    assert len(keys) == 1
    # ...while the state that shapes the shader does change it (so the one key above is no accident)
    for state in ({"specularenable": True}, {"shademode": "flat"}, {"normalizenormals": True},
                  {"lighting": False}):
        e = variant(render_state=state)
        assert rend.variant_key(e, e.items[0]) not in keys, state


# --- the assembled GLSL --------------------------------------------------------------------------------

def active_source(src: str) -> str:
    """The lines of a GLSL source that its #if/#ifdef/#else/#endif leave in, with #defines applied to
    the conditions (a small preprocessor: enough for shaders/)."""
    defines = {}
    out, stack = [], []          # stack of (this branch active, some branch already taken, parent active)
    for line in src.splitlines():
        s = line.strip()
        active = all(a for a, _, _ in stack)
        m = re.match(r"#\s*(\w+)\s*(.*)", s)
        if not m:
            if active:
                out.append(line)
            continue
        kw, rest = m.groups()
        rest = rest.split("//")[0].strip()
        if kw in ("if", "ifdef", "ifndef"):
            if kw == "ifdef":
                v = rest in defines
            elif kw == "ifndef":
                v = rest not in defines
            else:
                v = _eval(rest, defines)
            stack.append([active and v, v, active])
            stack[-1][0] = active and v
        elif kw == "elif":
            top = stack[-1]
            v = (not top[1]) and _eval(rest, defines)
            top[0], top[1] = top[2] and v, top[1] or v
        elif kw == "else":
            top = stack[-1]
            top[0], top[1] = top[2] and not top[1], True
        elif kw == "endif":
            stack.pop()
        elif kw == "define" and active:
            name, _, value = rest.partition(" ")
            defines[name] = value.strip()
            out.append(line)
        elif active:
            out.append(line)
    assert not stack, "unbalanced #if"
    return "\n".join(out), defines


def _eval(expr, defines):
    e = re.sub(r"defined\s*\(\s*(\w+)\s*\)", lambda m: "1" if m.group(1) in defines else "0", expr)
    for _ in range(5):   # expand macros defined as other macros
        e = re.sub(r"\b[A-Za-z_]\w*\b", lambda m: str(defines.get(m.group(0), m.group(0))), e)
    e = e.replace("&&", " and ").replace("||", " or ").replace("!", " not ").replace(" not =", "!=")
    e = re.sub(r"\b[A-Za-z_]\w*\b", lambda m: m.group(0) if m.group(0) in ("and", "or", "not") else "0", e)
    return bool(eval(e, {"__builtins__": {}}))


def test_preprocessor_helper():
    src = "#define A 1\n#define B 0\n#if A\na\n#if B\nb\n#else\nnotb\n#endif\n#else\nnota\n#endif\n#if !B && A\nc\n#endif"
    text, _ = active_source(src)
    assert [l for l in text.splitlines() if not l.startswith("#")] == ["a", "notb", "c"]


def _calls(text, fn):
    """Calls of fn in the source, not counting its definition."""
    return [m.start() for m in re.finditer(rf"(?<!void )\b{fn}\s*\(", text)]


@pytest.mark.parametrize("stage", ["vert", "frag"])
@pytest.mark.parametrize("shade", ["gouraud", "perpixel"])
def test_one_directional_light_has_no_loop_and_no_spot_code(stage, shade):
    key = VariantKey.for_draw(FVF(normal=True, diffuse=True), RenderState(shademode=shade,
                                                                          specularenable=True),
                              ("directional",))
    d = key.defines()
    assert d["UBER"] == 0 and d["LIGHT_COUNT"] == 1
    assert d["LIGHT_CALLS"] == "directional_light(LIGHT0, P, N, E, s);"
    src = assemble(key, stage)
    assert "#define LIGHT_CALLS directional_light(LIGHT0, P, N, E, s);" in src
    text, defs = active_source(src)
    code = "\n".join(l for l in text.splitlines() if not l.lstrip().startswith("#"))
    body = code.replace("LIGHT_CALLS", defs["LIGHT_CALLS"])
    assert not re.search(r"\bfor\s*\(", body), "a loop survived in the specialised variant"
    # the uber fields stay declared in the shared Lights block, but nothing reads them
    uses = re.sub(r"uniform Lights \{.*?\};", "", body, flags=re.S)
    assert "u_light_count" not in uses and "u_light_type" not in uses
    assert _calls(body, "spot_light") == [] and _calls(body, "point_light") == []
    # exactly the one directional call, and the lighting runs in the stage the shade mode says
    assert len(_calls(body, "directional_light")) == 1
    lit_here = (shade == "perpixel") == (stage == "frag")
    assert len(_calls(body, "d3d_lighting")) == (1 if lit_here else 0)


def test_uber_variant_loops_over_eight_lights():
    key = VariantKey.for_draw(FVF(normal=True), RenderState(), ("directional",), uber=True)
    text, _ = active_source(assemble(key, "vert"))
    assert re.search(r"for\s*\(\s*int i = 0; i < LIGHT_SLOTS;", text) and "#define LIGHT_SLOTS 8\n" in text
    assert _calls(text, "spot_light") and _calls(text, "point_light") and _calls(text, "directional_light")


def test_light_calls_take_the_enabled_lights_by_type_then_index():
    data = dict(BASE, light=[{"index": 5, "type": "spot", "diffuse": [1, 1, 1, 1], "direction": [0, 0, 1],
                              "range": 5.0, "attenuation0": 1.0, "theta": 0.2, "phi": 0.4},
                             {"index": 1, "type": "point", "diffuse": [1, 1, 1, 1], "range": 5.0,
                              "attenuation0": 1.0},
                             {"index": 3, "enabled": False},
                             {"index": 2}])
    s = parse_scene(data, "order.toml")
    key = VariantKey.for_draw(s.items[0].fvf, s.items[0].render_state, [x.light.type for x in s.enabled_lights])
    # slots by type (directional, point, spot), each type in index order: light[2] (directional) first
    assert key.defines()["LIGHT_CALLS"] == ("directional_light(LIGHT0, P, N, E, s); point_light(LIGHT1, P, N, E, s); "
                                            "spot_light(LIGHT2, P, N, E, s);")


@pytest.mark.parametrize("uber", (False, True), ids=("specialised", "uber"))
def test_lights_lost_in_view_space_never_reach_the_shader(uber):
    """A point light that View (scale 2) moves to x = 6e38, past FLT_MAX: it adds nothing, so no draw
    evaluates it and no inf reaches the Lights block (bug: the uber variant took every enabled light,
    and float32(6e38) = inf went to the GPU). A spot whose direction View zeroes is left out the same
    way; a directional one without direction keeps its slot (its ambient term) with direction 0."""
    from app.d3d import view_lights
    from app.gl.blocks import lights_block
    from app.plan.variants import draw_variant, slot_order
    data = {"transform": {"view": [[2.0, 0, 0, 0], [0, 2.0, 0, 0], [0, 0, 0.0, 0], [0, 0, 0, 1.0]]},
            "light": [{"type": "point", "position": [3e38, 0, 0], "range": 10.0, "attenuation0": 1.0},
                      {"type": "spot", "position": [0, 0, 0], "direction": [0, 0, 1.0], "range": 10.0,
                       "attenuation0": 1.0, "theta": 0.5, "phi": 1.0},
                      {"type": "directional", "direction": [0, 0, 1.0], "ambient": [0.5, 0.5, 0.5, 1]}],
            "draw": [{"fvf": "xyz|normal", "positions": [[0, 0, 0.5]] * 3, "normals": [[0, 0, -1.0]] * 3}]}
    scene = parse_scene(data, "lost.toml")
    draw = scene.items[0]
    key, lights = draw_variant(slot_order(view_lights(scene.lights, scene.view)), draw, draw.world @ scene.view,
                               scene.material, uber)
    assert [(v.index, v.type) for v in lights] == [(2, "directional")]
    assert not np.any(lights[0].direction)
    with np.errstate(over="raise"):
        block = np.frombuffer(lights_block(lights), np.float32)
    assert np.all(np.isfinite(block))


# --- colour0's alpha, constant per draw (variants.constant_alpha) ----------------------------------------

def _terrain_draw(alpha_bytes=None, **state):
    """The lab terrain's first block (vertex diffuse, COLOR1 as the diffuse source), its vertices' alpha
    bytes replaced by `alpha_bytes` (one per vertex, or one for all) and its render state changed."""
    from dataclasses import replace
    from app.scene import frame_draws
    scene = load_scene(ROOT / "assets" / "scenes" / "lab" / "terrain_gouraud.toml")
    draw = frame_draws(scene)[0]
    draw = replace(draw, render_state=replace(draw.render_state, **state))
    if alpha_bytes is not None:
        v = draw.vertices.copy()
        v["diffuse"] = (v["diffuse"] & 0x00FFFFFF) | (np.asarray(alpha_bytes, np.uint32) << 24)
        draw = replace(draw, vertices=v)
    return scene, draw


@pytest.mark.parametrize("alpha_bytes, state, expected", [
    (0xFF, {}, "1"), (0x00, {}, "0"),
    (0x80, {}, ""),                                        # a constant, but not one that survives interpolation
    ("mixed", {}, ""),                                     # alpha varies over the draw
    (0xFF, {"diffusematerialsource": "material"}, ""),     # the material's alpha: a value, never in the key
    (0x00, {"lighting": False}, "0"),                      # unlit: the vertex diffuse itself
])
def test_constant_alpha_only_where_every_vertex_has_alpha_0_or_1(alpha_bytes, state, expected):
    """Catches colour0.a taken as constant when it varies over the draw, or when it is a constant that
    perspective-correct interpolation moves by an ulp across a rounding boundary (0x80), or taken from
    the vertices where DIFFUSEMATERIALSOURCE says the material's alpha counts."""
    from app.plan.variants import constant_alpha
    _, draw = _terrain_draw(None if alpha_bytes == "mixed" else alpha_bytes, **state)
    if alpha_bytes == "mixed":
        _, draw = _terrain_draw(np.arange(draw.vertex_count) % 2 * 0xFF, **state)
    assert constant_alpha(draw, draw.render_state) == expected


def test_a_constant_alpha_passes_rgb_only_and_draws_the_interpolated_frame(rend):
    """Catches a variant that still interpolates alpha (the saving lost) or writes another alpha than the
    interpolating uber variant stores: the terrain with every vertex alpha 0 (the frame's alpha is 0
    wherever it draws) and with 0xFF, both identical to the uber frame."""
    from dataclasses import replace
    from app.scene import frame_draws
    from app.plan.variants import draw_variant, slot_order
    from app import d3d
    for byte in (0x00, 0xFF):
        scene, _ = _terrain_draw()
        draws = []
        for d in frame_draws(scene):
            v = d.vertices.copy()
            v["diffuse"] = (v["diffuse"] & 0x00FFFFFF) | np.uint32(byte << 24)
            draws.append(replace(d, vertices=v))
        lights = slot_order(d3d.view_lights(scene.lights, scene.view))
        key, _ = draw_variant(lights, draws[0], draws[0].world @ scene.view, scene.material)
        assert key.alpha == ("1" if byte else "0")
        vs = assemble(key, "vert")
        assert "#define CONSTANT_ALPHA 1" in vs
        special, drawn, _ = render_with_coverage(lambda s: rend.render(s, draws=draws), scene)
        uber = rend.render(scene, DrawOptions(uber=True), draws=draws)
        assert np.array_equal(special, uber)
        assert drawn.any() and (special[drawn][:, 3] == byte).all()


def test_a_float_target_stores_the_interpolated_alpha(rend):
    """Catches the constant alpha used for a float colour buffer: there interpolating 1.0 leaves 0.99999994
    at some pixels, which a float buffer keeps (an 8-bit one rounds it to 255), so the frame must equal
    the interpolating uber variant's bit for bit."""
    from app.bench.configs import base_scene, lights_scene
    scene = lights_scene(base_scene(160, 90), "points8", "gouraud")
    size = (160, 90)
    frames = []
    for uber in (False, True):
        tex, depth = rend.ctx.texture(size, 4, dtype="f4"), rend.ctx.depth_renderbuffer(size)
        fbo = rend.ctx.framebuffer(color_attachments=[tex], depth_attachment=depth)
        try:
            rend.draw_frame(scene, DrawOptions(uber=uber), fbo=fbo)
            frames.append(np.frombuffer(fbo.read(components=4, dtype="f4"), dtype="f4"))
        finally:
            for o in (fbo, tex, depth):
                o.release()
    assert np.array_equal(frames[0], frames[1])
