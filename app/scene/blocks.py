"""The lab's grid blocks: cells x cells quads as XYZ|NORMAL|DIFFUSE vertices and 16-bit indices.

Block vertices are stored relative to an anchor point (the terrain's first block) and the anchor goes
into the world matrix in float64: float32 vertex data then stays small even for terrain 1e5 units from
the origin, and blocks that share an anchor produce bit-identical vertices for the same world point.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from .. import d3d
from ..d3d import FVF
from .heightfield import HeightField
from .model import Block, Draw

BLOCK_FVF = FVF(normal=True, diffuse=True)   # XYZ|NORMAL|DIFFUSE, 28 bytes


def block_indices(cells: int) -> np.ndarray:
    """16-bit triangle-list indices for cells x cells quads, clockwise seen from above (+y).

    Seen from above with x right and z up the screen, (v00, v01, v11) and (v00, v11, v10) turn clockwise,
    so D3D's default CULL_CCW keeps the top side.
    """
    n = cells + 1
    if n * n > d3d.MAX_INDEX16_VERTICES:
        raise ValueError(f"a {cells}x{cells} block has {n * n} vertices; 16-bit indices address at most "
                         f"{d3d.MAX_INDEX16_VERTICES} (cells <= {int(np.sqrt(d3d.MAX_INDEX16_VERTICES)) - 1})")
    iz, ix = np.mgrid[0:cells, 0:cells]
    v00 = (iz * n + ix).ravel()
    v10, v01 = v00 + 1, v00 + n
    v11 = v01 + 1
    tris = np.stack([np.stack([v00, v01, v11], 1), np.stack([v00, v11, v10], 1)], axis=1)
    return tris.reshape(-1).astype(np.uint16)


def gradient_colors(heights, low: int, high: int, hrange) -> np.ndarray:
    """D3DCOLORs blended byte by byte from `low` to `high` over the field's height range."""
    lo, hi = hrange
    t = np.zeros_like(heights) if hi <= lo else np.clip((heights - lo) / (hi - lo), 0.0, 1.0)
    a = d3d.d3dcolor_bytes([low]).astype(np.float64)
    b = d3d.d3dcolor_bytes([high]).astype(np.float64)
    bgra = np.floor(a + (b - a) * t[:, None] + 0.5).astype(np.uint8)
    return np.ascontiguousarray(bgra).view("<u4").ravel()


def block_vertices(field: HeightField, cells: int, cell_width: float, origin, anchor,
                   diffuse: Optional[int] = 0xFFFFFFFF, gradient=None) -> np.ndarray:
    """(cells+1)^2 XYZ|NORMAL|DIFFUSE vertices, positions relative to `anchor` (see module doc)."""
    n = cells + 1
    iz, ix = np.mgrid[0:n, 0:n]
    wx = origin[0] + ix.ravel() * float(cell_width)
    wz = origin[2] + iz.ravel() * float(cell_width)
    wy = origin[1] + field.height(wx, wz)
    v = np.zeros(n * n, dtype=BLOCK_FVF.dtype)
    v["position"] = np.stack([wx - anchor[0], wy - anchor[1], wz - anchor[2]], axis=1)
    v["normal"] = field.normal(wx, wz)
    if gradient is not None:
        v["diffuse"] = gradient_colors(wy - origin[1], gradient[0], gradient[1], field.range)
    else:
        v["diffuse"] = diffuse
    return v


def block_draw(block: Block, field: HeightField, anchor) -> Draw:
    """A [[block]] as the DrawIndexedPrimitiveUP call the lab makes for it."""
    verts = block_vertices(field, block.cells, block.cell_width, block.origin, anchor,
                           block.diffuse, block.gradient)
    world = d3d.translation(*anchor) @ block.world
    return Draw(primitive="trianglelist", fvf=BLOCK_FVF, vertices=verts, indices=block_indices(block.cells),
                world=world, render_state=block.render_state, where=block.where, view=block.view,
                projection=block.projection, material=block.material, lights=block.lights)
