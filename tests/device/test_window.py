"""Device(window=True): Present shows the frame upright in a glfw window, returns the same pixels as a
headless device, handles the window's events, and reports the window closing in `closed`.

Runs under the private Xvfb of tests/conftest.py (skipped, with the reason, where Xvfb is missing). The
probe reads the window's back buffer just before glfw.swap_buffers shows it.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys

from app.resources import ROOT

PROBE = r"""
import json
import glfw, numpy as np
import app.device as d3d9

screens, polls = [], [0]
real_swap, real_poll = glfw.swap_buffers, glfw.poll_events

def swap_buffers(window):
    fw, fh = glfw.get_framebuffer_size(window)
    screens.append(np.frombuffer(device.ctx.screen.read(viewport=(0, 0, fw, fh), components=3, alignment=1),
                                 np.uint8).reshape(fh, fw, 3))
    real_swap(window)

def poll_events():
    polls[0] += 1
    real_poll()

glfw.swap_buffers, glfw.poll_events = swap_buffers, poll_events

def frame(device):
    v = d3d9.vertex_array(d3d9.D3DFVF_XYZ | d3d9.D3DFVF_DIFFUSE, 3)
    v["position"] = [(-1, -1, 0.5), (-1, 1, 0.5), (1, 1, 0.5)]         # the upper-left half
    v["diffuse"] = [0xFFFF0000, 0xFF00FF00, 0xFF0000FF]
    device.SetRenderState(d3d9.D3DRS_LIGHTING, d3d9.FALSE)
    device.SetFVF(d3d9.D3DFVF_XYZ | d3d9.D3DFVF_DIFFUSE)
    device.Clear(0, None, d3d9.D3DCLEAR_TARGET | d3d9.D3DCLEAR_ZBUFFER, 0xFF203040, 1.0, 0)
    device.BeginScene()
    device.DrawPrimitiveUP(d3d9.D3DPT_TRIANGLELIST, 1, v, v.itemsize)
    device.EndScene()
    return device.Present()

with d3d9.Device(64, 48, device="software") as device:
    headless = frame(device)
device = d3d9.Device(64, 48, window=True, title="probe")
shown = frame(device)
open_before = device.closed
glfw.set_window_should_close(device.window, True)      # what the close button does
after = frame(device)
out = {"equal": bool(np.array_equal(shown, headless)),
       "upright": bool(np.array_equal(screens[0][::-1], shown[:, :, :3])),
       "not_blank": len(np.unique(shown.reshape(-1, 4), axis=0)) > 3, "polls": polls[0], "shown": len(screens),
       "open_before": open_before, "closed_after": device.closed, "still_renders": bool(np.array_equal(after, shown))}
device.close()
out["closed"] = device.closed
print(json.dumps(out))
"""


def test_window_device_shows_and_returns_the_frame_and_reports_closing(xvfb):
    r = subprocess.run([sys.executable, "-c", PROBE], env=xvfb, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert got == {"equal": True, "upright": True, "not_blank": True, "polls": 2, "shown": 2, "open_before": False,
                   "closed_after": True, "still_renders": True, "closed": True}, got


KEYS = r"""
import signal, sys
import glfw
import app.device as d3d9

with d3d9.Device(32, 24, window=True, title="keys") as device:
    device.Present()
    on_key = glfw.set_key_callback(device.window, None)       # the device's own: glfw hands it back
    glfw.set_key_callback(device.window, on_key)
    on_key(device.window, glfw.KEY_A, 0, glfw.PRESS, 0)
    device.Present()
    print("after A:", device.closed)
    on_key(device.window, glfw.KEY_ESCAPE, 0, glfw.PRESS, 0)    # what pressing Esc sends
    device.Present()
    print("after Esc:", device.closed)
    frames = 0
    while True:                                                # a loop that never looks at `closed`
        device.Present()
        frames += 1
        if frames == 3:
            signal.raise_signal(signal.SIGINT)                 # Ctrl+C
    print("not reached")
"""


def test_esc_closes_a_window_device_and_ctrl_c_ends_it_with_one_line(xvfb):
    """Bugs caught: Esc did nothing in a device window (the lab quits on it), and Ctrl+C in a student's
    loop printed a traceback from inside Present() instead of the CLI's one line and exit 130."""
    # SIGINT's default disposition in the child: a background job (nohup, `make test &`) starts with it
    # ignored, the device then leaves Ctrl+C alone, and the loop below would never end
    r = subprocess.run([sys.executable, "-c", KEYS], env=xvfb, cwd=ROOT, capture_output=True, text=True, timeout=120,
                       preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert r.stdout == "after A: False\nafter Esc: True\n", r.stdout + r.stderr
    assert (r.returncode, r.stderr) == (130, "error: interrupted (Ctrl+C)\n")
