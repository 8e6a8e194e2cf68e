"""Explain the frame: the lecture's caveats as diagnostics, and what the renderer will do for a scene.

`diagnose(scene)` looks at a validated scene (no GL) for the mistakes the lecture warns about (its last
slide, "주의사항") and a few more that leave a light or a colour without effect. Each diagnostic is one
line: where (the table, e.g. draw[0], block[2], light[1], [target] clear), what is wrong, why it matters
and what to change. `render` and `shots` print them as warnings; `explain` prints them together with
the vertex formats, the lights in view space, the live terms of the lighting equation and the shader
variants, which is "model only what a scene needs" made visible.

Every per-vertex check is vectorised with NumPy over the frame's vertices in view space, where D3D9
lights them (P = position·World·View, lights moved by View only).
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .. import d3d
from ..plan.variants import cut_off
from ..scene import Draw, Scene, frame_draws

NORMAL_TOLERANCE = 1e-3        # |length - 1| above this is "not unit length"
SUGGESTED_AMBIENT = 0x000F0F0F  # the lecture's minimum global ambient
SOURCE_NAMES = {"material": "material", "color1": "vertex diffuse (color1)",
                "color2": "vertex specular (color2)"}


# --- helpers ----------------------------------------------------------------------------------------

def rgb_zero(color) -> bool:
    return not np.any(np.asarray(color, dtype=np.float64)[:3])


def ambient_rgb(dword: int) -> tuple:
    return tuple(d3d.d3dcolor_to_rgba([dword])[0][:3])


def fmt(x: float) -> str:
    return f"{float(x):.6g}"


def fmt_vec(v) -> str:
    return "(" + ", ".join(fmt(x) for x in v) + ")"


def used_vertices(draw: Draw) -> np.ndarray:
    """The vertices the draw call actually references (all of them for DrawPrimitiveUP)."""
    if draw.indices is None:
        return draw.vertices[: draw.index_count]
    return draw.vertices[np.unique(draw.indices)]


def view_positions(draw: Draw, view: np.ndarray) -> np.ndarray:
    """(N, 3) float64 view-space positions of the draw's referenced vertices, where D3D9 lights them."""
    return d3d.transform_points(used_vertices(draw)["position"], draw.world @ view)


def join(wheres: list) -> str:
    return ", ".join(wheres)


def _merge(pairs: list) -> list:
    """(where, body) pairs to lines; identical bodies (e.g. four blocks with the same problem) share one."""
    order, groups = [], {}
    for where, body in pairs:
        if body not in groups:
            groups[body] = []
            order.append(body)
        if where not in groups[body]:
            groups[body].append(where)
    return [f"{join(groups[b])}: {b}" for b in order]


def vertex_colors_zero(draw: Draw, source: str) -> bool:
    field = {"color1": "diffuse", "color2": "specular"}[source]
    rgba = d3d.d3dcolor_to_rgba(used_vertices(draw)[field])
    return not np.any(rgba[:, :3])


def color_source_zero(scene: Scene, draw: Draw, which: str) -> bool:
    """True when the colour D3D9 takes Cd/Ca/Ce/Cs from is black (rgb) for every vertex of the draw."""
    src = d3d.material_source(draw.render_state, which, draw.fvf)
    if src == "material":
        return rgb_zero(getattr(scene.state_at(draw).material, which))
    return vertex_colors_zero(draw, src)


def _origin_of_world(scene: Scene, draw: Draw) -> str:
    """Which table a draw's world matrix comes from."""
    own = not np.array_equal(draw.world[:3, :3], scene.world[:3, :3])
    return "its own world" if own else "transform.world"


def _scale_factors(m3: np.ndarray) -> np.ndarray:
    return np.linalg.svd(np.asarray(m3, dtype=np.float64)[:3, :3], compute_uv=False)


# --- the diagnostics ----------------------------------------------------------------------------------

def diagnose(scene: Scene, draws: Optional[list] = None) -> list:
    """One line per problem, each naming where, what, why and what to change. Empty for a sound scene."""
    draws = frame_draws(scene) if draws is None else draws
    lit = [d for d in draws if d.render_state.lighting and not d.fvf.rhw]    # XYZRHW is never lit
    lines: list = []
    lines += _fov_in_radians(scene)
    lines += _missing_normals(lit)
    lines += _black_material(scene, lit)
    lines += _black_frame(scene, lit)
    lines += _black_clear(scene, lit)
    lines += _unnormalised(scene, lit)
    lines += _specular_off(scene, lit)
    lines += _lights_lost_in_view(scene, lit)
    lines += _lights_missing_geometry(scene, lit)
    return lines


FOV_RADIANS_BELOW = 5.0       # a [camera] fov_y under this many degrees was most likely meant as radians


