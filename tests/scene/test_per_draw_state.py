"""State that changes between draws (scene-format: [draw.material], [[draw.light]], per-draw view and
projection, the same on [[block]]) as the loader reads it, and float32 as D3D9 holds every light,
material and matrix value. Expected values are written down from the spec, not computed by app code."""
from __future__ import annotations

import math

import numpy as np
import pytest

from app.d3d import DEFAULT_LIGHT
from app.scene import SceneError, frame_draws, parse_scene
from app.scene.sections import TABLE_KEYS

TRI = {"fvf": "xyz|normal", "positions": [[0.0, 0.0, 0.5], [0.0, 1.0, 0.5], [1.0, 0.0, 0.5]],
       "normals": [[0.0, 0.0, -1.0]] * 3}
RED = {"diffuse": [1.0, 0.0, 0.0, 1.0]}
SUN = {"index": 0, "type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
LAMP = {"index": 3, "type": "point", "diffuse": [0.0, 1.0, 0.0, 1.0], "position": [0.0, 0.0, 0.0],
        "range": 10.0, "attenuation0": 1.0}


def load(draws=(), lights=(SUN, LAMP), blocks=(), **top):
    data = {"material": {"diffuse": [0.5, 0.5, 0.5, 1.0]}, "light": [dict(l) for l in lights],
            "draw": [{**TRI, **d} for d in draws], **top}
    if blocks:
        data["heightfield"] = {"kind": "flat"}
        data["block"] = [{"cells": 2, **b} for b in blocks]
    return parse_scene(data, "per_draw.toml")


def enabled(scene, item):
    return {s.index: s.enabled for s in scene.state_at(item).lights}


def test_draw_material_holds_for_that_draw_only():
    """Bug: a draw's [draw.material] leaking into the draws after it, or replacing the frame's."""
    s = load([{}, {"material": RED}, {}])
    mats = [s.state_at(d).material for d in s.items]
    assert mats[0] == mats[2] == s.material and s.material.diffuse == (0.5, 0.5, 0.5, 1.0)
    assert mats[1].diffuse == (1.0, 0.0, 0.0, 1.0) and mats[1].ambient == (0.0, 0.0, 0.0, 0.0)   # omitted: 0


def test_light_enable_toggles_the_frames_light_for_one_draw():
    """Bug: a LightEnable entry replacing the frame's light by the default light, or sticking to later draws."""
    s = load([{"light": [{"index": 3, "enabled": False}]}, {}])
    assert enabled(s, s.items[0]) == {0: True, 3: False} and enabled(s, s.items[1]) == {0: True, 3: True}
    assert s.state_at(s.items[0]).lights[1].light == s.lights[1].light      # the same lamp, only off


def test_light_enable_on_a_never_set_index_is_the_default_light():
    """LightEnable on an index never SetLight: D3D9's default light (directional, Diffuse (1,1,1,0))."""
    s = load([{"light": [{"index": 5, "enabled": True}]}])
    slot = s.state_at(s.items[0]).lights[-1]
    assert (slot.index, slot.enabled, slot.light) == (5, True, DEFAULT_LIGHT)
    assert [x.index for x in s.state_at(s.items[0]).lights] == [0, 3, 5]   # index order


def test_set_light_for_one_draw_is_enabled_by_default():
    """A [[draw.light]] with light fields is SetLight for that draw; enabled defaults to true."""
    s = load([{"light": [{**LAMP, "diffuse": [0.0, 0.0, 1.0, 1.0]}]}, {}])
    at0, at1 = s.state_at(s.items[0]), s.state_at(s.items[1])
    assert at0.lights[1].enabled and at0.lights[1].light.diffuse == (0.0, 0.0, 1.0, 1.0)
    assert at1.lights[1].light.diffuse == (0.0, 1.0, 0.0, 1.0)


def test_frame_without_per_draw_state_resolves_to_the_frames_own():
    """Today's files mean what they mean: every draw's state is the frame's, the very same object."""
    s = load([{}, {"world": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [2, 0, 0, 1]]}])
    assert all(s.state_at(d) is s.frame_state for d in s.items) and not s.per_draw
    assert load([{"material": RED}]).per_draw


@pytest.mark.parametrize("draw, table, key, words", [
    ({"light": [{"enabled": False}]}, "draw[0].light[0]", "index", "required"),
    ({"light": [{"index": 3}]}, "draw[0].light[0]", "enabled", "required"),
    ({"light": [{"index": 2, "diffuse": [1, 1, 1, 1]}]}, "draw[0].light[0]", "type", "required"),
    ({"light": [{**LAMP, "type": "spot", "direction": [0, 0, 1], "theta": 0.5, "phi": 3.2}]},
     "draw[0].light[0]", "phi", "<="),
    ({"light": [{"index": 3, "enabled": False}, {"index": 3, "enabled": True}]}, "draw[0].light[1]", "index",
     "twice"),
    ({"light": [{"index": 1, "enabled": True, "rnage": 1}]}, "draw[0].light[0]", "rnage", None),
    ({"material": {"diffuse": [1, 0, 0, 1], "powr": 2}}, "draw[0].material", "powr", None),
    ({"view": [[1, 0, 0], [0, 1, 0]]}, "draw[0]", "view", "4 rows"),
    ({"light": [{"index": i, "enabled": True} for i in range(10, 17)]}, "draw[0].light[6]", "enabled",
     "9 lights enabled"),
])
def test_per_draw_errors_name_the_draw_and_the_key(draw, table, key, words):
    """Bug: an error that names the frame's [[light]] or no key, or a ninth light at one draw let through."""
    with pytest.raises(SceneError) as e:
        load([{}, draw][1:])
    assert (e.value.table, e.value.key) == (table, key)
    if words:
        assert words in e.value.message


