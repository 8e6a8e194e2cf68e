"""What the two exercises share around their D3D9 code: the command line, the headless frame (-o), and
the window, where the lab's keys and camera (app/lab) drive the same device calls a student would make:
a key that switches D3DRS_SHADEMODE becomes SetRenderState(D3DRS_SHADEMODE, ...), a light key
LightEnable(i, ...), the camera SetTransform(D3DTS_VIEW, D3DXMatrixLookAtLH(...)).

Exit codes as `python -m app`: 2 for an output that cannot be written, 3 for no OpenGL context.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import fields, replace
from pathlib import Path
from types import SimpleNamespace

from ..d3d import RenderState
from ..device import (D3DSHADE_FLAT, D3DSHADE_GOURAUD, D3DSHADE_PERPIXEL_EXT, D3DTS_VIEW, D3DXMatrixLookAtLH,
                      Device)
from ..device.constants import render_state_dword
from ..files import PathError, check_output, shown, write_png
from ..gl.contexts import BACKENDS, ContextError
from ..scene import Camera

SHADES = {"flat": D3DSHADE_FLAT, "gouraud": D3DSHADE_GOURAUD, "perpixel": D3DSHADE_PERPIXEL_EXT}


def parser(name: str, doc: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"python -m app.exercises.{name}", description=doc.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-o", "--output", help=f"write the frame to this PNG (default without --window: {name}.png)")
    p.add_argument("--window", action="store_true", help="interactive: the lab's keys and camera (H lists them)")
    p.add_argument("--shade", choices=tuple(SHADES), default="gouraud", help="D3DRS_SHADEMODE (default gouraud)")
    p.add_argument("--width", type=int, default=640, help="back buffer width (default 640)")
    p.add_argument("--height", type=int, default=480, help="back buffer height (default 480)")
    p.add_argument("--frames", type=int, help="with --window: stop after N frames (and write -o)")
    p.add_argument("--backend", choices=BACKENDS, default="auto", help="headless GL context (default auto)")
    p.add_argument("--device", default="auto", help="EGL device: auto, software or an index")
    return p


def run_exercise(name: str, doc: str, setup, create, camera, render, argv=None) -> int:
    """setup(device, shade) once, blocks = create(), then render(device, blocks) per frame."""
    args = parser(name, doc).parse_args(argv)
    out = Path(args.output) if args.output else (None if args.window else Path(f"{name}.png"))
    try:
        target = check_output(out) if out is not None else None
        with Device(args.width, args.height, window=args.window, title=name, backend=args.backend,
                    device=args.device) as device:
            setup(device, SHADES[args.shade])
            blocks = create()
            if args.window:
                image = interactive(device, lambda: render(device, blocks), camera, args.frames)
            else:
                image = render(device, blocks)
        if target is not None:
            write_png(target, image)
            print(f"{name} -> {shown(out)} ({image.shape[1]}x{image.shape[0]})")
    except (PathError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ContextError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    return 0


def interactive(device: Device, frame, camera, frames=None, say=print):
    """frame() until the window closes (or Esc, or `frames` frames), with the lab's keys and camera;
    returns the last frame."""
    import glfw

    from ..lab.keys import key_help
    from ..lab.state import LabState
    from ..lab.window import after_frame, connect

    image = frame()
    eye, at, fov_y, near, far = camera
    lab = LabState(replace(device.scene(), camera=Camera(eye=eye, at=at, fov_y=fov_y, near=near, far=far)),
                   shot_stem=device.title)
    say(key_help())
    connect(device.window, lab, say)

    view = device.GetTransform(D3DTS_VIEW)
    known = {s.index for s in lab.lights}
    drawn, last, title = 1, time.perf_counter(), None
    while not device.closed and "quit" not in lab.requests and (frames is None or drawn < frames):
        now = time.perf_counter()
        lab.update(now - last)
        last = now
        apply(lab, device, view, known)
        image = frame()
        drawn += 1
        after_frame(lab, SimpleNamespace(read=lambda: image), device.title, say)
        if lab.title() != title:
            title = lab.title()
            glfw.set_window_title(device.window, title)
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
