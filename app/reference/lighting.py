"""Direct3D 9 fixed-function vertex lighting in float64, written from ../shared/spec/d3d9-lighting.md.

This is the independent half of the GL check: it never looks at the shaders. Everything works on
arrays of points so the same `shade` serves per-vertex lighting (GOURAUD, FLAT, PHONG) and this
project's PERPIXEL mode (the same equation per fragment, fed interpolated P, N and vertex colours).
All vectors are in view space (eye at the origin looking along +z, left-handed, row vectors).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .. import d3d
from ..d3d import FVF, Light, Material, RenderState

WHITE = np.array([1.0, 1.0, 1.0, 1.0])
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
    """The enabled lights of a scene (LightSlot or Light) in view space, in index order."""
    out = []
    view = np.asarray(view, dtype=np.float64)
    for item in lights:
        if hasattr(item, "enabled"):
            if not item.enabled:
                continue
            item = item.light
        lt: Light = item
        pos = np.append(np.asarray(lt.position, np.float64), 1.0) @ view
        direction = np.append(np.asarray(lt.direction, np.float64), 0.0) @ view
        direction = _safe_normalize(direction[None, :3])[0]
        out.append(ViewLight(type=lt.type, diffuse=np.asarray(lt.diffuse, np.float64),
                             specular=np.asarray(lt.specular, np.float64),
                             ambient=np.asarray(lt.ambient, np.float64), position=pos[:3],
                             direction=direction, range=float(lt.range), falloff=float(lt.falloff),
                             attenuation=(float(lt.attenuation0), float(lt.attenuation1),
                                          float(lt.attenuation2)),
                             cos_half_theta=float(np.cos(lt.theta / 2.0)),
                             cos_half_phi=float(np.cos(lt.phi / 2.0))))
    return out


def _safe_normalize(v: np.ndarray) -> np.ndarray:
    """normalize() that leaves zero vectors zero instead of producing NaN (the spec's guard)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def view_space(positions: np.ndarray, normals: Optional[np.ndarray], world: np.ndarray, view: np.ndarray,
               normalizenormals: bool) -> tuple:
    """P = position·World·View and N = normal·inverse-transpose(World·View) (normalised only when
    NORMALIZENORMALS is TRUE; zero normals stay zero; no normal means N = 0)."""
    wv = np.asarray(world, np.float64) @ np.asarray(view, np.float64)
    pos = np.asarray(positions, np.float64)
    P = pos @ wv[:3, :3] + wv[3, :3]
    if normals is None:
        return P, np.zeros_like(P)
    N = np.asarray(normals, np.float64) @ d3d.normal_matrix(wv)
    if normalizenormals:
        N = _safe_normalize(N)
    return P, N


def _source(which: str, state: RenderState, fvf: FVF, material: Material, color1, color2, n: int):
    src = d3d.material_source(state, which, fvf)
    if src == "color1":
        return np.asarray(color1, np.float64)
    if src == "color2":
        return np.asarray(color2, np.float64)
    return np.broadcast_to(np.asarray(getattr(material, which), np.float64), (n, 4))


def shade(P: np.ndarray, N: np.ndarray, color1: Optional[np.ndarray], color2: Optional[np.ndarray],
          fvf: FVF, state: RenderState, material: Material, lights: Sequence[ViewLight]) -> tuple:
    """colour0 and colour1 (each (n, 4) float64, saturated) at view-space points P with normals N.

    `color1`/`color2` are the vertex diffuse/specular as RGBA floats (None when the format lacks them);
    N is used exactly as given (the caller normalises it when NORMALIZENORMALS says so).
    """
    P = np.atleast_2d(np.asarray(P, np.float64))
    N = np.atleast_2d(np.asarray(N, np.float64))
    n = len(P)
    has1, has2 = color1 is not None, color2 is not None
    vertex_spec = np.asarray(color2, np.float64) if has2 else np.zeros((n, 4))
    if not state.lighting:
        c0 = np.asarray(color1, np.float64) if has1 else np.broadcast_to(WHITE, (n, 4))
        return np.clip(c0, 0.0, 1.0), np.clip(vertex_spec, 0.0, 1.0)

    Cd = _source("diffuse", state, fvf, material, color1, color2, n)
    Cs = _source("specular", state, fvf, material, color1, color2, n)
    Ca = _source("ambient", state, fvf, material, color1, color2, n)
    Ce = _source("emissive", state, fvf, material, color1, color2, n)
    Ga = d3d.d3dcolor_to_rgba([state.ambient])[0]

    A = np.zeros((n, 4))
    D = np.zeros((n, 4))
    S = np.zeros((n, 4))
    power = float(material.power)
    if state.localviewer:
        E = _safe_normalize(-P)
    else:
        E = np.broadcast_to(EYE_DIRECTION_INFINITE, P.shape)
    for lt in lights:
        if lt.type == "directional":
            L = np.broadcast_to(-lt.direction, P.shape)
            atten = np.ones(n)
        else:
            delta = lt.position - P
            d = np.linalg.norm(delta, axis=1)
            L = _safe_normalize(delta)
            a0, a1, a2 = lt.attenuation
            with np.errstate(divide="ignore"):
                atten = np.where(d > lt.range, 0.0, 1.0 / (a0 + a1 * d + a2 * d * d))
        if lt.type == "spot":
            rho = _dot(-L, lt.direction)
            ct, cp = lt.cos_half_theta, lt.cos_half_phi
            spot = np.zeros(n)
            spot[rho > ct] = 1.0
            between = (rho > cp) & (rho <= ct)
            if np.any(between):   # only reachable when cos(φ/2) < cos(θ/2), so never 0/0
                spot[between] = ((rho[between] - cp) / (ct - cp)) ** lt.falloff
            atten = atten * spot
        NdotL = _dot(N, L)
        A += lt.ambient * atten[:, None]
        D += lt.diffuse * (np.maximum(NdotL, 0.0) * atten)[:, None]
        if state.specular_model == "reflect":
            # The lecture's Phong form: (E·R)^Power with R = reflect(-L, N) = 2(N·L)N - L.
            R = 2.0 * NdotL[:, None] * N - L
            base = _dot(E, R)
        else:
            H = _safe_normalize(L + E)
            base = _dot(N, H)
        lit = (NdotL > 0.0) & (base > 0.0)
        factor = np.where(lit, 1.0 if power == 0.0 else np.power(np.where(lit, base, 1.0), power), 0.0)
        S += lt.specular * (factor * atten)[:, None]

    c0 = np.empty((n, 4))
    c0[:, :3] = Ce[:, :3] + Ca[:, :3] * Ga[:3] + Ca[:, :3] * A[:, :3] + Cd[:, :3] * D[:, :3]
    c0[:, 3] = Cd[:, 3]
    c1 = Cs * S if state.specularenable else vertex_spec
    return np.clip(c0, 0.0, 1.0), np.clip(c1, 0.0, 1.0)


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
    state = draw.render_state
    if lights is None:
        lights = view_lights(scene.lights, scene.view)
    pos, nrm, c1, c2 = vertex_inputs(draw)
    P, N = view_space(pos, nrm, draw.world, scene.view, state.normalizenormals)
    return shade(P, N, c1, c2, draw.fvf, state, scene.material, lights)