def test_block_carries_its_state_into_its_draw():
    """Bug: frame_draws dropping a [[block]]'s material or lights when it turns the block into a draw."""
    s = load(blocks=[{"material": RED, "light": [{"index": 0, "enabled": False}]}, {"origin": [64.0, 0.0, 0.0]}])
    d0, d1 = frame_draws(s)
    assert s.state_at(d0).material.diffuse == (1.0, 0.0, 0.0, 1.0) and enabled(s, d0) == {0: False, 3: True}
    assert s.state_at(d1) is s.frame_state


def test_draw_view_moves_the_frames_lights_and_a_degenerate_one_is_lit_not_refused():
    """A draw's own View moves the frame's lights too. One it turns degenerate is lit as D3D9 lights it
    (the scene format's "Lights that leave float range in view space"), with a diagnostic that names the
    light, never refused (bug: the file the device accepted call by call could not be loaded)."""
    from app.diagnostics import diagnose
    squash = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]     # direction (0,0,1) -> 0
    s = load([{}, {"view": squash}])
    lines = [line for line in diagnose(s) if "direction" in line]
    assert len(lines) == 1 and lines[0].startswith("light[0]: the directional light's direction (0, 0, 1) "
                                                   "becomes zero or overflows 32-bit floats"), lines


def test_draw_projection_does_not_follow_the_size_but_the_cameras_does():
    """with_size: a [camera]'s projection follows the back buffer's aspect, a draw's explicit one does not."""
    own = [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    s = load([{}, {"projection": own}], camera={"eye": [0.0, 0.0, -5.0], "at": [0.0, 0.0, 0.0]},
             target={"width": 200, "height": 100})
    t = s.with_size(100, 100)
    # D3DXMatrixPerspectiveFovLH: _11 = cot(fov/2) / aspect, with the default fov_y of 45 degrees
    cot = 1 / math.tan(math.radians(45.0) / 2)
    assert t.state_at(t.items[0]).projection[0, 0] == pytest.approx(cot, rel=1e-6)
    assert s.state_at(s.items[0]).projection[0, 0] == pytest.approx(cot / 2, rel=1e-6)
    assert t.state_at(t.items[1]).projection[0, 0] == 2.0


def test_every_light_and_material_field_and_matrix_is_float32():
    """D3D9 holds D3DLIGHT9, D3DMATERIAL9 and D3DMATRIX as 32-bit floats: the loader rounds first, so a
    spot's Phi = pi is float32(pi) = 3.14159274 > pi, and cos(Phi/2) = -4.37e-8 (not +6e-17)."""
    spot = {"index": 1, "type": "spot", "diffuse": [0.1, 1, 1, 1], "position": [0.1, 0, 0],
            "direction": [0, 0, 1], "range": 10.0, "attenuation0": 1.0, "theta": 1.0, "phi": math.pi}
    s = load([{"material": {"diffuse": [0.1, 0, 0, 1], "power": 0.1}, "world": [[0.1, 0, 0, 0], [0, 1, 0, 0],
                                                                                [0, 0, 1, 0], [0, 0, 0, 1]]}],
             lights=[spot])
    light = s.lights[0].light
    assert light.phi == 3.1415927410125732 > math.pi
    assert math.cos(light.phi / 2) == pytest.approx(-4.371139e-8, rel=1e-6)
    assert light.diffuse[0] == light.position[0] == 0.10000000149011612       # float32(0.1)
    m = s.state_at(s.items[0]).material
    assert m.diffuse[0] == m.power == 0.10000000149011612
    assert s.items[0].world[0, 0] == 0.10000000149011612


def test_table_keys_is_what_the_loader_allows():
    """Bug: a key added to a parser but not to TABLE_KEYS (the schema would not know it), or the reverse."""
    for table, data in (("draw.light", {"index": 0, "enabled": True, "bogus": 1}),
                        ("draw.material", {"bogus": 1})):
        key = table.split(".")[1]
        with pytest.raises(SceneError, match="bogus"):
            load([{key: [data] if key == "light" else data}])
    assert {"material", "light", "view", "projection", "world", "render_state"} <= TABLE_KEYS["draw"]
    # [[block]] takes the same per-draw keys; only the vertex stream's keys are the draw's alone
    assert TABLE_KEYS["draw"] - TABLE_KEYS["block"] == {"primitive", "fvf", "positions", "normals", "specular",
                                                        "indices"}


def test_world_view_is_checked_with_the_draws_own_view():
    """A draw's view that overflows World·View in float32 is refused at that draw's view; the same view as
    the frame's is refused at transform.view. Catches a check that multiplies World by the frame's View."""
    huge = [[1e30, 0, 0, 0], [0, 1e30, 0, 0], [0, 0, 1e30, 0], [0, 0, 0, 1]]
    world = [[1e10, 0, 0, 0], [0, 1e10, 0, 0], [0, 0, 1e10, 0], [0, 0, 0, 1]]
    with pytest.raises(SceneError) as e:
        load([{}, {"view": huge, "world": world}], lights=())
    assert (e.value.table, e.value.key) == ("draw[1]", "world")
    with pytest.raises(SceneError) as e:
        load([{}, {"view": huge}], lights=(), transform={"world": world})
    assert (e.value.table, e.value.key) == ("draw[1]", "view")
    load([{}, {"world": world}], lights=())                  # the frame's identity View: fine
