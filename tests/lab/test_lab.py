"""The windowed lab (app/lab.py): its screenshot equals `render`, and every key does what it says.

The window test starts its own Xvfb and runs `python -m app lab` as a subprocess; it is skipped, with
the reason printed, where Xvfb is not installed. The key tests send glfw's key constants to LabState
and need no window; the few that draw use the session's headless context.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import glfw
import numpy as np
import pytest

from app import d3d
from app.files import read_png
from app.cli.lab import register
from app.lab.camera import FLY_SPEED
from app.lab.state import LabState, key_help
from app.lab.view import LabView
from app.lab.window import after_frame
from app.scene import Block, load_scene, parse_scene

from app.resources import ROOT
LAB = ROOT / "assets" / "scenes" / "lab"
TERRAIN = LAB / "terrain_gouraud.toml"
BLOCKS = LAB / "blocks_flat.toml"


def press(state: LabState, key: int, mods: int = 0):
    """A key press and its release, as glfw delivers them; returns what the press reported."""
    msg = state.on_key(key, glfw.PRESS, mods)
    state.on_key(key, glfw.RELEASE, mods)
    return msg


def blocks_of(scene):
    return [it for it in scene.items if isinstance(it, Block)]


# --- the window against the headless path ----------------------------------------------------------

def _lab_command() -> list:
    return [sys.executable, "-m", "app", "lab"]


@pytest.fixture(scope="module")
def xvfb():
    """A private Xvfb display: yields the environment for subprocesses that need DISPLAY."""
    exe = shutil.which("Xvfb")
    if exe is None:
        print("SKIP: Xvfb is not installed (Debian package xvfb); the window test needs a display")
        pytest.skip("Xvfb is not installed (apt-get install xvfb)")
    for n in range(87, 200):
        if not (Path(f"/tmp/.X11-unix/X{n}").exists() or Path(f"/tmp/.X{n}-lock").exists()):
            break
    else:
        pytest.skip("no free X display number in :87..:199")
    proc = subprocess.Popen([exe, f":{n}", "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    sock = Path(f"/tmp/.X11-unix/X{n}")
    deadline = time.monotonic() + 20
    while not sock.exists():
        if proc.poll() is not None:
            err = proc.stderr.read().decode(errors="replace").strip().splitlines()[-3:]
            pytest.fail(f"Xvfb :{n} exited with {proc.returncode}: {' / '.join(err)}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"Xvfb :{n} did not create {sock} within 20 s")
        time.sleep(0.05)
    env = {k: v for k, v in os.environ.items() if k not in ("WAYLAND_DISPLAY",)}
    env["DISPLAY"] = f":{n}"
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    try:
        yield env
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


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


# --- keys -------------------------------------------------------------------------------------------

def test_shade_mode_cycles_through_flat_gouraud_perpixel():
    s = LabState(load_scene(TERRAIN))
    assert s.scene().render_state.shademode == "gouraud"
    seen = []
    for _ in range(3):
        press(s, glfw.KEY_M)
        scene = s.scene()
        seen.append(scene.render_state.shademode)
        assert {b.render_state.shademode for b in blocks_of(scene)} == {seen[-1]}
        assert {d.render_state.shademode for d in s.frame_draws()[0]} == {seen[-1]}
    assert seen == ["perpixel", "flat", "gouraud"]
    press(s, glfw.KEY_M, glfw.MOD_SHIFT)
    assert s.scene().render_state.shademode == "flat"
    # Key repeat does not cycle again.
    s.on_key(glfw.KEY_M, glfw.REPEAT, 0)
    assert s.scene().render_state.shademode == "flat"


@pytest.mark.parametrize("key,field", [(glfw.KEY_L, "lighting"), (glfw.KEY_C, "specularenable"),
                                       (glfw.KEY_V, "localviewer"), (glfw.KEY_N, "normalizenormals")])
def test_render_state_toggles(key, field):
    s = LabState(load_scene(TERRAIN))
    before = getattr(s.scene().render_state, field)
    press(s, key)
    scene = s.scene()
    assert getattr(scene.render_state, field) is (not before)
    assert all(getattr(d.render_state, field) is (not before) for d in s.frame_draws()[0])
    press(s, key)
    assert getattr(s.scene().render_state, field) is before


def test_wireframe_toggles_fillmode():
    s = LabState(load_scene(TERRAIN))
    press(s, glfw.KEY_F)
    assert s.scene().render_state.fillmode == "wireframe"
    assert {d.render_state.fillmode for d in s.frame_draws()[0]} == {"wireframe"}
    assert "wireframe" in s.title()
    press(s, glfw.KEY_F)
    assert s.scene().render_state.fillmode == "solid"


def test_light_keys_toggle_light_slots():
    s = LabState(load_scene(TERRAIN))
    assert [l.index for l in s.scene().enabled_lights] == [0, 1, 2]
    msg = press(s, glfw.KEY_2)                       # key 2 = light slot 1, the point lamp
    assert "light 1 (point) off" == msg
    scene = s.scene()
    assert [(l.index, l.enabled) for l in scene.lights] == [(0, True), (1, False), (2, True)]
    assert "lights 0 2" in s.title()
    press(s, glfw.KEY_2)
    assert [l.index for l in s.scene().enabled_lights] == [0, 1, 2]
    # A slot the scene never set: LightEnable creates D3D9's default light there.
    press(s, glfw.KEY_KP_5)
    slot = {l.index: l for l in s.scene().lights}[4]
    assert slot.enabled and slot.light == d3d.DEFAULT_LIGHT
    press(s, glfw.KEY_5)
    assert not {l.index: l for l in s.scene().lights}[4].enabled


def test_grid_size_keeps_footprint():
    s = LabState(load_scene(TERRAIN))
    press(s, glfw.KEY_F6)                             # grid 16
    blocks = blocks_of(s.scene())
    assert len(blocks) == 4
    assert {b.cells for b in blocks} == {16}
    assert {b.cells * b.cell_width for b in blocks} == {32 * 32.0}
    draws = s.frame_draws()[0]
    assert [d.vertex_count for d in draws] == [17 * 17] * 4
    assert [d.index_count for d in draws] == [16 * 16 * 6] * 4
    # G cycles 8 -> 16 -> 32 -> 64 -> 8; Shift+G goes back.
    got = []
    for _ in range(4):
        press(s, glfw.KEY_G)
        got.append(blocks_of(s.scene())[0].cells)
    assert got == [32, 64, 8, 16]
    press(s, glfw.KEY_G, glfw.MOD_SHIFT)
    assert blocks_of(s.scene())[0].cells == 8
    press(s, glfw.KEY_0)
    assert [b.cells for b in blocks_of(s.scene())] == [32] * 4


def test_grid_size_on_blocks_of_different_sizes():
    """blocks_flat has 8, 16, 32 and 64 cell blocks: each keeps its own footprint at grid 64."""
    base = load_scene(BLOCKS)
    s = LabState(base)
    press(s, glfw.KEY_F8)
    for old, new in zip(blocks_of(base), blocks_of(s.scene())):
        assert new.cells == 64 and new.origin == old.origin
        assert new.cells * new.cell_width == pytest.approx(old.cells * old.cell_width)
    assert [d.vertex_count for d in s.frame_draws()[0]] == [65 * 65] * 4


def test_add_block_grows_terrain_2x2():
    s = LabState(load_scene(TERRAIN))
    assert s.frame_draws()[1] == "up"
    origins = []
    for n in range(1, 5):
        assert "added" in press(s, glfw.KEY_B)
        blocks = blocks_of(s.scene())
        assert len(blocks) == n
        draws, upload = s.frame_draws()
        assert upload == "static" and len(draws) == n
        assert f"terrain {n} blocks" in s.title()
    origins = [b.origin for b in blocks_of(s.scene())]
    assert sorted(origins) == sorted([(0.0, 0.0, 0.0), (1024.0, 0.0, 0.0), (0.0, 0.0, 1024.0),
                                      (1024.0, 0.0, 1024.0)])
    assert {b.cells for b in blocks_of(s.scene())} == {32}
    # Static buffers stay valid: the same Draw objects frame after frame until something changes.
    first = s.frame_draws()[0]
    assert all(a is b for a, b in zip(first, s.frame_draws()[0]))
    press(s, glfw.KEY_M)
    assert not any(a is b for a, b in zip(first, s.frame_draws()[0]))
    # The grid key rebuilds the terrain at the new grid, same blocks, same footprint.
    press(s, glfw.KEY_F6)
    assert [b.cells for b in blocks_of(s.scene())] == [16] * 4
    assert sorted(b.origin for b in blocks_of(s.scene())) == sorted(origins)
    press(s, glfw.KEY_B)                              # the spiral goes on outward: ring 2
    assert len(blocks_of(s.scene())) == 5
    press(s, glfw.KEY_B, glfw.MOD_SHIFT)
    assert s.terrain is None and len(blocks_of(s.scene())) == 4 and s.frame_draws()[1] == "up"


def test_terrain_of_four_blocks_draws_like_the_scene(gl_context):
    """Four presses of B rebuild terrain_gouraud's 2x2 blocks at run time: the same pixels."""
    view = LabView(gl_context)
    try:
        s = LabState(load_scene(TERRAIN))
        view.draw(s, 160, 120)
        scene_img = view.read()
        for _ in range(4):
            press(s, glfw.KEY_B)
            view.draw(s, 160, 120)
        assert view.renderer._static, "terrain blocks should be drawn from static buffers"
        np.testing.assert_array_equal(view.read(), scene_img)
        # A state change makes new draws: the old static buffers are released, not leaked.
        press(s, glfw.KEY_M)
        view.draw(s, 160, 120)
        assert len(view.renderer._static) == 4
        # Adding a block keeps the others' Draws and buffers and uploads only the new one.
        before = s.frame_draws()[0]
        press(s, glfw.KEY_B)
        view.draw(s, 160, 120)
        after = s.frame_draws()[0]
        assert len(after) == 5 and len(view.renderer._static) == 5
        assert all(any(a is b for b in after) for a in before)
    finally:
        view.release()


