"""Timing: medians of many frames, configurations interleaved round by round, glFinish inside; the
floor frame every time is measured against; the machine's description."""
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
