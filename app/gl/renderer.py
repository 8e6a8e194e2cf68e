"""The GL renderer: validated scene objects in, an 8-bit RGBA frame (top row first) out.

It sets GL up the way D3D9 would draw: an offscreen framebuffer with a 24-bit depth buffer, the first
vertex provoking flat shading, LESSEQUAL, D3D's cull and fill modes, and the shaders of app/variants.py
(clip-space remap and half-pixel shift in the vertex shader). Vertex streams go to GL as the bytes of
the D3D FVF vertices, unconverted.
"""
from __future__ import annotations

import ctypes
import dataclasses
import time

import moderngl
import numpy as np

from .. import d3d
from ..scene import Draw, Scene, frame_draws
from .contexts import gl_proc_address, make_current
from .variants import SOURCE_CODES, VariantKey, assemble

PRIMITIVE_MODES = {"trianglelist": moderngl.TRIANGLES, "trianglestrip": moderngl.TRIANGLE_STRIP,
                   "trianglefan": moderngl.TRIANGLE_FAN}
DEPTH_FUNCS = {"never": "0", "less": "<", "equal": "==", "lessequal": "<=", "greater": ">",
               "notequal": "!=", "greaterequal": ">=", "always": "1"}
ATTRIBUTE_FORMATS = {"position": ("3f", "in_position"), "normal": ("3f", "in_normal"),
                     "diffuse": ("4f1", "in_diffuse"), "specular": ("4f1", "in_specular")}
ATTRIBUTE_SIZES = {"3f": 12, "4f": 16, "4f1": 4}
LIGHT_TYPE_CODES = {"directional": 0, "point": 1, "spot": 2}
UPLOADS = ("up", "static")
GL_FRONT_AND_BACK = 0x0408
POLYGON_MODES = {"point": 0x1B00, "wireframe": 0x1B01, "solid": 0x1B02}   # D3DFILLMODE -> GL_POINT/LINE/FILL


def _mat4(m: np.ndarray) -> bytes:
    """A D3D row-major matrix for GLSL's `v * M` (column-major storage = the transpose's rows)."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float64).T, dtype="f4").tobytes()


def _set(prog: moderngl.Program, name: str, value) -> None:
    """Set a uniform the compiler kept; a specialised variant drops the ones it does not need."""
    u = prog.get(name, None)
    if u is None:
        return
    if isinstance(value, bytes):
        u.write(value)
    elif isinstance(value, np.ndarray):
        value = value[: u.array_length]     # per-light arrays: the variant may keep fewer slots
        u.write(np.ascontiguousarray(value, dtype="i4" if value.dtype.kind in "iub" else "f4").tobytes())
    else:
        u.value = value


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


def apply_render_state(ctx: moderngl.Context, st: d3d.RenderState, fbo, polygon_mode) -> None:
    """D3D9's cull, depth and fill states as GL state, for a clip space whose y is mirrored."""
    if st.cullmode == "none":
        ctx.disable(moderngl.CULL_FACE)
    else:
        # GL's window y runs with D3D's screen y (see d3d9.vert), which mirrors the on-screen
        # turning: D3D's counter-clockwise is GL's clockwise, i.e. GL's back face.
        ctx.enable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        ctx.cull_face = "back" if st.cullmode == "ccw" else "front"
    if st.zenable:
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = DEPTH_FUNCS[st.zfunc]
    else:
        ctx.disable(moderngl.DEPTH_TEST)
    fbo.depth_mask = bool(st.zwriteenable)
    polygon_mode(GL_FRONT_AND_BACK, POLYGON_MODES[st.fillmode])


