"""The lab's window (app/lab/window.py): its screenshot equals `render`, it shows the frame upright,
glfw's codes become the key table's names, and what the user asks for prints even with -q.

The window tests start their own Xvfb (the xvfb fixture, tests/conftest.py) and run `python -m app lab`
as a subprocess; they are skipped, with the reason printed, where Xvfb is not installed. Key presses reach
the real window's callback from tests/tools/glfw_keys.py, which wraps glfw.swap_buffers; no X input tool
is needed.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from app.files import read_png
from app.lab.keys import ACTIONS, key_help
from app.resources import ROOT

LAB = ROOT / "assets" / "scenes" / "lab"
TERRAIN = LAB / "terrain_gouraud.toml"


def _lab_command() -> list:
    return [sys.executable, "-m", "app", "lab"]


def _headless_env() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.mark.parametrize("scene", [TERRAIN, LAB / "blocks_perpixel.toml"], ids=lambda p: p.stem)
def test_window_screenshot_equals_headless_render(xvfb, tmp_path, scene):
    """The window draws into an offscreen image of the framebuffer's size and the screenshot is read
    from it, so it must equal `render` at that size. Measured on Mesa 22.3 llvmpipe, Xvfb GLX against
    EGL: identical (max channel difference 0); the tolerance below allows only a handful of pixels
    off by 1 should another Mesa's GLX and EGL paths ever disagree."""
    shot, ref = tmp_path / "out.png", tmp_path / "ref.png"
    lab = subprocess.run(_lab_command() + [str(scene), "--frames", "3", "--screenshot", str(shot),
                                           "--width", "320", "--height", "240"],
                         env=xvfb, cwd=tmp_path, capture_output=True, text=True, timeout=180)
    assert lab.returncode == 0, lab.stderr
    assert "keys:" in lab.stdout and "3 frames" in lab.stdout
    render = subprocess.run([sys.executable, "-m", "app", "render", str(scene), "--width", "320",
                             "--height", "240", "-o", str(ref)],
                            env=_headless_env(), cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert render.returncode == 0, render.stderr
    a, b = read_png(shot).astype(np.int16), read_png(ref).astype(np.int16)
    assert a.shape == b.shape == (240, 320, 4)
    diff = np.abs(a - b).max(axis=2)
    print(f"{scene.stem}: window vs headless: max channel difference {diff.max()}, "
          f"{int((diff > 0).sum())} pixels differ")
    assert diff.max() <= 1 and int((diff > 0).sum()) <= 8


WINDOW_PROBE = r"""
import json, sys
import glfw, numpy as np
from app.gl.contexts import create_window
from app.lab.state import LabState
from app.lab.view import LabView
from app.gl.renderer import Renderer
from app.scene import load_scene

scene = load_scene(sys.argv[1])
window, ctx = create_window(320, 240, "probe", visible=True)
state, view, out = LabState(scene), LabView(ctx), []
for size in ((320, 240), (400, 180)):
    glfw.set_window_size(window, *size)
    for _ in range(50):
        glfw.poll_events()
        if glfw.get_framebuffer_size(window) == size:
            break
    fw, fh = glfw.get_framebuffer_size(window)
    view.draw(state, fw, fh)
    view.present(fw, fh)
    with ctx:
        screen = np.frombuffer(ctx.screen.read(viewport=(0, 0, fw, fh), components=3, alignment=1), np.uint8).reshape(fh, fw, 3)
    img = view.read()
    ref = Renderer(ctx).render(scene.with_size(fw, fh))
    glfw.swap_buffers(window)
    # GL's window row 0 is the bottom of the screen: upright on screen = rows reversed in memory.
    out.append({"fb": [fw, fh], "upright": bool(np.array_equal(screen[::-1], img[:, :, :3])),
                "equals_render": bool(np.array_equal(img, ref))})
view.release()
print(json.dumps(out))
"""


def test_window_shows_frame_upright_and_follows_resize(xvfb):
    """What the window shows is the offscreen image the right way up, at the framebuffer's size."""
    r = subprocess.run([sys.executable, "-c", WINDOW_PROBE, str(TERRAIN)], env=xvfb, cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    import json
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert [g["fb"] for g in got] == [[320, 240], [400, 180]]
    assert all(g["upright"] and g["equals_render"] for g in got), got


def test_window_bad_scene_exits_2(xvfb, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[target]\nwidth = -3\n")
    r = subprocess.run(_lab_command() + [str(bad), "--frames", "1"], env=xvfb, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "bad.toml" in r.stderr and "Traceback" not in r.stderr


def test_no_display_exits_3(tmp_path):
    """Without a display glfw's error is raised and reported as 'no usable OpenGL context'."""
    r = subprocess.run(_lab_command() + [str(TERRAIN), "--frames", "1"], env=_headless_env(),
                       cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 3, (r.returncode, r.stderr)
    assert r.stderr.startswith("error:") and "Traceback" not in r.stderr


LAB_BESIDE_A_DEVICE = r"""
import sys
import numpy as np
import app.device as d3d9
from app.lab.window import LabOptions, run
from app.scene import load_scene

with d3d9.Device(32, 24, window=True) as device:
    device.Clear(0, None, d3d9.D3DCLEAR_TARGET, 0xFF336699, 1.0, 0)
    first = device.Present()
    run(load_scene(sys.argv[1]), sys.argv[1], LabOptions(64, 48, frames=2, hidden=True, say=lambda *a: None,
                                                         news=lambda *a: None))
    device.Clear(0, None, d3d9.D3DCLEAR_TARGET, 0xFF996633, 1.0, 0)
    second = device.Present()                     # the device's window still works after the lab's ended
print(first[0, 0].tolist(), second[0, 0].tolist())
"""


def test_a_lab_window_ending_leaves_a_device_window_working(xvfb):
    """glfw is process-wide: the lab's window closing must not terminate it under another window of the
    same process. Catches a second owner of glfw's lifetime (the lab once called glfw.terminate() on
    every exit, and the device's next Present failed)."""
    r = subprocess.run([sys.executable, "-c", LAB_BESIDE_A_DEVICE, str(TERRAIN)], env=xvfb, cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split("\n")[-2] == "[51, 102, 153, 255] [153, 102, 51, 255]"


# --- glfw's codes into the key table's names -------------------------------------------------------

def test_glfw_keys_become_key_names():
    import glfw

    from app.lab.window import button_name, key_action, key_name
    assert key_name(glfw.KEY_M) == "M" and key_name(glfw.KEY_M, glfw.MOD_SHIFT) == "shift+M"
    assert key_name(glfw.KEY_M, glfw.MOD_CONTROL) == "M"          # only Shift changes what a key does
    assert [key_name(k) for k in (glfw.KEY_1, glfw.KEY_KP_1, glfw.KEY_F5, glfw.KEY_PAGE_UP, glfw.KEY_ESCAPE,
                                  glfw.KEY_BACKSPACE, glfw.KEY_UP)] == \
        ["1", "kp_1", "F5", "page_up", "escape", "backspace", "up"]
    assert key_name(glfw.KEY_LEFT_SHIFT, glfw.MOD_SHIFT) == key_name(glfw.KEY_RIGHT_SHIFT) == "shift"
    assert key_name(glfw.KEY_UNKNOWN) is None
    assert [key_action(a) for a in (glfw.PRESS, glfw.REPEAT, glfw.RELEASE)] == ["press", "repeat", "release"]
    assert [button_name(b) for b in (glfw.MOUSE_BUTTON_LEFT, glfw.MOUSE_BUTTON_RIGHT, glfw.MOUSE_BUTTON_MIDDLE)] \
        == ["left", "right", None]


def test_every_key_in_the_table_can_be_typed():
    """A name in the key table that the window never produces is a key that does nothing."""
    import glfw

    from app.lab.window import button_name, key_name
    codes = [getattr(glfw, a) for a in dir(glfw) if a.startswith("KEY_")]
    typed = {key_name(c, m) for c in codes for m in (0, glfw.MOD_SHIFT)}
    typed |= {f"{button_name(b)} drag" for b in (glfw.MOUSE_BUTTON_LEFT, glfw.MOUSE_BUTTON_RIGHT)} | {"wheel"}
    assert set(ACTIONS) <= typed, sorted(set(ACTIONS) - typed)


# --- the command: what prints, what is written, what is refused ------------------------------------

KEYS = ROOT / "tests" / "tools" / "glfw_keys.py"      # presses keys after given frames


def _lab_with_keys(env, cwd, steps: dict, *args):
    return subprocess.run([sys.executable, KEYS, json.dumps(steps), "app", "lab", str(TERRAIN), "--width", "160",
                           "--height", "120", *map(str, args)], env=env, cwd=cwd, capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("quiet", [True, False], ids=["quiet", "verbose"])
def test_quiet_keeps_what_the_user_asked_for(xvfb, tmp_path, quiet):
    """-q silences the start-up key list, the window/fps lines and the change log (M), not the key list
    on H, the state line on I, or where a screenshot went."""
    steps = {"1": [["key", "KEY_H"]], "2": [["key", "KEY_I"]], "3": [["key", "KEY_M"]], "4": [["key", "KEY_P"]]}
    r = _lab_with_keys(xvfb, tmp_path, steps, "--frames", 5, "--shot-dir", tmp_path, *(["-q"] if quiet else []))
    assert r.returncode == 0 and r.stderr == "", r.stderr
    shot = tmp_path / "lab-terrain_gouraud-001.png"
    asked = [*key_help().splitlines(),
             "terrain_gouraud.toml: gouraud, lighting on, lights 0 1 2, specular on, local viewer on, normalize off, "
             "solid, grid 32; eye [1024, 900, -600], at [1024, 0, 1024]",
             f"{TERRAIN} -> {shot} (160x120)"]
    out = r.stdout.splitlines()
    if quiet:
        assert out == asked
    else:
        assert out[:len(key_help().splitlines())] == key_help().splitlines()          # at start-up
        assert out[-1].startswith("5 frames in ") and "shademode = perpixel" in out
        assert [line for line in out if line in asked] == key_help().splitlines() + asked
    assert read_png(shot).shape == (120, 160, 4)


def test_shot_dir_that_vanishes_is_one_line_and_the_lab_goes_on(xvfb, tmp_path):
    shots, moved = tmp_path / "shots", tmp_path / "moved"
    shots.mkdir()
    steps = {"1": [["key", "KEY_P"]], "2": [["rename", [str(shots), str(moved)]], ["key", "KEY_F12"]],
             "3": [["mkdir", str(shots)], ["key", "KEY_P"]]}
    r = _lab_with_keys(xvfb, tmp_path, steps, "--frames", 5, "--shot-dir", shots)
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines() == [f"screenshot not saved: {shots / 'lab-terrain_gouraud-002.png'}: "
                                     "No such file or directory"]
    assert "5 frames in " in r.stdout                                  # it went on drawing
    first, last = moved / "lab-terrain_gouraud-001.png", shots / "lab-terrain_gouraud-002.png"
    np.testing.assert_array_equal(read_png(first), read_png(last))    # the same frame, both whole
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")) == \
        ["moved", "moved/lab-terrain_gouraud-001.png", "shots", "shots/lab-terrain_gouraud-002.png"]


def test_screenshot_on_exit_into_a_vanished_folder_exits_2_naming_it(xvfb, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    r = _lab_with_keys(xvfb, tmp_path, {"1": [["rename", [str(out), str(tmp_path / "gone")]]]},
                       "--frames", 2, "--screenshot", out / "final.png", "-q")
    assert r.returncode == 2
    assert r.stderr.splitlines() == [f"error: {out / 'final.png'}: No such file or directory"]
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["gone"]


def test_screenshot_as_jpeg(xvfb, tmp_path):
    """--screenshot x.jpg writes a JPEG (RGB), close to `render`'s PNG of the same frame."""
    from PIL import Image
    shot, ref = tmp_path / "out.jpg", tmp_path / "ref.png"
    lab = subprocess.run(_lab_command() + [str(TERRAIN), "--frames", "2", "--screenshot", str(shot),
                                           "--width", "160", "--height", "120", "-q"],
                         env=xvfb, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert lab.returncode == 0, lab.stderr
    assert lab.stdout.splitlines() == [f"{TERRAIN} -> {shot} (160x120)"]
    with Image.open(shot) as im:
        assert (im.format, im.mode, im.size) == ("JPEG", "RGB", (160, 120))
    render = subprocess.run([sys.executable, "-m", "app", "render", str(TERRAIN), "--width", "160",
                             "--height", "120", "-o", str(ref)],
                            env=_headless_env(), cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert render.returncode == 0, render.stderr
    diff = np.abs(read_png(shot)[:, :, :3].astype(int) - read_png(ref)[:, :, :3].astype(int))
    print(f"JPEG against render's PNG: mean channel difference {diff.mean():.2f}")
    assert diff.mean() < 3


@pytest.mark.parametrize("name", ["x.bmp", "x", "x.png.tmp"])
def test_screenshot_with_an_unknown_suffix_is_refused_up_front(tmp_path, name):
    """Refused before any window opens (so no display is needed): exit 2, one line, nothing written."""
    r = subprocess.run(_lab_command() + [str(TERRAIN), "--frames", "1", "--screenshot", str(tmp_path / name)],
                       env=_headless_env(), cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    suffix = name.rpartition(".")[2] if "." in name else None
    assert r.stderr.splitlines() == [
        f"error: --screenshot {tmp_path / name}: cannot write a {'.' + suffix if suffix else 'suffix-less'} image; "
        "the name must end in .png, .jpg, .jpeg (PNG as `render` writes it, or RGB JPEG)"]
    assert list(tmp_path.iterdir()) == []


def test_lab_without_a_display_prints_the_error_only(tmp_path):
    """Bug caught: the 22 lines of the key list came first, and the one line that matters (no window)
    scrolled by after them."""
    r = subprocess.run(_lab_command() + [str(TERRAIN), "--frames", "1"], env=_headless_env(), cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 3 and r.stdout == "", r.stdout
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no window"), r.stderr
