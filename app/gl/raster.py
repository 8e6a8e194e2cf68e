"""The GL state and render target D3D9's frame needs, shared by the renderer, the legacy renderer and the
device's screen: an RGBA8 framebuffer with a 24-bit depth buffer read back top row first, and D3D9's
cull, depth and fill states (with the provoking vertex FLAT needs) as the GL state they set."""
from __future__ import annotations

import ctypes
import dataclasses
import time
from typing import Optional

import moderngl
import numpy as np

from .. import d3d
from ..plan.options import DrawOptions
from .contexts import gl_proc_address, make_current


DEPTH_FUNCS = {"never": "0", "less": "<", "equal": "==", "lessequal": "<=", "greater": ">",
               "notequal": "!=", "greaterequal": ">=", "always": "1"}
GL_FRONT_AND_BACK = 0x0408
POLYGON_MODES = {"point": 0x1B00, "wireframe": 0x1B01, "solid": 0x1B02}   # D3DFILLMODE -> GL_POINT/LINE/FILL


def polygon_mode_function(ctx: moderngl.Context):
    """glPolygonMode for `ctx` (moderngl wraps no GL_POINT fill): like D3D9's FILLMODE it applies after
    culling, for points as for lines."""
    addr = gl_proc_address(ctx, "glPolygonMode")
    if not addr:
        raise RuntimeError("glPolygonMode not found for this context")
    return ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_uint)(addr)


def offscreen_framebuffer(ctx: moderngl.Context, size) -> moderngl.Framebuffer:
    """The render target D3D9's frame lands in: RGBA8 colour and a 24-bit depth buffer."""
    return ctx.framebuffer(color_attachments=[ctx.renderbuffer(size, 4)],
                           depth_attachment=ctx.depth_renderbuffer(size))


def release_framebuffer(fbo) -> None:
    for a in (*fbo.color_attachments, fbo.depth_attachment):
        a.release()
    fbo.release()


def read_frame(fbo, size) -> np.ndarray:
    """(H, W, 4) uint8 RGBA. Memory row 0 is D3D's top row (the y mirror in the clip-space remap), so no
    flip is needed."""
    data = fbo.read(components=4, alignment=1)
    return np.frombuffer(data, dtype=np.uint8).reshape(size[1], size[0], 4).copy()


def render_with_coverage(render, scene) -> tuple:
    """(image, coverage (H, W) bool, ms): the frame `render(scene)` draws, and which pixels a draw wrote.

    Nothing blends, so rendering twice with two clear colours that differ in every channel tells
    them apart: a pixel that comes out the same both times was written by a draw. The first render
    also compiles the shaders; the second, timed one gives the frame time."""
    other = dataclasses.replace(scene, target=dataclasses.replace(scene.target,
                                                                  clear=scene.target.clear ^ 0xFFFFFFFF))
    first = render(other)
    t0 = time.perf_counter()
    img = render(scene)
    ms = (time.perf_counter() - t0) * 1e3
    return img, np.all(first == img, axis=2), ms


class Offscreen:
    """What both renderers share (the GLSL one and GL's fixed function): one context, one offscreen
    target of the frame's size, and the frame read back. A subclass draws with draw_frame(scene, options,
    draws=...)."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._fbo = None

    def make_current(self) -> None:
        """Every public call starts here: the GL state a renderer sets belongs to its own context."""
        make_current(self.ctx)

    def _framebuffer(self, size):
        if self._fbo is None or self._fbo.size != size:
            self._release_framebuffer()
            self._fbo = offscreen_framebuffer(self.ctx, size)
        return self._fbo

    def _release_framebuffer(self) -> None:
        if self._fbo is not None:
            release_framebuffer(self._fbo)
            self._fbo = None

    def read(self, scene) -> np.ndarray:
        size = (scene.target.width, scene.target.height)
        self.make_current()
        return read_frame(self._framebuffer(size), size)

    def render(self, scene, options: DrawOptions = DrawOptions(), *, draws=None) -> np.ndarray:
        """One frame as (H, W, 4) uint8 RGBA, top row first."""
        self.draw_frame(scene, options, draws=draws)
        return self.read(scene)

    def render_with_coverage(self, scene) -> tuple:
        return render_with_coverage(self.render, scene)


@dataclasses.dataclass(frozen=True)
class RasterState:
    """D3D9's cull, depth and fill states as the GL state they set (raster_state)."""
    cull: Optional[str]           # moderngl's cull face, "back" or "front"; None: no culling
    depth: Optional[str]          # moderngl's depth func ("<=", ...); None: no depth test
    zwrite: bool                  # depth writes
    fill: int                     # glPolygonMode's GL_POINT, GL_LINE or GL_FILL
    provoking: int                # moderngl's FIRST_ or LAST_VERTEX_CONVENTION


def raster_state(st: d3d.RenderState, shade: str) -> RasterState:
    """D3D9's cull, depth and fill states as the GL state they set, for a clip space whose y is mirrored."""
    # GL's window y runs with D3D's screen y (see d3d9.vert), which mirrors the on-screen turning:
    # D3D's counter-clockwise is GL's clockwise, i.e. GL's back face.
    cull = None if st.cullmode == "none" else ("back" if st.cullmode == "ccw" else "front")
    # Flat shading takes D3D9's first vertex. The provoking vertex changes nothing else (smooth varyings,
    # and a per-pixel variant's flat light values, which every vertex carries alike), and llvmpipe draws
    # faster with GL's default, the last vertex.
    provoking = moderngl.FIRST_VERTEX_CONVENTION if shade == "flat" else moderngl.LAST_VERTEX_CONVENTION
    return RasterState(cull, DEPTH_FUNCS[st.zfunc] if st.zenable else None, bool(st.zwriteenable),
                       POLYGON_MODES[st.fillmode], provoking)


def apply_raster_state(ctx, fbo, polygon_mode, state: RasterState, current: Optional[RasterState]) -> None:
    """Set the GL state of raster_state() that differs from `current` (None: unknown, set all)."""
    cull, depth, zwrite, fill, provoking = state.cull, state.depth, state.zwrite, state.fill, state.provoking
    if current is None or current.cull != cull:
        if cull is None:
            ctx.disable(moderngl.CULL_FACE)
        else:
            ctx.enable(moderngl.CULL_FACE)
            ctx.front_face = "ccw"
            ctx.cull_face = cull
    if current is None or current.depth != depth:
        if depth is None:
            ctx.disable(moderngl.DEPTH_TEST)
        else:
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = depth
    if current is None or current.zwrite != zwrite:
        fbo.depth_mask = zwrite
    if current is None or current.fill != fill:
        polygon_mode(GL_FRONT_AND_BACK, fill)
    if current is None or current.provoking != provoking:
        ctx.provoking_vertex = provoking


def apply_render_state(ctx, st: d3d.RenderState, fbo, polygon_mode) -> None:
    """All of D3D9's cull, depth and fill states at once, the first vertex provoking (as the legacy
    renderer, which shades flat with glShadeModel, needs it for every draw)."""
    apply_raster_state(ctx, fbo, polygon_mode, raster_state(st, "flat"), None)