def light_uniforms(scene: Scene) -> dict:
    """The enabled lights in index order, moved into view space by View (float64, then float32)."""
    n = 8
    u = {k: np.zeros((n, 4)) for k in ("u_light_diffuse", "u_light_specular", "u_light_ambient")}
    u.update({k: np.zeros((n, 3)) for k in ("u_light_position", "u_light_direction", "u_light_attenuation",
                                            "u_light_spot")})
    u["u_light_range"] = np.zeros(n)
    types = np.zeros(n, dtype=np.int32)
    lights = d3d.view_lights(scene.lights, scene.view)
    for i, v in enumerate(lights):
        L = v.light
        types[i] = LIGHT_TYPE_CODES[L.type]
        u["u_light_diffuse"][i], u["u_light_specular"][i], u["u_light_ambient"][i] = L.diffuse, L.specular, L.ambient
        u["u_light_position"][i] = v.position
        u["u_light_direction"][i] = v.direction
        u["u_light_range"][i] = L.range
        u["u_light_attenuation"][i] = (L.attenuation0, L.attenuation1, L.attenuation2)
        u["u_light_spot"][i] = (v.cos_half_theta, v.cos_half_phi, L.falloff)
    u["u_light_type"] = types
    u["u_light_count"] = len(lights)
    return u


def render_with_coverage(render, scene: Scene) -> tuple:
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


