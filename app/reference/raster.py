"""A vectorised NumPy rasterizer that reproduces what the GL renderer gets from Mesa's llvmpipe.

The GL renderer maps D3D9 onto GL as x_gl = x + w/W, y_gl = -y + w/H, z_gl = 2z - w and draws into an
FBO whose memory row 0 is the D3D top row. llvmpipe then:
  * clips every triangle that leaves the GL view volume against its six planes (no guard band), in
    the order +x, -x, +y, -y, near, far, and fans the polygon from its first vertex;
  * snaps window positions to 1/256 pixel (8 sub-pixel bits) after removing the half-pixel offset, so
    pixel (col, row) samples the snapped point (col, row) exactly: D3D's integer pixel centres;
  * culls and rejects by the sign of the snapped (integer) area, zero area is never drawn;
  * fills by the top-left rule in this y-down space with exact integer edge functions;
  * interpolates depth linearly and attributes perspective-correctly from the unsnapped positions.
Everything here follows that, in float64 and int64, vectorised over triangles and pixels.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Optional

import numpy as np

SUBPIXEL_BITS = 8                 # llvmpipe FIXED_ORDER
SUBPIXEL = 1 << SUBPIXEL_BITS
DEPTH_BITS = 24
DEPTH_MAX = (1 << DEPTH_BITS) - 1
MAX_POLY = 9                      # a triangle clipped by 6 planes has at most 3 + 6 vertices
CHUNK = 1 << 20                   # candidate pixels per vectorised batch (memory vs. overhead)
TIE_BITS = 63 - DEPTH_BITS        # depth-test keys: 24-bit depth above the fragment's order


# --- transform and clipping ---------------------------------------------------------------------------

def clip_space(positions: np.ndarray, world, view, projection) -> np.ndarray:
    """(N, 4) clip coordinates: position·World·View·Projection, row vectors, float64."""
    m = np.asarray(world, np.float64) @ np.asarray(view, np.float64) @ np.asarray(projection, np.float64)
    p = np.asarray(positions, np.float64)
    return p @ m[:3] + m[3]


def pretransformed_clip(positions: np.ndarray, width: int, height: int) -> np.ndarray:
    """(N, 4) clip coordinates of D3DFVF_XYZRHW vertices ([x, y, z, rhw] in back-buffer pixels): the
    screen position taken back through D3D's viewport with w = 1/rhw, as the GL renderer feeds them."""
    p = np.asarray(positions, np.float64)
    w = 1.0 / p[:, 3]
    x_ndc = 2.0 * p[:, 0] / width - 1.0
    y_ndc = 1.0 - 2.0 * p[:, 1] / height
    return np.stack([x_ndc * w, y_ndc * w, p[:, 2] * w, w], axis=1)


def clip_planes(width: int, height: int) -> np.ndarray:
    """(6, 4) planes on D3D clip coordinates whose dot product is the distance llvmpipe clips by.

    They are GL's w ± x_gl, w ± y_gl, w ± z_gl written in D3D terms; the near plane is D3D's z >= 0.
    """
    iw, ih = 1.0 / width, 1.0 / height
    return np.array([[-1.0, 0.0, 0.0, 1.0 - iw],     # w - x_gl
                     [1.0, 0.0, 0.0, 1.0 + iw],      # w + x_gl
                     [0.0, 1.0, 0.0, 1.0 - ih],      # w - y_gl
                     [0.0, -1.0, 0.0, 1.0 + ih],     # w + y_gl
                     [0.0, 0.0, 2.0, 0.0],           # w + z_gl = 2z     (D3D near plane z >= 0)
                     [0.0, 0.0, -2.0, 2.0]])         # w - z_gl = 2(w-z) (far plane z <= w)


