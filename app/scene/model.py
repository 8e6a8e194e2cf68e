"""The scene model: one frame as a D3D9 program sets it up, validated, with no GL and no TOML.

Front ends (scene files, the device API) build these objects; the renderers, the diagnostics and the
bench read them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Optional

import numpy as np

from .. import d3d
from ..d3d import FVF, Material, RenderState, f32  # noqa: F401  (f32: the scene package's too)


@dataclass(frozen=True)
class Target:
    width: int = 640
    height: int = 480
    clear: int = 0xFF000000
    clear_z: float = 1.0


@dataclass(frozen=True)
class Camera:
    """D3DXMatrixLookAtLH + D3DXMatrixPerspectiveFovLH; the aspect comes from the target size."""
    eye: tuple
    at: tuple
    up: tuple = (0.0, 1.0, 0.0)
    fov_y: float = 45.0
    near: float = 1.0
    far: float = 1000.0

    def view(self) -> np.ndarray:
        return f32(d3d.look_at_lh(self.eye, self.at, self.up))

    def projection(self, width: int, height: int) -> np.ndarray:
        return f32(d3d.perspective_fov_lh(math.radians(self.fov_y), width / height, self.near, self.far))


@dataclass(frozen=True, eq=False)
class DrawState:
    """What is in force at one draw besides World and the render states: View, Projection, the material
    and every light slot (LightSlots in index order). Scene.state_at is its one home."""
    view: np.ndarray
    projection: np.ndarray
    material: Material
    lights: tuple

    @property
    def enabled_lights(self) -> list:
        return [s for s in self.lights if s.enabled]

    def __eq__(self, other) -> bool:
        return isinstance(other, DrawState) and (self is other or (
            self.material == other.material and self.lights == other.lights
            and np.array_equal(self.view, other.view) and np.array_equal(self.projection, other.projection)))

    def __hash__(self) -> int:
        return hash((self.material, self.lights, self.view.tobytes(), self.projection.tobytes()))


@dataclass(frozen=True)
class Draw:
    """One DrawIndexedPrimitiveUP (indices given) or DrawPrimitiveUP call, with its state in force."""
    primitive: str
    fvf: FVF
    vertices: np.ndarray            # structured array of fvf.dtype: the user-memory vertex stream
    indices: Optional[np.ndarray]   # uint16, or None for DrawPrimitiveUP
    world: np.ndarray               # float64 4x4 in force for this draw
    render_state: RenderState
    where: str = "draw"             # table name for messages (e.g. "draw[2]", "block[0]")
    # State that holds just for this draw; None: the frame's (Scene.state_at resolves it).
    view: Optional[np.ndarray] = None
    projection: Optional[np.ndarray] = None
    material: Optional[Material] = None
    lights: Optional[tuple] = None  # every LightSlot in force at the draw, index order

    @property
    def vertex_count(self) -> int:
        return len(self.vertices)

    @property
    def index_count(self) -> int:
        return len(self.vertices) if self.indices is None else len(self.indices)

    @property
    def triangle_count(self) -> int:
        n = self.index_count
        return n // 3 if self.primitive == "trianglelist" else max(n - 2, 0)

    def triangles(self) -> np.ndarray:
        """(T, 3) vertex indices per triangle, first vertex = D3D9's flat-shading provoking vertex."""
        idx = np.arange(self.vertex_count) if self.indices is None else self.indices.astype(np.int64)
        t = self.triangle_count
        if self.primitive == "trianglelist":
            return idx[: 3 * t].reshape(t, 3)
        i = np.arange(t)
        if self.primitive == "trianglestrip":
            # Odd triangles swap their last two vertices so every triangle keeps the strip's winding,
            # and the provoking vertex stays vertex i (GL and D3D agree on this order).
            a, b, c = idx[i], idx[i + 1], idx[i + 2]
            odd = (i % 2) == 1
            b2, c2 = np.where(odd, c, b), np.where(odd, b, c)
            return np.stack([a, b2, c2], axis=1)
        # trianglefan: triangle i is (i+1, i+2, 0) in provoking-first order, same winding as (0, i+1, i+2)
        return np.stack([idx[i + 1], idx[i + 2], np.full(t, idx[0])], axis=1)


@dataclass(frozen=True)
class HeightFieldSpec:
    kind: str = "flat"
    height: float = 0.0
    amplitude: float = 64.0
    wavelength: tuple = (512.0, 384.0)
    phase: tuple = (0.0, 0.0)
    image: Optional[Path] = None
    spacing: float = 32.0
    scale: float = 255.0
    origin: tuple = (0.0, 0.0)

    @property
    def range(self) -> tuple:
        """(lowest, highest) height the field can take: for colour gradients and extent checks."""
        if self.kind == "waves":
            return self.height - abs(self.amplitude), self.height + abs(self.amplitude)
        if self.kind == "heightmap":
            return self.height + min(0.0, self.scale), self.height + max(0.0, self.scale)
        return self.height, self.height


@dataclass(frozen=True)
class Block:
    """One grid block of the lab exercise: cells x cells quads sampled from the shared height field."""
    cells: int
    cell_width: float
    origin: tuple
    diffuse: Optional[int]
    gradient: Optional[tuple]       # (low D3DCOLOR, high D3DCOLOR) over the height field's range
    render_state: RenderState
    world: np.ndarray
    where: str = "block"
    view: Optional[np.ndarray] = None          # as Draw's: None is the frame's
    projection: Optional[np.ndarray] = None
    material: Optional[Material] = None
    lights: Optional[tuple] = None


@dataclass(frozen=True)
class Scene:
    path: Path
    target: Target
    world: np.ndarray
    view: np.ndarray
    projection: np.ndarray
    camera: Optional[Camera]
    render_state: RenderState
    material: Material
    lights: tuple                   # LightSlot, sorted by index
    items: tuple                    # Draw and Block, in file order
    heightfield: Optional[HeightFieldSpec]

    @property
    def enabled_lights(self) -> list:
        return [s for s in self.lights if s.enabled]

    @cached_property
    def frame_state(self) -> DrawState:
        """The frame's own View, Projection, material and lights: a draw's unless it says otherwise."""
        return DrawState(self.view, self.projection, self.material, self.lights)

    def state_at(self, draw) -> DrawState:
        """The View, Projection, material and lights in force at `draw` (a Draw or a Block of this
        frame): the draw's own where it has them, the frame's elsewhere. Every consumer asks here."""
        if draw.view is None and draw.projection is None and draw.material is None and draw.lights is None:
            return self.frame_state
        pick = lambda mine, frame: frame if mine is None else mine
        return DrawState(pick(draw.view, self.view), pick(draw.projection, self.projection),
                         pick(draw.material, self.material), pick(draw.lights, self.lights))

    @property
    def per_draw(self) -> bool:
        """Whether some draw of the frame has a View, Projection, material or lights of its own."""
        return any(self.state_at(it) != self.frame_state for it in self.items)

    def with_size(self, width: int, height: int) -> "Scene":
        """The same frame at another back-buffer size (a camera's aspect follows the size)."""
        target = replace(self.target, width=int(width), height=int(height))
        proj = self.camera.projection(width, height) if self.camera else self.projection
        return replace(self, target=target, projection=proj)
