"""`explain SCENE`: the diagnostics and what the renderer will do for a scene. Needs no GL."""
from __future__ import annotations

import argparse
import sys

from .common import add_path_arg

def cmd_explain(args) -> int:
    from ..diagnostics import explain
    from ..scene import load_scene
    scene = load_scene(args.scene)
    sys.stdout.write(explain(scene, path=args.path))
    return 0


def register(subparsers) -> argparse.ArgumentParser:
    """Add `explain SCENE` to an argparse CLI."""
    p = subparsers.add_parser(
        "explain", help="diagnose a scene and show what the renderer will do for it",
        description="Print the scene's diagnostics (the lecture's caveats), each draw's vertex format and "
                    "size, the enabled lights in view space, the live terms of the lighting equation and "
                    "the shader variants with their GLSL #defines (--path legacy: the GL fixed-function "
                    "state that port sets and, per draw, the D3D9 states it approximates or drops). "
                    "Needs no OpenGL. Exit 0; a bad scene file exits 2.")
    p.add_argument("scene", help="scene file (.toml)")
    add_path_arg(p)
    p.set_defaults(func=cmd_explain)
    return p
