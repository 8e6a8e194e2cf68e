"""What the commands share: argument types, the size and context options, output checks, warnings.

Command modules import this one; the parser (parser.py) imports the command modules; so the arrows
point one way.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..args import device_arg, int_arg, positive_int  # noqa: F401  (the commands' argument types, shared with the exercises)
from ..files import shown


class UsageError(Exception):
    """Bad arguments or an unwritable output path (exit 2)."""


def add_context_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=("auto", "egl", "osmesa"), default="auto",
                   help="headless GL: EGL, OSMesa, or the first that works (default auto)")
    p.add_argument("--device", type=device_arg, default="auto",
                   help="EGL device: auto, software (Mesa llvmpipe, reproducible) or an index")


PATHS = ("glsl", "legacy")


def add_path_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--path", choices=PATHS, default="glsl",
                   help="glsl: D3D9's lighting reproduced in shaders (default); legacy: GL's own "
                        "fixed-function lighting (glLight, glMaterial), the obvious port, for comparison")


def open_renderer(args):
    """(context, renderer) for --path: the GLSL renderer on create_context's core context, or the
    legacy renderer on its own compatibility-profile EGL context."""
    if getattr(args, "path", "glsl") != "legacy":
        from ..gl.renderer import Renderer
        ctx = open_context(args)
        return ctx, Renderer(ctx)
    if args.backend == "osmesa":
        raise UsageError("--path legacy draws through EGL only (PyOpenGL's calls reach EGL's context); "
                         "use --backend egl or auto")
    if getattr(args, "upload", "up") != "up":
        raise UsageError(f"--upload {args.upload}: the legacy path copies vertices on every draw; "
                         "use --upload up")
    from ..gl.contexts import create_compat_context
    from ..gl.legacy_renderer import LegacyRenderer
    ctx = create_compat_context(device=args.device)
    try:
        return ctx, LegacyRenderer(ctx)
    except Exception:
        ctx.release()
        raise


def add_size_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--width", type=positive_int, help="override [target] width")
    p.add_argument("--height", type=positive_int, help="override [target] height")




def sized(scene, args):
    """The scene at the size the command line asks for, if it asks."""
    w, h = getattr(args, "width", None), getattr(args, "height", None)
    if w is None and h is None:
        return scene
    return scene.with_size(w or scene.target.width, h or scene.target.height)


def open_context(args):
    from ..gl.contexts import create_context
    return create_context(backend=args.backend, device=args.device)


def check_output_file(path: Path, inputs=()) -> Path:
    """Refuse early (before any rendering) an output file that cannot be written, or whose writing
    would destroy something (one of `inputs`, a folder, a device, a FIFO). Returns the path to write."""
    from ..files import PathError, check_output
    if not path.is_dir():
        check_output_dir(path.parent, for_file=path)
    try:
        return check_output(path, inputs)
    except PathError as e:
        raise UsageError(str(e)) from None


def scene_inputs(scene) -> list:
    """Every file a scene is read from: the scene file and its height map image."""
    hf = scene.heightfield
    return [scene.path] + ([hf.image] if hf is not None and hf.image is not None else [])


def check_image_name(path: Path, option: str = "-o") -> None:
    """Refuse, before any work, an image output that cannot be written (check_output_file: what is
    there says most), then one whose suffix is not a format we write (files.IMAGE_FORMATS)."""
    from ..files import PathError, check_image_name as check
    check_output_file(path)
    try:
        check(path, option)
    except PathError as e:
        raise UsageError(str(e)) from None


def image_job(args) -> tuple:
    """What `render` and `reference` do before drawing, in this order: the output's name and suffix
    checked before any work, the scene loaded at the size asked for, the output checked against the
    files the scene reads, the frame's draws built once. (output, path to write, scene, draws)."""
    from ..scene import frame_draws, load_scene
    out = Path(args.output)
    check_image_name(out)
    scene = sized(load_scene(args.scene), args)
    target = check_output_file(out, scene_inputs(scene))
    return out, target, scene, frame_draws(scene)


def write_output(path: Path, write, data) -> None:
    """write(path, data) (one of files' atomic writers), with a failure named after the output (not its
    temporary file)."""
    from ..files import PathError
    try:
        write(path, data)
    except PathError as e:
        raise UsageError(str(e)) from None
    except OSError as e:
        raise UsageError(f"{shown(path)}: cannot write output ({e.strerror})") from None


def write_output_image(path: Path, img) -> None:
    """write_image (PNG or JPEG, as the suffix says) through write_output."""
    from ..files import write_image
    write_output(path, write_image, img)


def check_output_dir(path: Path, for_file: Path = None) -> None:
    """Refuse early (before any rendering) an output folder that cannot be written."""
    from ..files import PathError, check_output_folder
    try:
        check_output_folder(path, for_file)
    except PathError as e:
        raise UsageError(str(e)) from None


def available_memory() -> int:
    """Bytes this process can still allocate: the least of the machine's MemAvailable, the address-space
    limit (ulimit -v) and the cgroup's memory.max, each less what is in use."""
    import resource
    limits = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                limits.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        try:
            vm = next(int(line.split()[1]) * 1024 for line in Path("/proc/self/status").read_text().splitlines()
                      if line.startswith("VmSize:"))
        except (OSError, ValueError, StopIteration):
            vm = 0
        limits.append(soft - vm)
    try:
        cg = Path("/sys/fs/cgroup")
        cap = (cg / "memory.max").read_text().strip()
        if cap != "max":
            limits.append(int(cap) - int((cg / "memory.current").read_text()))
    except (OSError, ValueError):
        pass
    return max(min(limits), 0) if limits else 1 << 62


def check_reference_memory(scene, draws) -> None:
    """Refuse, before it starts, a reference render that cannot fit in memory (one line, exit 2)."""
    from ..reference import estimate_bytes
    need, have = estimate_bytes(scene, draws), available_memory()
    if need > have:
        w, h = scene.target.width, scene.target.height
        raise UsageError(f"{shown(scene.path)}: the NumPy reference needs about {need / 2**30:.1f} GiB for "
                         f"{w}x{h} pixels, {have / 2**30:.1f} GiB is available; use a smaller --width/--height")


def make_output_dir(path: Path) -> None:
    """Create an output folder (and parents) or refuse it with one line, before any work is done."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"{path}: cannot create output folder ({e.strerror})") from None
    check_output_dir(path)


def warn(scene, args, draws=None) -> None:
    """The lecture's caveats for this scene on stderr; never changes the exit code. `draws` (the
    frame's, from scene.frame_draws) saves building the blocks a second time."""
    if getattr(args, "quiet", False):
        return
    from ..diagnostics import diagnose
    for d in diagnose(scene, draws):
        print(f"warning: {shown(scene.path)}: {d}", file=sys.stderr)
