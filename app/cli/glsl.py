"""`glsl SCENE -o DIR`: for porters, the GLSL of every shader variant the scene's frame compiles, one
file per stage holding exactly the string given to glShaderSource, and DIR/variants.json: per variant
its vertex layout and uniform blocks, per draw its raster state and block values (app/gl/export.py)."""
from __future__ import annotations

from pathlib import Path

from ..files import PathError, matching_input, shown
from .common import (UsageError, add_context_args, add_size_args, check_output_file, make_output_dir,
                     open_context, scene_inputs, sized)

MANIFEST = "variants.json"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "glsl", help="write the GLSL of every shader variant a scene uses, and variants.json (for porters)",
        description="Write, for every shader variant the scene's frame uses, its vertex and fragment GLSL "
                    "exactly as compiled on this context (vN.vert, vN.frag: each compiles alone; with "
                    "--target es300 the same stages as GLSL ES 3.00), and "
                    f"DIR/{MANIFEST}: each variant's key, draws, vertex attributes and uniform blocks, and "
                    "each draw's raster state and uniform values (decoded and as block bytes).")
    p.add_argument("scene", help="scene file (.toml)")
    p.add_argument("-o", "--output", required=True, help="output folder (created if missing)")
    p.add_argument("--target", choices=("330", "es300"), default="330",
                   help="330: desktop GLSL 3.30 core, the strings compiled here (default); es300: GLSL ES 3.00 "
                        "(WebGL2, OpenGL ES 3), the same stages with highp floats and ints")
    add_context_args(p)
    add_size_args(p)
    p.set_defaults(func=cmd_glsl)


def check_folder(out: Path, inputs) -> None:
    """Refuse, before any work, an output folder that is an input or a file."""
    inp = matching_input(out, inputs)
    if inp is not None:
        raise UsageError(f"{shown(out)}: is the input {shown(inp)}; give a folder for the GLSL files")
    if out.exists() and not out.is_dir():
        raise UsageError(f"{shown(out)}: is not a folder; give a folder for the GLSL files")


def cmd_glsl(args) -> int:
    from ..files import check_output, write_text
    from ..gl.export import export_glsl, to_json
    from ..gl.renderer import Renderer
    from ..scene import load_scene

    out = Path(args.output)
    scene = sized(load_scene(args.scene), args)
    inputs = scene_inputs(scene)
    check_folder(out, inputs)
    make_output_dir(out)
    manifest = check_output_file(out / MANIFEST, inputs)
    ctx = open_context(args)
    try:
        renderer = Renderer(ctx)
        try:
            exported = export_glsl(renderer, scene, scene_name=shown(args.scene), target=args.target)
        finally:
            renderer.release()
    finally:
        ctx.release()
    try:
        targets = {name: check_output(out / name, inputs) for name in exported.files}
        for name, text in exported.files.items():      # the sources first: the manifest names only files
            write_text(targets[name], text)             # that are there
        write_text(manifest, to_json(exported.manifest) + "\n")
    except PathError as e:
        raise UsageError(str(e)) from None
    except OSError as e:
        raise UsageError(f"{shown(out)}: cannot write output ({e.strerror})") from None
    n = len(exported.manifest["variants"])
    print(f"{shown(args.scene)} -> {shown(out)}: {n} variant{'s' if n != 1 else ''} "
          f"({', '.join(exported.files)}), {len(exported.manifest['draws'])} draws, {MANIFEST}")
    return 0
