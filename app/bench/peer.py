"""The peer: the straightforward moderngl program a user writes first for the lab terrain, in the style
of moderngl's own examples. One program, a loop over eight lights in the vertex shader (diffuse times
distance attenuation, no Range, no specular, no spot), the whole mesh in one draw, the frame read back
bottom row first and flipped.

It is the bench's point of comparison for speed (the lights group's "peer" row), and its error against
the same float64 truth shows what the shortcuts cost: no specular, no Range cut, the vertex colour as the
ambient colour, and GL's pixel centres half a pixel away from D3D9's.
"""
from __future__ import annotations

import moderngl
import numpy as np

from .. import d3d
from ..gl.contexts import make_current
from ..scene import frame_draws

VERTEX_SHADER = """
#version 330

uniform mat4 Mvp;
uniform vec3 Ambient;
uniform vec3 LightPosition[8];
uniform vec3 LightColor[8];
uniform vec3 LightAttenuation[8];

in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;

out vec3 v_color;

void main() {
    gl_Position = Mvp * vec4(in_position, 1.0);
    vec3 light = Ambient;
    for (int i = 0; i < 8; ++i) {
        vec3 to_light = LightPosition[i] - in_position;
        float d = length(to_light);
        float lambert = max(dot(in_normal, to_light / d), 0.0);
        vec3 a = LightAttenuation[i];
        light += LightColor[i] * lambert / (a.x + a.y * d + a.z * d * d);
    }
    v_color = in_color * light;
}
"""

FRAGMENT_SHADER = """
#version 330

in vec3 v_color;
out vec4 f_color;

void main() {
    f_color = vec4(v_color, 1.0);
}
"""


def world_mesh(scene, draws) -> tuple:
    """The frame's draws as one world-space mesh: (vertices (N, 9) float32: position, normal, RGB colour;
    indices (M,) uint32), every draw an indexed triangle list."""
    verts, faces, base = [], [], 0
    for draw in draws:
        v = draw.vertices
        pos = d3d.transform_points(v["position"], draw.world)
        nrm = v["normal"].astype(np.float64) @ d3d.normal_matrix(draw.world)
        rgb = d3d.d3dcolor_to_rgba(v["diffuse"])[:, :3]
        verts.append(np.hstack([pos, nrm, rgb]))
        faces.append(draw.triangles().reshape(-1) + base)
        base += len(v)
    return np.vstack(verts).astype("f4"), np.concatenate(faces).astype("u4")


class Peer:
    """The peer program on `ctx`, drawing the terrain of whatever scene it is given (built once per scene)."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        make_current(ctx)
        self.prog = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        self.mvp = self.prog["Mvp"]
        self.fbo = None
        self.scene = None
        self.vbo = self.ibo = self.vao = None

    def _setup(self, scene, draws) -> None:
        self._release_mesh()
        vertices, indices = world_mesh(scene, draws)
        self.vbo = self.ctx.buffer(vertices)
        self.ibo = self.ctx.buffer(indices)
        self.vao = self.ctx.vertex_array(self.prog, self.vbo, "in_position", "in_normal", "in_color",
                                         index_buffer=self.ibo, index_element_size=4)
        lights = [s.light for s in scene.enabled_lights][:8]
        lights += [d3d.Light(type="point", attenuation0=1.0)] * (8 - len(lights))   # black: adds nothing
        self.prog["LightPosition"].write(np.array([L.position for L in lights], "f4"))
        self.prog["LightColor"].write(np.array([L.diffuse[:3] for L in lights], "f4"))
        self.prog["LightAttenuation"].write(
            np.array([(L.attenuation0, L.attenuation1, L.attenuation2) for L in lights], "f4"))
        self.prog["Ambient"].value = tuple(d3d.d3dcolor_to_rgba([scene.render_state.ambient])[0][:3])
        size = (scene.target.width, scene.target.height)
        if self.fbo is None or self.fbo.size != size:
            if self.fbo is not None:
                self._release_fbo()
            self.fbo = self.ctx.simple_framebuffer(size)
        self.scene = scene

    def draw_frame(self, scene, options=None, *, draws=None) -> None:
        """`options` is taken and ignored: a naive program has one way to draw."""
        make_current(self.ctx)
        if scene is not self.scene:
            self._setup(scene, frame_draws(scene) if draws is None else draws)
        self.fbo.use()
        self.ctx.clear(*d3d.d3dcolor_to_rgba([scene.target.clear])[0])
        self.ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.ctx.front_face = "cw"          # D3D9's triangles turn clockwise: without this, inside out
        self.mvp.write((scene.view @ scene.projection).astype("f4"))
        self.vao.render()

    def render(self, scene, options=None, *, draws=None) -> np.ndarray:
        """The frame as (H, W, 4) uint8 RGBA, top row first (GL's rows come bottom first: flipped)."""
        self.draw_frame(scene, draws=draws)
        w, h = self.fbo.size
        return np.flipud(np.frombuffer(self.fbo.read(components=4), np.uint8).reshape(h, w, 4)).copy()

    def _release_mesh(self) -> None:
        for o in (self.vao, self.vbo, self.ibo):
            if o is not None:
                o.release()
        self.vbo = self.ibo = self.vao = None

    def _release_fbo(self) -> None:
        for a in (*self.fbo.color_attachments, self.fbo.depth_attachment):
            a.release()
        self.fbo.release()
        self.fbo = None

    def release(self) -> None:
        make_current(self.ctx)
        self._release_mesh()
        if self.fbo is not None:
            self._release_fbo()
        self.prog.release()
