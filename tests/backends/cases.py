"""What a case of the backend tables is, and the small scene builders the tables share.

A Case is a scene plus what D3D9 makes of it, worked out by hand in the table that builds the case
(never by calling app/ code): the lit colours of some draws' vertices, and/or the frame's pixels.
test_backends.py runs every case on every backend (GL specialised, GL uber, NumPy reference).

Geometry uses identity World/View/Projection unless a case says otherwise, so view space is the
position as given: the eye at the origin looking along +z, a vertex at z = 0.5 is on screen at
NDC (x, y), and a normal (0, 0, -1) faces the eye.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from app.scene import parse_scene

W = H = 16
Z = 0.5
FACE = [0.0, 0.0, -1.0]      # a normal facing the eye
ATOL = 2e-6                  # float32 vertex pipeline against float64 numbers worked out here


@dataclass(frozen=True)
class Vertices:
    """Expected colour0 (n, 4) and colour1 of the vertices of draw `item`.

    colour1 is compared on rgb only when given as (n, 3): the lit colour1's alpha never reaches a pixel.
    """
    item: int
    colour0: Optional[np.ndarray] = None
    colour1: Optional[np.ndarray] = None
    rows: Optional[tuple] = None          # only these vertices (default: all)


@dataclass(frozen=True)
class Case:
    name: str
    scene: object
    vertices: tuple = ()                  # Vertices expectations
    pixels: Optional[np.ndarray] = None   # expected RGBA: (4,) for every pixel, or (H, W, 4)
    mask: Optional[np.ndarray] = None     # (H, W) bool: where pixels are compared (default everywhere)
    pixel_tol: int = 1
    channels: tuple = (0, 1, 2, 3)        # which channels of the pixels are compared
    atol: float = ATOL


def expect(item, colour0=None, colour1=None, rows=None) -> Vertices:
    as_array = (lambda v: None if v is None else np.atleast_2d(np.asarray(v, dtype=np.float64)))
    return Vertices(item, as_array(colour0), as_array(colour1), rows)


# --- scene builders --------------------------------------------------------------------------------

def scene(draws, lights=(), material=None, state=None, size=(W, H), transform=None, clear=0xFF000000,
          **target):
    data = {"target": {"width": size[0], "height": size[1], "clear": clear, **target}}
    if transform:
        data["transform"] = transform
    if state:
        data["render_state"] = dict(state)
    if material is not None:
        data["material"] = dict(material)
    if lights:
        data["light"] = [dict(l) for l in lights]
    data["draw"] = [dict(d) for d in (draws if isinstance(draws, (list, tuple)) else [draws])]
    return parse_scene(data, "case.toml")


def draw(positions, normals=None, diffuse=None, specular=None, **extra) -> dict:
    """A [[draw]] table whose FVF is exactly the parts given."""
    d = {"positions": [[float(c) for c in p] for p in positions]}
    fvf = ["xyz"]
    if normals is not None:
        fvf.append("normal")
        d["normals"] = [[float(c) for c in n] for n in normals]
    if diffuse is not None:
        fvf.append("diffuse")
        d["diffuse"] = list(diffuse)
    if specular is not None:
        fvf.append("specular")
        d["specular"] = list(specular)
    d["fvf"] = "|".join(fvf)
    d.update(extra)
    return d


def points(positions, normals=None, diffuse=None, specular=None, **extra) -> dict:
    """Vertices for their colours only: padded (repeating the last) to a trianglelist."""
    cols = [positions, normals, diffuse, specular]
    cols = [None if c is None else list(c) for c in cols]
    while len(cols[0]) % 3:
        for c in cols:
            if c is not None:
                c.append(c[-1])
    return draw(*cols, **extra)


# Full-screen quad at depth Z: bottom-left, top-left, top-right, bottom-right, as two triangles that
# turn clockwise on screen (D3D's default CULL_CCW keeps them).
QUAD = [[-1.0, -1.0, Z], [-1.0, 1.0, Z], [1.0, 1.0, Z], [1.0, -1.0, Z]]
QUAD_INDICES = [0, 1, 2, 0, 2, 3]


def quad(normal=None, diffuse=None, specular=None, z=Z, **extra) -> dict:
    pos = [[x, y, z] for x, y, _ in QUAD]
    return draw(pos, None if normal is None else [normal] * 4, None if diffuse is None else [diffuse] * 4,
                None if specular is None else [specular] * 4, indices=QUAD_INDICES, **extra)


def screen_to_ndc(x, y, w=W, h=H) -> list:
    """D3D screen position (pixel centres on integers, y down) to NDC."""
    return [2.0 * x / w - 1.0, 1.0 - 2.0 * y / h]


def on_screen(pts, z=Z, w=W, h=H) -> list:
    return [[*screen_to_ndc(x, y, w, h), z] for x, y in pts]


# --- arithmetic spelled out ---------------------------------------------------------------------

def byte(v) -> np.ndarray:
    """D3D9's float to UNORM8: saturate, then round to nearest (0.5 -> 128)."""
    return np.floor(np.clip(np.asarray(v, dtype=np.float64), 0.0, 1.0) * 255.0 + 0.5).astype(int)


def d3dcolor(dword) -> np.ndarray:
    """0xAARRGGBB as RGBA floats, byte by byte."""
    return np.array([(dword >> 16) & 255, (dword >> 8) & 255, dword & 255, (dword >> 24) & 255]) / 255.0


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def rgba(rgb, a=1.0) -> list:
    return [*np.asarray(rgb, dtype=np.float64), a]


def inside_mask(tri, w=W, h=H, margin=0.25) -> np.ndarray:
    """Pixels whose D3D centre lies inside the screen triangle by at least `margin` pixels (either
    winding; a negative margin grows it)."""
    (x0, y0), (x1, y1), (x2, y2) = tri
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)

    def edge(ax, ay, bx, by):
        return ((bx - ax) * (ys - ay) - (by - ay) * (xs - ax)) / np.hypot(bx - ax, by - ay)
    area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    e = np.stack([edge(x0, y0, x1, y1), edge(x1, y1, x2, y2), edge(x2, y2, x0, y0)]) * np.sign(area)
    return np.all(e > margin, axis=0)


def image(h, w, rgba_of_pixel) -> np.ndarray:
    """An (h, w, 4) expected image from a function of (row, col) arrays returning 4 channel arrays."""
    rows, cols = np.mgrid[0:h, 0:w]
    return np.stack([np.broadcast_to(c, (h, w)) for c in rgba_of_pixel(rows, cols)], axis=-1).astype(int)
