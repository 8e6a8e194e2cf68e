"""The "What a glLight port loses" picture of docs/porting.md: one lab frame drawn by the GLSL path
(D3D9-exact), by the legacy path (GL's fixed function, the naive glLight port), and their difference as
app.compare.diff's heat map, side by side and labelled.

    python -m app.bench.legacy_picture [-o assets/readme/legacy.png] [--scene SCENE]

Both frames are drawn on Mesa's llvmpipe (--device software), so the picture is the same on every
machine with that Mesa; each panel is the scene's frame at its own size, shown 1:1 (no resampling).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..compare.diff import diff_image, heat_colors
from ..files import PathError, check_output, write_png
from ..gl.contexts import ContextError, create_compat_context, create_context, make_current, renderer_name
from ..gl.renderer import Renderer
from ..resources import ROOT, SCENE_DIR
from ..scene import SceneError, load_scene
from .report import figure_rgba

SCENE = SCENE_DIR / "lab" / "terrain_gouraud.toml"
OUTPUT = ROOT / "assets" / "readme" / "legacy.png"
MARGIN, GAP, TOP, BOTTOM = 12, 12, 74, 90   # pixels around and between the panels, title and caption rows


def frames(scene, device: str = "software") -> tuple:
    """(GLSL frame, legacy frame, the legacy context's renderer name) of `scene`; each frame is
    (image (H, W, 4) uint8, coverage (H, W) bool: the pixels a draw wrote)."""
    from ..gl.legacy_renderer import LegacyRenderer
    ctx = create_context(backend="egl", device=device)
    make_current(ctx)
    glsl = Renderer(ctx)
    lctx = create_compat_context(device=device)
    try:
        legacy = LegacyRenderer(lctx)
        name = renderer_name(lctx)
        legacy_frame = legacy.render_with_coverage(scene)[:2]
        legacy.release()
    finally:
        lctx.release()
    make_current(ctx)
    glsl_frame = glsl.render_with_coverage(scene)[:2]
    glsl.release()
    ctx.release()
    return glsl_frame, legacy_frame, name


def difference(legacy_frame, glsl_frame) -> dict:
    """Max and mean |legacy - GLSL| over r, g, b (8-bit levels) and the share of pixels over 1 LSB, over
    the pixels both frames drew (the clear colour around the terrain is left out of the mean)."""
    (a, ca), (b, cb) = legacy_frame, glsl_frame
    d = np.abs(a.astype(np.int16) - b.astype(np.int16))[..., :3][ca & cb]
    if not d.size:
        return {"max": 0, "mean": 0.0, "over_1lsb": 0.0}
    return {"max": int(d.max()), "mean": float(d.mean()), "over_1lsb": float(np.mean(d.max(axis=1) > 1))}


def picture(glsl_frame, legacy_frame, scene_name: str, gl_renderer: str = ""):
    """Three labelled panels (GLSL, legacy, heat-map difference) and the heat map's scale, as a matplotlib
    Figure on the Agg canvas, laid out in pixels so each frame is shown 1:1. The frames are (image,
    coverage) as frames() gives them. Text is large: docs/porting.md shows the picture at about half size."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    glsl, legacy = glsl_frame[0], legacy_frame[0]
    h, w = glsl.shape[:2]
    W, H = 2 * MARGIN + 3 * w + 2 * GAP, TOP + h + BOTTOM
    dpi = 100
    fig = Figure(figsize=(W / dpi, H / dpi), dpi=dpi, facecolor="white")
    FigureCanvasAgg(fig)
    d = difference(legacy_frame, glsl_frame)
    titles = ("D3D9-exact (--path glsl)", "the glLight port (--path legacy)",
              f"difference: max {d['max']}, mean {d['mean']:.2f}, {100 * d['over_1lsb']:.1f}% over 1 LSB")
    for i, (img, title) in enumerate(zip((glsl, legacy, diff_image(legacy, glsl)), titles)):
        x0 = MARGIN + i * (w + GAP)
        ax = fig.add_axes((x0 / W, BOTTOM / H, w / W, h / H), gid=f"panel{i}")
        ax.imshow(img[..., :3], interpolation="nearest")
        ax.set_axis_off()
        ax.set_title(title, fontsize=15, pad=6)
    fig.text(MARGIN / W, 1 - 8 / H, f"What a glLight port loses: {scene_name}", fontsize=17, va="top")
    caption = ("A sun, a point lamp with Range 1400 (near left) and a spot with an inner cone (far right).",
               "GL has no Range: past it the lamp still lights (the far side). GL has no inner cone: its "
               "spot factor is ρ^e, not D3D9's falloff.")
    if gl_renderer:
        caption += (f"{w}x{h} per panel, {gl_renderer}; python -m app.bench.legacy_picture",)
    for i, line in enumerate(caption):
        fig.text(MARGIN / W, (BOTTOM - 8 - 25 * i) / H, line, fontsize=13 if i < 2 else 11, va="top",
                 color="0.1" if i < 2 else "0.4")
    # the heat map's scale under the difference panel: 1 LSB red, 16 yellow, 255 white (log scale)
    x0 = MARGIN + 2 * (w + GAP)
    bar = fig.add_axes(((x0 + w * 0.38) / W, (BOTTOM - 30) / H, w * 0.58 / W, 16 / H), gid="scale")
    levels = np.geomspace(1, 255, 256)
    bar.imshow(heat_colors(levels)[None, :, :], aspect="auto", extent=(0, 1, 0, 1), interpolation="nearest")
    ticks = (1, 4, 16, 64, 255)
    bar.set_xticks([np.log(t) / np.log(255) for t in ticks], [str(t) for t in ticks], fontsize=11)
    bar.set_yticks([])
    bar.tick_params(length=3, pad=2)
    bar.set_xlabel("levels, largest channel (grey: equal)", fontsize=11, labelpad=2)
    return fig


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m app.bench.legacy_picture",
                                description="One frame by the GLSL path, the legacy path and their difference, "
                                            "side by side: the \"What a glLight port loses\" picture of "
                                            "docs/porting.md.")
    p.add_argument("-o", "--output", default=str(OUTPUT), help=f"PNG to write (default {OUTPUT.relative_to(ROOT)})")
    p.add_argument("--scene", default=str(SCENE), help="scene file (default the lab terrain)")
    args = p.parse_args(argv)
    scene_path = Path(args.scene).resolve()
    try:
        scene = load_scene(scene_path)      # at its own size: the numbers of docs/porting.md's table
        hf = scene.heightfield
        output = check_output(args.output, inputs=[scene_path] + ([hf.image] if hf and hf.image else []))
    except (SceneError, PathError) as e:
        print(f"legacy_picture: {e}", file=sys.stderr)
        return 2
    try:
        glsl, legacy, name = frames(scene)
    except ContextError as e:
        print(f"legacy_picture: {e}", file=sys.stderr)
        return 3
    inside = scene_path.is_relative_to(SCENE_DIR.resolve())
    fig = picture(glsl, legacy, scene_path.relative_to(SCENE_DIR.resolve()).with_suffix("").as_posix()
                  if inside else scene_path.name, name)
    out = write_png(output, figure_rgba(fig))
    d = difference(legacy, glsl)
    print(f"{out}: max {d['max']}, mean {d['mean']:.3f}, {100 * d['over_1lsb']:.1f}% over 1 LSB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
