"""The bench's float64 ground truth: per pixel, the ray through its centre meets the analytic height
field, and the D3D9 lighting equation is evaluated there with the true normal.

Independent by design: it has its own normalize, light transform and lighting equation (written from
docs/d3d9-lighting.md), because the error it reports must not come from the code it measures.
"""
from __future__ import annotations

import math
import time

import numpy as np

from .. import d3d
from ..scene import Block, HeightField, Scene


def _normalize(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _lipschitz(field) -> float:
    """An upper bound of |grad h| over the field."""
    s = field.spec
    if s.kind == "waves":
        kx, kz = 2 * np.pi / s.wavelength[0], 2 * np.pi / s.wavelength[1]
        return abs(s.amplitude) * math.hypot(kx, kz)
    if s.kind == "flat":
        return 0.0
    # heightmap (bilinear): its slope is bounded by the steepest neighbour difference per spacing
    img = field._img
    g = max(np.abs(np.diff(img, axis=0)).max(initial=0.0), np.abs(np.diff(img, axis=1)).max(initial=0.0))
    return float(g) / s.spacing * math.sqrt(2.0) * 1.01


def pixel_rays(scene: Scene) -> tuple:
    """(eye (3,), unit directions (H, W, 3)) in world space, one ray through each D3D9 pixel centre."""
    W, H = scene.target.width, scene.target.height
    vp = scene.view @ scene.projection
    inv = np.linalg.inv(vp)
    eye = np.linalg.inv(scene.view)[3, :3]
    jj, ii = np.mgrid[0:H, 0:W].astype(np.float64)
    ndc = np.stack([2.0 * ii / W - 1.0, 1.0 - 2.0 * jj / H, np.ones_like(ii), np.ones_like(ii)], axis=-1)
    far = ndc @ inv
    far = far[..., :3] / far[..., 3:4]
    return eye, _normalize(far - eye)


def intersect_heightfield(field, eye, dirs, box, tol=1e-5, max_iter=5000) -> tuple:
    """First intersection of each ray with y = h(x, z) inside box = (x0, x1, y0, y1, z0, z1).

    Returns (t (n,), hit (n,) bool, unresolved count). Sphere tracing with a per-ray Lipschitz bound
    never passes the first root; a ray is a hit once f(t) <= tol world units.
    """
    d = dirs.reshape(-1, 3)
    n = len(d)
    lo = np.array([box[0], box[2], box[4]])
    hi = np.array([box[1], box[3], box[5]])
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1, t2 = (lo - eye) * inv, (hi - eye) * inv
    tmin = np.where(np.isnan(t1), -np.inf, np.minimum(t1, t2))
    tmax = np.where(np.isnan(t1), np.inf, np.maximum(t1, t2))
    # a ray parallel to a slab is inside it or never
    par = d == 0
    outside = par & ((eye < lo) | (eye > hi))
    tmin = np.where(par, -np.inf, tmin)
    tmax = np.where(par, np.inf, tmax)
    t_in = np.maximum(tmin.max(axis=1), 0.0)
    t_out = tmax.min(axis=1)
    alive = (t_in <= t_out) & ~outside.any(axis=1)
    G = _lipschitz(field)
    L = np.abs(d[:, 1]) + G * np.hypot(d[:, 0], d[:, 2])
    L = np.maximum(L * 1.0001, 1e-12)
    t = t_in.copy()
    hit = np.zeros(n, dtype=bool)
    active = np.flatnonzero(alive)
    ex, ey, ez = eye
    for _ in range(max_iter):
        if not len(active):
            break
        ta = t[active]
        da = d[active]
        x, y, z = ex + ta * da[:, 0], ey + ta * da[:, 1], ez + ta * da[:, 2]
        f = y - field.height(x, z)
        done = f <= tol
        hit[active[done]] = True
        ta = ta + np.maximum(f, 0.0) / L[active]
        t[active] = ta
        keep = ~done & (ta <= t_out[active])
        active = active[keep]
    return t, hit, int(len(active))


def d3d_lighting(P, N, diffuse, scene: Scene, state: d3d.RenderState) -> np.ndarray:
    """D3D9's lighting at view-space points P (n, 3) with normals N and vertex diffuse (n, 4):
    the output merge's RGBA in 0..1, float64 (the spec's equations, written out again here)."""
    n = len(P)
    fvf = d3d.FVF(normal=True, diffuse=True)
    mat = scene.material

    def source(which):
        src = d3d.material_source(state, which, fvf)
        if src == "color1":
            return diffuse
        return np.broadcast_to(np.asarray(getattr(mat, which), np.float64), (n, 4))   # no COLOR2

    Cd, Cs, Ca, Ce = (source(w) for w in ("diffuse", "specular", "ambient", "emissive"))
    if not state.lighting:
        return np.clip(np.concatenate([diffuse[:, :3], diffuse[:, 3:]], axis=1), 0, 1)
    if state.normalizenormals:
        N = _normalize(N)
    Ga = d3d.d3dcolor_to_rgba([state.ambient])[0][:3]
    A, D, S = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    E = _normalize(-P) if state.localviewer else np.broadcast_to([0.0, 0.0, -1.0], P.shape)
    power = float(mat.power)
    view = scene.view
    for slot in scene.enabled_lights:
        lt = slot.light
        direction = _normalize((np.append(lt.direction, 0.0) @ view)[None, :3])[0]
        if lt.type == "directional":
            L = np.broadcast_to(-direction, P.shape)
            atten = np.ones(n)
        else:
            lp = (np.append(lt.position, 1.0) @ view)[:3]
            delta = lp - P
            dist = np.linalg.norm(delta, axis=1)
            L = _normalize(delta)
            with np.errstate(divide="ignore"):
                atten = 1.0 / (lt.attenuation0 + lt.attenuation1 * dist + lt.attenuation2 * dist * dist)
            atten = np.where(dist > lt.range, 0.0, atten)
            if lt.type == "spot":
                rho = np.einsum("ij,j->i", -L, direction)
                ct, cp = math.cos(lt.theta / 2), math.cos(lt.phi / 2)
                spot = np.where(rho > ct, 1.0, 0.0)
                mid = (rho > cp) & (rho <= ct)
                if mid.any():
                    spot[mid] = ((rho[mid] - cp) / (ct - cp)) ** lt.falloff
                atten = atten * spot
        NdotL = np.einsum("ij,ij->i", N, L)
        A += np.asarray(lt.ambient[:3]) * atten[:, None]
        D += np.asarray(lt.diffuse[:3]) * (np.maximum(NdotL, 0.0) * atten)[:, None]
        if state.specular_model == "reflect":
            base = np.einsum("ij,ij->i", E, 2.0 * NdotL[:, None] * N - L)
        else:
            base = np.einsum("ij,ij->i", N, _normalize(L + E))
        lit = (NdotL > 0) & (base > 0)
        factor = np.where(lit, 1.0 if power == 0 else np.power(np.where(lit, base, 1.0), power), 0.0)
        S += np.asarray(lt.specular[:3]) * (factor * atten)[:, None]
    c0 = np.clip(Ce[:, :3] + Ca[:, :3] * Ga + Ca[:, :3] * A + Cd[:, :3] * D, 0.0, 1.0)
    rgb = c0 + (np.clip(Cs[:, :3] * S, 0.0, 1.0) if state.specularenable else 0.0)
    return np.concatenate([np.clip(rgb, 0.0, 1.0), np.clip(Cd[:, 3:4], 0.0, 1.0)], axis=1)


def surface(scene: Scene) -> dict:
    """The analytic height field the scene's blocks sample, seen through every pixel centre: which pixels
    hit it, and there the view-space point, true normal and vertex-colour gradient (unquantised). It
    depends on the camera, the blocks and the field only, so scenes that differ in lights share it.

    Returns {"hit": (H*W,) bool, "P", "N" (n, 3) view space, "diffuse" (n, 4), "unresolved": int,
    "seconds": float, "size": (W, H), "view": the View it was traced with}."""
    t0 = time.perf_counter()
    blocks = [it for it in scene.items if isinstance(it, Block)]
    if not blocks:
        raise ValueError("ground truth needs a scene with [[block]] tables")
    for b in blocks:
        if not np.allclose(b.world, np.identity(4)):
            raise ValueError(f"{b.where}: ground truth assumes an identity world matrix")
    hf = HeightField(scene.heightfield)
    oy = blocks[0].origin[1]
    lo_h, hi_h = hf.range
    box = (min(b.origin[0] for b in blocks), max(b.origin[0] + b.cells * b.cell_width for b in blocks),
           oy + lo_h - 1e-6, oy + hi_h + 1e-6,
           min(b.origin[2] for b in blocks), max(b.origin[2] + b.cells * b.cell_width for b in blocks))
    eye, dirs = pixel_rays(scene)
    t, hit, unresolved = intersect_heightfield(hf, eye, dirs, box)
    d = dirs.reshape(-1, 3)[hit]
    Pw = eye + t[hit, None] * d
    x, z = Pw[:, 0], Pw[:, 2]
    Pw[:, 1] = oy + hf.height(x, z)          # onto the surface exactly (f <= tol above it)
    Nw = hf.normal(x, z)
    b0 = blocks[0]
    if b0.gradient is not None:
        lo_c, hi_c = (d3d.d3dcolor_to_rgba([c])[0] for c in b0.gradient)
        span = hi_h - lo_h
        s = np.zeros(len(x)) if span <= 0 else np.clip((Pw[:, 1] - oy - lo_h) / span, 0.0, 1.0)
        diffuse = lo_c + (hi_c - lo_c) * s[:, None]
    else:
        diffuse = np.broadcast_to(d3d.d3dcolor_to_rgba([b0.diffuse])[0], (len(x), 4))
    view = scene.view
    return {"hit": hit, "P": Pw @ view[:3, :3] + view[3, :3], "N": Nw @ d3d.normal_matrix(view),
            "diffuse": np.asarray(diffuse, np.float64), "unresolved": unresolved,
            "seconds": time.perf_counter() - t0, "size": (scene.target.width, scene.target.height),
            "view": np.array(view)}


def ground_truth(scene: Scene, traced: dict = None) -> dict:
    """Per-pixel float64 lighting of the analytic height field the scene's blocks sample, under the
    scene's lights; `traced`: its surface() if already traced (same camera, blocks and size).

    Returns {"image": (H, W, 4) uint8, "covered": (H, W) bool, "unresolved": int, "seconds": float}.
    """
    t0 = time.perf_counter()
    surf = surface(scene) if traced is None else traced
    W, H = scene.target.width, scene.target.height
    if surf["size"] != (W, H) or not np.array_equal(surf["view"], scene.view):
        raise ValueError("the traced surface belongs to another camera or size")
    b0 = next(it for it in scene.items if isinstance(it, Block))
    rgba = d3d_lighting(surf["P"], surf["N"], surf["diffuse"], scene, b0.render_state)
    hit = surf["hit"]
    img = np.zeros((H * W, 4), dtype=np.uint8)
    img[:] = d3d.d3dcolor_bytes([scene.target.clear])[0][[2, 1, 0, 3]]
    img[hit] = np.floor(rgba * 255.0 + 0.5).astype(np.uint8)
    seconds = time.perf_counter() - t0 + (surf["seconds"] if traced is None else 0.0)
    return {"image": img.reshape(H, W, 4), "covered": hit.reshape(H, W), "unresolved": surf["unresolved"],
            "seconds": seconds}
