"""The legacy renderer: the scene drawn by GL's own fixed-function lighting, as the obvious port does.

A second, deliberately naive renderer beside app/gl/renderer.py. It issues the mapping of
app/plan/legacy.py through PyOpenGL (glLightfv, glMaterialfv, glLightModel, glShadeModel,
glColorMaterial, the client-state pointers) in its own compatibility-profile context
(contexts.create_compat_context), while moderngl, attached to that context, keeps the framebuffer, the
cull/depth/fill states and the read-back the GLSL renderer uses. So the two paths differ only in
lighting and in GL's fixed-function rules.

PyOpenGL rather than ctypes: it is the binding pyrender and others use for exactly these calls, it
converts NumPy arrays, and it checks glGetError after every call, raising GLError, so a state GL
refuses can never pass unnoticed. Its calls go to the EGL context current on this thread: the context's
maker (contexts.create_compat_context) sets PYOPENGL_PLATFORM, and OpenGL is first imported here, by a
LegacyRenderer, once that context exists.
"""
from __future__ import annotations

import ctypes

import moderngl

from .. import d3d
from ..scene import Draw, Scene, frame_draws
from .contexts import ContextError
from ..plan.legacy import GLLight, LegacyDraw, gl_lights, legacy_draw, modelview, projection
from ..plan.options import DrawOptions, drawing
from .raster import Offscreen, apply_render_state, polygon_mode_function

GL = None                  # PyOpenGL's GL module, imported by the first LegacyRenderer (import_gl)
GL_BGRA = 0x80E1
PRIMITIVES = {"trianglelist": 0x0004, "trianglestrip": 0x0005, "trianglefan": 0x0006}


def import_gl():
    """PyOpenGL's GL, imported on first use: PyOpenGL picks its platform at that import, from
    PYOPENGL_PLATFORM, which the compatibility context's maker has set by then."""
    global GL
    if GL is None:
        try:
            from OpenGL import GL as gl
        except ImportError as e:   # a missing PyOpenGL, or no libOpenGL/libGL for it to load
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise ContextError("the legacy path needs PyOpenGL (pip install -r requirements.txt): "
                               + first) from None
        GL = gl
    return GL


def _offset(draw: Draw, field: str) -> ctypes.c_void_p:
    """Byte offset of an FVF field in the vertex, as the pointer GL reads from the bound buffer."""
    return ctypes.c_void_p(draw.vertices.dtype.fields[field][1])


