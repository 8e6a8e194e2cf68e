"""The frame's draw list: the one step every consumer of a scene takes (renderers, diagnostics, bench).

A scene holds [[draw]] calls and [[block]] tables in file order; the frame is the list of
DrawIndexedPrimitiveUP / DrawPrimitiveUP calls that D3D9 would receive, blocks turned into indexed
triangle lists over the shared height field.
"""
from __future__ import annotations

from .blocks import block_draw
from .heightfield import HeightField
from .model import Block, Scene


def frame_draws(scene: Scene) -> list:
    """Every draw of the frame in file order, blocks turned into indexed triangle lists."""
    blocks = [it for it in scene.items if isinstance(it, Block)]
    field = HeightField(scene.heightfield) if blocks else None
    anchor = blocks[0].origin if blocks else (0.0, 0.0, 0.0)
    return [block_draw(it, field, anchor) if isinstance(it, Block) else it for it in scene.items]
