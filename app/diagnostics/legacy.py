"""What the legacy path (GL's fixed function, app/plan/legacy.py) loses against D3D9, per draw.

`losses(scene, draw)` names each D3D9 state the glLight port approximates or drops for that draw, and
only where it changes this frame: a Range that no vertex of the draw lies beyond, or a spot cone that
reaches none of them, is not listed. `legacy_lines(scene, draws)` is `explain --path legacy`'s section:
the GL lights and, per draw, what GL is given and what it loses. No GL: the mapping is plain numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import d3d
from ..plan.legacy import GL_NAMES, MAX_SHININESS, gl_lights, legacy_draw
from ..scene import Draw, Scene
from .caveats import SOURCE_NAMES, fmt, fmt_vec, rgb_zero, used_vertices, view_positions

SOURCE_STATES = {"diffuse": "diffusematerialsource", "ambient": "ambientmaterialsource",
                 "emissive": "emissivematerialsource", "specular": "specularmaterialsource"}


@dataclass(frozen=True)
class Loss:
    verb: str          # "approximates" or "drops"
    state: str         # the D3D9 state, as the scene file names it
    what: str          # what GL does instead, and how much of the draw it touches

    def __str__(self) -> str:
        return f"{self.verb} {self.state}: {self.what}"


def _specular_live(scene: Scene, draw: Draw) -> bool:
    st = draw.render_state
    return (st.specularenable and draw.fvf.normal
            and any(not rgb_zero(s.light.specular) for s in scene.state_at(draw).enabled_lights))


def losses(scene: Scene, draw: Draw) -> list:
    """Each D3D9 state of this draw that the legacy path approximates or drops, where it shows."""
    st = draw.render_state
    if draw.fvf.rhw:                   # never lit; what is lost is 1/w, where it varies
        rhw = used_vertices(draw)["position"][:, 3]
        if rhw.min() == rhw.max():
            return []
        return [Loss("drops", "rhw (D3DFVF_XYZRHW)", f"glOrtho over the back buffer's pixels takes x, y, z with "
                                                     f"w = 1, and rhw here runs {fmt(rhw.min())}..{fmt(rhw.max())}: "
                                                     "colours interpolate linearly on screen, not "
                                                     "perspective-correctly")]
    if not st.lighting:
        return []                      # unlit: vertex colours and the colour sum, exactly
    out = []
    if st.shademode == "perpixel":
        out.append(Loss("approximates", "shademode perpixel",
                        "GL's fixed function lights per vertex only: GL_SMOOTH, i.e. gouraud"))
    specular = _specular_live(scene, draw)
    if specular and st.specular_model == "reflect":
        out.append(Loss("approximates", "specular_model reflect",
                        "GL's only specular is the halfway form (N·H)^Power"))
    m = scene.state_at(draw).material
    if specular and m.power > MAX_SHININESS:
        out.append(Loss("approximates", f"[material] power {fmt(m.power)}",
                        f"GL_SHININESS is at most {fmt(MAX_SHININESS)}: highlights come out wider"))
    plan = legacy_draw(scene, draw)
    if plan.color.dropped:
        fed = ", ".join(plan.color.tracks)
        source = SOURCE_NAMES["color1" if plan.color.field == "diffuse" else "color2"]
        for which, src in plan.color.dropped:
            out.append(Loss("drops", f"render_state.{SOURCE_STATES[which]} {src}",
                            f"glColorMaterial feeds one vertex colour ({source} -> {fed}); "
                            f"{which} is [material] {which} {fmt_vec(getattr(m, which))} instead"))
    if specular:
        out.append(Loss("drops", "the specular alpha (colour1.a = Cs.a)",
                        "GL's secondary colour has no alpha; no effect on the frame (alpha is colour0.a)"))
    return out + _light_losses(scene, draw)


def _light_losses(scene: Scene, draw: Draw) -> list:
    out = []
    at = scene.state_at(draw)                  # the View and lights in force at the draw
    P = view_positions(draw, at.view)
    n = len(P)
    scaled = np.zeros(n)            # per vertex: sum over the lights of Atten times its largest colour
    on_light = np.zeros(n, dtype=bool)
    for slot, v in zip(at.enabled_lights, d3d.view_lights(at.enabled_lights, at.view)):
        L = v.light
        if L.type == "directional" or v.adds_nothing:
            continue
        delta = P - v.position                 # light to vertex
        dist = np.linalg.norm(delta, axis=1)
        reach = dist <= L.range
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            atten = 1.0 / (L.attenuation0 + L.attenuation1 * dist + L.attenuation2 * dist * dist)
        biggest = max(abs(c) for c in (*L.ambient[:3], *L.diffuse[:3], *L.specular[:3]))
        if biggest > 0:
            scaled += np.where(reach, atten * biggest, 0.0)
        on_light |= reach & (dist == 0)
        beyond = int(np.count_nonzero(~reach))
        if beyond:
            out.append(Loss("drops", f"light[{slot.index}] range {fmt(L.range)}",
                            f"GL has no cut: {beyond} of {n} vertices lie beyond it and are lit"))
        if L.type == "spot" and L.theta < L.phi and L.falloff != 0.0:
            away = dist > 0
            rho = (delta[away] @ v.direction) / dist[away]
            inside = int(np.count_nonzero(rho > math.cos(L.phi / 2.0)))
            if inside:
                light = next(g for g in gl_lights(scene, draw) if g.index == slot.index)
                out.append(Loss("approximates", f"light[{slot.index}] theta {fmt(L.theta)} / falloff "
                                                f"{fmt(L.falloff)}",
                                f"GL has no inner cone: spot factor rho^{fmt(light.spot_exponent)} inside "
                                f"GL_SPOT_CUTOFF {fmt(light.spot_cutoff)}° (phi/2) instead of 1 inside "
                                f"theta/2 and D3D's falloff between; {inside} of {n} vertices inside the cone"))
    hard = int(np.count_nonzero(on_light | ~(scaled < d3d.FLT_MAX)))
    if hard:
        out.append(Loss("approximates", "D3D9's arithmetic rules (1/0 = inf, 0·inf = 0, saturate(inf) = 1)",
                        f"{hard} of {n} vertices sit on a light or get light sums beyond float32; GL's "
                        "fixed function computes IEEE floats there (0·inf = NaN)"))
    return out


def _light_line(light) -> str:
    head = f"    light[{light.index}] -> GL_LIGHT{light.slot}: {light.type}, GL_POSITION {fmt_vec(light.position)}"
    if light.type == "directional":
        return head
    a0, a1, a2 = light.attenuation
    line = f"{head}, attenuation 1/({fmt(a0)} + {fmt(a1)}·d + {fmt(a2)}·d²), range {fmt(light.range)} dropped"
    if light.type == "spot":
        line += (f", GL_SPOT_DIRECTION {fmt_vec(light.spot_direction)}, GL_SPOT_CUTOFF "
                 f"{fmt(light.spot_cutoff)}°, GL_SPOT_EXPONENT {fmt(light.spot_exponent)}")
    return line


def _draw_line(scene: Scene, draw: Draw) -> str:
    p = legacy_draw(scene, draw)
    bits = [GL_NAMES[p.shade]]
    if not p.lighting:
        bits.append("lighting off, vertex diffuse" if p.primary else "lighting off, white")
        if p.secondary:
            bits.append("+ vertex specular (GL_COLOR_SUM)")
        return ", ".join(bits)
    bits.append("GL_LIGHTING")
    if p.color.mode is not None:
        source = SOURCE_NAMES["color1" if p.color.field == "diffuse" else "color2"]
        bits.append(f"glColorMaterial({GL_NAMES[p.color.mode]}) from {source}")
    bits.append(f"GL_SHININESS {fmt(p.shininess)}")
    bits.append("local viewer" if p.local_viewer else "infinite viewer")
    if p.normalize:
        bits.append("GL_NORMALIZE")
    return ", ".join(bits)


def legacy_lines(scene: Scene, draws: list) -> list:
    """`explain --path legacy`: the GL lights, and per draw what GL gets and what it loses."""
    out = ["legacy path (GL fixed function, compatibility profile; eye space = view space with z flipped):"]
    lights = gl_lights(scene)
    out.append(f"  lights: {len(lights)}" + ("" if lights else " (none)"))
    out += [_light_line(g) for g in lights]
    frame = scene.frame_state
    for d in draws:                   # glLight again before a draw whose lights or View differ
        at = scene.state_at(d)
        if at.lights != frame.lights or not np.array_equal(at.view, frame.view):
            mine = gl_lights(scene, d)
            out.append(f"  {d.where}: its own lights: {len(mine)}" + ("" if mine else " (none)"))
            out += ["  " + _light_line(g) for g in mine]
    out.append("  draws:")
    order, groups = [], {}
    for d in draws:
        lost = losses(scene, d)
        body = [f"{_draw_line(scene, d)}"]
        body += [f"      {x}" for x in lost] if lost else ["      exact: nothing approximated or dropped"]
        body = tuple(body)
        if body not in groups:
            groups[body] = []
            order.append(body)
        groups[body].append(d.where)
    for body in order:
        out.append(f"    {', '.join(groups[body])}: {body[0]}")
        out += list(body[1:])
    return out