def _fov_in_radians(scene: Scene) -> list:
    cam = scene.camera
    if cam is None or not cam.fov_y < FOV_RADIANS_BELOW:
        return []
    meant = math.degrees(cam.fov_y)
    fix = f"; for {fmt(cam.fov_y)} radians write fov_y = {meant:.4g}" if meant < 180.0 else ""
    return [f"[camera] fov_y: fov_y = {fmt(cam.fov_y)} looks like radians; fov_y is in degrees (a {fmt(cam.fov_y)}° "
            f"view is a telescope's, the frame shows a sliver of the scene){fix}"]


def _missing_normals(lit: list) -> list:
    pairs = []
    for d in lit:
        if not d.fvf.normal:
            pairs.append((d.where, f"lighting is on but the vertex format {d.fvf.name} has no normal; N = 0, "
                                   "so lights add no diffuse or specular (only ambient and emissive) and the "
                                   "draw renders dark; add normal to fvf (and give normals), or set "
                                   "render_state.lighting = false"))
    return _merge(pairs)


def _black_material(scene: Scene, lit: list) -> list:
    pairs = []
    for d in lit:
        srcs = [d3d.material_source(d.render_state, w, d.fvf) for w in ("diffuse", "ambient", "emissive")]
        if all(s == "material" for s in srcs) and all(
                rgb_zero(getattr(scene.state_at(d).material, w)) for w in ("diffuse", "ambient", "emissive")):
            pairs.append((d.where, "lighting is on, the diffuse, ambient and emissive colours all come from "
                                   "[material] (no vertex colour source) and [material] diffuse, ambient and "
                                   "emissive are zero (D3D9's default material, as if SetMaterial was never "
                                   "called), so the draw renders black; set [material] diffuse/ambient "
                                   "(e.g. [1.0, 1.0, 1.0, 1.0])"))
    return _merge(pairs)


def _black_frame(scene: Scene, lit: list) -> list:
    dark = [d for d in lit if not scene.state_at(d).enabled_lights]      # no light on at the draw
    if not dark:
        return []
    black = [d.where for d in dark
             if rgb_zero(ambient_rgb(d.render_state.ambient)) and color_source_zero(scene, d, "emissive")]
    if not black:
        return []
    disabled = [f"light[{s.index}]" for s in scene.lights if not s.enabled]
    hint = (f" or enable {', '.join(disabled)} (enabled = true)" if disabled else "")
    what = "the frame will be black" if len(black) == len(lit) else "these draws will be black"
    return [f"{join(black)}: no enabled light, render_state.ambient = 0x00000000 and a zero emissive colour: "
            f"{what} (colour0 = Ce + Ca·Ga + Ca·A + Cd·D has every term zero); add an enabled [[light]]{hint}, "
            f"or set render_state.ambient = 0x{SUGGESTED_AMBIENT:08X}"]


def _black_clear(scene: Scene, lit: list) -> list:
    if scene.target.clear & 0x00FFFFFF or not lit:
        return []
    return [f"[target] clear: the clear colour 0x{scene.target.clear:08X} is black while lighting is on; "
            "unlit or wrongly lit geometry is black too and cannot be told from the background; "
            "set [target] clear to a non-black colour (e.g. 0xFF303848)"]


def _unnormalised(scene: Scene, lit: list) -> list:
    pairs = []
    for d in lit:
        if not d.fvf.normal or d.render_state.normalizenormals:
            continue
        n = used_vertices(d)["normal"].astype(np.float64)
        length = np.linalg.norm(n, axis=1)
        nonzero = length > 0
        off = nonzero & (np.abs(length - 1.0) > NORMAL_TOLERANCE)
        if off.any():
            pairs.append((d.where, f"{int(off.sum())} of {len(n)} normals are not unit length (lengths "
                                   f"{fmt(length[off].min())}..{fmt(length[off].max())}) and "
                                   "NORMALIZENORMALS is off; D3D9 lights them as given, so diffuse and "
                                   "specular are scaled by the wrong amount; give unit normals or set "
                                   "render_state.normalizenormals = true"))
        view = scene.state_at(d).view
        wv = d.world @ view
        nm = d3d.normal_matrix(wv)
        s = _scale_factors(nm)
        if np.any(np.abs(s - 1.0) > NORMAL_TOLERANCE):
            own_view = "its own view" if d.view is not None else "transform.view"
            sources = [src for src, m in ((_origin_of_world(scene, d), d.world), (own_view, view))
                       if np.any(np.abs(_scale_factors(m[:3, :3]) - 1.0) > NORMAL_TOLERANCE)]
            src = " and ".join(sources) or "World·View"
            span = fmt(s.min()) if np.isclose(s.min(), s.max()) else f"{fmt(s.min())}..{fmt(s.max())}"
            pairs.append((d.where, f"World·View scales (from {src}), so its inverse transpose turns unit "
                                   f"normals into length {span} and NORMALIZENORMALS is off; "
                                   "lighting comes out too dark or too bright; set "
                                   "render_state.normalizenormals = true (or take the scale out of the "
                                   "matrix)"))
    return _merge(pairs)


