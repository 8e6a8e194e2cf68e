"""Property test: any table at all given to the loader gives a Scene or a SceneError, nothing else.

Scenes are drawn from the contract's keys (docs/scene-format.md) with mostly plausible values,
and every value may instead be anything TOML can hold (any type, nan, inf, huge integers, dates, nested
arrays and tables), with unknown keys sprinkled in. A scene that loads must also be safe to draw: its
vertex streams, World·View matrices and light uniforms are finite 32-bit floats (no silent NaN).
"""
from __future__ import annotations

import copy
import math
import string

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from app import d3d
from app.scene import Block, Draw, Scene, SceneError, parse_scene

from app.resources import ROOT
SCENE_PATH = ROOT / "assets" / "scenes" / "lab" / "fuzz.toml"     # heightmap paths resolve from here
F32 = d3d.FLT_MAX

# --- values of any TOML type -------------------------------------------------------------------------

scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-2 ** 63, max_value=2 ** 63 - 1),
    st.integers(),                                     # beyond 64 bits: parse_scene may get any dict
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-45, 1e-39, 1e38, 3.5e38, 1e300, math.pi]),
    st.text(max_size=8),
    st.sampled_from(["xyz", "point", "spot", "directional", "flat", "gouraud", "none", "color1", "waves"]),
    st.datetimes(), st.dates(), st.times(),
)
anything = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                         st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                        max_leaves=8)
unknown_key = st.text(alphabet=string.ascii_lowercase + "_", min_size=1, max_size=10)


def table(required: dict, optional: dict):
    """A table with the given keys; optional ones may be left out."""
    return st.fixed_dictionaries(required, optional=optional)


def _places(node, path=()):
    """Every (container path, key) in a nested scene: where a spoiler can go."""
    if isinstance(node, dict):
        yield path, None                       # the table itself: add an unknown key here
        for k, v in node.items():
            yield path, k
            yield from _places(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield path, i
            yield from _places(v, path + (i,))


@st.composite
def spoiled(draw, good):
    """A plausible scene with up to three spoilers: a value replaced by anything, a key removed, or
    an unknown key added, anywhere in the nesting."""
    data = copy.deepcopy(draw(good))          # strategies may share objects (st.just): never edit those
    for _ in range(draw(st.sampled_from([0, 0, 1, 1, 1, 2, 3]))):
        places = list(_places(data))
        path, key = draw(st.sampled_from(places))
        node = data
        for k in path:
            node = node[k]
        if key is None:
            node[draw(unknown_key)] = draw(anything)
        elif draw(st.booleans()):
            node[key] = draw(anything)
        elif isinstance(node, dict):
            del node[key]
        else:
            node.pop(key)
    return data


# --- plausible values (mostly valid, with the edges of each rule) --------------------------------------

num = st.one_of(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4), st.integers(-100, 100),
                st.sampled_from([0.0, 1e-30, 1e30, 3e38, -3e38, 1e-40]))
pos_num = st.one_of(st.floats(0.0, 1e4), st.floats(0.0, 1e4), st.sampled_from([0.0, 1e-30, 1e-40, 1e30, 3e38]))
angle = st.one_of(st.floats(0.0, math.pi), st.sampled_from([0.0, math.pi, math.pi / 2, -0.1, 3.5]))
color = st.one_of(st.integers(0, 0xFFFFFFFF), st.sampled_from([0xFF000000, 0xFFFFFFFF, 0x00000000]))
colorvalue = st.lists(st.one_of(st.floats(-2.0, 4.0), st.sampled_from([0.0, 1.0, 1e30])), min_size=4, max_size=4)


def vec(n, elem=num):
    return st.lists(elem, min_size=n, max_size=n)


def choice(choices):
    """An enum value: usually valid (any case), sometimes not."""
    return st.one_of(*[st.sampled_from(choices)] * 30, st.sampled_from([c.upper() for c in choices]),
                     st.text(max_size=6))


def identity():
    return [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]


matrix = st.one_of(
    st.builds(identity),
    st.lists(vec(4, st.floats(-10, 10)), min_size=4, max_size=4),
    st.lists(vec(4, st.one_of(st.floats(-10, 10), st.sampled_from([0.0, 1e-39, 1e30]))), min_size=4, max_size=4),
)

render_state = table({}, {
    **{k: st.booleans() for k in d3d.RENDER_STATE_BOOLS},
    "ambient": color,
    **{k: choice(v) for k, v in d3d.RENDER_STATE_CHOICES.items()},
})

