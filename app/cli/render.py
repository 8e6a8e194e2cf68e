"""`render SCENE -o OUT.png` and `shots [SCENE ...] -o DIR`: scene files to PNGs, headless."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from ..resources import SCENE_DIR, shipped_scenes
from .common import (UsageError, add_context_args, add_path_arg, add_size_args, check_output_file,
                     make_output_dir, open_renderer, sized, warn, write_output_png)


def register(sub) -> None:
    r = sub.add_parser("render", help="render one scene to a PNG", description="Render one scene file "
                       "headless to an 8-bit RGBA PNG (top row first), written atomically.")
    r.add_argument("scene", help="scene file (.toml)")
    r.add_argument("-o", "--output", required=True, help="output PNG")
    add_context_args(r)
    add_path_arg(r)
    add_size_args(r)
    r.add_argument("--upload", choices=("up", "static"), default="up",
                   help="per-draw upload like DrawIndexedPrimitiveUP (default) or static buffers")
    r.add_argument("-q", "--quiet", action="store_true", help="no diagnostics on stderr")
    r.set_defaults(func=cmd_render)

    s = sub.add_parser("shots", help="render many scenes (default: all of assets/scenes) to a folder",
                       description="Render scenes with one GL context; a bad scene is reported and "
                                   "skipped, and the exit code is 1 if any failed.")
    s.add_argument("scenes", nargs="*", help="scene files (default: assets/scenes/**/*.toml)")
    s.add_argument("-o", "--output", default="out", help="output folder (default out/)")
    add_context_args(s)
    add_path_arg(s)
    add_size_args(s)
    s.add_argument("--upload", choices=("up", "static"), default="up", help="vertex upload path")
    s.add_argument("-q", "--quiet", action="store_true", help="no diagnostics on stderr")
    s.set_defaults(func=cmd_shots)


def cmd_render(args) -> int:
    from ..scene import frame_draws, load_scene

    out = Path(args.output)
    scene = sized(load_scene(args.scene), args)
    check_output_file(out)
    draws = frame_draws(scene)       # built once: for the diagnostics and for the frame
    warn(scene, args, draws)
    _, renderer = open_renderer(args)
    img = renderer.render(scene, upload=args.upload, draws=draws)
    write_output_png(out, img)
    print(f"{args.scene} -> {out} ({img.shape[1]}x{img.shape[0]})")
    return 0


def scene_files(paths) -> list:
    if paths:
        return [Path(p) for p in paths]
    return shipped_scenes()


def output_name(scene_path: Path, out_dir: Path) -> Path:
    """out_dir/<path below assets/scenes>.png, so hard/… scenes keep their folder."""
    try:
        rel = scene_path.resolve().relative_to(SCENE_DIR)
    except ValueError:
        rel = Path(scene_path.name)
    return out_dir / rel.with_suffix(".png")


def cmd_shots(args) -> int:
    from ..files import write_png
    from ..scene import SceneError, frame_draws, load_scene

    out_dir = Path(args.output)
    make_output_dir(out_dir)
    files = scene_files(args.scenes)
    if not files:
        raise UsageError(f"no scene files found in {SCENE_DIR}")
    targets = {}
    for path in files:
        other = targets.setdefault(output_name(path, out_dir), path)
        if other is not path:
            raise UsageError(f"{path}: would overwrite the output of {other} "
                             f"({output_name(path, out_dir)}); render them into separate folders")
    _, renderer = open_renderer(args)
    failed = 0
    for i, path in enumerate(files, 1):
        tag = f"[{i}/{len(files)}]"
        try:
            scene = sized(load_scene(path), args)
            draws = frame_draws(scene)
            warn(scene, args, draws)
            target = output_name(path, out_dir)
            target.parent.mkdir(parents=True, exist_ok=True)
            t0 = time.perf_counter()
            img = renderer.render(scene, upload=args.upload, draws=draws)
            ms = (time.perf_counter() - t0) * 1e3
            write_png(target, img)
            print(f"{tag} {path} -> {target} ({ms:.1f} ms)", flush=True)
        except SceneError as e:
            failed += 1
            print(f"{tag} error: {e}", file=sys.stderr, flush=True)
        except OSError as e:
            failed += 1
            print(f"{tag} error: {path}: cannot write output {target} ({e.strerror})", file=sys.stderr,
                  flush=True)
        except Exception as e:  # one broken scene must not stop the batch or print a traceback
            failed += 1
            first = (str(e).strip().splitlines() or [""])[0]
            print(f"{tag} error: {path}: {type(e).__name__}: {first}", file=sys.stderr, flush=True)
    print(f"{len(files) - failed} of {len(files)} scenes rendered to {out_dir}")
    return 1 if failed else 0