class LegacyRenderer(Offscreen):
    """Draws scenes with GL's fixed-function pipeline on a compatibility-profile moderngl context."""

    def __init__(self, ctx: moderngl.Context):
        import_gl()
        super().__init__(ctx)
        self.make_current()
        if b"Compatibility" not in GL.glGetString(GL.GL_VERSION):
            raise ContextError("the legacy path needs a compatibility-profile context, got "
                               f"{ctx.info.get('GL_VERSION', '?')}")
        ctx.provoking_vertex = moderngl.FIRST_VERTEX_CONVENTION   # D3D9's flat rule: the first vertex
        self._polygon_mode = polygon_mode_function(ctx)

    def variant_label(self, scene: Scene, draw) -> str:
        """What draws `draw` (the gallery names it): one fixed-function pipeline for every draw."""
        return "legacy GL fixed function"

    # --- state --------------------------------------------------------------------------------------

    @staticmethod
    def _set_light(light: GLLight) -> None:
        """One light, set while MODELVIEW is the identity, so GL keeps its eye-space position as given."""
        n = GL.GL_LIGHT0 + light.slot
        GL.glLightfv(n, GL.GL_AMBIENT, light.ambient)
        GL.glLightfv(n, GL.GL_DIFFUSE, light.diffuse)
        GL.glLightfv(n, GL.GL_SPECULAR, light.specular)
        GL.glLightfv(n, GL.GL_POSITION, light.position)
        GL.glLightfv(n, GL.GL_SPOT_DIRECTION, light.spot_direction)
        GL.glLightf(n, GL.GL_SPOT_CUTOFF, light.spot_cutoff)
        GL.glLightf(n, GL.GL_SPOT_EXPONENT, light.spot_exponent)
        GL.glLightf(n, GL.GL_CONSTANT_ATTENUATION, light.attenuation[0])
        GL.glLightf(n, GL.GL_LINEAR_ATTENUATION, light.attenuation[1])
        GL.glLightf(n, GL.GL_QUADRATIC_ATTENUATION, light.attenuation[2])
        GL.glEnable(n)

    def _set_lights(self, scene: Scene, draw: Draw) -> None:
        """glLight for the lights in force at `draw`, in eye space (the modelview is the identity)."""
        GL.glMatrixMode(GL.GL_MODELVIEW)
        GL.glLoadIdentity()
        for i in range(d3d.MAX_ACTIVE_LIGHTS):
            GL.glDisable(GL.GL_LIGHT0 + i)
        for light in gl_lights(scene, draw):
            self._set_light(light)
        GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL, GL.GL_SEPARATE_SPECULAR_COLOR)
        GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, GL.GL_FALSE)

    @staticmethod
    def _set_lighting(p: LegacyDraw) -> None:
        GL.glShadeModel(p.shade)
        GL.glDisable(GL.GL_COLOR_MATERIAL)    # glMaterial below must not be overridden by the colour
        if not p.lighting:
            GL.glDisable(GL.GL_LIGHTING)
            GL.glDisable(GL.GL_NORMALIZE)
            (GL.glEnable if p.secondary else GL.glDisable)(GL.GL_COLOR_SUM)
            return
        GL.glEnable(GL.GL_LIGHTING)
        GL.glDisable(GL.GL_COLOR_SUM)         # with lighting on, separate specular always sums
        (GL.glEnable if p.normalize else GL.glDisable)(GL.GL_NORMALIZE)
        GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, p.global_ambient)
        GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, GL.GL_TRUE if p.local_viewer else GL.GL_FALSE)
        face = GL.GL_FRONT_AND_BACK
        GL.glMaterialfv(face, GL.GL_AMBIENT, p.ambient)
        GL.glMaterialfv(face, GL.GL_DIFFUSE, p.diffuse)
        GL.glMaterialfv(face, GL.GL_SPECULAR, p.specular)
        GL.glMaterialfv(face, GL.GL_EMISSION, p.emission)
        GL.glMaterialf(face, GL.GL_SHININESS, p.shininess)
        if p.color.mode is not None:
            GL.glColorMaterial(face, p.color.mode)
            GL.glEnable(GL.GL_COLOR_MATERIAL)

    @staticmethod
    def _set_arrays(draw: Draw, p: LegacyDraw) -> list:
        """Client-state pointers into the bound vertex buffer (the FVF bytes); returns what it enabled."""
        stride = draw.vertices.dtype.itemsize
        on = [GL.GL_VERTEX_ARRAY]
        GL.glVertexPointer(3, GL.GL_FLOAT, stride, _offset(draw, "position"))
        if draw.fvf.normal:
            GL.glNormalPointer(GL.GL_FLOAT, stride, _offset(draw, "normal"))
            on.append(GL.GL_NORMAL_ARRAY)
        else:
            GL.glNormal3f(0.0, 0.0, 0.0)      # D3D9: no normal in the format is N = 0
        primary = p.color.field if p.lighting else p.primary
        if primary:
            # The D3DCOLOR's bytes, B, G, R, A in memory: GL_BGRA reads them in that order.
            GL.glColorPointer(GL_BGRA, GL.GL_UNSIGNED_BYTE, stride, _offset(draw, primary))
            on.append(GL.GL_COLOR_ARRAY)
        else:
            GL.glColor4f(1.0, 1.0, 1.0, 1.0)  # unlit without a diffuse colour: white, as D3D9
        if p.secondary:
            GL.glSecondaryColorPointer(GL_BGRA, GL.GL_UNSIGNED_BYTE, stride, _offset(draw, p.secondary))
            on.append(GL.GL_SECONDARY_COLOR_ARRAY)
        for a in on:
            GL.glEnableClientState(a)
        return on

    # --- frames -------------------------------------------------------------------------------------

    def draw_frame(self, scene: Scene, options: DrawOptions = DrawOptions(), *, draws=None) -> None:
        """Clear and draw the frame. Vertices are copied on every draw (DrawIndexedPrimitiveUP), the
        only upload this path has, and GL's own lighting has no uber shader."""
        if drawing(options) != DrawOptions():
            raise ValueError(f"the legacy path uploads per draw and has no uber shader (DrawOptions()), "
                             f"got {options}")
        self.make_current()
        size = (scene.target.width, scene.target.height)
        fbo = self._framebuffer(size)
        fbo.use()
        self.ctx.viewport = (0, 0, *size)
        fbo.depth_mask = True
        fbo.clear(*d3d.d3dcolor_to_rgba([scene.target.clear])[0], depth=scene.target.clear_z)
        GL.glUseProgram(0)
        GL.glBindVertexArray(0)
        lit = None                           # (lights, View) the GL lights were set for
        for draw in frame_draws(scene) if draws is None else draws:
            at = scene.state_at(draw)
            if lit is None or lit[0] is not at.lights or lit[1] is not at.view:   # a port sets them per object
                self._set_lights(scene, draw)
                lit = (at.lights, at.view)
            p = legacy_draw(scene, draw)
            apply_render_state(self.ctx, draw.render_state, fbo, self._polygon_mode)
            self._set_lighting(p)
            GL.glMatrixMode(GL.GL_PROJECTION)
            GL.glLoadMatrixf(projection(scene, draw))
            GL.glMatrixMode(GL.GL_MODELVIEW)
            GL.glLoadMatrixf(modelview(draw, scene))
            vbo = self.ctx.buffer(draw.vertices.tobytes())
            ibo = None if draw.indices is None else self.ctx.buffer(draw.indices.astype("<u2").tobytes())
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, vbo.glo)
            arrays = self._set_arrays(draw, p)
            mode = PRIMITIVES[draw.primitive]
            if ibo is None:
                GL.glDrawArrays(mode, 0, draw.vertex_count)
            else:
                GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, ibo.glo)
                GL.glDrawElements(mode, draw.index_count, GL.GL_UNSIGNED_SHORT, ctypes.c_void_p(0))
                GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, 0)
            for a in arrays:
                GL.glDisableClientState(a)
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
            for b in (vbo, ibo):
                if b is not None:
                    b.release()
        self._polygon_mode(GL.GL_FRONT_AND_BACK, GL.GL_FILL)
        GL.glDisable(GL.GL_LIGHTING)

    def release(self) -> None:
        self.make_current()
        self._release_framebuffer()