light_fields = {
    "index": st.integers(0, 12), "enabled": st.booleans(),
    "diffuse": colorvalue, "specular": colorvalue, "ambient": colorvalue,
    "position": vec(3), "direction": vec(3, st.one_of(st.floats(-1, 1), st.just(0.0), st.just(1e-30))),
    "range": pos_num, "falloff": st.floats(-2, 4), "attenuation0": pos_num, "attenuation1": pos_num,
    "attenuation2": pos_num, "theta": angle, "phi": angle,
}
light = st.one_of(
    table({}, {"index": st.integers(0, 12), "enabled": st.booleans()}),    # D3D9's default light
    table({"type": choice(d3d.D3DLIGHTTYPES)}, light_fields),
    table({"type": choice(d3d.D3DLIGHTTYPES)}, light_fields),
)

fvf_text = st.one_of(
    st.lists(st.sampled_from(d3d.FVF_PARTS), min_size=1, max_size=4, unique=True).map("|".join),
    st.text(alphabet="xyznormaldifusepc|", max_size=12))


@st.composite
def draw_table(draw):
    n = draw(st.sampled_from([3, 3, 3, 6, 6, 4, 5, 0, 2, 7]))
    parts = draw(st.lists(st.sampled_from(("normal", "diffuse", "specular")), unique=True))
    near_n = st.one_of(st.just(n), st.just(n), st.just(n), st.integers(0, 8))
    cols = lambda: near_n.flatmap(lambda m: st.lists(color, min_size=m, max_size=m))
    optional = {
        "primitive": choice(d3d.PRIMITIVES),
        "fvf": st.one_of(*[st.just("|".join(["xyz", *parts]))] * 10, fvf_text),
        "indices": st.lists(st.integers(0, max(n - 1, 0)), max_size=9) | st.lists(st.integers(-1, n), max_size=9),
        "world": matrix, "render_state": render_state,
    }
    required = {"positions": st.lists(vec(3), min_size=n, max_size=n)}
    if "normal" in parts:
        required["normals"] = near_n.flatmap(lambda m: st.lists(vec(3, st.floats(-2, 2)), min_size=m, max_size=m))
    for p in ("diffuse", "specular"):
        if p in parts:
            required[p] = cols()
    return draw(table(required, optional))


block = table({"cells": st.one_of(st.integers(1, 6), st.integers(1, 6), st.sampled_from([0, 255, 256]))}, {
    "cell_width": st.one_of(st.floats(0.5, 64), st.sampled_from([0.0, 1e-30, 3e38])),
    "origin": vec(3), "diffuse": color, "gradient": st.lists(color, min_size=2, max_size=2),
    "world": matrix, "render_state": render_state,
})

heightfield = st.one_of(
    table({"kind": st.just("flat")}, {"height": num}),
    table({"kind": st.just("waves")}, {"height": num, "amplitude": num,
                                       "wavelength": vec(2, st.one_of(st.floats(1.0, 1e3), st.floats(-1, 1),
                                                                      st.just(1e-300))),
                                       "phase": vec(2)}),
    table({"kind": st.just("heightmap"),
           "image": st.sampled_from(["../../heightmaps/island.png"] * 3 + ["nope.png", "../../heightmaps", ""])},
          {"height": num, "spacing": st.floats(1.0, 64.0) | pos_num, "scale": num, "origin": vec(2)}),
    table({"kind": choice(("flat", "waves", "heightmap"))}, {}),
)


@st.composite
def camera(draw):
    near = draw(st.one_of(st.floats(0.01, 100.0), pos_num))
    far = near * draw(st.sampled_from([10.0, 1e3, 1e6, 10.0, 1e3, 1e6, 1.0])) if draw(st.integers(0, 5)) else draw(pos_num)
    return draw(table({"eye": vec(3), "at": vec(3)}, {
        "up": vec(3, st.floats(-1, 1)), "fov_y": st.one_of(st.floats(1.0, 170.0), st.floats(-10, 190),
                                                           st.just(1e-300)),
        "near": st.just(near), "far": st.just(far)}))


view_setup = st.one_of(
    st.fixed_dictionaries({}, optional={"camera": camera(),
                                        "transform": table({}, {"world": matrix})}),
    st.fixed_dictionaries({}, optional={"transform": table({}, {"world": matrix, "view": matrix,
                                                                "projection": matrix})}),
)

