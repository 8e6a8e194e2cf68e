"""`render SCENE -o OUT.png` and `shots [SCENE ...] -o DIR`: scene files to PNGs, headless."""
from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..plan.options import UPLOADS, DrawOptions
from ..resources import SCENE_DIR, shipped_scenes
from ..files import shown
from .common import (UsageError, add_context_args, add_path_arg, add_size_args, image_job, make_output_dir,
                     open_renderer, scene_inputs, sized, warn, write_output_image)
from .web import write_page


def register(sub) -> None:
    r = sub.add_parser("render", help="render one scene to a PNG", description="Render one scene file "
                       "headless to an 8-bit RGBA PNG (top row first), written atomically.")
    r.add_argument("scene", help="scene file (.toml)")
    r.add_argument("-o", "--output", required=True,
                   help="output image: .png (8-bit RGBA, top row first) or .jpg/.jpeg (RGB JPEG)")
    add_context_args(r)
    add_path_arg(r)
    add_size_args(r)
    r.add_argument("--upload", choices=UPLOADS, default="up",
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
    s.add_argument("--upload", choices=UPLOADS, default="up", help="vertex upload path")
    s.add_argument("--web", action="store_true",
                   help="also write each scene's WebGL2 page (as `web` does) beside its PNG; the gallery links it")
    s.add_argument("-q", "--quiet", action="store_true", help="no diagnostics on stderr")
    s.set_defaults(func=cmd_shots)


def cmd_render(args) -> int:
    out, target, scene, draws = image_job(args)      # the draws: for the diagnostics and for the frame
    warn(scene, args, draws)
    _, renderer = open_renderer(args)
    img = renderer.render(scene, DrawOptions(upload=args.upload), draws=draws)
    write_output_image(target, img)
    print(f"{shown(args.scene)} -> {shown(out)} ({img.shape[1]}x{img.shape[0]})")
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


@dataclass(frozen=True)
class Loaded:
    """One scene file of a batch, read before anything is written: its scene, or why it did not load."""
    path: Path
    scene: object = None              # the Scene, sized
    error: Optional[str] = None       # the SceneError's line


def load_batch(files, args) -> tuple:
    """([Loaded] in the files' order, every input file they read: the scene files and their height maps)."""
    from ..scene import SceneError, load_scene
    loaded, inputs = [], list(files)
    for path in files:
        try:
            scene = sized(load_scene(path), args)
        except SceneError as e:
            loaded.append(Loaded(path, error=str(e)))
            continue
        inputs += scene_inputs(scene)
        loaded.append(Loaded(path, scene))
    return loaded, inputs


def shoot(renderer, scene, path: Path, out_dir: Path, target: Path, name: str, args):
    """Render one loaded scene to `target` in `out_dir`: (its gallery entry, ms)."""
    from ..files import write_png
    from ..scene import frame_draws
    from . import gallery
    draws = frame_draws(scene)
    warn(scene, args, draws)
    target.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    img = renderer.render(scene, DrawOptions(upload=args.upload), draws=draws)
    ms = (time.perf_counter() - t0) * 1e3
    write_png(target, img)
    labels = [renderer.variant_label(scene, d) for d in draws]
    return gallery.rendered(name, path, target.relative_to(out_dir), scene, draws, labels), ms


def cmd_shots(args) -> int:
    from ..files import PathError, check_output
    from ..scene import SceneError
    from . import gallery

    out_dir = Path(args.output)
    files = scene_files(args.scenes)
    if not files:
        raise UsageError(f"no scene files found in {shown(SCENE_DIR)}")
    targets = {}
    for path in files:
        other = targets.setdefault(output_name(path, out_dir), path)
        if other is not path:
            raise UsageError(f"{shown(path)}: would overwrite the output of {shown(other)} "
                             f"({shown(output_name(path, out_dir))}); render them into separate folders")
    # Every scene is read before anything is written, so that no output can land on an input (a scene
    # file or its height map); a scene that does not load is reported in its turn below.
    loaded, inputs = load_batch(files, args)
    make_output_dir(out_dir)
    index = out_dir / "index.html"
    pages = [output_name(path, out_dir).with_suffix(".html") for path in files] if args.web else []
    for target in [output_name(path, out_dir) for path in files] + pages + [index]:
        try:
            check_output(target, inputs)
        except PathError as e:
            raise UsageError(str(e)) from None
    ctx, renderer = open_renderer(args)
    shots = []
    for i, item in enumerate(loaded, 1):
        tag, path = f"[{i}/{len(files)}]", item.path
        target = output_name(path, out_dir)
        rel = target.relative_to(out_dir)
        name = rel.with_suffix("").as_posix()
        error = item.error
        if error is None:
            try:
                shot, ms = shoot(renderer, item.scene, path, out_dir, target, name, args)
                page = ""
                if args.web:
                    try:
                        write_page(item.scene, target.with_suffix(".html"), shown(path))
                        shot, page = dataclasses.replace(shot, page=rel.with_suffix(".html").as_posix()), " + page"
                    except UsageError as e:        # the PNG stands; the page is named as missing, and why
                        print(f"{tag} warning: no page: {e}", file=sys.stderr, flush=True)
                shots.append(shot)
                print(f"{tag} {shown(path)} -> {shown(target)}{page} ({ms:.1f} ms)", flush=True)
                continue
            except (SceneError, PathError) as e:
                error = str(e)
            except OSError as e:
                error = f"{shown(path)}: cannot write output {shown(target)} ({e.strerror})"
            except Exception as e:  # one broken scene must not stop the batch or print a traceback
                first = (str(e).strip().splitlines() or [""])[0]
                error = f"{shown(path)}: {type(e).__name__}: {first}"
        shots.append(gallery.failed(name, path, error))
        print(f"{tag} error: {error}", file=sys.stderr, flush=True)
    failed = sum(1 for s in shots if s.error)
    info = ctx.info
    note = (f"{info.get('GL_RENDERER', '?')}, OpenGL {info.get('GL_VERSION', '?')}; "
            f"upload {args.upload}; path {getattr(args, 'path', 'glsl')}")
    try:
        gallery.write_gallery(out_dir, shots, note=note)
    except PathError as e:
        raise UsageError(str(e)) from None
    except OSError as e:
        raise UsageError(f"{shown(index)}: cannot write the gallery ({e.strerror})") from None
    print(f"{len(files) - failed} of {len(files)} scenes rendered to {shown(out_dir)}; "
          f"gallery: {shown(index)}")
    return 1 if failed else 0
