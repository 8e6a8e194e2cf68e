"""Long runs stay bounded: memory (RSS from /proc/self/status) and live GL objects.

GL objects are counted with the GL itself (glIsBuffer, glIsVertexArray, glIsProgram, glIsFramebuffer,
glIsRenderbuffer on every name up to a bound), so a buffer or VAO that moderngl forgot to delete shows,
whatever moderngl's own bookkeeping says.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import gc

import numpy as np
import pytest

from app.scene import frame_draws
from app.scene import load_scene

from app.resources import ROOT
from app.plan.options import DrawOptions
SCENES = ROOT / "assets" / "scenes"
MB = 1024 * 1024
NAME_BOUND = 20000          # probe GL names 1..NAME_BOUND (Mesa does not always reuse deleted names)


def rss_bytes() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


class GLObjects:
    """Counts live GL objects of the current context by asking glIs* about every name."""

    KINDS = ("Buffer", "VertexArray", "Program", "Framebuffer", "Renderbuffer", "Shader")

    def __init__(self):
        name = ctypes.util.find_library("OpenGL") or "libOpenGL.so.0"
        try:
            lib = ctypes.CDLL(name)
        except OSError:
            pytest.skip("libOpenGL (glvnd) not found: cannot query GL objects")
        self.fns = {}
        for kind in self.KINDS:
            fn = getattr(lib, f"glIs{kind}")
            fn.restype, fn.argtypes = ctypes.c_ubyte, [ctypes.c_uint]
            self.fns[kind] = fn
        self._use_program = lib.glUseProgram
        self._use_program.restype, self._use_program.argtypes = None, [ctypes.c_uint]

    def settle(self, ctx) -> None:
        """Let deferred deletes happen. GL keeps a deleted program (and its shader) alive while it is part
        of the current state, and glIsProgram still says yes; Mesa holds on to the program of the last
        transform feedback draw until the next ordinary draw. That is one object, not a leak: one tiny
        draw with a throw-away program and glUseProgram(0) let it go, and the throw-away goes too."""
        import moderngl
        prog = ctx.program(vertex_shader="#version 330\nvoid main() { gl_Position = vec4(0.0, 0.0, 0.0, 1.0); }",
                           fragment_shader="#version 330\nout vec4 c;\nvoid main() { c = vec4(1.0); }")
        rb = ctx.renderbuffer((1, 1))
        fbo = ctx.framebuffer(color_attachments=[rb])
        fbo.use()
        vao = ctx.vertex_array(prog, [])
        vao.render(moderngl.POINTS, vertices=1)
        for o in (vao, fbo, rb, prog):
            o.release()
        self._use_program(0)

    def live(self, kind: str, names) -> list:
        fn = self.fns[kind]
        return [n for n in names if fn(n)]

    def count(self, bound: int = NAME_BOUND) -> dict:
        return {k: len(self.live(k, range(1, bound + 1))) for k in self.KINDS}


@pytest.fixture(scope="module")
def own_renderer():
    """A context of its own, so other tests' objects do not blur the counts."""
    from app.gl.contexts import create_context
    from app.gl.renderer import Renderer
    ctx = create_context(backend="egl", device="software")
    r = Renderer(ctx)
    yield r
    r.release()
    ctx.release()


def tiny(path, size=16):
    return load_scene(path).with_size(size, size)


def frame_mix():
    """Scenes that exercise every path: blocks, draws with and without indices, per-pixel, flat."""
    return [tiny(SCENES / "lab" / "blocks_flat.toml"), tiny(SCENES / "lab" / "terrain_perpixel.toml"),
            tiny(SCENES / "hard" / "light_at_vertex.toml"), tiny(SCENES / "hard" / "degenerate_triangles.toml")]


def _make_current(renderer):
    if hasattr(renderer, "make_current"):
        renderer.make_current()


@pytest.mark.slow
def test_1000_frames_do_not_grow_memory_or_gl_objects(own_renderer):
    r = own_renderer
    scenes = frame_mix()
    tf_scene = scenes[2]
    tf_draw = frame_draws(tf_scene)[0]
    gl = GLObjects()

    def frames(n):
        for i in range(n):
            r.render(scenes[i % len(scenes)])
            if i % 5 == 0:
                r.vertex_colors(tf_scene, tf_draw)

    frames(100)                              # warm-up: compile every variant, size the framebuffer
    gc.collect()
    _make_current(r)
    gl.settle(r.ctx)
    before_objects = gl.count()
    before = rss_bytes()
    frames(1000)
    gc.collect()
    growth = rss_bytes() - before
    _make_current(r)
    gl.settle(r.ctx)
    after_objects = gl.count()
    assert growth < 20 * MB, f"RSS grew by {growth / MB:.1f} MB over 1000 frames"
    assert after_objects == before_objects, (before_objects, after_objects)
    # Bounded by the frames' shape, not their number: per position in a frame, a vertex and an index
    # buffer (per-draw upload refills them) and its two uniform blocks, plus ProcessVertices' two blocks;
    # a vertex array per program and position at most.
    positions = max(len(frame_draws(s)) for s in scenes)
    assert after_objects["Buffer"] <= 4 * positions + 2, after_objects
    assert after_objects["VertexArray"] <= positions * after_objects["Program"], after_objects


