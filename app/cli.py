"""`python -m app COMMAND`: the command line.

Exit codes: 0 success; 1 a check or comparison failed (or, for shots, some scene failed); 2 bad input
(scene file, arguments, output path); 3 no usable OpenGL context. Errors are one line on stderr, never a
traceback.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path

from . import __version__
from .scene import SCENE_DIR, shipped_scenes

# Modules that add their own subcommands through register(subparsers).
COMMAND_MODULES = ("app.check", "app.compare", "app.diagnostics", "app.lab", "app.bench")


class UsageError(Exception):
    """Bad arguments or an unwritable output path (exit 2)."""


def add_context_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=("auto", "egl", "osmesa"), default="auto",
                   help="headless GL: EGL, OSMesa, or the first that works (default auto)")
    p.add_argument("--device", type=device_arg, default="auto",
                   help="EGL device: auto, software (Mesa llvmpipe, reproducible) or an index")


def device_arg(text: str) -> str:
    """--device: auto, software or a non-negative EGL device index."""
    if text in ("auto", "software") or (text.isdigit() and len(text) < 6):
        return text
    raise argparse.ArgumentTypeError(f"must be auto, software or a device index, got {text!r}")


def add_size_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--width", type=positive_int, help="override [target] width")
    p.add_argument("--height", type=positive_int, help="override [target] height")


def int_arg(lo: int, hi: int = None):
    """An argparse type: an integer in lo..hi, with a message that says so."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi}, got {v}" if hi is not None
                                             else f"must be >= {lo}, got {v}")
        return v
    return parse


positive_int = int_arg(1, 16384)   # image sizes


def sized(scene, args):
    """The scene at the size the command line asks for, if it asks."""
    w, h = getattr(args, "width", None), getattr(args, "height", None)
    if w is None and h is None:
        return scene
    return scene.with_size(w or scene.target.width, h or scene.target.height)


def open_context(args):
    from .contexts import create_context
    return create_context(backend=args.backend, device=args.device)


def check_output_file(path: Path) -> None:
    """Refuse early (before any rendering) an output file that cannot be written."""
    if path.is_dir():
        raise UsageError(f"{path}: is a folder; give a file name for the PNG")
    check_output_dir(path.parent, for_file=path)


def write_output_png(path: Path, img) -> None:
    """write_png, with a failure named after the output (not its temporary file)."""
    from .images import write_png
    try:
        write_png(path, img)
    except OSError as e:
        raise UsageError(f"{path}: cannot write output ({e.strerror})") from None


def check_output_dir(path: Path, for_file: Path = None) -> None:
    """Refuse early (before any rendering) an output folder that cannot be written."""
    who = for_file or path
    if not path.exists():
        raise UsageError(f"{who}: output folder {path} does not exist")
    if not path.is_dir():
        raise UsageError(f"{who}: {path} is not a folder")
    if not os.access(path, os.W_OK | os.X_OK):
        raise UsageError(f"{who}: output folder {path} is not writable")


def make_output_dir(path: Path) -> None:
    """Create an output folder (and parents) or refuse it with one line, before any work is done."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"{path}: cannot create output folder ({e.strerror})") from None
    check_output_dir(path)


def warn(scene, args, draws=None) -> None:
    """The lecture's caveats for this scene on stderr; never changes the exit code. `draws` (the
    frame's, from geometry.frame_draws) saves building the blocks a second time."""
    if getattr(args, "quiet", False):
        return
    from .diagnostics import diagnose
    for d in diagnose(scene, draws):
        print(f"warning: {scene.path}: {d}", file=sys.stderr)


# --- render / shots ---------------------------------------------------------------------------------

def cmd_render(args) -> int:
    from .geometry import frame_draws
    from .renderer import Renderer
    from .scene import load_scene

    out = Path(args.output)
    scene = sized(load_scene(args.scene), args)
    check_output_file(out)
    draws = frame_draws(scene)       # built once: for the diagnostics and for the frame
    warn(scene, args, draws)
    ctx = open_context(args)
    img = Renderer(ctx).render(scene, upload=args.upload, draws=draws)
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
    from .geometry import frame_draws
    from .images import write_png
    from .renderer import Renderer
    from .scene import SceneError, load_scene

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
    ctx = open_context(args)
    renderer = Renderer(ctx)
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


# --- parser -----------------------------------------------------------------------------------------

class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2), like every other error of this tool."""

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m app",
                                description="Direct3D 9 fixed-function lighting on OpenGL: render scene "
                                            "files, check them against a NumPy reference, diff images.")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    r = sub.add_parser("render", help="render one scene to a PNG", description="Render one scene file "
                       "headless to an 8-bit RGBA PNG (top row first), written atomically.")
    r.add_argument("scene", help="scene file (.toml)")
    r.add_argument("-o", "--output", required=True, help="output PNG")
    add_context_args(r)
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
    add_size_args(s)
    s.add_argument("--upload", choices=("up", "static"), default="up", help="vertex upload path")
    s.add_argument("-q", "--quiet", action="store_true", help="no diagnostics on stderr")
    s.set_defaults(func=cmd_shots)

    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return p


def main(argv=None) -> int:
    from .contexts import ContextError
    from .scene import SceneError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (SceneError, UsageError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ContextError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    except OSError as e:
        print(f"error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
