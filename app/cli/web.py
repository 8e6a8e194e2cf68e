"""`web SCENE -o OUT.html`: the scene as one self-contained WebGL2 page (app/web), the lab in a browser."""
from __future__ import annotations

from pathlib import Path

from ..files import shown
from .common import UsageError, add_size_args, check_output_file, scene_inputs, sized, warn, write_output


def register(sub) -> None:
    p = sub.add_parser(
        "web", help="write the scene as one self-contained WebGL2 page (the lab in a browser)",
        description="Write one HTML file that draws the scene with WebGL2 as `render` draws it (the same "
                    "vertex bytes, std140 blocks and lighting code, as GLSL ES 3.00) and takes the lab's "
                    "keys and mouse: M, L, 1-8, C, V, N, G, B, R, drag, wheel. No network and no other file: "
                    "open it from a disk or any static web host. OUT.html?bare shows only the frame, 1:1.")
    p.add_argument("scene", help="scene file (.toml)")
    p.add_argument("-o", "--output", required=True, help="output HTML file")
    add_size_args(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no diagnostics on stderr")
    p.set_defaults(func=cmd_web)


def write_page(scene, out: Path, name: str) -> int:
    """Build and write (atomically) the page of `scene` to `out`; its size in bytes."""
    from ..files import write_text
    from ..web import PageError, build_page
    try:
        html = build_page(scene, name)
    except PageError as e:
        raise UsageError(str(e)) from None
    write_output(out, write_text, html)
    return len(html.encode("utf-8"))


def cmd_web(args) -> int:
    from ..scene import frame_draws, load_scene

    out = Path(args.output)
    scene = sized(load_scene(args.scene), args)
    target = check_output_file(out, scene_inputs(scene))
    warn(scene, args, frame_draws(scene))
    size = write_page(scene, target, shown(args.scene))
    print(f"{shown(args.scene)} -> {shown(out)} ({scene.target.width}x{scene.target.height}, "
          f"{size / 2**20:.2f} MiB)")
    return 0
