"""What the renderer will do for a scene, as printable text (`explain`): the diagnostics, each draw's
vertex format and size, the lights in view space, the live terms of the lighting equation and the
shader variants with their GLSL #defines. It needs no GL: "model only what a scene needs" made visible.
For the legacy path (GL's fixed function) the variants give way to what that port sets and loses
(legacy.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import d3d
from ..files import count
from ..plan.variants import scene_variants, slot_order
from ..scene import Draw, Scene, frame_draws
from .caveats import SOURCE_NAMES, ambient_rgb, color_source_zero, diagnose, fmt, fmt_vec, join, rgb_zero
from .legacy import legacy_lines

PATHS = ("glsl", "legacy")


@dataclass
class _Group:
    key: object
    ambient: int
    material: object             # the material in force at its draws (terms name its colours)
    wheres: list
    draw: Draw


def _light_lines(state, head: str = "lights", indent: str = "  ") -> list:
    """The lights enabled under `state` (a DrawState) in view space by its View."""
    views = slot_order(d3d.view_lights(state.lights, state.view))
    out = []
    enabled = state.enabled_lights
    disabled = [s for s in state.lights if not s.enabled]
    out.append(f"{head}: {len(enabled)} enabled in view space (moved by View only; "
               f"slots by type, then index){'' if not disabled else ', disabled: ' + ', '.join(f'light[{s.index}]' for s in disabled)}")
    if not enabled:
        out.append(f"{indent}(none)")
    for i, v in enumerate(views):
        L, slot = v.light, v
        head = f"{indent}light[{slot.index}] -> slot {i}: {L.type}"
        if v.lost:
            head += (f" (its {v.lost} is lost in view space: "
                     f"{'ambient only' if not v.adds_nothing else 'adds nothing'})")
        cols = (f"diffuse {fmt_vec(L.diffuse)}, specular {fmt_vec(L.specular)}, ambient {fmt_vec(L.ambient)}")
        if L.type == "directional":
            out.append(f"{head}, direction {fmt_vec(views[i].direction)} (L = -direction), {cols}")
            continue
        att = (f"attenuation 1/({fmt(L.attenuation0)} + {fmt(L.attenuation1)}·d + {fmt(L.attenuation2)}·d²)")
        line = f"{head}, position {fmt_vec(views[i].position)}"
        if L.type == "spot":
            line += f", direction {fmt_vec(views[i].direction)}"
        line += f", range {fmt(L.range)}, {att}"
        if L.type == "spot":
            ct, cp, fo = views[i].cos_half_theta, views[i].cos_half_phi, L.falloff
            line += (f", cone theta {fmt(L.theta)} rad ({fmt(math.degrees(L.theta))}°) / phi {fmt(L.phi)} rad "
                     f"({fmt(math.degrees(L.phi))}°): cos(theta/2) {fmt(ct)}, cos(phi/2) {fmt(cp)}, "
                     f"falloff {fmt(fo)}")
        out.append(f"{line}, {cols}")
    return out


def _per_draw_lines(scene: Scene, draws: list) -> list:
    """Each draw whose material, lights, View or Projection differ from the frame's: what it has instead
    (nothing for a frame without per-draw state)."""
    frame = scene.frame_state
    out = []
    for d in draws:
        at = scene.state_at(d)
        if at == frame:
            continue
        own = [name for name, same in (("material", at.material == frame.material),
                                       ("lights", at.lights == frame.lights),
                                       ("view", np.array_equal(at.view, frame.view)),
                                       ("projection", np.array_equal(at.projection, frame.projection))) if not same]
        out.append(f"  {d.where}: its own {', '.join(own)}")
        if "material" in own:
            m = at.material
            out.append(f"    material: diffuse {fmt_vec(m.diffuse)}, ambient {fmt_vec(m.ambient)}, specular "
                       f"{fmt_vec(m.specular)}, emissive {fmt_vec(m.emissive)}, power {fmt(m.power)}")
        if "lights" in own or "view" in own:
            out += _light_lines(at, "    lights", "      ")
    return (["state that changes between draws (the frame's tables hold for the other draws):"] + out
            if out else [])


def _term_lines(scene: Scene, g: _Group) -> list:
    key, d, st, m = g.key, g.draw, g.draw.render_state, g.material
    if not key.lighting:
        c0 = "vertex diffuse" if d.fvf.diffuse else "white (no diffuse in the format)"
        c1 = "vertex specular" if d.fvf.specular else "0"
        why = "pre-transformed (xyzrhw), never lit whatever lighting says" if d.fvf.rhw else "unlit"
        return [f"    {why}: colour0 = {c0}, colour1 = {c1}"
                f"{' (added: specularenable)' if st.specularenable else ' (not added: specularenable off)'}"]
    lights = [s.light for s in scene.state_at(d).enabled_lights]
    Cd, Cs, Ca, Ce = key.sources
    ga = ambient_rgb(st.ambient)

    def src(name, which):
        if name == "material":
            table = "[material]" if m == scene.material else f"[{d.where}.material]"
            return f"{table} {which} {fmt_vec(getattr(m, which))}"
        return SOURCE_NAMES[name]

    def live(flag, why_not):
        return "live" if flag else f"dead ({why_not})"

    zero = lambda which: color_source_zero(scene, d, which)
    light_amb = any(not rgb_zero(L.ambient) for L in lights)
    amb_ok = not zero("ambient") and (not rgb_zero(ga) or light_amb)
    amb_why = ("Ca is zero" if zero("ambient") else "Ga is zero and no light has ambient")
    dif_ok = d.fvf.normal and any(not rgb_zero(L.diffuse) for L in lights) and not zero("diffuse")
    dif_why = ("no normal in the format" if not d.fvf.normal else
               "no enabled light with diffuse" if not any(not rgb_zero(L.diffuse) for L in lights) else
               "Cd is zero")
    spec_lights = any(not rgb_zero(L.specular) for L in lights)
    spec_ok = key.specular and d.fvf.normal and spec_lights and not zero("specular")
    spec_why = ("specularenable off" if not st.specularenable else "no normal in the format"
                if not d.fvf.normal else "no enabled light with specular" if not spec_lights else "Cs is zero")
    emi_ok = not zero("emissive")
    out = [
        f"    ambient  Ca·(Ga + ΣLa·Atten·Spot): {live(amb_ok, amb_why)}; Ca = {src(Ca, 'ambient')}, "
        f"Ga = render_state.ambient 0x{st.ambient:08X}",
        f"    diffuse  Cd·ΣLd·max(N·L,0)·Atten·Spot: {live(dif_ok, dif_why)}; Cd = {src(Cd, 'diffuse')}",
    ]
    if key.specular:
        form = "(N·H)^Power, halfway" if key.specular_model == "halfway" else "(E·R)^Power, reflect"
        view_s = "local viewer" if key.localviewer else "non-local viewer"
        out.append(f"    specular Cs·ΣLs·{form}, {view_s}, Power {fmt(m.power)}: {live(spec_ok, spec_why)}; "
                   f"Cs = {src(Cs, 'specular')}")
    else:
        out.append(f"    specular: dead (specularenable off; colour1 = "
                   f"{'vertex specular, unlit' if d.fvf.specular else '0'})")
    out.append(f"    emissive Ce: {live(emi_ok, 'Ce is zero')}; Ce = {src(Ce, 'emissive')}")
    out.append(f"    normals: {'normalized (normalizenormals)' if key.normalizenormals else 'used as given'}"
               if d.fvf.normal else "    normals: none (N = 0)")
    return out


def explain(scene: Scene, path: str = "glsl") -> str:
    """The diagnostics plus what the renderer of `path` ("glsl" or "legacy") will do, as printable text."""
    if path not in PATHS:
        raise ValueError(f"path must be one of {PATHS}, got {path!r}")
    draws = frame_draws(scene)
    out = [f"scene: {scene.path}",
           f"target: {scene.target.width}x{scene.target.height}, clear 0x{scene.target.clear:08X}"]
    diags = diagnose(scene, draws)
    out.append(f"diagnostics: {len(diags) or 'none'}")
    out += [f"  warning: {d}" for d in diags]

    groups: list = []
    out.append(f"draws: {len(draws)} (file order, blocks as indexed triangle lists)")
    for d, (key, reach) in zip(draws, scene_variants(scene, draws)):
        at = scene.state_at(d)
        enabled = len(at.enabled_lights)
        gid = next((i for i, g in enumerate(groups) if g.key == key and g.ambient == d.render_state.ambient
                    and g.material == at.material), None)
        if gid is None:
            groups.append(_Group(key=key, ambient=d.render_state.ambient, material=at.material, wheres=[d.where],
                                 draw=d))
            gid = len(groups) - 1
        else:
            groups[gid].wheres.append(d.where)
        idx = (f"{count(d.index_count, 'index', 'indices')} (16-bit)" if d.indices is not None
               else "no indices (DrawPrimitiveUP)")
        st = d.render_state
        lighting = ("pre-transformed (no World, View, Projection or lights)" if d.fvf.rhw else
                    f"lighting {'on' if st.lighting else 'off'}")
        if st.lighting and not d.fvf.rhw and len(reach) < enabled:
            reached = {v.index for v in reach}
            missed = ", ".join(f"light[{s.index}]" for s in at.enabled_lights if s.index not in reached)
            lighting += f", {len(reach)} of {enabled} lights reach it ({missed}: Range or cone misses it)"
        out.append(f"  {d.where}: {d.primitive}, fvf {d.fvf.name} ({d.vertices.dtype.itemsize} bytes per "
                   f"vertex), {count(d.vertex_count, 'vertex', 'vertices')}, {idx}, {count(d.triangle_count, 'triangle')}; "
                   f"{st.shademode}, {lighting}"
                   f"{f'; variant #{gid + 1}' if path == 'glsl' else ''}")
    out += _light_lines(scene.frame_state)
    out += _per_draw_lines(scene, draws)
    if path == "legacy":
        return "\n".join(out + legacy_lines(scene, draws)) + "\n"
    distinct = len({g.key for g in groups})
    out.append(f"shader variants: {distinct}" + ("" if distinct == len(groups) else
               f" ({len(groups)} groups of terms: the same variant under another material)"))
    for i, g in enumerate(groups, 1):
        out.append(f"  #{i} {g.key.label}  ({join(g.wheres)})")
        out.append("    terms:")
        out += ["  " + t for t in _term_lines(scene, g)]
        out.append("    GLSL:")
        out += [f"      #define {k} {v}" for k, v in g.key.defines().items()]
    return "\n".join(out) + "\n"