def test_screenshot_key_writes_png(gl_context, tmp_path):
    view = LabView(gl_context)
    try:
        s = LabState(load_scene(TERRAIN), shot_dir=tmp_path)
        assert press(s, glfw.KEY_P) is None and s.want_screenshot
        view.draw(s, 160, 120)
        said = []
        path = after_frame(s, view, TERRAIN, said.append)
        assert path is not None and path.parent == tmp_path and path.exists()
        np.testing.assert_array_equal(read_png(path), view.read())
        assert not s.want_screenshot and said and str(path) in said[0]
        press(s, glfw.KEY_F12)
        view.draw(s, 160, 120)
        second = after_frame(s, view, TERRAIN, said.append)
        assert second != path and second.exists()
        assert after_frame(s, view, TERRAIN, said.append) is None     # no key, no file
    finally:
        view.release()


def test_help_key_prints_key_list(gl_context):
    view = LabView(gl_context)
    try:
        s = LabState(load_scene(TERRAIN))
        press(s, glfw.KEY_H)
        view.draw(s, 32, 24)
        said = []
        after_frame(s, view, TERRAIN, said.append)
        assert said == [key_help()]
    finally:
        view.release()


def test_fly_keys_move_the_eye_and_reset_restores_it():
    base = load_scene(TERRAIN)
    s = LabState(base)
    eye0, at0 = np.array(base.camera.eye), np.array(base.camera.at)
    forward = (at0 - eye0) / np.linalg.norm(at0 - eye0)
    s.on_key(glfw.KEY_W, glfw.PRESS, 0)
    s.update(0.5)
    s.on_key(glfw.KEY_W, glfw.RELEASE, 0)
    s.update(0.5)                                     # released: no further movement
    step = FLY_SPEED * np.linalg.norm(at0 - eye0) * 0.5
    scene = s.scene()
    np.testing.assert_allclose(scene.camera.eye, eye0 + forward * step)
    np.testing.assert_allclose(scene.camera.at, at0 + forward * step)
    assert not np.allclose(scene.view, base.view)
    # Arrows strafe like A/D: right is x for this camera (looking along +z).
    s.on_key(glfw.KEY_RIGHT, glfw.PRESS, 0)
    s.update(0.1)
    s.on_key(glfw.KEY_RIGHT, glfw.RELEASE, 0)
    assert s.scene().camera.eye[0] > scene.camera.eye[0]
    assert "camera reset" == press(s, glfw.KEY_R)
    scene = s.scene()
    assert scene.camera == base.camera
    np.testing.assert_array_equal(scene.view, base.view)