def clip_triangles(verts: np.ndarray, width: int, height: int) -> tuple:
    """Clip (T, 3, D) triangles (clip position in [..., :4], then attributes) to the view volume.

    Returns (tris (K, 3, D), source (K,) index of the input triangle, edges (K, 3) bool). Triangles
    inside pass untouched, triangles outside one plane are dropped, the rest are Sutherland-Hodgman
    clipped (vectorised over triangles) and fanned from their first vertex, as llvmpipe's draw module
    does. edges[k, i] says whether edge i (0->1, 1->2, 2->0) lies on an edge of the input triangle
    (what wireframe draws) rather than on a clip plane or a fan diagonal.
    """
    planes = clip_planes(width, height)
    dist = verts[..., :4] @ planes.T                          # (T, 3, 6)
    out = dist < 0.0
    bad = ~np.all(np.isfinite(verts[..., :4]), axis=(1, 2))
    rejected = np.any(np.all(out, axis=1), axis=1) | bad
    crossing = np.any(out, axis=(1, 2)) & ~rejected
    keep = ~rejected & ~crossing
    src_keep = np.nonzero(keep)[0]
    edges_keep = np.ones((len(src_keep), 3), bool)
    if not np.any(crossing):
        return verts[keep], src_keep, edges_keep

    src_c = np.nonzero(crossing)[0]
    C, D = len(src_c), verts.shape[2]
    poly = np.zeros((C, MAX_POLY, D))
    poly[:, :3] = verts[src_c]
    n = np.full(C, 3)
    flag = np.zeros((C, MAX_POLY), bool)        # the edge that starts at this vertex is original
    flag[:, :3] = True
    slot = np.arange(MAX_POLY)[None, :]
    for p in range(6):
        d = poly[..., :4] @ planes[p]                          # (C, MAX_POLY)
        valid = slot < n[:, None]
        if np.all(d[valid] >= 0.0):
            continue   # no polygon reaches outside this plane: clipping would return it unchanged
        nxt = np.where(slot + 1 < n[:, None], slot + 1, 0)
        d_next = np.take_along_axis(d, nxt, 1)
        v_next = np.take_along_axis(poly, nxt[..., None], 1)
        inside = d >= 0.0
        keep_v = valid & inside
        cross = valid & (inside != (d_next >= 0.0))
        # Intersect from the inside vertex so both triangles sharing an edge get the same point.
        a = np.where(inside[..., None], poly, v_next)
        b = np.where(inside[..., None], v_next, poly)
        da = np.where(inside, d, d_next)
        db = np.where(inside, d_next, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(cross, da / (da - db), 0.0)
        inter = a + t[..., None] * (b - a)
        cand = np.stack([poly, inter], axis=2).reshape(C, 2 * MAX_POLY, D)
        mask = np.stack([keep_v, cross], axis=2).reshape(C, 2 * MAX_POLY)
        # An entering intersection continues the original edge; a leaving one starts the clip edge.
        cflag = np.stack([flag, flag & ~inside], axis=2).reshape(C, 2 * MAX_POLY)
        order = np.argsort(~mask, axis=1, kind="stable")[:, :MAX_POLY]
        poly = np.take_along_axis(cand, order[..., None], 1)
        flag = np.take_along_axis(cflag, order, 1)
        n = np.minimum(mask.sum(axis=1), MAX_POLY)
    fans, srcs, flags = [], [], []
    for k in range(MAX_POLY - 2):
        ok = n > k + 2
        if not np.any(ok):
            break
        fans.append(np.stack([poly[ok, 0], poly[ok, k + 1], poly[ok, k + 2]], axis=1))
        srcs.append(src_c[ok])
        last = n[ok] == k + 3
        flags.append(np.stack([flag[ok, 0] & (k == 0), flag[ok, k + 1], flag[ok, k + 2] & last], axis=1))
    tris = np.concatenate([verts[keep]] + fans)
    src = np.concatenate([src_keep] + srcs)
    edges = np.concatenate([edges_keep] + flags)
    # Keep primitive order: draws resolve depth ties by submission order.
    order = np.argsort(src, kind="stable")
    return tris[order], src[order], edges[order]


# --- triangle setup -------------------------------------------------------------------------------------

@dataclass
class Setup:
    """Screen-space triangles ready to rasterise, all (K, 3) unless noted; y grows downwards."""
    x: np.ndarray          # float64 window x, D3D convention (pixel centres on integers)
    y: np.ndarray
    z: np.ndarray          # z/w, 0..1
    inv_w: np.ndarray      # 1/w for perspective-correct interpolation
    X: np.ndarray          # int64 snapped x in 1/256 pixel
    Y: np.ndarray
    attrs: np.ndarray      # (K, 3, D-4) attributes, in the same (possibly swapped) vertex order
    source: np.ndarray     # (K,) index of the input (clipped) triangle
    edges: np.ndarray      # (K, 3) bool: edge i (i -> i+1) is an edge of the original triangle


def setup_triangles(verts: np.ndarray, width: int, height: int, cullmode: str,
                    edges: Optional[np.ndarray] = None, unfilled: bool = False) -> Setup:
    """Viewport, snap, cull. `verts` is (K, 3, D) after clipping: clip position, then attributes.

    cullmode "ccw" culls triangles that turn counter-clockwise as a viewer sees the screen (y down),
    "cw" culls clockwise ones. The snapped integer area decides, as in llvmpipe; zero area is dropped.
    Kept triangles are reordered (vertices 1 and 2 swapped, the first vertex stays first) so that all
    have a positive area and one inside test serves both windings.

    unfilled=True is the setup of WIREFRAME/POINT: the draw module's cull stage decides by the sign of
    the float area, keeps zero-area triangles when nothing is culled, and the vertex order is kept
    (line directions matter to the diamond-exit rule).
    """
    clip = verts[..., :4]
    w = clip[..., 3]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv_w = 1.0 / w
        x = (clip[..., 0] * inv_w + 1.0) * (width / 2.0)
        y = (1.0 - clip[..., 1] * inv_w) * (height / 2.0)
        z = clip[..., 2] * inv_w
    finite = np.all(np.isfinite(x) & np.isfinite(y) & np.isfinite(z) & (w > 0), axis=1)
    src = np.nonzero(finite)[0]
    x, y, z, inv_w = x[src], y[src], z[src], inv_w[src]
    X = np.rint(x * SUBPIXEL).astype(np.int64)
    Y = np.rint(y * SUBPIXEL).astype(np.int64)
    # area > 0: clockwise on a y-down screen; < 0: counter-clockwise.
    if unfilled:
        area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    else:
        area = (X[:, 1] - X[:, 0]) * (Y[:, 2] - Y[:, 0]) - (X[:, 2] - X[:, 0]) * (Y[:, 1] - Y[:, 0])
    keep = np.ones(len(area), bool) if unfilled and cullmode == "none" else area != 0
    if cullmode == "ccw":
        keep &= area > 0
    elif cullmode == "cw":
        keep &= area < 0
    sel = np.nonzero(keep)[0]
    flip = (area[sel] < 0) & (not unfilled)
    perm = np.where(flip[:, None], [0, 2, 1], [0, 1, 2])
    # One flat vertex index serves every per-vertex array (selection and reorder in one gather).
    flat_sel = sel[:, None] * 3 + perm
    flat_src = src[sel][:, None] * 3 + perm

    def pick(a):
        return a.reshape(-1)[flat_sel]
    attrs = verts.reshape(-1, verts.shape[2])[flat_src, 4:]
    if edges is None:
        edges = np.ones((len(verts), 3), bool)
    # Swapping vertices 1 and 2 turns edges (01, 12, 20) into (02, 21, 10): old edges 2, 1, 0.
    eperm = np.where(flip[:, None], [2, 1, 0], [0, 1, 2])
    return Setup(x=pick(x), y=pick(y), z=pick(z), inv_w=pick(inv_w), X=pick(X), Y=pick(Y),
                 attrs=attrs, source=src[sel], edges=np.take_along_axis(edges[src[sel]], eperm, 1))


# --- coverage -------------------------------------------------------------------------------------------

@dataclass
class Fragments:
    """One batch of covered pixels: triangle index (into Setup), pixel index row*W+col, 24-bit depth."""
    tri: np.ndarray
    pixel: np.ndarray
    depth: np.ndarray


def edge_coefficients(X: np.ndarray, Y: np.ndarray) -> tuple:
    """Integer edge functions E = A·col + B·row + C (pixel units folded into A, B) per edge, with the
    top-left rule folded into C so that a pixel is inside exactly when all three E >= 0."""
    Xa, Ya = X, Y
    Xb, Yb = np.roll(X, -1, axis=1), np.roll(Y, -1, axis=1)   # edges 0->1, 1->2, 2->0
    dx, dy = Xb - Xa, Yb - Ya
    A = -dy * SUBPIXEL
    B = dx * SUBPIXEL
    C = dy * Xa - dx * Ya
    top_left = (dy < 0) | ((dy == 0) & (dx > 0))      # left edges, and horizontal top edges
    C = C - np.where(top_left, 0, 1)
    return A, B, C


def bounding_boxes(X: np.ndarray, Y: np.ndarray, width: int, height: int) -> tuple:
    """Pixel bounding boxes (inclusive) of snapped triangles, clamped to the target."""
    x0 = np.maximum(-((-X.min(axis=1)) // SUBPIXEL), 0)
    x1 = np.minimum(X.max(axis=1) // SUBPIXEL, width - 1)
    y0 = np.maximum(-((-Y.min(axis=1)) // SUBPIXEL), 0)
    y1 = np.minimum(Y.max(axis=1) // SUBPIXEL, height - 1)
    return x0, x1, y0, y1


def planes(x: np.ndarray, y: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(K, M, 3) plane equations v = a·col + b·row + c through (x, y, values) at the three vertices of
    each triangle ((K, 3) positions, (K, 3, M) values): llvmpipe's linear setup from float positions.
    A sliver whose float area vanished (its snapped area did not) gets the first vertex's value."""
    ex, ey = (x[:, 1] - x[:, 0])[:, None], (y[:, 1] - y[:, 0])[:, None]
    fx, fy = (x[:, 2] - x[:, 0])[:, None], (y[:, 2] - y[:, 0])[:, None]
    ev, fv = values[:, 1] - values[:, 0], values[:, 2] - values[:, 0]
    det = ex * fy - ey * fx
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (ev * fy - ey * fv) / det
        b = (ex * fv - ev * fx) / det
    bad = ~np.isfinite(a) | ~np.isfinite(b)
    a, b = np.where(bad, 0.0, a), np.where(bad, 0.0, b)
    c = values[:, 0] - a * x[:, 0, None] - b * y[:, 0, None]
    return np.stack([a, b, c], axis=2)


def depth_unorm24(z: np.ndarray, overwrite: bool = False) -> np.ndarray:
    """Window depth to the 24-bit depth buffer as llvmpipe stores it: clamp to 0..1, scale by 2^24-1
    in float32 and round to nearest even (so 0.5 -> 8388608 and 0.3f -> 5033164, measured).
    overwrite=True clamps `z` (a float64 temporary) in place instead of copying it."""
    scaled = np.clip(z, 0.0, 1.0, out=z if overwrite else None).astype(np.float32)
    scaled *= np.float32(DEPTH_MAX)
    return np.rint(scaled, out=scaled).astype(np.int64)


def clear_depth(clear_z: float) -> int:
    """The depth buffer value of Clear(D3DCLEAR_ZBUFFER, clear_z), converted like fragment depth."""
    return int(depth_unorm24(np.array([clear_z]))[0])


def depth_planes(s: Setup) -> np.ndarray:
    """(K, 3) coefficients of z = a·col + b·row + c (depth is interpolated linearly on screen)."""
    return planes(s.x, s.y, s.z[..., None])[:, 0]


def rasterize(s: Setup, width: int, height: int, chunk: int = CHUNK) -> Iterator[Fragments]:
    """Covered pixels of every triangle, in triangle order, in batches of about `chunk` box pixels.

    Scanline form of the integer edge test: for each row of a triangle's box, each edge
    A·col + B·row + C >= 0 bounds col from one side by an exact floor division, so the covered span
    comes out without testing pixels one by one (tests check it against a brute-force per-pixel
    test). Spans are expanded to fragments with np.repeat; tall boxes are split into bands of
    rows so no single triangle exceeds a batch.
    """
    K = len(s.X)
    if K == 0:
        return
    A, B, C = edge_coefficients(s.X, s.Y)
    zp = depth_planes(s)
    x0, x1, y0, y1 = bounding_boxes(s.X, s.Y, width, height)
    bw = x1 - x0 + 1
    bh = y1 - y0 + 1
    tri = np.nonzero((bw > 0) & (bh > 0))[0]
    bw, bh, x0, x1, y0 = bw[tri], bh[tri], x0[tri], x1[tri], y0[tri]
    rows_per_band = np.maximum(chunk // bw, 1)
    bands = -(-bh // rows_per_band)
    if np.any(bands > 1):
        rep = np.repeat(np.arange(len(tri)), bands)
        band = np.arange(len(rep)) - np.repeat(np.cumsum(bands) - bands, bands)
        by0 = y0[rep] + band * rows_per_band[rep]
        bh = np.minimum(rows_per_band[rep], bh[rep] - band * rows_per_band[rep])
        tri, bw, x0, x1, y0 = tri[rep], bw[rep], x0[rep], x1[rep], by0
    ends = np.cumsum(bw * bh)
    start, n_items = 0, len(tri)
    while start < n_items:
        base = ends[start] - bw[start] * bh[start]
        stop = max(int(np.searchsorted(ends, base + chunk, side="right")), start + 1)
        sl = slice(start, stop)
        start = stop
        rows = bh[sl]
        t_row = np.repeat(tri[sl], rows)
        row = np.repeat(y0[sl], rows) + (np.arange(int(rows.sum())) - np.repeat(np.cumsum(rows) - rows, rows))
        lo = np.repeat(x0[sl], rows)
        hi = np.repeat(x1[sl], rows)
        for e in range(3):
            a = A[t_row, e]
            r = B[t_row, e] * row + C[t_row, e]
            q = r // np.where(a == 0, 1, np.abs(a))
            lo = np.where(a > 0, np.maximum(lo, -q), lo)        # col >= ceil(-r / a)
            hi = np.where(a < 0, np.minimum(hi, q), hi)         # col <= floor(r / -a)
            hi = np.where((a == 0) & (r < 0), lo - 1, hi)       # edge parallel to the row, row outside
        n = np.maximum(hi - lo + 1, 0)
        total = int(n.sum())
        if total == 0:
            continue
        za = zp[t_row, 0]
        z_lo = za * lo + zp[t_row, 1] * row + zp[t_row, 2]
        # Per fragment: offset along its span (int32 halves the memory traffic; values are small).
        offs = np.arange(total, dtype=np.int32)
        offs -= np.repeat((np.cumsum(n) - n).astype(np.int32), n)
        z = np.repeat(za, n)
        z *= offs
        z += np.repeat(z_lo, n)        # z_lo + za·offs, the same operations as before in place
        pixel = np.repeat((row * width + lo).astype(np.int32), n)
        pixel += offs
        yield Fragments(tri=np.repeat(t_row.astype(np.int32), n), pixel=pixel,
                        depth=depth_unorm24(z, overwrite=True))


# --- depth test -----------------------------------------------------------------------------------------

def _passes(zfunc: str, new: np.ndarray, old: np.ndarray) -> np.ndarray:
    return {"never": lambda: np.zeros(new.shape, bool), "less": lambda: new < old,
            "equal": lambda: new == old, "lessequal": lambda: new <= old,
            "greater": lambda: new > old, "notequal": lambda: new != old,
            "greaterequal": lambda: new >= old, "always": lambda: np.ones(new.shape, bool)}[zfunc]()


def resolve(frags: Fragments, depth_buffer: np.ndarray, zenable: bool, zwriteenable: bool,
            zfunc: str) -> tuple:
    """The fragment that ends up in each pixel after one draw's fragments are tested in order.

    Fragments must be in submission order. Returns (pixel, fragment index) of the final writer of each
    written pixel and updates `depth_buffer` (flat int64) in place. Sequential depth testing is solved in
    closed form per state instead of per fragment:
      * no depth test, or no depth write: each fragment passes against the old value on its own, and
        the last passing one wins;
      * writes with less/lessequal (greater/greaterequal): the nearest (farthest) depth wins, ties go
        to the first (less, greater) or the last (lessequal, greaterequal) fragment;
      * equal: passing never changes the stored value; notequal: the stored value after fragment k is
        always d_k, so fragment k passes iff d_k differs from the fragment before it.
    """
    pix, dep = frags.pixel, frags.depth
    n = len(pix)
    if n == 0:
        return pix, pix
    if not zenable:
        passing = np.ones(n, bool)
    elif not zwriteenable or zfunc in ("equal", "never", "always"):
        passing = _passes(zfunc, dep, depth_buffer[pix])
    elif zfunc in ("less", "lessequal", "greater", "greaterequal"):
        nearest = zfunc in ("less", "lessequal")
        first = zfunc in ("less", "greater")
        # One int64 key per fragment, the depth to minimise above its order, so a single min-scatter
        # finds each pixel's winner; ties: "less"/"greater" keep the first, the "...equal" forms the
        # last fragment.
        key = dep.astype(np.int64) if nearest else DEPTH_MAX - dep.astype(np.int64)
        key <<= TIE_BITS
        key |= np.arange(n) if first else np.arange(n - 1, -1, -1)
        none = np.iinfo(np.int64).max
        best = np.full(depth_buffer.shape, none)
        np.minimum.at(best, pix, key)
        upix = np.flatnonzero(best != none)
        bk = best[upix]
        win = bk & ((1 << TIE_BITS) - 1)
        if not first:
            np.subtract(n - 1, win, out=win)
        win_d = bk >> TIE_BITS          # the winner's depth comes back out of its key
        if not nearest:
            np.subtract(DEPTH_MAX, win_d, out=win_d)
        ok = _passes(zfunc, win_d, depth_buffer[upix])
        if not ok.all():
            upix, win, win_d = upix[ok], win[ok], win_d[ok]
        depth_buffer[upix] = win_d
        return upix, win
    else:  # notequal with writes
        srt = np.argsort(pix, kind="stable")
        sp, sd = pix[srt], dep[srt]
        prev = np.empty_like(sd)
        prev[1:] = sd[:-1]
        first = np.ones(n, bool)
        first[1:] = sp[1:] != sp[:-1]
        prev[first] = depth_buffer[sp[first]]
        passing = np.empty(n, bool)
        passing[srt] = sd != prev
        last = np.ones(n, bool)
        last[:-1] = sp[1:] != sp[:-1]
        depth_buffer[sp[last]] = sd[last]
    if not np.any(passing):
        return pix[:0], pix[:0]
    idx = np.nonzero(passing)[0]
    winner = np.full(depth_buffer.shape, -1, dtype=np.int64)
    np.maximum.at(winner, pix[idx], idx)
    upix = np.nonzero(winner >= 0)[0]
    win = winner[upix]
    if zenable and zwriteenable and zfunc in ("always",):
        depth_buffer[upix] = dep[win]
    return upix, win


# --- interpolation --------------------------------------------------------------------------------------

def attribute_planes(s: Setup) -> np.ndarray:
    """(3, M+1, K) planes of attribute/w (M of them) and of 1/w: perspective-correct interpolation
    is their ratio. Laid out plane-coefficient first so per-fragment work runs on contiguous rows."""
    values = np.concatenate([s.attrs * s.inv_w[..., None], s.inv_w[..., None]], axis=2)
    return np.ascontiguousarray(planes(s.x, s.y, values).transpose(2, 1, 0))


def interpolate(plane_coefs: np.ndarray, tri: np.ndarray, col: np.ndarray, row: np.ndarray) -> np.ndarray:
    """(M, F) perspective-correct attributes at pixel centres (col, row) of triangles `tri`.

    Evaluated as (a·col + b·row) + c, then divided by the same for 1/w (that order fixes the bits).
    One coefficient at a time into two reused (M+1, F) buffers: fewer large temporaries, and
    take(mode="clip") with `out` skips the buffered copy of mode="raise" (indices are valid)."""
    m1, F = plane_coefs.shape[1], len(tri)
    tri = np.asarray(tri, np.intp)     # take() wants intp: convert once, not once per coefficient
    v, g = np.empty((m1, F)), np.empty((m1, F))
    np.take(plane_coefs[0], tri, axis=1, out=v, mode="clip")
    v *= col.astype(np.float64)
    np.take(plane_coefs[1], tri, axis=1, out=g, mode="clip")
    g *= row.astype(np.float64)
    v += g
    np.take(plane_coefs[2], tri, axis=1, out=g, mode="clip")
    v += g
    out = v[:-1]
    out /= v[-1]
    return out


# --- wireframe and point fill modes -------------------------------------------------------------------

def _snap32(v) -> np.ndarray:
    """llvmpipe's subpixel_snap of a float32 window coordinate after removing the pixel offset."""
    return np.rint((np.asarray(v, np.float32) - np.float32(0.5)) * np.float32(SUBPIXEL)).astype(np.int64)


@np.errstate(divide="ignore", invalid="ignore")
def line_quads(x1, y1, x2, y2) -> tuple:
    """The 1-pixel-wide parallelograms llvmpipe rasterises for lines, in fixed point.

    (x, y) are D3D window positions (float64, (L,)). llvmpipe works on GL window coordinates (+0.5) in
    float32 and applies the diamond-exit rule by moving the quad's ends by up to half a pixel along the
    major axis; this is that computation (Mesa 22's lp_setup_line.c, checked pixel for pixel against
    llvmpipe on random lines), vectorised. Returns (X (L, 4), Y (L, 4), keep (L,), xmajor
    (L,), swapped (L,)): keep is False for zero-length lines, swapped says v1 and v2 traded places.
    """
    f = np.float32
    v1x, v1y = (x1 + 0.5).astype(f), (y1 + 0.5).astype(f)
    v2x, v2y = (x2 + 0.5).astype(f), (y2 + 0.5).astype(f)
    dx, dy = v1x - v2x, v1y - v2y
    keep = (dx * dx + dy * dy) != 0
    half = f(0.5)
    x1d, y1d = v1x - np.floor(v1x) - half, v1y - np.floor(v1y) - half
    x2d, y2d = v2x - np.floor(v2x) - half, v2y - np.floor(v2y) - half
    sign = lambda a: a >= 0  # noqa: E731  (llvmpipe's sign(): true for x >= 0)
    xmajor = np.abs(dx) >= np.abs(dy)
    dydx, dxdy = dy / dx, dx / dy   # the other axis' slope may be inf/NaN; it is never selected
    zero = np.zeros_like(dx)
    xo, yo, xoe, yoe = zero.copy(), zero.copy(), zero.copy(), zero.copy()

    # X-major lines.
    y2dx = np.where((y2d == -half) & (dy < 0), half, y2d)
    in1 = np.abs(x1d) + np.abs(y1d) < half
    yi1 = (v1y - np.floor(v1y)) + x1d * dydx
    ds = np.where(in1, True, np.where(sign(x1d) == sign(-dx), False,
                  np.where(sign(-y1d) != sign(dy), True, (yi1 < 1) & (yi1 > 0))))
    in2 = np.abs(x2d) + np.abs(y2dx) < half
    yi2 = (v2y - np.floor(v2y)) + x2d * dydx
    de = np.where(in2, False, np.where(sign(x2d) != sign(-dx), False,
                  np.where(sign(-y2dx) == sign(dy), True, (yi2 < 1) & (yi2 > 0))))
    neg = dx < 0
    wds = sign(-x1d) != sign(dx)                       # "are we already drawing start/end?"
    wde = (sign(x2d) == sign(-dx)) | (x2d == 0)
    # dx < 0: v1 and v2 swap, so the start correction moves the far end and vice versa.
    a_start = np.where(neg, -x1d - half, -x1d + half)
    a_end = np.where(neg, -x2d - half, -x2d + half)
    fix_s, fix_e = xmajor & (wds != ds), xmajor & (wde != de)
    # offsets applied to (post-swap) v1 are xo/yo, to v2 xoe/yoe
    xo = np.where(fix_s & ~neg, a_start, xo)
    xoe = np.where(fix_s & neg, a_start, xoe)
    xo = np.where(fix_e & neg, a_end, xo)
    xoe = np.where(fix_e & ~neg, a_end, xoe)
    m = xmajor
    yo = np.where(m, xo * dydx, yo)
    yoe = np.where(m, xoe * dydx, yoe)

    # Y-major lines.
    x2dy = np.where((x2d == -half) & (dx < 0), half, x2d)
    xi1 = (v1x - np.floor(v1x)) + y1d * dxdy
    ds_y = np.where(in1, True, np.where(sign(-y1d) == sign(dy), False,
                    np.where(sign(x1d) != sign(-dx), True, (xi1 < 1) & (xi1 > 0))))
    in2y = np.abs(x2dy) + np.abs(y2d) < half
    xi2 = (v2x - np.floor(v2x)) + y2d * dxdy
    de_y = np.where(in2y, False, np.where(sign(-y2d) != sign(dy), False,
                    np.where(sign(x2dy) == sign(-dx), True, (xi2 < 1) & (xi2 >= 0))))
    pos = dy > 0
    wds_y = sign(y1d) == sign(dy)
    wde_y = (sign(-y2d) == sign(dy)) | (y2d == 0)
    b_start = np.where(pos, -y1d + half, -y1d - half)
    b_end = np.where(pos, -y2d + half, -y2d - half)
    fys, fye = ~xmajor & (wds_y != ds_y), ~xmajor & (wde_y != de_y)
    yo = np.where(fys & ~pos, b_start, yo)
    yoe = np.where(fys & pos, b_start, yoe)
    yo = np.where(fye & pos, b_end, yo)
    yoe = np.where(fye & ~pos, b_end, yoe)
    m = ~xmajor
    xo = np.where(m, yo * dxdy, xo)
    xoe = np.where(m, yoe * dxdy, xoe)

    swapped = np.where(xmajor, neg, pos)
    ax, ay = np.where(swapped, v2x, v1x), np.where(swapped, v2y, v1y)   # post-swap v1
    bx, by = np.where(swapped, v1x, v2x), np.where(swapped, v1y, v2y)   # post-swap v2
    X0, X1 = _snap32(ax + xo), _snap32(bx + xoe)
    Y0, Y1 = _snap32(ay + yo), _snap32(by + yoe)
    hw = SUBPIXEL // 2
    X = np.where(xmajor[:, None], np.stack([X0, X1, X1, X0], 1),
                 np.stack([X0 - hw, X1 - hw, X1 + hw, X0 + hw], 1))
    Y = np.where(xmajor[:, None], np.stack([Y0 - hw, Y1 - hw, Y1 + hw, Y0 + hw], 1),
                 np.stack([Y0, Y1, Y1, Y0], 1))
    return X, Y, keep, xmajor, swapped


def rasterize_edges(s: Setup, width: int, height: int) -> tuple:
    """Fragments of FILLMODE WIREFRAME from an unfilled setup (vertex order kept).

    Each triangle's original edges are drawn in the draw module's order (2->0, 0->1, 1->2) as
    llvmpipe's lines: a diamond-exit parallelogram (line_quads) filled with the triangle rules, depth
    and attributes interpolated along the major axis only. Returns (Fragments with tri = triangle,
    values (F, M) interpolated attributes)."""
    order = np.array([2, 0, 1])
    k = np.repeat(np.arange(len(s.x)), 3)
    e = np.tile(order, len(s.x))
    on = s.edges[k, e]
    k, a = k[on], e[on]
    b = (a + 1) % 3
    x1, y1, x2, y2 = s.x[k, a], s.y[k, a], s.x[k, b], s.y[k, b]
    X, Y, keep, xmajor, _ = line_quads(x1, y1, x2, y2)
    lines = np.nonzero(keep)[0]
    quad_tris = np.array([[0, 1, 2], [0, 2, 3]])
    QX = X[lines][:, quad_tris].reshape(-1, 3)
    QY = Y[lines][:, quad_tris].reshape(-1, 3)
    zeros = np.zeros(QX.shape)
    q = Setup(x=QX / SUBPIXEL, y=QY / SUBPIXEL, z=zeros, inv_w=zeros + 1.0, X=QX, Y=QY,
              attrs=np.zeros(QX.shape + (0,)), source=np.repeat(lines, 2), edges=np.ones(QX.shape, bool))
    area = (QX[:, 1] - QX[:, 0]) * (QY[:, 2] - QY[:, 0]) - (QX[:, 2] - QX[:, 0]) * (QY[:, 1] - QY[:, 0])
    flip = area < 0
    for arr in (q.x, q.y, q.X, q.Y):
        arr[flip] = arr[flip][:, [0, 2, 1]]
    good = area != 0
    q = Setup(x=q.x[good], y=q.y[good], z=q.z[good], inv_w=q.inv_w[good], X=q.X[good], Y=q.Y[good],
              attrs=q.attrs[good], source=q.source[good], edges=q.edges[good])
    chunks = list(rasterize(q, width, height))
    if not chunks:
        empty = np.zeros(0, np.int64)
        return Fragments(tri=empty, pixel=empty, depth=empty), np.zeros((0, s.attrs.shape[2]))
    line = q.source[np.concatenate([c.tri for c in chunks])]
    pixel = np.concatenate([c.pixel for c in chunks])
    row, col = np.divmod(pixel, width)
    # Position along the line: x for x-major, y for y-major (llvmpipe's wide-line interpolation).
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(xmajor[line], (col - x1[line]) / (x2 - x1)[line], (row - y1[line]) / (y2 - y1)[line])
    t = np.nan_to_num(t)
    kk, aa, bb = k[line], a[line], b[line]
    z = s.z[kk, aa] + t * (s.z[kk, bb] - s.z[kk, aa])
    wa, wb = (1.0 - t) * s.inv_w[kk, aa], t * s.inv_w[kk, bb]
    values = (wa[:, None] * s.attrs[kk, aa] + wb[:, None] * s.attrs[kk, bb]) / (wa + wb)[:, None]
    return Fragments(tri=kk, pixel=pixel, depth=depth_unorm24(z)), values


def rasterize_points(clip: np.ndarray, attrs: np.ndarray, width: int, height: int) -> tuple:
    """Fragments of one-pixel points at clip positions (P, 4) with attributes (P, M), in order.

    A point outside the view volume is dropped; llvmpipe fills the snapped square of side 1 around
    it with the top-left rule, which for size 1 is the pixel (ceil(x - 1/2), ceil(y - 1/2)).
    Returns (Fragments with tri = point index, values (F, M))."""
    inside = np.all(clip @ clip_planes(width, height).T >= 0.0, axis=1) & (clip[:, 3] > 0)
    idx = np.nonzero(inside)[0]
    c = clip[idx]
    x = (c[:, 0] / c[:, 3] + 1.0) * (width / 2.0)
    y = (1.0 - c[:, 1] / c[:, 3]) * (height / 2.0)
    half = SUBPIXEL // 2
    col = -((half - np.rint(x * SUBPIXEL).astype(np.int64)) // SUBPIXEL)
    row = -((half - np.rint(y * SUBPIXEL).astype(np.int64)) // SUBPIXEL)
    ok = (col >= 0) & (col < width) & (row >= 0) & (row < height)
    idx, col, row = idx[ok], col[ok], row[ok]
    z = clip[idx, 2] / clip[idx, 3]
    return Fragments(tri=idx, pixel=row * width + col, depth=depth_unorm24(z)), attrs[idx]
