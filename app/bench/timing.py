"""Timing: medians of many frames, configurations interleaved round by round, glFinish inside; what one
timed run of a frame configuration, a block upload and the floor frame does; the machine's description."""
from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ..gl.contexts import make_current


@dataclass
class Timed:
    """One timed configuration: `run()` does one frame (or one operation) and waits for it."""
    key: str
    run: Callable[[], Optional[float]]     # may return perf_counter() at the end of CPU submission
    samples: list = field(default_factory=list)
    submit: list = field(default_factory=list)

    @property
    def ms(self) -> float:
        return float(np.median(self.samples)) * 1e3

    @property
    def submit_ms(self) -> Optional[float]:
        return float(np.median(self.submit)) * 1e3 if self.submit else None

    @property
    def iqr_ms(self) -> list:
        return [float(np.percentile(self.samples, q)) * 1e3 for q in (25, 75)]


def measure(configs: list, warmup: int, rounds: int, frames: int) -> None:
    """Warm every configuration up, then time `frames` runs of each, round by round (interleaved)."""
    for c in configs:
        for _ in range(warmup):
            c.run()
    clock = time.perf_counter
    for _ in range(rounds):
        for c in configs:
            for _ in range(frames):
                t0 = clock()
                t_submit = c.run()
                c.samples.append(clock() - t0)
                if t_submit is not None:
                    c.submit.append(t_submit - t0)


def time_calls(key: str, fn: Callable, runs: int) -> tuple:
    """(Timed, the last result) for `runs` back-to-back calls of a slow `fn` (the NumPy reference: seconds
    a call, so no warm-up and no interleaving, which would multiply the bench's run time)."""
    t = Timed(key, fn)
    result = None
    for _ in range(max(1, runs)):
        t0 = time.perf_counter()
        result = fn()
        t.samples.append(time.perf_counter() - t0)
    return t, result


def frame_run(ctx, renderer, cfg) -> Callable[[], float]:
    """One frame of configuration `cfg` (configs.FrameConfig) with its pre-built draws, drawn by
    `renderer` (the GLSL or the legacy one, each on its own context `ctx`) and waited for; the run
    returns when CPU submission ended, so the report can split submit time from GPU time."""
    def run() -> float:
        make_current(ctx)
        renderer.draw_frame(cfg.scene, **cfg.how)
        t = time.perf_counter()
        finish(ctx)
        return t
    return run


class SubmitParts:
    """The CPU submission of an unchanged frame, in parts. Each run draws the frame (draw_frame: the
    renderer's own work and its draw calls, up to glFinish), waits for it, then issues the same frame's
    draw calls alone (the plan's vertex arrays, without blocks or state) and waits again. The draw calls
    alone are what any program pays llvmpipe for these vertices (vertex shading, clipping and binning run
    on the calling thread); the difference is the renderer's own CPU time per frame."""

    def __init__(self, ctx, renderer, cfg):
        self.ctx, self.renderer, self.cfg = ctx, renderer, cfg
        self.frame, self.calls_only = [], []

    def run(self) -> float:
        ctx, clock = self.ctx, time.perf_counter
        make_current(ctx)
        t0 = clock()
        self.renderer.draw_frame(self.cfg.scene, **self.cfg.how)
        t1 = clock()
        ctx.finish()
        steps = self.renderer.plan(self.cfg.scene, **self.cfg.how).steps      # the plan just replayed
        t2 = clock()
        for step in steps:
            step.vao.render(step.mode, vertices=step.count)
        t3 = clock()
        ctx.finish()
        self.frame.append(t1 - t0)
        self.calls_only.append(t3 - t2)
        return t1

    def ms(self) -> dict:
        """Medians in ms: the whole submission, the draw calls alone, and the renderer's own share."""
        f, c = np.array(self.frame), np.array(self.calls_only)
        return {"frame": float(np.median(f)) * 1e3, "calls": float(np.median(c)) * 1e3,
                "renderer": float(np.median(f - c)) * 1e3}


def cpu_run(fn: Callable) -> Callable[[], None]:
    """A plain CPU call as a timed run: its result is dropped (a run returns only None or the end of
    CPU submission, see Timed)."""
    def run() -> None:
        fn()
    return run


def upload_run(ctx, draw) -> Callable[[], None]:
    """Create, fill and release one draw's vertex and 16-bit index buffers: the per-draw cost of
    DrawIndexedPrimitiveUP-style upload without any drawing."""
    vbytes, ibytes = draw.vertices.tobytes(), draw.indices.astype("<u2").tobytes()

    def run() -> None:
        make_current(ctx)
        vbo, ibo = ctx.buffer(vbytes), ctx.buffer(ibytes)
        ctx.finish()
        vbo.release()
        ibo.release()
    return run


FLOOR_VS = """#version 330 core
in vec2 in_pos;
void main() { gl_Position = vec4(in_pos, 0.0, 1.0); }
"""
FLOOR_FS = """#version 330 core
out vec4 frag_color;
void main() { frag_color = vec4(0.25, 0.5, 0.75, 1.0); }
"""


def finish(ctx) -> None:
    """glFinish on `ctx`, whichever context the last call left current."""
    make_current(ctx)
    ctx.finish()


class Floor:
    """Clear colour and depth, then one full-screen quad with a constant-colour shader: the least a
    frame into a framebuffer of this size can cost (made current and finished like every frame)."""

    def __init__(self, ctx, size):
        import moderngl
        self.ctx, self.size = ctx, size
        make_current(ctx)
        self.fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer(size, 4)],
                                   depth_attachment=ctx.depth_renderbuffer(size))
        self.prog = ctx.program(vertex_shader=FLOOR_VS, fragment_shader=FLOOR_FS)
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4")
        self.vbo = ctx.buffer(quad.tobytes())
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, "2f", "in_pos")])
        self.mode = moderngl.TRIANGLE_STRIP

    def run(self) -> float:
        import moderngl
        ctx = self.ctx
        make_current(ctx)
        self.fbo.use()
        ctx.viewport = (0, 0, *self.size)
        self.fbo.depth_mask = True
        self.fbo.clear(0.1, 0.1, 0.1, 0.0, depth=1.0)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.vao.render(self.mode)
        t = time.perf_counter()
        finish(ctx)
        return t

    def image(self) -> np.ndarray:
        make_current(self.ctx)
        data = self.fbo.read(components=4, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(self.size[1], self.size[0], 4)

    def release(self) -> None:
        make_current(self.ctx)
        for o in (self.vao, self.vbo, self.prog, *self.fbo.color_attachments, self.fbo.depth_attachment,
                  self.fbo):
            o.release()


def machine_description() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu or platform.machine(), "machine": platform.machine(), "nproc": os.cpu_count(),
            "platform": platform.platform(), "python": platform.python_version()}
