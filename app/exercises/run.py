"""What the two exercises share around their D3D9 code: the command line, the headless frame (-o), and
the window, where the lab's keys and camera (app/lab) drive the same device calls a student would make:
a key that switches D3DRS_SHADEMODE becomes SetRenderState(D3DRS_SHADEMODE, ...), a light key
LightEnable(i, ...), the camera SetTransform(D3DTS_VIEW, D3DXMatrixLookAtLH(...)).

The command line has `python -m app`'s manners: one-line errors, exit 2 for bad arguments or an output
that cannot be written (checked before any work), 3 for no OpenGL context or window, 130 for Ctrl+C;
the device's diagnostics print as `warning:` lines.
"""
from __future__ import annotations

import argparse
import sys
import warnings
from dataclasses import fields, replace
from pathlib import Path
from types import SimpleNamespace

from ..args import Parser, device_arg, int_arg, positive_int
from ..d3d import RenderState
from ..device import (D3D9Warning, D3DSHADE_FLAT, D3DSHADE_GOURAUD, D3DSHADE_PERPIXEL_EXT, D3DTS_VIEW,
                      D3DXMatrixLookAtLH, Device)
from ..device.constants import render_state_dword
from ..device.screen import INTERRUPTED
from ..files import (PathError, check_image_name, check_output, check_output_folder, remove_temporaries, shown,
                     write_image)
from ..gl.contexts import BACKENDS, ContextError
from ..lab.keys import key_help
from ..scene import Camera

SHADES = {"flat": D3DSHADE_FLAT, "gouraud": D3DSHADE_GOURAUD, "perpixel": D3DSHADE_PERPIXEL_EXT}
EXIT_CODES = ("exit codes: 0 done; 2 bad arguments or an output that cannot be written (refused before "
              "any work); 3 no OpenGL context or no window; 130 Ctrl+C")


def parser(name: str, doc: str) -> argparse.ArgumentParser:
    p = Parser(prog=f"python -m app.exercises.{name}", description=doc.strip(),
               epilog=f"{EXIT_CODES}\n\nwith --window:\n{key_help()}",
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-o", "--output", metavar="IMAGE",
                   help=f"write the (last) frame to IMAGE: .png as `render` writes it (8-bit RGBA), or "
                        f".jpg/.jpeg as RGB JPEG (default without --window: {name}.png; with --window: none)")
    p.add_argument("--window", action="store_true",
                   help="open a window driven by the lab's keys and camera (listed below); Esc or closing "
                        "the window ends it (a display is needed)")
    p.add_argument("--shade", choices=tuple(SHADES), default="gouraud",
                   help="D3DRS_SHADEMODE: flat, gouraud or this project's per-pixel lighting (default gouraud)")
    p.add_argument("--width", type=positive_int, default=640, help="back buffer width, 1..16384 (default 640)")
    p.add_argument("--height", type=positive_int, default=480, help="back buffer height, 1..16384 (default 480)")
    p.add_argument("--frames", type=int_arg(1), metavar="N",
                   help="with --window: stop after N frames (then write -o, if given)")
    p.add_argument("--backend", choices=BACKENDS, default="auto",
                   help="headless GL context: EGL, OSMesa, or the first that works (default auto)")
    p.add_argument("--device", type=device_arg, default="auto",
                   help="EGL device: auto, software (Mesa llvmpipe, reproducible) or an index")
    return p


def _show_d3d9_warnings(show):
    """warnings.showwarning that prints a D3D9Warning as one `warning:` line, as `render` prints them."""
    def showwarning(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, D3D9Warning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)
    return showwarning


def run_exercise(name: str, doc: str, setup, create, camera, render, argv=None) -> int:
    """setup(device, shade) once, blocks = create(), then render(device, blocks) per frame."""
    args = parser(name, doc).parse_args(argv)
    out = Path(args.output) if args.output else (None if args.window else Path(f"{name}.png"))
    try:
        target = None
        if out is not None:                   # refused before any work, naming the output
            if not out.is_dir():
                check_output_folder(out.parent, out)
            target = check_output(out)
            check_image_name(out)
        with warnings.catch_warnings():
            warnings.simplefilter("default", D3D9Warning)
            warnings.showwarning = _show_d3d9_warnings(warnings.showwarning)
            with Device(args.width, args.height, window=args.window, title=name, backend=args.backend,
                        device=args.device) as device:
                setup(device, SHADES[args.shade])
                blocks = create()
                if args.window:
                    image = interactive(device, lambda: render(device, blocks), camera, args.frames)
                else:
                    image = render(device, blocks)
        if target is not None:
            try:
                write_image(target, image)
            except OSError as e:
                raise PathError(f"{shown(out)}: cannot write output ({e.strerror})") from None
            print(f"{name} -> {shown(out)} ({image.shape[1]}x{image.shape[0]})")
    except PathError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ContextError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        remove_temporaries()
        print(INTERRUPTED, file=sys.stderr)
        return 130
    return 0


def interactive(device: Device, frame, camera, frames=None, say=print):
    """frame() until the window closes (or Esc, or `frames` frames), with the lab's keys and camera and
    the lab's title (state and fps); returns the last frame."""
    import time

    from ..lab.state import LabState
    from ..lab.window import TitleClock, after_frame, connect

    image = frame()
    eye, at, fov_y, near, far = camera
    lab = LabState(replace(device.scene(), camera=Camera(eye=eye, at=at, fov_y=fov_y, near=near, far=far)),
                   shot_stem=device.title)
    say(key_help())
    connect(device.window, lab, say)

    view = device.GetTransform(D3DTS_VIEW)
    known = {s.index for s in lab.lights}
    drawn, last, clock = 1, time.perf_counter(), TitleClock(device.window)
    clock.frame_done(lab)
    while not device.closed and "quit" not in lab.requests and (frames is None or drawn < frames):
        now = time.perf_counter()
        lab.update(now - last)
        last = now
        apply(lab, device, view, known)
        image = frame()
        drawn += 1
        after_frame(lab, SimpleNamespace(read=lambda: image), device.title, say)
        clock.frame_done(lab)
    return image


def apply(lab, device: Device, view, known: set) -> None:
    """The lab's switches as the lecture's device calls, only where they differ from the device's state."""
    state = lab.render_state
    for f in fields(RenderState):
        number, dword = render_state_dword(f.name, getattr(state, f.name))
        if device.GetRenderState(number) != dword:
            device.SetRenderState(number, dword)
    want = {s.index: s.enabled for s in lab.lights}
    for on in (False, True):              # lights off first: at most 8 may be on at once
        for i in sorted(known | set(want)):
            if want.get(i, False) != on or (i not in known and not on):
                continue                      # not this pass, or never set and staying off
            if i not in known or device.GetLightEnable(i) != on:
                device.LightEnable(i, on)     # an index never set gets D3D9's default light
                known.add(i)
    device.SetTransform(D3DTS_VIEW, D3DXMatrixLookAtLH(lab.rig.eye, lab.rig.at, lab.rig.up) if lab.moved else view)