def test_mouse_orbits_and_wheel_zooms():
    base = load_scene(TERRAIN)
    s = LabState(base)
    at0 = np.array(base.camera.at)
    r0 = np.linalg.norm(np.array(base.camera.eye) - at0)
    s.on_cursor(100, 100)
    s.on_mouse_button(glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
    s.on_cursor(160, 120)
    s.on_mouse_button(glfw.MOUSE_BUTTON_LEFT, glfw.RELEASE, 0)
    s.on_cursor(400, 400)                             # no button: no orbit
    cam = s.scene().camera
    np.testing.assert_allclose(cam.at, at0)
    assert np.linalg.norm(np.array(cam.eye) - at0) == pytest.approx(r0)
    assert not np.allclose(cam.eye, base.camera.eye)
    s.on_scroll(0, 2)
    cam2 = s.scene().camera
    assert np.linalg.norm(np.array(cam2.eye) - at0) == pytest.approx(r0 * 0.85 ** 2)
    # Orbiting straight over the top is clamped short of the pole (look_at would degenerate).
    s.on_mouse_button(glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
    s.on_cursor(400, -100000)
    assert np.all(np.isfinite(s.scene().view))
    press(s, glfw.KEY_R)
    assert s.scene().camera == base.camera


def test_explicit_view_is_kept_until_the_user_moves():
    view = d3d.look_at_lh((0.0, 3.0, -5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    view[0, 0] *= 1.0000001                           # not exactly a look-at: must survive untouched
    proj = d3d.perspective_fov_lh(0.8, 4 / 3, 0.5, 50.0)
    data = {"transform": {"view": view.tolist(), "projection": proj.tolist()},
            "draw": [{"positions": [[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0]]}]}
    base = parse_scene(data, "explicit.toml")
    s = LabState(base)
    scene = s.scene(320, 240)
    np.testing.assert_array_equal(scene.view, base.view)
    np.testing.assert_array_equal(scene.projection, base.projection)
    np.testing.assert_allclose(s.rig.eye, (0.0, 3.0, -5.0), atol=1e-5)
    s.on_scroll(0, 1)
    moved = s.scene(320, 240)
    assert not np.allclose(moved.view, base.view)
    np.testing.assert_array_equal(moved.projection, base.projection)
    press(s, glfw.KEY_R)
    np.testing.assert_array_equal(s.scene().view, base.view)


def test_shift_r_resets_everything():
    base = load_scene(TERRAIN)
    s = LabState(base)
    for k in (glfw.KEY_M, glfw.KEY_L, glfw.KEY_1, glfw.KEY_F5, glfw.KEY_B):
        press(s, k)
    s.on_scroll(0, 1)
    press(s, glfw.KEY_R, glfw.MOD_SHIFT)
    scene = s.scene()
    assert scene.render_state == base.render_state and scene.lights == base.lights
    assert [b.cells for b in blocks_of(scene)] == [32] * 4 and not s.overrides
    assert s.terrain is None and scene.camera == base.camera


def test_size_follows_the_framebuffer():
    s = LabState(load_scene(TERRAIN))
    scene = s.scene(800, 300)
    assert (scene.target.width, scene.target.height) == (800, 300)
    np.testing.assert_allclose(scene.projection, base_projection := scene.camera.projection(800, 300))
    assert base_projection[0, 0] == pytest.approx(base_projection[1, 1] * 300 / 800)


def test_title_shows_the_state():
    s = LabState(load_scene(TERRAIN))
    t = s.title(59.94)
    for part in ("gouraud", "lighting on", "lights 0 1 2", "specular on", "local viewer on",
                 "normalize off", "solid", "grid 32", "59.9 fps"):
        assert part in t, (part, t)
    press(s, glfw.KEY_L)
    assert "lighting off" in s.title()


def test_help_lists_every_key():
    import argparse
    p = argparse.ArgumentParser(prog="python -m app")
    register(p.add_subparsers())
    lab = p._subparsers._group_actions[0].choices["lab"]
    text = lab.format_help()
    for word in ("--frames", "--screenshot", "--width", "--height", "W A S D", "F12", "1 .. 8",
                 "D3DRS_SHADEMODE", "D3DRS_FILLMODE", "grid size"):
        assert word in text, word
    args = p.parse_args(["lab"])
    assert Path(args.scene) == TERRAIN and args.frames is None
