"""The GL renderer: validated scene objects in, an 8-bit RGBA frame (top row first) out.

It sets GL up the way D3D9 would draw: an offscreen framebuffer with a 24-bit depth buffer, the first
vertex provoking flat shading (GL's last everywhere else, where it changes nothing), LESSEQUAL, D3D's
cull and fill modes (raster.py), the shaders of app/gl/variants.py (clip-space remap and half-pixel
shift in the vertex shader) and the two uniform blocks (blocks.py). Vertex streams go to GL as the bytes
of the D3D FVF vertices, unconverted.

An unchanged frame costs no more than its draw calls. A frame is turned into a plan once (plan_frame):
per draw its program, its vertex array (built once per program and buffers, kept with the buffers),
its render state, and the bytes of its two uniform blocks (std140: the lights that reach it, and its
transforms, material and per-draw constants). Drawing the same scene again replays the plan: a block is
written only when its bytes differ from what its buffer holds, a GL state only when it changes.
"""
from __future__ import annotations

import dataclasses
import re
from typing import Optional

import moderngl
import numpy as np

from .. import d3d
from ..scene import Draw, Scene, frame_draws
from ..plan.options import DrawOptions, drawing
from ..plan.variants import VariantKey, draw_variant, state_lights
from .blocks import DRAW_BINDING, LIGHTS_BINDING, draw_block, lights_block
from .raster import (GL_FRONT_AND_BACK, POLYGON_MODES, Offscreen, RasterState, apply_raster_state,
                     polygon_mode_function, raster_state)
from .variants import assemble

PRIMITIVE_MODES = {"trianglelist": moderngl.TRIANGLES, "trianglestrip": moderngl.TRIANGLE_STRIP,
                   "trianglefan": moderngl.TRIANGLE_FAN}
ATTRIBUTE_FORMATS = {"position": ("3f", "in_position"), "normal": ("3f", "in_normal"),
                     "diffuse": ("4f1", "in_diffuse"), "specular": ("4f1", "in_specular")}
ATTRIBUTE_SIZES = {"3f": 12, "4f": 16, "4f1": 4}


def fragment_uniforms_gathered(info: dict) -> bool:
    """Whether a per-pixel variant should read its light values from flat varyings: on Mesa's llvmpipe
    before 23, which loads each fragment-stage uniform lane by lane (measured: 22.3 gathers, 25.0 loads
    once per draw); there flat varyings are 1.8x faster at eight lights, elsewhere their triangle setup
    costs more than it saves (18% slower on Mesa 25). The pixels are the same either way (tested).

    Only at llvmpipe's 256-bit (or wider) vectors: at 128 bits (CPUs without AVX, or
    LP_NATIVE_VECTOR_WIDTH=128) Mesa 22's JIT-compiled draw code writes past its vertex buffer once a
    vertex carries about 20 outputs (valgrind: invalid writes under vao.render; the heap is corrupted,
    and renders abort with "malloc(): invalid size"), so there every value comes from the blocks."""
    renderer = str(info.get("GL_RENDERER", ""))
    if "llvmpipe" not in renderer:
        return False
    bits = re.search(r"(\d+) bits", renderer)
    if bits is None or int(bits.group(1)) < 256:
        return False
    m = re.search(r"Mesa (\d+)\.", str(info.get("GL_VERSION", "")))
    return m is not None and int(m.group(1)) < 23


def vertex_layout(draw: Draw, prog: moderngl.Program) -> list:
    """[(FVF field, moderngl format, GLSL attribute or None, byte offset)] of `draw`'s vertex as `prog`
    reads it: the D3D FVF bytes unconverted (D3DCOLOR as 4 normalized bytes, b, g, r, a), a field the
    program does not read (None) skipped as padding."""
    out, offset = [], 0
    for field in draw.vertices.dtype.names:
        f, name = ATTRIBUTE_FORMATS[field]
        if field == "position" and draw.fvf.rhw:
            f = "4f"                                   # D3DFVF_XYZRHW: x, y, z, rhw
        out.append((field, f, name if prog.get(name, None) is not None else None, offset))
        offset += ATTRIBUTE_SIZES[f]
    return out


