"""Time two checkouts' GL renderers back to back on the bench's 1280x720 eight-light terrains.

Issue 17 asked for per-pixel lighting at least 2x faster than an earlier commit, measured back to back.
An older checkout's bench has no such configuration, so the scenes are built here, with this checkout's
app.bench.configs, pickled, and drawn by each checkout's own Renderer in its own process (the scene
model is the same between them). Each process times a floor (clear + full-screen quad + glFinish +
readback) and the frames (draw_frame + glFinish + readback) interleaved, and reports medians and
multiples of its own floor; the processes alternate, so machine load hits both alike.

    git worktree add /tmp/old 254a197
    .venv/bin/python tests/tools/compare_renderers.py /tmp/old . [--runs 3] [--mesa-root /tmp/mesa25/root]

--mesa-root draws both with a Mesa unpacked by tests/tools/unpack_mesa_backports.sh (Mesa 25 beside
the system's Mesa 22) instead of the system's.
"""
from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

CHILD = r"""
import json, pickle, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1])
import moderngl
from app.gl.contexts import create_context
from app.gl.renderer import Renderer
from app.scene import frame_draws
try:                       # DrawOptions since issue 22; an older checkout takes upload= itself
    from app.plan.options import DrawOptions
    HOW = {"options": DrawOptions(upload="static")}
except ImportError:
    HOW = {"upload": "static"}
ctx = create_context("egl", "software")
scenes = pickle.load(open(sys.argv[2], "rb"))
r = Renderer(ctx)
draws = {k: frame_draws(s) for k, s in scenes.items()}
size = (1280, 720)
fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer(size, 4)], depth_attachment=ctx.depth_renderbuffer(size))
prog = ctx.program(vertex_shader="#version 330 core\nin vec2 p; void main() { gl_Position = vec4(p, 0, 1); }",
                   fragment_shader="#version 330 core\nout vec4 c; void main() { c = vec4(0.25, 0.5, 0.75, 1); }")
vbo = ctx.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], "f4").tobytes())
vao = ctx.vertex_array(prog, [(vbo, "2f", "p")])

def floor():
    ctx.__enter__()
    fbo.use()
    ctx.viewport = (0, 0, *size)
    fbo.clear(0.1, 0.1, 0.1, 0.0, depth=1.0)
    ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
    vao.render(moderngl.TRIANGLE_STRIP)
    ctx.finish()
    fbo.read(components=4, alignment=1)

def frame(k):
    def f():
        r.draw_frame(scenes[k], draws=draws[k], **HOW)
        ctx.__enter__()
        ctx.finish()
        r.read(scenes[k])
    return f

runs = {"floor": floor, **{k: frame(k) for k in scenes}}
for f in runs.values():
    for _ in range(3):
        f()
t = {k: [] for k in runs}
for _ in range(8):
    for k, f in runs.items():
        for _ in range(6):
            t0 = time.perf_counter()
            f()
            t[k].append(time.perf_counter() - t0)
print(json.dumps({"renderer": ctx.info["GL_RENDERER"], "version": ctx.info["GL_VERSION"], "ms": {k: float(np.median(v)) * 1e3 for k, v in t.items()}}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkouts", nargs=2, type=Path, help="OLD NEW: two checkouts of this project")
    ap.add_argument("--runs", type=int, default=3, help="alternating runs of each (default 3)")
    ap.add_argument("--mesa-root", type=Path, help="a Mesa unpacked with dpkg-deb -x: draw with it")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    env = None
    if args.mesa_root:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from measure_golden_fuzz import mesa_env
        env = {**os.environ, **mesa_env(args.mesa_root.resolve())}
    from app.bench.configs import base_scene, lights_scene
    scenes = {shade: lights_scene(base_scene(1280, 720), "points8", shade) for shade in ("gouraud", "perpixel")}
    scenes["perpixel 8 lamps"] = lights_scene(base_scene(1280, 720), "lamps8", "perpixel")
    with tempfile.NamedTemporaryFile(suffix=".pkl") as f:
        pickle.dump(scenes, f)
        f.flush()
        results = {str(c): [] for c in args.checkouts}
        for _ in range(args.runs):
            for c in args.checkouts:
                out = subprocess.run([sys.executable, "-c", CHILD, str(c.resolve()), f.name], capture_output=True,
                                     text=True, check=True, env=env).stdout
                results[str(c)].append(json.loads(out.strip().splitlines()[-1]))
    first = next(iter(results.values()))[0]
    print(f"{first['renderer']}, {first.get('version', '')}\n")
    print("| checkout | run | floor ms | " + " | ".join(f"{k} ms (x floor)" for k in scenes) + " |\n|---|---:|---:|"
          + "---:|" * len(scenes))
    for c, rows in results.items():
        for i, r in enumerate(rows, 1):
            ms = r["ms"]
            print(f"| {c} | {i} | {ms['floor']:.3f} | "
                  + " | ".join(f"{ms[k]:.3f} ({ms[k] / ms['floor']:.2f})" for k in scenes) + " |")
    old, new = (results[str(c)] for c in args.checkouts)
    for shade in scenes:
        ratios = sorted(o["ms"][shade] / n["ms"][shade] for o, n in zip(old, new))
        print(f"{shade}: old/new {ratios[len(ratios) // 2]:.2f}x (median of {len(ratios)}; "
              f"{ratios[0]:.2f} to {ratios[-1]:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