def _specular_off(scene: Scene, lit: list) -> list:
    off = [d.where for d in lit if not d.render_state.specularenable]
    if not off:
        return []
    tables = []
    for d in [d for d in lit if not d.render_state.specularenable]:      # the state in force at each
        at = scene.state_at(d)
        mine = (["[material] specular"] if not rgb_zero(at.material.specular) else []) + [
            f"light[{s.index}] specular" for s in at.enabled_lights if not rgb_zero(s.light.specular)]
        tables += [t for t in mine if t not in tables]
    if not tables:
        return []
    return [f"{', '.join(tables)}: a specular colour is set but SPECULARENABLE is off for {join(off)}; "
            "D3D9 then adds no highlight and the colour has no effect; "
            "set render_state.specularenable = true (or zero the specular colours)"]


def _lights_lost_in_view(scene: Scene, lit: list) -> list:
    """Enabled lights that the View in force at a lit draw takes out of float32 range (d3d.to_view says
    how D3D9 then lights them); once per light, whichever draws it is lost at."""
    lost = {}
    for d in lit:
        at = scene.state_at(d)
        for v in d3d.view_lights(at.lights, at.view):
            if v.lost:
                lost.setdefault((v.index, v.light, v.lost), v)
    lines = []
    for v in lost.values():
        where, kind = f"light[{v.index}]", v.light.type
        if v.lost == "position":
            lines.append(f"{where}: the {kind} light's position {fmt_vec(v.light.position)} overflows 32-bit "
                         f"floats once moved into view space by View, so it is beyond any range and adds "
                         f"nothing; move {where} position closer or check the view matrix")
        elif v.lost and kind == "directional":
            lines.append(f"{where}: the directional light's direction {fmt_vec(v.light.direction)} becomes "
                         "zero or overflows 32-bit floats once moved into view space by View, so L = 0: "
                         "N·L = 0 and only its ambient term adds (no diffuse, no specular); check the view "
                         f"matrix or {where} direction")
        elif v.lost:
            lines.append(f"{where}: the spot light's direction {fmt_vec(v.light.direction)} becomes zero or "
                         "overflows 32-bit floats once moved into view space by View, so rho = 0 is outside "
                         f"its cone and it adds nothing; check the view matrix or {where} direction")
    return lines


def _lights_missing_geometry(scene: Scene, lit: list) -> list:
    """Point and spot lights that reach no vertex of the draws they are enabled for (each in the View in
    force at that draw): for a frame without per-draw state, the frame's lit vertices."""
    users: dict = {}                      # (index, light) -> [(draw, its ViewLight)], in draw order
    for d in lit:
        at = scene.state_at(d)
        for v in d3d.view_lights([s for s in at.lights if s.light.type in ("point", "spot")], at.view):
            if not v.adds_nothing:                     # _lights_lost_in_view says why
                users.setdefault((v.index, v.light), []).append((d, v))
    lines = []
    for (index, L), pairs in sorted(users.items(), key=lambda kv: kv[0][0]):
        where = f"light[{index}]"
        draws = [d for d, _ in pairs]
        # D3D9's cuts at each lit vertex, as the variants' reach test makes them (plan.variants.cut_off)
        cuts = [cut_off(v, view_positions(d, scene.state_at(d).view)) for d, v in pairs]
        dist, beyond, rho, outside = (np.concatenate(c) for c in zip(*cuts))
        n = len(dist)
        whose = (f"the frame's {n} lit vertices" if len(draws) == len(lit)
                 else f"the {n} lit vertices of {join([d.where for d in draws])}")
        whose_all = (f"all {n} lit vertices of the frame" if len(draws) == len(lit)
                     else f"all {n} lit vertices of {join([d.where for d in draws])}")
        # Per-pixel draws light interpolated positions, which can fall inside a cone or range between vertices.
        caveat = (" (perpixel draws may still catch it between vertices)"
                  if any(d.render_state.shademode == "perpixel" for d in draws) else "")
        nearest = float(dist.min())
        if beyond.all():
            lines.append(f"{where}: the {L.type} light's range {fmt(L.range)} reaches none of {whose} "
                         f"(the nearest is {fmt(nearest)} away) and D3D9 cuts light off "
                         f"beyond the range, so it lights nothing{caveat}; set {where} range >= "
                         f"{fmt(math.ceil(nearest))} or move its position closer")
        if L.type == "spot":
            away = dist > 0
            if away.any() and outside[away].all():
                off_axis = math.acos(float(np.clip(rho[away].max(), -1.0, 1.0)))
                need = 2 * off_axis
                widen = (f" or widen phi (phi > {fmt(need)} rad)" if need < math.pi else
                         " (no phi up to pi reaches it from this direction)")
                lines.append(f"{where}: the spot light's cone (phi = {fmt(L.phi)} rad, half angle "
                             f"{fmt(math.degrees(L.phi / 2))}°) misses {whose_all} (the "
                             f"closest is {fmt(math.degrees(off_axis))}° off its axis), and D3D9 lights per "
                             f"vertex, so it lights nothing{caveat}; aim {where} direction at the "
                             f"geometry{widen}")
    return lines
