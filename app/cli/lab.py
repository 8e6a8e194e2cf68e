"""`lab [SCENE]`: the lab exercise in a glfw window (app.lab)."""
from __future__ import annotations

import argparse

from ..lab.keys import key_help
from ..lab.state import DEFAULT_SCENE
from .common import (check_image_name, check_output_dir, check_output_file, int_arg, positive_int, scene_inputs,
                     warn)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "lab", help="the lab in a window: change shading, lights and grids live",
        description="Open a window (glfw, GL 3.3 core) that draws a scene with the same renderer as\n"
                    "`render`, with keys for what the lecture teaches. Needs a display (X11; Xvfb works).\n"
                    "The frame is drawn offscreen at the window's framebuffer size and shown flipped;\n"
                    "screenshots come from that image, so they equal `render` at the same size.",
        epilog=key_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", nargs="?", default=str(DEFAULT_SCENE),
                   help="scene file (.toml; default assets/scenes/lab/terrain_gouraud.toml)")
    p.add_argument("--width", type=positive_int, help="window width (default: [target] width, 640)")
    p.add_argument("--height", type=positive_int, help="window height (default: [target] height, 480)")
    p.add_argument("--frames", type=int_arg(1), help="render this many frames, then exit (tests, CI)")
    p.add_argument("--screenshot", metavar="PATH",
                   help="save the last frame to PATH on exit: .png exactly as `render` writes it, "
                        ".jpg/.jpeg as RGB JPEG")
    p.add_argument("--shot-dir", default=".", help="folder for P/F12 screenshots (default: current)")
    p.add_argument("--hidden", action="store_true", help="do not show the window (a display is still needed)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no warnings, start-up key list, window/fps lines or change log; what you ask for "
                        "(H, I, screenshot paths) and errors still print")
    p.set_defaults(func=cmd_lab)


def cmd_lab(args) -> int:
    from pathlib import Path

    from ..lab.window import LabOptions, run
    from ..scene import load_scene

    shot = Path(args.screenshot) if args.screenshot else None
    if shot is not None:
        check_image_name(shot, "--screenshot")
    scene = load_scene(args.scene)
    if shot is not None:
        shot = check_output_file(shot, scene_inputs(scene))   # never the scene or its height map
    shot_dir = Path(args.shot_dir)
    check_output_dir(shot_dir)
    warn(scene, args)
    return run(scene, args.scene, LabOptions(args.width or scene.target.width, args.height or scene.target.height,
                                             frames=args.frames, shot=shot, shot_dir=shot_dir, hidden=args.hidden,
                                             say=_say, news=_quiet if args.quiet else _say))


def _say(line: str) -> None:
    print(line, flush=True)


def _quiet(line: str) -> None:
    """-q: the change log and diagnostics go nowhere."""
