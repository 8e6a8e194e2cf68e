"""The reference frame: D3D9 vertex processing (lighting.py) feeding the llvmpipe-exact rasterizer
(raster.py), into an RGBA8 colour buffer and a 24-bit depth buffer.

Consecutive draws that share every render state and vertex layout (the blocks of a terrain) are
rasterised as one batch: vertex processing stays per draw (each has its own World), but triangle
setup, the depth test and colour output run once over all of them, in submission order, which gives
the same result as drawing them one after another.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import d3d
from ..scene import frame_draws
from . import raster
from .lighting import Surface, safe_normalize, shade, vertex_colors, vertex_inputs, view_lights, view_space


def to_unorm8(c: np.ndarray, overwrite: bool = False) -> np.ndarray:
    """Float colour to 8 bits, round to nearest (0.5 -> 128), as the RGBA8 colour buffer stores it.

    overwrite=True reuses `c` (a float64 temporary) for the intermediate steps instead of allocating."""
    c = np.clip(c, 0.0, 1.0, out=c if overwrite else None)
    c *= 255.0
    c += 0.5
    return np.floor(c, out=c).astype(np.uint8, order="C")


def _as_rgba32(rgba8: np.ndarray) -> np.ndarray:
    """(n, 4) uint8 RGBA as (n,) uint32 (same bytes), so one pixel moves as one machine word."""
    return np.ascontiguousarray(rgba8).view(np.uint32).reshape(-1)


def output_color(c0: np.ndarray, c1: np.ndarray, specularenable: bool) -> np.ndarray:
    """rgb = colour0.rgb + colour1.rgb (SPECULARENABLE only), saturated; alpha = colour0.a."""
    out = np.array(np.asarray(c0).T, dtype=np.float64)   # channel-major: shade's own layout
    if specularenable:
        out[:3] += np.asarray(c1).T[:3]
    return np.clip(out, 0.0, 1.0, out=out).T


@dataclass
class _Prepared:
    """One draw after vertex processing and clipping, before triangle setup."""
    verts: np.ndarray             # (K, 3, 4 + M): clip position, then the attributes of `layout`
    edges: np.ndarray             # (K, 3) original-edge flags (wireframe)
    flat: Optional[np.ndarray]    # (K, 4) FLAT colour of each clipped triangle, else None
    layout: tuple                 # attribute names, e.g. ("color",) or ("P", "N", "color1")
    source: np.ndarray            # (K,) the draw's triangle each clipped triangle comes from
    triangles: np.ndarray         # (T, 3, 4 + M) the draw's triangles before clipping (POINT fill)
    flat_all: Optional[np.ndarray]  # (T, 4) FLAT colour of every triangle


_WIDTHS = {"color": 4, "P": 3, "N": 3, "color1": 4, "color2": 4}


def _split(values: np.ndarray, layout: tuple) -> dict:
    out, off = {}, 0
    for name in layout:
        out[name] = values[:, off:off + _WIDTHS[name]]
        off += _WIDTHS[name]
    return out


def prepare(scene, draw, lights) -> Optional[_Prepared]:
    """Vertex processing, primitive assembly and clipping of one draw.

    GOURAUD/PHONG/FLAT carry the lit colour (colour0 + colour1 when SPECULARENABLE: interpolation is
    linear, so summing first is exact); PERPIXEL carries view-space P, the transformed (not yet
    normalised) N and the raw vertex colours, and lights each fragment later.
    """
    W, H = scene.target.width, scene.target.height
    state = draw.render_state
    tris = draw.triangles()
    if len(tris) == 0:
        return None
    if state.shademode != "perpixel" or draw.fvf.rhw:     # XYZRHW is never lit: nothing to do per pixel
        c0, c1 = vertex_colors(scene, draw, lights)
        attrs = np.array(c0)
        if state.specularenable:
            attrs[:, :3] += c1[:, :3]
        layout = ("color",)
    else:
        pos, nrm, col1, col2 = vertex_inputs(draw)
        P, N = view_space(pos, nrm, draw.world, scene.state_at(draw).view, normalizenormals=False)
        layout = ("P", "N") + (("color1",) if col1 is not None else ()) + (("color2",) if col2 is not None else ())
        attrs = np.concatenate([P, N] + [c for c in (col1, col2) if c is not None], axis=1)
    pos = draw.vertices["position"].astype(np.float64)
    if draw.fvf.rhw:
        clip = raster.pretransformed_clip(pos, W, H)
    else:
        at = scene.state_at(draw)
        clip = raster.clip_space(pos, draw.world, at.view, at.projection)
    verts = np.concatenate([clip, attrs], axis=1)[tris]                     # (T, 3, 4 + M)
    clipped, source, edges = raster.clip_triangles(verts, W, H)
    flat_all = attrs[tris[:, 0]] if state.shademode == "flat" else None   # the first vertex, always
    return _Prepared(verts=clipped, edges=edges, flat=None if flat_all is None else flat_all[source],
                     layout=layout, source=source, triangles=verts, flat_all=flat_all)


def _batch_key(scene, draw):
    """Draws shaded together share it: the render states, and per pixel also the FVF and the material
    and lights in force (per vertex, each draw's colours are lit before batching)."""
    st = draw.render_state
    perpixel = st.shademode == "perpixel" and not draw.fvf.rhw
    return (st, draw.fvf if perpixel or draw.fvf.rhw else None, scene.state_at(draw) if perpixel else None)


def draw_batch(scene, draws: list, parts: list, color, depth, covered, lights) -> None:
    """Set up, rasterise, depth-test and shade consecutive draws that share one state, in place on the
    flat (H*W) colour, depth and coverage buffers."""
    W, H = scene.target.width, scene.target.height
    draw = draws[0]
    state = draw.render_state
    verts = np.concatenate([p.verts for p in parts])
    edges = np.concatenate([p.edges for p in parts])
    flat = np.concatenate([p.flat for p in parts]) if parts[0].flat is not None else None
    layout = parts[0].layout
    if flat is not None:   # carry the flat colour as a per-vertex attribute through setup
        verts = np.concatenate([verts, np.repeat(flat[:, None, :], 3, axis=1)], axis=2)
    unfilled = state.fillmode != "solid"
    s = raster.setup_triangles(verts, W, H, state.cullmode, edges, unfilled=unfilled)
    if len(s.x) == 0:
        return
    values = None
    if state.fillmode == "solid":
        chunks = list(raster.rasterize(s, W, H))
        if not chunks:
            return
        frags = chunks[0] if len(chunks) == 1 else raster.Fragments(
            tri=np.concatenate([f.tri for f in chunks]), pixel=np.concatenate([f.pixel for f in chunks]),
            depth=np.concatenate([f.depth for f in chunks]))
    elif state.fillmode == "wireframe":
        frags, values = raster.rasterize_edges(s, W, H)
    else:
        frags, values = _points(parts, s, W, H)
    if len(frags.pixel) == 0:
        return
    pix, win = raster.resolve(frags, depth, state.zenable, state.zwriteenable, state.zfunc)
    if len(pix) == 0:
        return
    if values is not None:
        values = values[win]
    if flat is not None:
        if values is not None:
            rgba32 = _as_rgba32(to_unorm8(values[:, -4:]))
        else:   # one colour per triangle: convert it once, then gather a word per pixel
            rgba32 = _as_rgba32(to_unorm8(s.attrs[:, 0, -4:]))[frags.tri[win]]
    else:
        if values is None:
            row, col = np.divmod(pix, W)
            values = raster.interpolate(raster.attribute_planes(s), frags.tri[win], col, row).T
        rgba32 = _as_rgba32(_fragment_colors(scene, draw, layout, values, lights))
    color.view(np.uint32).reshape(-1)[pix] = rgba32
    covered[pix] = True


def _points(parts: list, s, W: int, H: int) -> tuple:
    """FILLMODE POINT: the vertices of every triangle that survives culling, one pixel each, in
    triangle order; vertices that clipping created are not points (D3D9 draws the triangle's own
    vertices; GL's polygon mode gives them no edge flag)."""
    tri_offsets = np.cumsum([0] + [len(p.triangles) for p in parts])
    source = np.concatenate([p.source + t0 for p, t0 in zip(parts, tri_offsets[:-1])])
    triangles = np.concatenate([p.triangles for p in parts])
    if parts[0].flat_all is not None:
        flat = np.concatenate([p.flat_all for p in parts])
        triangles = np.concatenate([triangles, np.repeat(flat[:, None, :], 3, axis=1)], axis=2)
    kept = np.unique(source[s.source])
    pts = triangles[kept].reshape(-1, triangles.shape[2])
    return raster.rasterize_points(pts[:, :4], pts[:, 4:], W, H)


def _fragment_colors(scene, draw, layout, values, lights) -> np.ndarray:
    """Final RGBA8 (F, 4) of fragments whose interpolated attributes are `values` (F, M); `values` is
    a temporary and may be overwritten."""
    state = draw.render_state
    v = _split(values, layout)
    if "color" in v:
        return to_unorm8(v["color"], overwrite=True)
    N = safe_normalize(v["N"]) if state.normalizenormals else v["N"]
    c0, c1 = shade(Surface(v["P"], N, v.get("color1"), v.get("color2")), draw.fvf, state,
                   scene.state_at(draw).material, lights)
    return to_unorm8(output_color(c0, c1, state.specularenable), overwrite=True)


def estimate_bytes(scene, draws) -> int:
    """An upper estimate of the memory render() needs, measured on the shipped scenes (peak RSS): per
    pixel, the colour, depth and coverage buffers and the depth resolve (25 B), the fragments of a batch
    (64 B), and for smooth shading the perspective-correct interpolation of M attributes (32 B each,
    plus 1/w); flat shading gathers one colour per triangle instead."""
    per_pixel = 25 + 64
    for d in draws:
        st = d.render_state
        if st.shademode == "flat":
            continue
        m = 6 + 4 * d.fvf.diffuse + 4 * d.fvf.specular if st.shademode == "perpixel" else 4
        per_pixel = max(per_pixel, 25 + 64 + 32 * (m + 1))
    vertices = sum(d.vertices.nbytes for d in draws) * 8     # float64 copies and clipping
    return scene.target.width * scene.target.height * per_pixel + vertices + (64 << 20)


def render(scene, draws=None) -> tuple:
    """The frame as D3D9 would draw it, pixel-matched to the GL renderer on llvmpipe.

    Returns (image (H, W, 4) uint8 RGBA, first row = top; coverage (H, W) bool: pixels some draw wrote).
    `draws` defaults to app.scene.frame_draws(scene).
    """
    W, H = scene.target.width, scene.target.height
    clear = d3d.d3dcolor_bytes([scene.target.clear])[0][[2, 1, 0, 3]]
    color = np.empty((H * W, 4), np.uint8)
    color.view(np.uint32).fill(clear.astype(np.uint8).view(np.uint32)[0])   # a word per pixel
    depth = np.full(H * W, raster.clear_depth(scene.target.clear_z), np.int64)
    covered = np.zeros(H * W, bool)
    in_view = {}                     # the enabled lights in view space, once per (lights, View)
    batch, parts, lights = [], [], None
    for draw in (frame_draws(scene) if draws is None else draws):
        if batch and _batch_key(scene, draw) != _batch_key(scene, batch[0]):
            draw_batch(scene, batch, parts, color, depth, covered, lights)
            batch, parts = [], []
        at = scene.state_at(draw)
        mine = in_view.get((id(at.lights), id(at.view)))
        if mine is None:
            mine = in_view[id(at.lights), id(at.view)] = view_lights(at.lights, at.view)
        if not batch:
            lights = mine            # a per-pixel batch shares them (its key holds the state)
        p = prepare(scene, draw, mine)
        if p is not None and len(p.verts):
            batch.append(draw)
            parts.append(p)
    if batch:
        draw_batch(scene, batch, parts, color, depth, covered, lights)
    return color.reshape(H, W, 4), covered.reshape(H, W)
