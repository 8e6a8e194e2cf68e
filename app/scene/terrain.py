"""The lab's second exercise: a terrain of grid blocks created at run time, one after another."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .blocks import block_draw
from .heightfield import HeightField
from .model import Block, Draw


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

    def block(self, bx: int, bz: int) -> Block:
        """The [[block]] table of grid cell (bx, bz): the template moved by whole blocks."""
        o = self.template.origin
        return replace(self.template, origin=(o[0] + bx * self.size, o[1], o[2] + bz * self.size),
                       where=f"terrain[{bx},{bz}]")

    def block_at(self, bx: int, bz: int) -> Draw:
        key = (bx, bz)
        if key not in self.blocks:
            self.blocks[key] = block_draw(self.block(bx, bz), self.field, self.anchor)
        return self.blocks[key]

    def keys(self) -> list:
        """The created blocks' grid cells in drawing order: row by row (z, then x)."""
        return sorted(self.blocks, key=lambda k: (k[1], k[0]))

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
        return [self.blocks[k] for k in self.keys()]
