"""The lab's geometry: height fields, grid blocks and a terrain of blocks made on demand.

Every block samples one shared height field, normals included, so neighbouring blocks agree on every
edge vertex and lighting shows no seam. Block vertices are stored relative to an anchor point (the
terrain's first block) and the anchor goes into the world matrix in float64: float32 vertex data then
stays small even for terrain 1e5 units from the origin, and blocks that share an anchor produce
bit-identical vertices for the same world point.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from . import d3d
from .d3d import FVF
from .scene import Block, Draw, HeightFieldSpec, Scene

BLOCK_FVF = FVF(normal=True, diffuse=True)   # XYZ|NORMAL|DIFFUSE, 28 bytes


class HeightField:
    """y = f(x, z) in world units, with its gradient, evaluated in float64 on arrays."""

    def __init__(self, spec: HeightFieldSpec):
        self.spec = spec
        self._img = None
        if spec.kind == "heightmap":
            from PIL import Image
            with Image.open(spec.image) as im:
                # 16-bit grayscale keeps its precision (white = 65535); anything else is read as 8-bit L.
                if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                    raw, white = np.asarray(im, dtype=np.float64), 65535.0
                else:
                    raw, white = np.asarray(im.convert("L"), dtype=np.float64), 255.0
                self._img = np.clip(raw, 0.0, white) / white * spec.scale

    @property
    def range(self) -> tuple:
        return self.spec.range

    def height(self, x, z) -> np.ndarray:
        s = self.spec
        x, z = np.asarray(x, np.float64), np.asarray(z, np.float64)
        if s.kind == "waves":
            # y = height + amplitude * sin(2πx/λx + φx) * cos(2πz/λz + φz)
            kx, kz = 2 * np.pi / s.wavelength[0], 2 * np.pi / s.wavelength[1]
            return s.height + s.amplitude * np.sin(kx * x + s.phase[0]) * np.cos(kz * z + s.phase[1])
        if s.kind == "heightmap":
            return s.height + self._bilinear((x - s.origin[0]) / s.spacing, (z - s.origin[1]) / s.spacing)
        return np.full(np.broadcast(x, z).shape, s.height)

    def normal(self, x, z) -> np.ndarray:
        """Unit surface normals (N, 3) from the field's gradient: N ∝ (-∂y/∂x, 1, -∂y/∂z)."""
        s = self.spec
        x, z = np.asarray(x, np.float64), np.asarray(z, np.float64)
        if s.kind == "waves":
            kx, kz = 2 * np.pi / s.wavelength[0], 2 * np.pi / s.wavelength[1]
            dx = s.amplitude * kx * np.cos(kx * x + s.phase[0]) * np.cos(kz * z + s.phase[1])
            dz = -s.amplitude * kz * np.sin(kx * x + s.phase[0]) * np.sin(kz * z + s.phase[1])
        elif s.kind == "heightmap":
            h = s.spacing
            dx = (self.height(x + h, z) - self.height(x - h, z)) / (2 * h)
            dz = (self.height(x, z + h) - self.height(x, z - h)) / (2 * h)
        else:
            dx = dz = np.zeros(np.broadcast(x, z).shape)
        n = np.stack([-dx, np.ones_like(dx), -dz], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def _bilinear(self, u, v):
        img = self._img
        rows, cols = img.shape
        u = np.clip(u, 0.0, cols - 1.0)
        v = np.clip(v, 0.0, rows - 1.0)
        u0 = np.minimum(np.floor(u).astype(np.int64), max(cols - 2, 0))
        v0 = np.minimum(np.floor(v).astype(np.int64), max(rows - 2, 0))
        u1, v1 = np.minimum(u0 + 1, cols - 1), np.minimum(v0 + 1, rows - 1)
        fu, fv = u - u0, v - v0
        top = img[v0, u0] * (1 - fu) + img[v0, u1] * fu
        bot = img[v1, u0] * (1 - fu) + img[v1, u1] * fu
        return top * (1 - fv) + bot * fv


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
                world=world, render_state=block.render_state, where=block.where)


def frame_draws(scene: Scene) -> list:
    """Every draw of the frame in file order, blocks turned into indexed triangle lists."""
    blocks = [it for it in scene.items if isinstance(it, Block)]
    field = HeightField(scene.heightfield) if blocks else None
    anchor = blocks[0].origin if blocks else (0.0, 0.0, 0.0)
    return [block_draw(it, field, anchor) if isinstance(it, Block) else it for it in scene.items]


@dataclass
class Terrain:
    """The lab's second exercise: 32x32 blocks created at run time and drawn as one terrain.

    Blocks are keyed by grid coordinates (bx, bz); `add_next` grows the terrain block by block (2x2
    first, then ring by ring) and `ensure_around` creates the blocks near a point, as a camera would.
    """
    field: HeightField
    template: Block
    anchor: tuple = (0.0, 0.0, 0.0)
    blocks: dict = field(default_factory=dict)

    @property
    def size(self) -> float:
        return self.template.cells * self.template.cell_width

    def block_at(self, bx: int, bz: int) -> Draw:
        key = (bx, bz)
        if key not in self.blocks:
            o = self.template.origin
            origin = (o[0] + bx * self.size, o[1], o[2] + bz * self.size)
            b = Block(cells=self.template.cells, cell_width=self.template.cell_width, origin=origin,
                      diffuse=self.template.diffuse, gradient=self.template.gradient,
                      render_state=self.template.render_state, world=self.template.world,
                      where=f"terrain[{bx},{bz}]")
            self.blocks[key] = block_draw(b, self.field, self.anchor)
        return self.blocks[key]

    def add_next(self) -> Draw:
        """Create the next block in a square spiral order: (0,0), (1,0), (0,1), (1,1), then outward."""
        ring = 0
        while True:
            side = ring + 1
            for bz in range(side):
                for bx in range(side):
                    if max(bx, bz) == ring and (bx, bz) not in self.blocks:
                        return self.block_at(bx, bz)
            ring += 1

    def ensure_around(self, x: float, z: float, radius: float) -> list:
        o = self.template.origin
        lo_x, hi_x = int(np.floor((x - radius - o[0]) / self.size)), int(np.floor((x + radius - o[0]) / self.size))
        lo_z, hi_z = int(np.floor((z - radius - o[2]) / self.size)), int(np.floor((z + radius - o[2]) / self.size))
        return [self.block_at(bx, bz) for bz in range(lo_z, hi_z + 1) for bx in range(lo_x, hi_x + 1)]

    def draws(self) -> list:
        return [self.blocks[k] for k in sorted(self.blocks, key=lambda k: (k[1], k[0]))]
