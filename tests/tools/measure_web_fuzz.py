"""Measure how far the web page's first frame (headless Chromium, WebGL2 on SwiftShader) is from `render`
(llvmpipe) for every shipped lab, lights and states scene: the numbers behind tests/web/test_page.py's
MEASURED table and its tolerance (max_diff 2; max_pixels twice the pixels measured over it, + 2).

    .venv/bin/python tests/tools/measure_web_fuzz.py [--scenes hard] [--fps]

It prints a Markdown table: per scene the largest channel difference, the pixels differing at all, by
more than 1 and by more than 2, and the page's size. --scenes picks other folders of assets/scenes.
--fps instead measures the frames per second the page reaches for the 64x64 terrain at 640x480
(lab/terrain_gouraud.toml, G pressed once: four blocks of 64x64 cells) in each shade mode: 10 frames,
each with every block rewritten as after a camera move and waited for, three runs. It changes no file.
"""
from __future__ import annotations

import argparse
import base64
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "web"))

from app.gl.contexts import create_context          # noqa: E402
from app.gl.renderer import Renderer                # noqa: E402
from app.scene import load_scene                    # noqa: E402
from app.web import build_page                      # noqa: E402
from chromium import Browser                        # noqa: E402


def fps() -> int:
    scene = load_scene(ROOT / "assets" / "scenes" / "lab" / "terrain_gouraud.toml")
    print("| shade | fps (3 runs of 10 frames) |\n| --- | --- |")
    with tempfile.TemporaryDirectory() as tmp, Browser(timeout=300) as browser:
        out = Path(tmp) / "terrain.html"
        out.write_text(build_page(scene), encoding="utf-8")
        page = browser.page(out.as_uri() + "?bare")
        page.wait("window.d3d9gl")
        page.eval("d3d9gl.key('G')")
        for _ in range(3):
            words = page.eval("d3d9gl.words()")
            page.eval("d3d9gl.frame()")                  # compiles the variant
            runs = [page.eval("d3d9gl.bench(10)") for _ in range(3)]
            print(f"| {words[0]} ({words[-1]}) | {', '.join(f'{r:.1f}' for r in runs)} |", flush=True)
            page.eval("d3d9gl.key('M')")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="*", default=["lab", "lights", "states"], help="folders of assets/scenes")
    ap.add_argument("--fps", action="store_true", help="measure the page's fps instead")
    args = ap.parse_args()
    if args.fps:
        return fps()
    scenes = sorted(p for d in args.scenes for p in (ROOT / "assets" / "scenes" / d).glob("*.toml"))
    ctx = create_context(backend="egl", device="software")
    renderer = Renderer(ctx)
    print("| scene | max | > 0 | > 1 | > 2 | page MiB |\n| --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp, Browser(timeout=300) as browser:
        for path in scenes:
            scene = load_scene(path)
            html = build_page(scene)
            out = Path(tmp) / f"{path.stem}.html"
            out.write_text(html, encoding="utf-8")
            page = browser.page(out.as_uri() + "?bare")
            page.wait("window.d3d9gl")
            data = base64.b64decode(page.eval("d3d9gl.frame()"))
            page.close()
            img = np.frombuffer(data, np.uint8).reshape(scene.target.height, scene.target.width, 4)
            d = np.abs(img.astype(np.int32) - renderer.render(scene).astype(np.int32)).max(axis=2)
            print(f"| {path.parent.name}/{path.stem} | {d.max()} | {(d > 0).sum()} | {(d > 1).sum()} | "
                  f"{(d > 2).sum()} | {len(html.encode()) / 2**20:.2f} |", flush=True)
    renderer.release()
    ctx.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
