"""The lab's GL side: frames drawn offscreen by the shared Renderer, shown flipped, read for screenshots."""
from __future__ import annotations

import numpy as np

from ..gl.contexts import make_current
from ..gl.renderer import Renderer
from ..scene import Scene
from .state import LabState


FLIP_VS = """#version 330 core
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
"""
FLIP_FS = """#version 330 core
uniform sampler2D u_image;
out vec4 f_color;
void main() {
    // One texel per pixel, rows mirrored: GL memory row 0 holds D3D's top row.
    ivec2 size = textureSize(u_image, 0);
    ivec2 p = ivec2(gl_FragCoord.xy);
    f_color = vec4(texelFetch(u_image, ivec2(p.x, size.y - 1 - p.y), 0).rgb, 1.0);
}
"""


class LabView:
    """Draws LabState frames offscreen with the shared Renderer, shows them, reads screenshots."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.renderer = Renderer(ctx)
        self.fbo = None
        self.texture = None
        self.depth = None
        self._static_ids = frozenset()
        self._flip = None
        self._flip_vao = None

    def _target(self, size):
        if self.fbo is None or self.fbo.size != size:
            self._release_target()
            self.texture = self.ctx.texture(size, 4)
            self.depth = self.ctx.depth_renderbuffer(size)
            self.fbo = self.ctx.framebuffer(color_attachments=[self.texture], depth_attachment=self.depth)
        return self.fbo

    def _release_target(self):
        for o in (self.fbo, self.texture, self.depth):
            if o is not None:
                o.release()
        self.fbo = self.texture = self.depth = None

    def draw(self, state: LabState, width: int, height: int) -> Scene:
        scene = state.scene(width, height)
        draws, options = state.frame_draws()
        ids = frozenset(map(id, draws)) if options.upload == "static" else frozenset()
        if not ids >= self._static_ids:
            self.renderer.release_static()       # blocks or states changed: drop the old buffers
        self._static_ids = ids
        make_current(self.ctx)
        fbo = self._target((width, height))
        self.renderer.draw_frame(scene, options, draws=draws, fbo=fbo)
        return scene

    def read(self) -> np.ndarray:
        """The last frame as (H, W, 4) uint8 RGBA, top row first (as Renderer.render returns it)."""
        w, h = self.fbo.size
        make_current(self.ctx)
        data = self.fbo.read(components=4, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 4).copy()

    def present(self, width: int, height: int) -> None:
        """Copy the offscreen image to the window's framebuffer, mirrored so it stands upright."""
        import moderngl
        ctx = self.ctx
        make_current(ctx)
        if self._flip is None:
            self._flip = ctx.program(vertex_shader=FLIP_VS, fragment_shader=FLIP_FS)
            self._flip_vao = ctx.vertex_array(self._flip, [])
        ctx.screen.use()
        ctx.viewport = (0, 0, width, height)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.wireframe = False
        self.texture.use(0)
        self._flip["u_image"].value = 0
        self._flip_vao.render(moderngl.TRIANGLE_STRIP, vertices=4)

    def release(self):
        self.renderer.release()
        make_current(self.ctx)
        self._release_target()
        for o in (self._flip_vao, self._flip):
            if o is not None:
                o.release()
        self._flip = self._flip_vao = None