@pytest.mark.slow
def test_static_upload_of_a_block_scene_does_not_grow(own_renderer):
    r = own_renderer
    scene = tiny(SCENES / "lab" / "blocks_flat.toml")
    for _ in range(5):
        r.render(scene, DrawOptions(upload="static"))
    cached = len(r._static)
    before = rss_bytes()
    try:
        for _ in range(200):
            r.render(scene, DrawOptions(upload="static"))
        assert len(r._static) == cached, f"static buffers: {cached} -> {len(r._static)}"
        assert rss_bytes() - before < 20 * MB
    finally:
        r.release_static()


def test_static_upload_with_kept_draws_reuses_buffers(own_renderer):
    """What the lab and the benchmark do: keep the Draw objects, and static buffers are made once."""
    r = own_renderer
    scene = tiny(SCENES / "lab" / "blocks_flat.toml")
    draws = frame_draws(scene)
    first = r.render(scene, DrawOptions(upload="static"), draws=draws)
    cached = len(r._static)
    assert cached == len(draws)
    for _ in range(50):
        img = r.render(scene, DrawOptions(upload="static"), draws=draws)
    assert len(r._static) == cached
    assert np.array_equal(img, first)
    assert np.array_equal(img, r.render(scene, DrawOptions(upload="up")))
    r.release_static()
    assert r._static == {}


@pytest.mark.slow
def test_50_contexts_created_and_released(gl_context):
    from app.gl.contexts import create_context
    from app.gl.renderer import Renderer

    scene = tiny(SCENES / "hard" / "light_at_vertex.toml")
    gl = GLObjects()
    reference = None
    before = None
    for i in range(50):
        ctx = create_context(backend="egl", device="software")
        r = Renderer(ctx)
        img = r.render(scene)
        r.vertex_colors(scene, frame_draws(scene)[0])
        if reference is None:
            reference = img
        assert np.array_equal(img, reference)
        r.release()
        _make_current(r)
        gl.settle(ctx)
        left = gl.count(bound=256)
        assert left == {k: 0 for k in GLObjects.KINDS}, f"context {i}: {left} GL objects left after release"
        ctx.release()
        del r, ctx
        if i == 4:
            gc.collect()
            before = rss_bytes()
    gc.collect()
    growth = rss_bytes() - before
    assert growth < 30 * MB, f"RSS grew by {growth / MB:.1f} MB over 45 contexts"
    # the shared session context still works afterwards
    from app.gl.renderer import Renderer as R
    r = R(gl_context)
    assert r.render(scene).shape == (16, 16, 4)
    r.release()


def test_renderer_release_deletes_programs_and_buffers(own_renderer, gl_context):
    from app.gl.renderer import Renderer

    gl = GLObjects()
    r = Renderer(gl_context)
    scenes = frame_mix()
    draws = frame_draws(scenes[0])
    r.render(scenes[0], DrawOptions(upload="static"), draws=draws)
    for s in scenes[1:]:
        r.render(s)
        r.render(s, DrawOptions(uber=True))
    r.vertex_colors(scenes[2], frame_draws(scenes[2])[0])
    programs = [p.glo for p in r.programs.values()]
    buffers = [b.glo for _, bufs in r._static.values() for b in bufs if b is not None]
    fbo = r._fbo
    framebuffers = [fbo.glo]
    renderbuffers = [a.glo for a in (*fbo.color_attachments, fbo.depth_attachment)]
    assert programs and buffers
    _make_current(r)
    assert len(gl.live("Program", programs)) == len(programs)
    assert len(gl.live("Buffer", buffers)) == len(buffers)
    r.release()
    _make_current(r)
    gl.settle(gl_context)
    assert gl.live("Program", programs) == []
    assert gl.live("Buffer", buffers) == []
    assert gl.live("Framebuffer", framebuffers) == []
    assert gl.live("Renderbuffer", renderbuffers) == []
    assert r.programs == {} and r._static == {} and r._fbo is None


def test_static_buffers_of_draws_no_longer_drawn_are_freed(own_renderer):
    """A caller that passes new Draw objects each frame (new blocks) does not pile up buffers."""
    r = own_renderer
    scene = tiny(SCENES / "lab" / "blocks_flat.toml")
    for _ in range(3):
        r.render(scene, DrawOptions(upload="static"), draws=frame_draws(scene))
        assert len(r._static) == 4                       # this frame's four blocks, no more
    r.release_static()