@dataclasses.dataclass
class UniformBuffer:
    """One uniform block's buffer and the bytes it holds now (written only when they change)."""
    buffer: moderngl.Buffer
    data: bytes


@dataclasses.dataclass
class Step:
    """One draw of a plan: everything its replay needs, nothing it must compute."""
    draw: Draw
    vao: moderngl.VertexArray
    mode: int
    count: int                                    # indices (or vertices) to draw: a stream's VAO outlives sizes
    state: RasterState
    blocks: tuple                                 # ((binding, block key, bytes), ...)
    stream: Optional[tuple] = None                # per-draw upload: (vbo, ibo) to refill from draw
    key: Optional[VariantKey] = None              # the variant vao.program compiles


@dataclasses.dataclass
class Plan:
    """A frame as GL calls: valid while scene, draws and options are the same objects."""
    scene: Scene
    draws: object
    how: tuple                                    # (DrawOptions, fbo, size)
    clear: tuple
    steps: list


class Renderer(Offscreen):
    """Draws scenes with one moderngl context; compiled variants are cached by their key."""

    def __init__(self, ctx: moderngl.Context):
        super().__init__(ctx)
        self.programs: dict = {}
        self.compiles = 0
        self._sources: dict = {}           # program GL name -> (vertex, fragment) source as compiled
        self._static: dict = {}            # id(draw) -> (draw, (vbo, ibo)): static buffers
        self._streams: list = []           # per-draw upload: one (vbo, ibo) per position in the frame
        self._vaos: dict = {}              # (program, vbo, ibo) GL names -> VertexArray
        self._blocks: dict = {}            # block key -> UniformBuffer
        self._frame = (None, [])           # (scene, its draws) when draw_frame is given no draws
        self._plan: Optional[Plan] = None
        self.make_current()   # the state below belongs to this context, whatever was current before
        ctx.provoking_vertex = moderngl.FIRST_VERTEX_CONVENTION
        self._polygon_mode = polygon_mode_function(ctx)
        # vec4 varyings between the stages for the values a per-pixel variant carries as flat varyings:
        # only where fragment-stage uniform loads are gathered lane by lane (variants.per_pixel_values)
        info = ctx.info
        self._varying_vec4s = min(int(info.get("GL_MAX_VERTEX_OUTPUT_COMPONENTS") or 64),
                                  int(info.get("GL_MAX_FRAGMENT_INPUT_COMPONENTS") or 64)) // 4 \
            if fragment_uniforms_gathered(info) else 0

    # --- programs ---------------------------------------------------------------------------------

    def program(self, key: VariantKey, feedback: bool = False, target_clamps: bool = True) -> moderngl.Program:
        """The compiled variant of `key`; `target_clamps`: the colour buffer it draws into is fixed-point,
        which saturates every colour written to it (so the fragment stage need not)."""
        if key.alpha and not target_clamps:
            key = dataclasses.replace(key, alpha="")   # a float target stores the interpolated alpha as is
        slot = (key, feedback) if target_clamps or feedback else (key, feedback, False)
        prog = self.programs.get(slot)
        if prog is None:
            # Stripped here, as moderngl would strip them: these are the strings glShaderSource gets.
            vs = assemble(key, "vert", feedback=feedback, varying_vec4s=self._varying_vec4s).strip()
            if feedback:
                fs = None
                prog = self.ctx.program(vertex_shader=vs, varyings=["v_color0", "v_color1", "v_clip"])
            else:
                fs = assemble(key, "frag", varying_vec4s=self._varying_vec4s, target_clamps=target_clamps).strip()
                prog = self.ctx.program(vertex_shader=vs, fragment_shader=fs)
            self._sources[prog.glo] = (vs, fs)
            for name, binding in (("Lights", LIGHTS_BINDING), ("Draw", DRAW_BINDING)):
                block = prog.get(name, None)
                if block is not None:
                    block.binding = binding
            self.programs[slot] = prog
            self.compiles += 1
        return prog

    def program_sources(self, prog: moderngl.Program) -> tuple:
        """(vertex, fragment) source of a program this renderer compiled: exactly the strings given to
        glShaderSource (fragment None for transform feedback)."""
        return self._sources[prog.glo]

    def variant_label(self, scene: Scene, draw: Draw) -> str:
        """The shader variant that draws `draw`, as explain and the gallery name it."""
        return self.variant_key(scene, draw).label

    def variant_key(self, scene: Scene, draw: Draw, options: DrawOptions = DrawOptions()) -> VariantKey:
        state = scene.state_at(draw)
        return draw_variant(state_lights(state), draw, draw.world @ state.view, state.material,
                            drawing(options).uber)[0]

    # --- uniform blocks ---------------------------------------------------------------------------

    def _block(self, key, data: bytes) -> moderngl.Buffer:
        """The uniform buffer `key`, holding `data` (written only when it held something else)."""
        entry = self._blocks.get(key)
        if entry is None:
            entry = self._blocks[key] = UniformBuffer(self.ctx.buffer(data), data)
        elif entry.data != data:
            entry.buffer.write(data)
            entry.data = data
        return entry.buffer

    def _bind_blocks(self, blocks, bound: Optional[dict] = None) -> None:
        """Bind each (binding, key, bytes); `bound`: what this frame bound so far (skip the same again)."""
        for binding, key, data in blocks:
            buf = self._block(key, data)
            if bound is None or bound.get(binding) is not buf:
                buf.bind_to_uniform_block(binding)
                if bound is not None:
                    bound[binding] = buf

    # --- vertex streams ---------------------------------------------------------------------------

    def _vertex_array(self, prog, draw: Draw, buffers):
        """The VAO of `prog` over `buffers`, made once (attributes the variant does not read are skipped
        as padding) and released with the buffers."""
        vbo, ibo = buffers
        key = (prog.glo, vbo.glo, 0 if ibo is None else ibo.glo)
        vao = self._vaos.get(key)
        if vao is not None:
            return vao
        layout = vertex_layout(draw, prog)
        fmt = [f if name is not None else f"{ATTRIBUTE_SIZES[f]}x" for _, f, name, _ in layout]
        names = [name for _, _, name, _ in layout if name is not None]
        content = [(vbo, " ".join(fmt), *names)]
        if ibo is None:
            vao = self.ctx.vertex_array(prog, content)
        else:
            vao = self.ctx.vertex_array(prog, content, index_buffer=ibo, index_element_size=2)
        self._vaos[key] = vao
        return vao

    @staticmethod
    def _index_bytes(draw: Draw):
        return draw.indices if draw.indices.dtype == np.dtype("<u2") else draw.indices.astype("<u2")

    def _static_buffers(self, draw: Draw):
        hit = self._static.get(id(draw))
        if hit is not None:
            return hit[1]
        vbo = self.ctx.buffer(draw.vertices.tobytes())
        ibo = None if draw.indices is None else self.ctx.buffer(self._index_bytes(draw).tobytes())
        self._static[id(draw)] = (draw, (vbo, ibo))   # keep draw alive so its id stays unique
        return vbo, ibo

    def _stream(self, i: int, draw: Draw):
        """Per-draw upload (DrawIndexedPrimitiveUP): the buffers of position i in the frame, refilled from
        the draw's user memory on every draw (stream())."""
        while len(self._streams) <= i:
            self._streams.append([None, None])
        pair = self._streams[i]
        if pair[0] is None:
            pair[0] = self.ctx.buffer(reserve=max(draw.vertices.nbytes, 4), dynamic=True)
        if draw.indices is not None and pair[1] is None:
            pair[1] = self.ctx.buffer(reserve=max(draw.indices.nbytes, 4), dynamic=True)
        return pair[0], (pair[1] if draw.indices is not None else None)

    def _fill_stream(self, draw: Draw, buffers) -> None:
        vbo, ibo = buffers
        vbo.orphan(draw.vertices.nbytes)
        vbo.write(np.ascontiguousarray(draw.vertices))
        if ibo is not None:
            ibo.orphan(draw.indices.nbytes)
            ibo.write(np.ascontiguousarray(self._index_bytes(draw)))

    def _release_vaos(self, buffers) -> None:
        names = {b.glo for b in buffers if b is not None}
        for key in [k for k in self._vaos if k[1] in names or k[2] in names]:
            self._vaos.pop(key).release()

    def _release_buffers(self, entry) -> None:
        if entry is not None:
            self._release_vaos(entry[1])
            for b in entry[1]:
                if b is not None:
                    b.release()

    def release_static(self) -> None:
        for entry in self._static.values():
            self._release_buffers(entry)
        self._static.clear()
        self._frame = (None, [])
        self._plan = None

    def _scene_draws(self, scene: Scene) -> list:
        """The frame's draws; the last scene's are kept, so its blocks are made (and, for static buffers,
        uploaded) once."""
        if self._frame[0] is not scene:
            self._frame = (scene, frame_draws(scene))
        return self._frame[1]

    # --- frames -----------------------------------------------------------------------------------

    def _release_framebuffer(self) -> None:
        if self._fbo is not None:
            self._plan = None                     # its steps draw into the target going away
        super()._release_framebuffer()

    def plan_frame(self, scene: Scene, options: DrawOptions, draws, fbo, size) -> Plan:
        """The frame as a Plan: keys, programs, vertex arrays, raster states and block bytes per draw."""
        static = options.upload == "static"
        frame = self._scene_draws(scene) if draws is None else draws
        in_view = {}                       # the enabled lights in view space, once per (lights, View)
        # A fixed-point colour buffer (ours, RGBA8) saturates what is written to it, as the GL spec says.
        clamps = fbo is None or all(a.dtype == "f1" for a in fbo.color_attachments)
        steps, shared = [], {}
        for i, draw in enumerate(frame):
            state = scene.state_at(draw)
            lights = in_view.get((id(state.lights), id(state.view)))
            if lights is None:
                lights = in_view[id(state.lights), id(state.view)] = state_lights(state)
            world_view = draw.world @ state.view
            key, mine = draw_variant(lights, draw, world_view, state.material, options.uber)
            prog = self.program(key, target_clamps=clamps)
            buffers = self._static_buffers(draw) if static else self._stream(i, draw)
            # Draws whose block bytes are the same (the terrain's blocks) share the buffer: no rebinding.
            blocks = tuple((binding, shared.setdefault((binding, data), (kind, i)), data) for binding, kind, data in
                           ((LIGHTS_BINDING, "lights", lights_block(mine)),
                            (DRAW_BINDING, "draw", draw_block(state, draw, world_view, size))))
            steps.append(Step(draw, self._vertex_array(prog, draw, buffers), PRIMITIVE_MODES[draw.primitive],
                              draw.index_count, raster_state(draw.render_state, key.shade), blocks,
                              None if static else buffers, key))
        if static:
            # Static buffers live as long as their draws are drawn: a frame without them frees them.
            drawn = {id(d) for d in frame}
            for k in [k for k in self._static if k not in drawn]:
                self._release_buffers(self._static.pop(k))
        clear = (*d3d.d3dcolor_to_rgba([scene.target.clear])[0], scene.target.clear_z)
        return Plan(scene, draws, (options, fbo, size), clear, steps)

    def draw_frame(self, scene: Scene, options: DrawOptions = DrawOptions(), *, draws=None, fbo=None,
                   clear: bool = True) -> None:
        """Clear and draw every draw of the frame into `fbo` (default: the renderer's offscreen one).

        clear=False draws on top of what `fbo` holds, depth included. Each draw uses the View,
        Projection, material and lights in force at it (Scene.state_at)."""
        self.make_current()
        self._draw_frame(scene, drawing(options), draws, fbo, clear)

    def plan(self, scene: Scene, options: DrawOptions = DrawOptions(), *, draws=None, fbo=None) -> Plan:
        """The plan draw_frame replays for these arguments: the last one while they are the same objects,
        else a new one (plan_frame). Its vertex arrays stay valid until another plan frees their buffers."""
        return self._plan_for(scene, drawing(options), draws, fbo)

    def _plan_for(self, scene: Scene, options: DrawOptions, draws, fbo) -> Plan:
        size = (scene.target.width, scene.target.height)
        plan = self._plan
        if (plan is None or plan.scene is not scene or plan.draws is not draws
                or plan.how != (options, fbo, size)):
            plan = self._plan = self.plan_frame(scene, options, draws, fbo, size)
        return plan

    def _draw_frame(self, scene, options: DrawOptions, draws, fbo, clear=True) -> None:
        size = (scene.target.width, scene.target.height)
        target = fbo or self._framebuffer(size)
        self._replay(self._plan_for(scene, options, draws, fbo), target, size, clear)

    def _replay(self, plan: Plan, fbo, size, clear: bool = True) -> None:
        ctx = self.ctx
        fbo.use()
        ctx.viewport = (0, 0, *size)
        if clear:
            fbo.depth_mask = True
            fbo.clear(*plan.clear[:4], depth=plan.clear[4])
        current, bound = None, {}
        for step in plan.steps:
            if step.stream is not None:
                self._fill_stream(step.draw, step.stream)
            self._bind_blocks(step.blocks, bound)
            apply_raster_state(ctx, fbo, self._polygon_mode, step.state, current)
            current = step.state
            step.vao.render(step.mode, vertices=step.count)
        if current is not None and current.fill != POLYGON_MODES["solid"]:
            self._polygon_mode(GL_FRONT_AND_BACK, POLYGON_MODES["solid"])
        if current is not None and current.provoking != moderngl.FIRST_VERTEX_CONVENTION:
            ctx.provoking_vertex = moderngl.FIRST_VERTEX_CONVENTION

    def vertex_colors(self, scene: Scene, draw: Draw, options: DrawOptions = DrawOptions()):
        """Lit colour0 and colour1 of each vertex of `draw` (transform feedback), float32 (N, 4) each.

        Lighting is read back per vertex, apart from rasterization, as D3D9's vertex pipeline outputs it.
        """
        _, c0, c1 = self.process_vertices(scene, draw, options)
        return c0, c1

    def process_vertices(self, scene: Scene, draw: Draw, options: DrawOptions = DrawOptions()):
        """D3D9's ProcessVertices for `draw`: (clip position, colour0, colour1), float32 (N, 4) each, read
        back with transform feedback from the same vertex shader the frame uses."""
        self.make_current()
        return self._process_vertices(scene, draw, drawing(options))

    def _process_vertices(self, scene, draw, options: DrawOptions):
        size = (scene.target.width, scene.target.height)
        state = scene.state_at(draw)
        world_view = draw.world @ state.view
        key, mine = draw_variant(state_lights(state), draw, world_view, state.material, options.uber)
        if key.shade != "gouraud":
            key = dataclasses.replace(key, shade="gouraud")
        prog = self.program(key, feedback=True)
        self._bind_blocks(((LIGHTS_BINDING, ("process", "lights"), lights_block(mine)),
                           (DRAW_BINDING, ("process", "draw"), draw_block(state, draw, world_view, size))))
        vbo = self.ctx.buffer(draw.vertices.tobytes())
        out = self.ctx.buffer(reserve=draw.vertex_count * 48)
        vao = self._vertex_array(prog, draw, (vbo, None))
        # A draw needs a complete framebuffer even with rasterizer discard: a surfaceless EGL context has
        # none by default (GL_INVALID_FRAMEBUFFER_OPERATION, nothing captured), so bind ours.
        self._framebuffer(size).use()
        vao.transform(out, mode=moderngl.POINTS, vertices=draw.vertex_count)
        data = np.frombuffer(out.read(), dtype="f4").reshape(draw.vertex_count, 3, 4).copy()
        self._release_vaos((vbo,))
        for o in (vbo, out):
            o.release()
        return data[:, 2], data[:, 0], data[:, 1]

    def release(self) -> None:
        self.make_current()
        self._release()

    def _release(self) -> None:
        self.release_static()
        for pair in self._streams:
            self._release_buffers((None, tuple(pair)))
        self._streams.clear()
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()
        for entry in self._blocks.values():
            entry.buffer.release()
        self._blocks.clear()
        for p in self.programs.values():
            p.release()
        self.programs.clear()
        self._sources.clear()
        self._release_framebuffer()