others = table({}, {
    "target": table({}, {"width": st.integers(1, 64), "height": st.integers(1, 64), "clear": color,
                         "clear_z": st.floats(0.0, 1.0)}),
    "render_state": render_state,
    "material": table({}, {"diffuse": colorvalue, "ambient": colorvalue, "specular": colorvalue,
                           "emissive": colorvalue, "power": st.floats(-5, 1e4)}),
    "light": st.lists(light, max_size=4, unique_by=lambda t: t.get("index")) | st.lists(light, min_size=8, max_size=10),
    "draw": st.lists(draw_table(), max_size=3),
})
terrain = st.one_of(st.just({}), st.fixed_dictionaries({"heightfield": heightfield,
                                                        "block": st.lists(block, min_size=1, max_size=2)}),
                    st.fixed_dictionaries({}, optional={"heightfield": heightfield,
                                                        "block": st.lists(block, max_size=2)}))
scene_tables = st.builds(lambda a, b, c: {**a, **b, **c}, view_setup, others, terrain)


# --- the property -------------------------------------------------------------------------------------

def _f32_finite(a) -> bool:
    a = np.asarray(a, dtype=np.float64)
    return bool(np.all(np.isfinite(a)) and np.all(np.abs(a) <= F32))


def check_drawable(scene: Scene) -> None:
    """What a loaded scene hands the GPU is finite float32 data."""
    from app.scene import frame_draws
    from app.gl.blocks import lights_block
    from app.plan.variants import slot_order

    assert all(isinstance(it, (Draw, Block)) for it in scene.items)
    for draw in frame_draws(scene):
        for name in draw.vertices.dtype.names:
            if draw.vertices.dtype[name].kind == "f":
                assert np.all(np.isfinite(draw.vertices[name])), (draw.where, name)
        if draw.indices is not None:
            assert int(draw.indices.max()) < draw.vertex_count
        wv = draw.world @ scene.view
        assert _f32_finite(wv), draw.where
        if draw.fvf.normal:
            assert _f32_finite(d3d.normal_matrix(wv)), draw.where
    assert _f32_finite(scene.projection)
    assert len(scene.enabled_lights) <= d3d.MAX_ACTIVE_LIGHTS
    # the Lights block as the GPU gets it (its few integers read as float32 are tiny, finite numbers): the
    # uber variant's lights, every enabled one but those the View left adding nothing (a position beyond
    # float32 in view space), which never reach a shader (app/d3d/lights.py)
    lights = [v for v in slot_order(d3d.view_lights(scene.lights, scene.view)) if not v.adds_nothing]
    block = np.frombuffer(lights_block(lights), dtype="<f4")
    assert _f32_finite(block)


def _one_line_naming_the_file(e: SceneError) -> None:
    text = str(e)
    assert text.startswith(f"{SCENE_PATH}: ") and "\n" not in text, text


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(spoiled(scene_tables))
# found by this test: a View that takes a point light's position beyond float32 (the light is lost in
# view space, adds nothing and is left out of every variant, so no inf reaches the Lights block)
@example({"transform": {"view": [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]},
          "light": [{"type": "point", "index": 0, "attenuation2": 1.0, "position": [0.0, 3e38, 0.0]}]})
# and a directional light whose (unused) Position that View takes beyond float32: D3D9 ignores it, and so
# does the Lights block (bug: an inf in the block, read by no shader but there all the same)
@example({"transform": {"view": [[0.0, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]},
          "light": [{"type": "directional", "index": 0, "direction": [0.0, 0.0, 1.0], "position": [3e38, 0.0, 0.0]}]})
def test_loader_gives_scene_or_scene_error(data):
    try:
        scene = parse_scene(data, SCENE_PATH)
    except SceneError as e:
        _one_line_naming_the_file(e)
        return
    check_drawable(scene)


# 50 + 50 examples: the hundred the one test of "any value" had, split between tables and not.
@settings(max_examples=50, deadline=None)
@given(st.one_of(scalars, st.lists(anything, max_size=4)))
def test_a_value_that_is_not_a_table_is_a_scene_error(data):
    """Not even a table (a number, a string, a date, a list, a list of tables): a SceneError, never a Scene
    and never another exception. Catches a loader that takes a list of tables for a scene, or one that
    calls .get on whatever it was given."""
    with pytest.raises(SceneError) as e:
        parse_scene(data, SCENE_PATH)
    _one_line_naming_the_file(e.value)


@settings(max_examples=50, deadline=None)
@given(st.dictionaries(st.text(max_size=6), anything, max_size=3))
def test_a_table_of_anything_is_a_drawable_scene_or_a_scene_error(data):
    """Any keys with any values: a Scene that is safe to draw (the empty table is one), or a one-line
    SceneError. Catches an exception other than SceneError for an unknown key or a value of any type."""
    try:
        scene = parse_scene(data, SCENE_PATH)
    except SceneError as e:
        _one_line_naming_the_file(e)
        return
    check_drawable(scene)
