"""Measure how far the web page's first frame (headless Chromium, WebGL2 on SwiftShader) is from `render`
(llvmpipe) for every shipped lab, lights and states scene: the numbers behind tests/web/test_page.py's
MEASURED table and its tolerance (max_diff 2; max_pixels twice the pixels measured over it, + 2).

    .venv/bin/python tests/tools/measure_web_fuzz.py

It prints a Markdown table: per scene the largest channel difference, the pixels differing at all, by
more than 1 and by more than 2, and the page's size. It changes no file.
"""
from __future__ import annotations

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


def main() -> int:
    scenes = sorted(p for d in ("lab", "lights", "states") for p in (ROOT / "assets" / "scenes" / d).glob("*.toml"))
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