class Renderer:
    """Draws scenes with one moderngl context; compiled variants are cached by their key."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.programs: dict = {}
        self.compiles = 0
        self._fbo = None
        self._static: dict = {}
        self._frame = (None, [])           # (scene, its draws) for static buffers without draws=
        self.make_current()   # the state below belongs to this context, whatever was current before
        ctx.provoking_vertex = moderngl.FIRST_VERTEX_CONVENTION
        self._polygon_mode = polygon_mode_function(ctx)

    def make_current(self) -> None:
        """Every public call starts here: the state below belongs to this renderer's context."""
        make_current(self.ctx)

    # --- programs ---------------------------------------------------------------------------------

    def program(self, key: VariantKey, feedback: bool = False) -> moderngl.Program:
        slot = (key, feedback)
        prog = self.programs.get(slot)
        if prog is None:
            vs = assemble(key, "vert", feedback=feedback)
            if feedback:
                prog = self.ctx.program(vertex_shader=vs, varyings=["v_color0", "v_color1", "v_clip"])
            else:
                prog = self.ctx.program(vertex_shader=vs, fragment_shader=assemble(key, "frag"))
            self.programs[slot] = prog
            self.compiles += 1
        return prog

    def variant_label(self, scene: Scene, draw: Draw) -> str:
        """The shader variant that draws `draw`, as explain and the gallery name it."""
        return self.variant_key(scene, draw).label

    def variant_key(self, scene: Scene, draw: Draw, uber: bool = False) -> VariantKey:
        return VariantKey.for_draw(draw.fvf, draw.render_state,
                                   [s.light.type for s in scene.enabled_lights], uber=uber)

    # --- uniforms ---------------------------------------------------------------------------------

    def _uniforms(self, prog, scene: Scene, draw: Draw, lights: dict, key: VariantKey, size) -> None:
        world_view = draw.world @ scene.view
        _set(prog, "u_world_view", _mat4(world_view))
        nm = np.ascontiguousarray(d3d.normal_matrix(world_view).T, dtype="f4")
        _set(prog, "u_normal_matrix", nm.tobytes())
        _set(prog, "u_projection", _mat4(scene.projection))
        _set(prog, "u_pixel_offset", (1.0 / size[0], 1.0 / size[1]))
        m, st = scene.material, draw.render_state
        _set(prog, "u_mat_diffuse", tuple(m.diffuse))
        _set(prog, "u_mat_ambient", tuple(m.ambient))
        _set(prog, "u_mat_specular", tuple(m.specular))
        _set(prog, "u_mat_emissive", tuple(m.emissive))
        _set(prog, "u_mat_power", float(m.power))
        _set(prog, "u_global_ambient", tuple(d3d.d3dcolor_to_rgba([st.ambient])[0]))
        for name, value in lights.items():
            if name not in ("u_light_type", "u_light_count"):
                _set(prog, name, value)
        if key.uber:
            fvf = draw.fvf
            _set(prog, "u_light_count", lights["u_light_count"])
            _set(prog, "u_light_type", lights["u_light_type"])
            _set(prog, "u_lighting", st.lighting and not fvf.rhw)   # XYZRHW is never lit
            _set(prog, "u_specular", st.specularenable)
            _set(prog, "u_reflect", st.specular_model == "reflect")
            _set(prog, "u_localviewer", st.localviewer)
            _set(prog, "u_normalizenormals", st.normalizenormals)
            _set(prog, "u_has_normal", fvf.normal)
            _set(prog, "u_sources", tuple(SOURCE_CODES[d3d.material_source(st, w, fvf)]
                                          for w in ("diffuse", "specular", "ambient", "emissive")))

    # --- vertex streams ---------------------------------------------------------------------------

    def _vertex_array(self, prog, draw: Draw, buffers):
        """A VAO over the FVF bytes; attributes a variant does not read are skipped as padding."""
        vbo, ibo = buffers
        fmt, names = [], []
        for field in draw.vertices.dtype.names:
            f, name = ATTRIBUTE_FORMATS[field]
            if field == "position" and draw.fvf.rhw:
                f = "4f"                               # D3DFVF_XYZRHW: x, y, z, rhw
            if prog.get(name, None) is None:
                fmt.append(f"{ATTRIBUTE_SIZES[f]}x")
            else:
                fmt.append(f)
                names.append(name)
        content = [(vbo, " ".join(fmt), *names)]
        if ibo is None:
            return self.ctx.vertex_array(prog, content)
        return self.ctx.vertex_array(prog, content, index_buffer=ibo, index_element_size=2)

    def _buffers(self, draw: Draw, upload: str):
        if upload == "static":
            hit = self._static.get(id(draw))
            if hit is not None:
                return hit[1]
        vbo = self.ctx.buffer(draw.vertices.tobytes())
        ibo = None if draw.indices is None else self.ctx.buffer(draw.indices.astype("<u2").tobytes())
        if upload == "static":
            self._static[id(draw)] = (draw, (vbo, ibo))   # keep draw alive so its id stays unique
        return vbo, ibo

    def _scene_draws(self, scene: Scene, upload: str) -> list:
        """The frame's draws; for static buffers the last scene's are kept, so its blocks are made and
        uploaded once."""
        if upload != "static":
            return frame_draws(scene)
        if self._frame[0] is not scene:
            self._frame = (scene, frame_draws(scene))
        return self._frame[1]

    @staticmethod
    def _release_buffers(entry) -> None:
        if entry is not None:
            for b in entry[1]:
                if b is not None:
                    b.release()

    def release_static(self) -> None:
        for entry in self._static.values():
            self._release_buffers(entry)
        self._static.clear()
        self._frame = (None, [])

    # --- frames -----------------------------------------------------------------------------------

    def _release_framebuffer(self) -> None:
        if self._fbo is not None:
            release_framebuffer(self._fbo)
            self._fbo = None

    def _framebuffer(self, size):
        if self._fbo is None or self._fbo.size != size:
            self._release_framebuffer()
            self._fbo = offscreen_framebuffer(self.ctx, size)
        return self._fbo

    def draw_frame(self, scene: Scene, upload: str = "up", uber: bool = False, draws=None, fbo=None,
                   clear: bool = True) -> None:
        """Clear and draw every draw of the frame into `fbo` (default: the renderer's offscreen one).

        clear=False draws on top of what `fbo` holds, depth included: the device API draws a frame whose
        lights, material or View change between draws as several scenes into one back buffer."""
        if upload not in UPLOADS:
            raise ValueError(f"upload must be one of {UPLOADS}, got {upload!r}")
        self.make_current()
        self._draw_frame(scene, upload, uber, draws, fbo, clear)

    def _draw_frame(self, scene, upload, uber, draws, fbo, clear=True) -> None:
        size = (scene.target.width, scene.target.height)
        fbo = fbo or self._framebuffer(size)
        fbo.use()
        self.ctx.viewport = (0, 0, *size)
        if clear:
            fbo.depth_mask = True
            fbo.clear(*d3d.d3dcolor_to_rgba([scene.target.clear])[0], depth=scene.target.clear_z)
        lights = light_uniforms(scene)
        draws = self._scene_draws(scene, upload) if draws is None else draws
        for draw in draws:
            key = self.variant_key(scene, draw, uber)
            prog = self.program(key)
            self._uniforms(prog, scene, draw, lights, key, size)
            apply_render_state(self.ctx, draw.render_state, fbo, self._polygon_mode)
            buffers = self._buffers(draw, upload)
            vao = self._vertex_array(prog, draw, buffers)
            vao.render(PRIMITIVE_MODES[draw.primitive])
            vao.release()
            if upload == "up":
                self._release_buffers((draw, buffers))
        if upload == "static":
            # Static buffers live as long as their draws are drawn: a frame without them frees them.
            drawn = {id(d) for d in draws}
            for key in [k for k in self._static if k not in drawn]:
                self._release_buffers(self._static.pop(key))
        self._polygon_mode(GL_FRONT_AND_BACK, POLYGON_MODES["solid"])

    def read(self, scene: Scene) -> np.ndarray:
        size = (scene.target.width, scene.target.height)
        self.make_current()
        return read_frame(self._framebuffer(size), size)

    def render(self, scene: Scene, upload: str = "up", uber: bool = False, draws=None) -> np.ndarray:
        """One frame as (H, W, 4) uint8 RGBA, top row first."""
        self.draw_frame(scene, upload=upload, uber=uber, draws=draws)
        return self.read(scene)

    def render_with_coverage(self, scene: Scene) -> tuple:
        return render_with_coverage(self.render, scene)

    def vertex_colors(self, scene: Scene, draw: Draw, uber: bool = False):
        """Lit colour0 and colour1 of each vertex of `draw` (transform feedback), float32 (N, 4) each.

        Lighting is read back per vertex, apart from rasterization, as D3D9's vertex pipeline outputs it.
        """
        _, c0, c1 = self.process_vertices(scene, draw, uber)
        return c0, c1

    def process_vertices(self, scene: Scene, draw: Draw, uber: bool = False):
        """D3D9's ProcessVertices for `draw`: (clip position, colour0, colour1), float32 (N, 4) each, read
        back with transform feedback from the same vertex shader the frame uses."""
        self.make_current()
        return self._process_vertices(scene, draw, uber)

    def _process_vertices(self, scene, draw, uber):
        size = (scene.target.width, scene.target.height)
        key = self.variant_key(scene, draw, uber)
        if key.shade != "gouraud":
            key = dataclasses.replace(key, shade="gouraud")
        prog = self.program(key, feedback=True)
        self._uniforms(prog, scene, draw, light_uniforms(scene), key, size)
        vbo = self.ctx.buffer(draw.vertices.tobytes())
        out = self.ctx.buffer(reserve=draw.vertex_count * 48)
        vao = self._vertex_array(prog, draw, (vbo, None))
        # A draw needs a complete framebuffer even with rasterizer discard: a surfaceless EGL context has
        # none by default (GL_INVALID_FRAMEBUFFER_OPERATION, nothing captured), so bind ours.
        self._framebuffer(size).use()
        vao.transform(out, mode=moderngl.POINTS, vertices=draw.vertex_count)
        data = np.frombuffer(out.read(), dtype="f4").reshape(draw.vertex_count, 3, 4).copy()
        for o in (vao, vbo, out):
            o.release()
        return data[:, 2], data[:, 0], data[:, 1]

    def release(self) -> None:
        self.make_current()
        self._release()

    def _release(self) -> None:
        self.release_static()
        for p in self.programs.values():
            p.release()
        self.programs.clear()
        self._release_framebuffer()
