"""Direct3D 9 fixed-function vertex lighting in float64, written from docs/d3d9-lighting.md.

This is the independent half of the GL check: it never looks at the shaders. Everything works on
arrays of points so the same `shade` serves per-vertex lighting (GOURAUD, FLAT, PHONG) and this
project's PERPIXEL mode (the same equation per fragment, fed interpolated P, N and vertex colours).
All vectors are in view space (eye at the origin looking along +z, left-handed, row vectors).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional, Sequence

import numpy as np

from .. import d3d
from ..d3d import FVF, Light, Material, RenderState

EYE_DIRECTION_INFINITE = np.array([0.0, 0.0, -1.0])   # toward the eye when LOCALVIEWER is FALSE


@dataclass(frozen=True)
class ViewLight:
    """One enabled D3DLIGHT9 moved into view space by View only (position w=1, direction w=0)."""
    type: str
    diffuse: np.ndarray      # (4,)
    specular: np.ndarray     # (4,)
    ambient: np.ndarray      # (4,)
    position: np.ndarray     # (3,) view space
    direction: np.ndarray    # (3,) view space, normalised (zero stays zero)
    range: float
    falloff: float
    attenuation: tuple       # (a0, a1, a2)
    cos_half_theta: float
    cos_half_phi: float


def view_lights(lights: Sequence, view: np.ndarray) -> list:
    """The enabled lights of a scene (LightSlot or Light) in view space, in index order. A light that View
    takes out of float32 range is lit as D3D9 computes it (the spec's "Lights that leave float range in
    view space"): a direction that becomes zero or overflows is L = 0, kept as a zero direction (a
    directional light keeps its ambient term, a spot's rho = 0 is outside its cone); a point or spot
    light whose position overflows is beyond any Range, so it is left out."""
    out = []
    view = np.asarray(view, dtype=np.float64)
    for item in lights:
        if hasattr(item, "enabled"):
            if not item.enabled:
                continue
            item = item.light
        lt: Light = item
        with np.errstate(over="ignore", invalid="ignore"):
            pos = np.append(np.asarray(lt.position, np.float64), 1.0) @ view
            direction = np.append(np.asarray(lt.direction, np.float64), 0.0) @ view
        if lt.type != "directional" and not np.all(np.abs(pos[:3]) <= d3d.FLT_MAX):
            continue                     # beyond any Range: adds nothing
        direction = direction[:3] if np.all(np.abs(direction[:3]) <= d3d.FLT_MAX) else np.zeros(3)
        direction = safe_normalize(direction[None, :])[0]
        out.append(ViewLight(type=lt.type, diffuse=np.asarray(lt.diffuse, np.float64),
                             specular=np.asarray(lt.specular, np.float64),
                             ambient=np.asarray(lt.ambient, np.float64), position=pos[:3],
                             direction=direction, range=float(lt.range), falloff=float(lt.falloff),
                             attenuation=(float(lt.attenuation0), float(lt.attenuation1),
                                          float(lt.attenuation2)),
                             cos_half_theta=float(np.cos(lt.theta / 2.0)),
                             cos_half_phi=float(np.cos(lt.phi / 2.0))))
    return out


def safe_normalize(v: np.ndarray) -> np.ndarray:
    """normalize() that leaves zero vectors zero instead of producing NaN (the spec's guard)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def view_space(positions: np.ndarray, normals: Optional[np.ndarray], world: np.ndarray, view: np.ndarray,
               normalizenormals: bool) -> tuple:
    """P = P4.xyz / P4.w with P4 = (position, 1)·World·View, and N = normal·M with M the upper-left 3x3
    of the inverse-transpose of the 4x4 World·View (normalised only when NORMALIZENORMALS is TRUE; zero
    normals stay zero; no normal means N = 0). A w of 0 puts the point at ±FLT_MAX, as 1/0 = inf and
    0·inf = 0 would, kept finite."""
    wv = np.asarray(world, np.float64) @ np.asarray(view, np.float64)
    pos = np.asarray(positions, np.float64)
    P4 = pos @ wv[:3] + wv[3]
    w = P4[:, 3:]
    with np.errstate(divide="ignore", invalid="ignore"):
        P = np.where(w != 0, P4[:, :3] / np.where(w != 0, w, 1.0), np.sign(P4[:, :3]) * d3d.FLT_MAX)
    P = np.clip(P, -d3d.FLT_MAX, d3d.FLT_MAX)
    if normals is None:
        return P, np.zeros_like(P)
    N = np.asarray(normals, np.float64) @ d3d.normal_matrix(wv)
    if normalizenormals:
        N = safe_normalize(N)
    return P, N


def _source(which: str, state: RenderState, fvf: FVF, material: Material, color1, color2) -> np.ndarray:
    """Cd/Cs/Ca/Ce as (4, n) (vertex colour) or (4, 1) (material), after D3D9's fall-back."""
    src = d3d.material_source(state, which, fvf)
    if src == "color1":
        return color1
    if src == "color2":
        return color2
    return np.asarray(getattr(material, which), np.float64)[:, None]


def _rows(a, k: int) -> Optional[np.ndarray]:
    """(n, k) input as contiguous (k, n): component-major, so each vector operation runs on long rows."""
    return None if a is None else np.ascontiguousarray(np.asarray(a, np.float64).reshape(-1, k).T)


def _dot3(a, b) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _mul(a, b) -> np.ndarray:
    """D3D9's vertex-pipeline multiply: 0 times anything is 0, so an infinite attenuation (a light
    exactly on a vertex with attenuation0 = 0: 1/0) never turns into NaN through a zero factor."""
    with np.errstate(invalid="ignore"):
        out = np.multiply(a, b)
    if np.all(np.isfinite(b)) and np.all(np.isfinite(a)):
        return out
    return np.where((np.asarray(a) == 0) | (np.asarray(b) == 0), 0.0, out)


def _normalize3(v) -> np.ndarray:
    """normalize() of (3, n) vectors that leaves zero vectors zero instead of producing NaN."""
    n = np.sqrt(_dot3(v, v))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = v / n                  # a plain divide, then zero the few zero (or NaN) lengths:
    bad = ~(n > 0)                   # the same values as divide(where=n > 0), at less cost
    if bad.any():
        out[..., bad] = 0.0
    return out


@dataclass(frozen=True)
class Surface:
    """What is lit: n view-space points P with normals N (used exactly as given: the caller normalises
    them when NORMALIZENORMALS says so), and their vertex diffuse and specular colours as RGBA floats
    (None when the format lacks them). Per vertex, or per fragment (interpolated) for PERPIXEL."""
    P: np.ndarray
    N: np.ndarray
    color1: Optional[np.ndarray] = None
    color2: Optional[np.ndarray] = None


def shade(surface: Surface, fvf: FVF, state: RenderState, material: Material,
          lights: Sequence[ViewLight]) -> tuple:
    """colour0 and colour1 (each (n, 4) float64, saturated) of `surface` lit by `lights`."""
    P, N = _rows(surface.P, 3), _rows(surface.N, 3)
    n = P.shape[1]
    color1, color2 = _rows(surface.color1, 4), _rows(surface.color2, 4)
    vertex_spec = color2 if color2 is not None else np.zeros((4, n))
    if not state.lighting:
        c0 = color1 if color1 is not None else np.ones((4, n))
        return np.clip(c0, 0.0, 1.0).T, np.clip(vertex_spec, 0.0, 1.0).T

    Cd = _source("diffuse", state, fvf, material, color1, color2)
    Cs = _source("specular", state, fvf, material, color1, color2)
    Ca = _source("ambient", state, fvf, material, color1, color2)
    Ce = _source("emissive", state, fvf, material, color1, color2)
    Ga = d3d.d3dcolor_to_rgba([state.ambient])[0][:, None]

    A = np.zeros((3, n))             # ambient and diffuse alpha are never used (alpha = Cd.a)
    D = np.zeros((3, n))
    S = np.zeros((3, n))
    power = float(material.power)
    E = _normalize3(-P) if state.localviewer else EYE_DIRECTION_INFINITE[:, None]
    for lt in lights:
        if lt.type == "directional":
            L = -lt.direction[:, None]
            atten = np.ones(n)
        else:
            delta = lt.position[:, None] - P
            d = np.sqrt(_dot3(delta, delta))
            L = _normalize3(delta)
            a0, a1, a2 = lt.attenuation
            with np.errstate(divide="ignore"):
                atten = np.where(d > lt.range, 0.0, 1.0 / (a0 + a1 * d + a2 * d * d))   # inf at d = 0 = a0
        if lt.type == "spot":
            rho = -_dot3(L, lt.direction)
            ct, cp = lt.cos_half_theta, lt.cos_half_phi
            spot = (rho > ct).astype(np.float64)
            between = (rho > cp) & (rho <= ct)
            if np.any(between):   # only reachable when cos(φ/2) < cos(θ/2), so never 0/0
                spot[between] = ((rho[between] - cp) / (ct - cp)) ** lt.falloff
            atten = _mul(spot, atten)
        NdotL = _dot3(N, L)
        A += _mul(lt.ambient[:3, None], atten)
        D += _mul(lt.diffuse[:3, None], _mul(np.maximum(NdotL, 0.0), atten))
        if state.specular_model == "reflect":
            # The lecture's Phong form: (E·R)^Power with R = reflect(-L, N) = 2(N·L)N - L.
            base = _dot3(E, 2.0 * NdotL * N - L)
        else:
            base = _dot3(N, _normalize3(L + E))
        lit = (NdotL > 0.0) & (base > 0.0)
        if power == 0.0:
            factor = lit.astype(np.float64)
        else:
            factor = np.where(lit, np.power(np.where(lit, base, 1.0), power), 0.0)
        S += _mul(lt.specular[:3, None], _mul(factor, atten))

    c0 = np.empty((4, n))
    c0[:3] = Ce[:3] + Ca[:3] * Ga[:3] + _mul(Ca[:3], A) + _mul(Cd[:3], D)
    c0[3] = Cd[3]
    if state.specularenable:     # colour1.a is Cs.a: the lights' Specular.a plays no part
        c1 = np.empty((4, n))
        c1[:3] = _mul(Cs[:3], S)
        c1[3] = Cs[3]
    else:
        c1 = vertex_spec
    return np.clip(c0, 0.0, 1.0).T, np.clip(np.broadcast_to(c1, (4, n)), 0.0, 1.0).T


def vertex_inputs(draw) -> tuple:
    """(positions, normals or None, diffuse RGBA or None, specular RGBA or None) of a draw's vertices."""
    v = draw.vertices
    fvf = draw.fvf
    pos = v["position"].astype(np.float64)
    nrm = v["normal"].astype(np.float64) if fvf.normal else None
    c1 = d3d.d3dcolor_to_rgba(v["diffuse"]) if fvf.diffuse else None
    c2 = d3d.d3dcolor_to_rgba(v["specular"]) if fvf.specular else None
    return pos, nrm, c1, c2


def vertex_colors(scene, draw, lights: Optional[list] = None) -> tuple:
    """(colour0, colour1), each (N, 4) float64, for every vertex of `draw` as D3D9's vertex pipeline
    computes them (the values the GL renderer's transform feedback should reproduce)."""
    state, at = draw.render_state, scene.state_at(draw)     # View, material, lights in force at the draw
    if lights is None:
        lights = view_lights(at.lights, at.view)
    pos, nrm, c1, c2 = vertex_inputs(draw)
    if draw.fvf.rhw:      # D3DFVF_XYZRHW: never lit, whatever LIGHTING says
        state = replace(state, lighting=False)
        P, N = np.zeros((len(pos), 3)), np.zeros((len(pos), 3))
    else:
        P, N = view_space(pos, nrm, draw.world, at.view, state.normalizenormals)
    return shade(Surface(P, N, c1, c2), draw.fvf, state, at.material, lights)
