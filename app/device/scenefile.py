"""A recorded frame (a Scene of draws) as scene-file tables, written as TOML by tomli-w.

Every value is written so that the loader reads back the same bits: float32 vertex data and float64
matrices as the exact float64 values (Python's repr round-trips), D3DCOLORs as integers. States and
worlds, View, Projection, the material and the lights are written once at the top and per draw only where
a draw differs, as a scene file's author would write them.
"""
from __future__ import annotations

from dataclasses import fields

import numpy as np
import tomli_w

from ..d3d import RenderState
from ..files import check_output, write_text
from ..scene import Block, Scene

HEADER = "# One frame recorded from D3D9 device calls by app.device (Device.save_scene).\n"


def _matrix(m) -> list:
    return np.asarray(m, dtype=np.float64).tolist()


def _state_changes(base: RenderState, state: RenderState) -> dict:
    return {f.name: getattr(state, f.name) for f in fields(RenderState)
            if getattr(state, f.name) != getattr(base, f.name)}


def _light(slot) -> dict:
    L = slot.light
    table = {"index": slot.index, "enabled": slot.enabled, "type": L.type}
    table.update({f.name: list(getattr(L, f.name)) if isinstance(getattr(L, f.name), tuple) else getattr(L, f.name)
                  for f in fields(L) if f.name != "type"})
    return table


def _material(m) -> dict:
    return {"diffuse": list(m.diffuse), "ambient": list(m.ambient), "specular": list(m.specular),
            "emissive": list(m.emissive), "power": m.power}


def _draw_lights(lights: tuple, frame: tuple) -> list:
    """[[draw.light]] tables that turn the frame's slots into the draw's: a LightEnable where only the
    flag differs, a SetLight where the light does; a slot the draw never had is off for it."""
    mine, base = {s.index: s for s in lights}, {s.index: s for s in frame}
    out = []
    for index in sorted(set(mine) | set(base)):
        s, b = mine.get(index), base.get(index)
        if s == b:
            continue
        if s is None:
            if b.enabled:
                out.append({"index": index, "enabled": False})
        elif b is not None and s.light == b.light:
            out.append({"index": index, "enabled": s.enabled})
        else:
            out.append(_light(s))
    return out


def _draw(draw, scene: Scene) -> dict:
    v = draw.vertices
    table = {"primitive": draw.primitive, "fvf": draw.fvf.name,
             "positions": v["position"].astype(np.float64).tolist()}
    if draw.fvf.normal:
        table["normals"] = v["normal"].astype(np.float64).tolist()
    for colour in ("diffuse", "specular"):
        if getattr(draw.fvf, colour):
            table[colour] = v[colour].tolist()
    if draw.indices is not None:
        table["indices"] = draw.indices.tolist()
    if not np.array_equal(draw.world, scene.world):
        table["world"] = _matrix(draw.world)
    for key in ("view", "projection"):
        if getattr(draw, key) is not None:
            table[key] = _matrix(getattr(draw, key))
    changes = _state_changes(scene.render_state, draw.render_state)
    if changes:
        table["render_state"] = changes
    if draw.material is not None:
        table["material"] = _material(draw.material)
    if draw.lights is not None:
        lights = _draw_lights(draw.lights, scene.lights)
        if lights:
            table["light"] = lights
    return table


def scene_tables(scene: Scene) -> dict:
    """The scene file's tables for a scene of [[draw]]s with explicit transforms (what the device records)."""
    if scene.camera is not None or scene.heightfield is not None or any(isinstance(i, Block) for i in scene.items):
        raise ValueError("scene_tables writes scenes of draws with explicit transforms (no [camera], "
                         "[heightfield] or [[block]])")
    t = scene.target
    tables = {"target": {"width": t.width, "height": t.height, "clear": t.clear, "clear_z": float(t.clear_z)},
              "transform": {"world": _matrix(scene.world), "view": _matrix(scene.view),
                            "projection": _matrix(scene.projection)}}
    state = _state_changes(RenderState(), scene.render_state)
    if state:
        tables["render_state"] = state
    tables["material"] = _material(scene.material)
    if scene.lights:
        tables["light"] = [_light(s) for s in scene.lights]
    if scene.items:
        tables["draw"] = [_draw(d, scene) for d in scene.items]
    return tables


def write_scene(path, scene: Scene):
    """Write the scene file atomically (app.files); a folder, a device or a FIFO is refused first."""
    text = HEADER + tomli_w.dumps(scene_tables(scene))
    return write_text(check_output(path), text)
