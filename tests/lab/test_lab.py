"""The lab's state (app/lab/state.py, keys.py, camera.py): every key does what the key list says, the
camera keeps the scene in view, and what the window draws from it equals `render`.

The tests send LabState key names ("M", "shift+M", "kp_5") as the window does, without glfw or a
window; the few that draw use the session's headless context. The window itself is in test_window.py.
"""
from __future__ import annotations

import math
import sys
import subprocess
from pathlib import Path

import numpy as np
import pytest

from app import d3d
from app.cli.lab import register
from app.files import read_png
from app.lab.camera import FLY_SPEED, GROUND_MARGIN, far_plane
from app.lab.keys import ACTIONS, KEYS, key_help
from app.lab.state import REQUESTS, LabState
from app.lab.view import LabView
from app.lab.window import Drag, after_frame
from app.resources import ROOT
from app.scene import Block, load_scene, parse_scene

LAB = ROOT / "assets" / "scenes" / "lab"
TERRAIN = LAB / "terrain_gouraud.toml"
BLOCKS = LAB / "blocks_flat.toml"


def press(state: LabState, key: str):
    """A key press and its release, as the window delivers them; returns what the press reported."""
    msg = state.on_key(key, "press")
    state.on_key(key, "release")
    return msg


def blocks_of(scene):
    return [it for it in scene.items if isinstance(it, Block)]


# --- keys -------------------------------------------------------------------------------------------

def test_shade_mode_cycles_through_flat_gouraud_perpixel():
    s = LabState(load_scene(TERRAIN))
    assert s.scene().render_state.shademode == "gouraud"
    seen = []
    for _ in range(3):
        press(s, "M")
        scene = s.scene()
        seen.append(scene.render_state.shademode)
        assert {b.render_state.shademode for b in blocks_of(scene)} == {seen[-1]}
        assert {d.render_state.shademode for d in s.frame_draws()[0]} == {seen[-1]}
    assert seen == ["perpixel", "flat", "gouraud"]
    press(s, "shift+M")
    assert s.scene().render_state.shademode == "flat"
    # Key repeat does not cycle again.
    s.on_key("M", "repeat")
    assert s.scene().render_state.shademode == "flat"


@pytest.mark.parametrize("key,field", [("L", "lighting"), ("C", "specularenable"),
                                       ("V", "localviewer"), ("N", "normalizenormals")])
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
    press(s, "F")
    assert s.scene().render_state.fillmode == "wireframe"
    assert {d.render_state.fillmode for d in s.frame_draws()[0]} == {"wireframe"}
    assert "wireframe" in s.status()
    press(s, "F")
    assert s.scene().render_state.fillmode == "solid"


def test_light_keys_toggle_light_slots():
    s = LabState(load_scene(TERRAIN))
    assert [l.index for l in s.scene().enabled_lights] == [0, 1, 2]
    msg = press(s, "2")                       # key 2 = light slot 1, the point lamp
    assert "light 1 (point) off" == msg
    scene = s.scene()
    assert [(l.index, l.enabled) for l in scene.lights] == [(0, True), (1, False), (2, True)]
    assert "lights 0 2" in s.title()
    press(s, "2")
    assert [l.index for l in s.scene().enabled_lights] == [0, 1, 2]
    # A slot the scene never set: LightEnable creates D3D9's default light there.
    press(s, "kp_5")
    slot = {l.index: l for l in s.scene().lights}[4]
    assert slot.enabled and slot.light == d3d.DEFAULT_LIGHT
    press(s, "5")
    assert not {l.index: l for l in s.scene().lights}[4].enabled


def test_grid_size_keeps_footprint():
    s = LabState(load_scene(TERRAIN))
    press(s, "F6")                             # grid 16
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
        press(s, "G")
        got.append(blocks_of(s.scene())[0].cells)
    assert got == [32, 64, 8, 16]
    press(s, "shift+G")
    assert blocks_of(s.scene())[0].cells == 8
    press(s, "0")
    assert [b.cells for b in blocks_of(s.scene())] == [32] * 4


def test_grid_size_on_blocks_of_different_sizes():
    """blocks_flat has 8, 16, 32 and 64 cell blocks: each keeps its own footprint at grid 64."""
    base = load_scene(BLOCKS)
    s = LabState(base)
    press(s, "F8")
    for old, new in zip(blocks_of(base), blocks_of(s.scene())):
        assert new.cells == 64 and new.origin == old.origin
        assert new.cells * new.cell_width == pytest.approx(old.cells * old.cell_width)
    assert [d.vertex_count for d in s.frame_draws()[0]] == [65 * 65] * 4


def test_add_block_grows_terrain_2x2():
    s = LabState(load_scene(TERRAIN))
    assert s.frame_draws()[1].upload == "up"
    origins = []
    for n in range(1, 5):
        assert "added" in press(s, "B")
        blocks = blocks_of(s.scene())
        assert len(blocks) == n
        draws, options = s.frame_draws()
        assert options.upload == "static" and len(draws) == n
        assert f"terrain {n} block{'s' * (n > 1)}" in s.status()       # "1 block", not "1 blocks"
    origins = [b.origin for b in blocks_of(s.scene())]
    assert sorted(origins) == sorted([(0.0, 0.0, 0.0), (1024.0, 0.0, 0.0), (0.0, 0.0, 1024.0),
                                      (1024.0, 0.0, 1024.0)])
    assert {b.cells for b in blocks_of(s.scene())} == {32}
    # Static buffers stay valid: the same Draw objects frame after frame until something changes.
    first = s.frame_draws()[0]
    assert all(a is b for a, b in zip(first, s.frame_draws()[0]))
    press(s, "M")
    assert not any(a is b for a, b in zip(first, s.frame_draws()[0]))
    # The grid key rebuilds the terrain at the new grid, same blocks, same footprint.
    press(s, "F6")
    assert [b.cells for b in blocks_of(s.scene())] == [16] * 4
    assert sorted(b.origin for b in blocks_of(s.scene())) == sorted(origins)
    press(s, "B")                              # the spiral goes on outward: ring 2
    assert len(blocks_of(s.scene())) == 5
    press(s, "shift+B")
    assert s.terrain is None and len(blocks_of(s.scene())) == 4 and s.frame_draws()[1].upload == "up"


def test_terrain_of_four_blocks_draws_like_the_scene(gl_context):
    """Four presses of B rebuild terrain_gouraud's 2x2 blocks at run time: the same pixels."""
    view = LabView(gl_context)
    try:
        s = LabState(load_scene(TERRAIN))
        view.draw(s, 160, 120)
        scene_img = view.read()
        for _ in range(4):
            press(s, "B")
            view.draw(s, 160, 120)
        assert view.renderer._static, "terrain blocks should be drawn from static buffers"
        np.testing.assert_array_equal(view.read(), scene_img)
        # A state change makes new draws: the old static buffers are released, not leaked.
        press(s, "M")
        view.draw(s, 160, 120)
        assert len(view.renderer._static) == 4
        # Adding a block keeps the others' Draws and buffers and uploads only the new one.
        before = s.frame_draws()[0]
        press(s, "B")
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
        assert press(s, "P") is None and s.requests == {"screenshot"}
        view.draw(s, 160, 120)
        said = []
        path = after_frame(s, view, TERRAIN, said.append)
        assert path is not None and path.parent == tmp_path and path.exists()
        np.testing.assert_array_equal(read_png(path), view.read())
        assert not s.requests and said == [f"{TERRAIN} -> {path} (160x120)"]
        press(s, "F12")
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
        press(s, "H")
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
    s.on_key("W", "press")
    s.update(0.5)
    s.on_key("W", "release")
    s.update(0.5)                                     # released: no further movement
    step = FLY_SPEED * np.linalg.norm(at0 - eye0) * 0.5
    scene = s.scene()
    np.testing.assert_allclose(scene.camera.eye, eye0 + forward * step)
    np.testing.assert_allclose(scene.camera.at, at0 + forward * step)
    assert not np.allclose(scene.view, base.view)
    # Arrows strafe like A/D: right is x for this camera (looking along +z).
    s.on_key("right", "press")
    s.update(0.1)
    s.on_key("right", "release")
    assert s.scene().camera.eye[0] > scene.camera.eye[0]
    assert "camera reset" == press(s, "R")
    scene = s.scene()
    assert scene.camera == base.camera
    np.testing.assert_array_equal(scene.view, base.view)


def test_mouse_orbits_and_wheel_zooms():
    base = load_scene(TERRAIN)
    s = LabState(base)
    at0 = np.array(base.camera.at)
    r0 = np.linalg.norm(np.array(base.camera.eye) - at0)
    s.on_drag("left", 60, 20)
    cam = s.scene().camera
    np.testing.assert_allclose(cam.at, at0)
    assert np.linalg.norm(np.array(cam.eye) - at0) == pytest.approx(r0)
    assert not np.allclose(cam.eye, base.camera.eye)
    s.on_drag("middle", 300, 300)                     # no action for it: nothing moves
    np.testing.assert_array_equal(s.scene().camera.eye, cam.eye)
    s.on_scroll(2)
    cam2 = s.scene().camera
    assert np.linalg.norm(np.array(cam2.eye) - at0) == pytest.approx(r0 * 0.85 ** 2)
    # Orbiting straight over the top is clamped short of the pole (look_at would degenerate).
    s.on_drag("left", 240, 100000)
    assert np.all(np.isfinite(s.scene().view))
    assert np.linalg.norm(np.array(s.scene().camera.eye) - at0) == pytest.approx(r0 * 0.85 ** 2)
    press(s, "R")
    assert s.scene().camera == base.camera


def test_right_drag_pans_eye_and_target_together():
    base = load_scene(TERRAIN)
    s = LabState(base)
    s.on_drag("right", 100, 0)
    cam = s.scene().camera
    shift = np.array(cam.at) - np.array(base.camera.at)
    np.testing.assert_allclose(np.array(cam.eye) - np.array(base.camera.eye), shift)
    # Dragging right moves the world right on screen: the camera goes left (-x here).
    assert shift[0] < 0 and shift[1] == pytest.approx(0) and shift[2] == pytest.approx(0)


def test_drag_tracker_turns_cursor_moves_into_drags():
    """window.Drag: moves count only while a button is down, from where it went down."""
    class Recorder:
        def __init__(self):
            self.drags = []

        def on_drag(self, button, dx, dy):
            self.drags.append((button, dx, dy))
    rec = Recorder()
    d = Drag(rec)
    d.move(100, 100)                                  # no button: nothing
    d.press("left", 100, 100)
    d.move(160, 120)
    d.move(150, 120)
    d.release("right")                                # not the dragging button: still dragging
    d.move(150, 130)
    d.release("left")
    d.move(400, 400)
    assert rec.drags == [("left", 60, 20), ("left", -10, 0), ("left", 0, 10)]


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
    s.on_scroll(1)
    moved = s.scene(320, 240)
    assert not np.allclose(moved.view, base.view)
    np.testing.assert_array_equal(moved.projection, base.projection)
    press(s, "R")
    np.testing.assert_array_equal(s.scene().view, base.view)


def test_shift_r_resets_everything():
    base = load_scene(TERRAIN)
    s = LabState(base)
    for k in ("M", "L", "1", "F5", "B"):
        press(s, k)
    s.on_scroll(1)
    press(s, "shift+R")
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


def test_title_is_short_and_leads_with_what_matters():
    """A 640-pixel window's title bar shows about 60 characters: shade mode, lighting, lights, fps."""
    s = LabState(load_scene(TERRAIN))
    t = s.title(59.94)
    assert t == "gouraud, lighting on, lights 0 1 2, 60 fps - terrain_gouraud" and len(t) <= 60
    assert s.title() == "gouraud, lighting on, lights 0 1 2 - terrain_gouraud"
    press(s, "L")
    press(s, "M")
    press(s, "1")
    assert s.title(120.2) == "perpixel, lighting off, lights 1 2, 120 fps - terrain_gouraud"


def test_state_key_prints_the_whole_state(gl_context):
    """I prints every state on one line, the camera as [camera] would give it; even with -q (say)."""
    view = LabView(gl_context)
    try:
        s = LabState(load_scene(TERRAIN))
        press(s, "F")
        press(s, "B")
        assert press(s, "I") is None and s.requests == {"state"}
        view.draw(s, 32, 24)
        said = []
        after_frame(s, view, TERRAIN, said.append)
        assert said == ["terrain_gouraud.toml: gouraud, lighting on, lights 0 1 2, specular on, local viewer on, "
                        "normalize off, wireframe, grid 32, terrain 1 block; eye [1024, 900, -600], "
                        "at [1024, 0, 1024]"]
        assert not s.requests
    finally:
        view.release()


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


# --- the key table ---------------------------------------------------------------------------------

def test_state_and_key_table_know_no_glfw():
    """The state takes key names; only window.py may import glfw."""
    r = subprocess.run([sys.executable, "-c", "import sys, app.lab.state, app.lab.keys, app.lab.camera; "
                        "print('glfw' in sys.modules)"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_every_action_in_the_key_table_runs_on_a_lab_state():
    """Each action runs on a LabState with what its event brings (a drag's dx, dy, the wheel's steps);
    what it asks of the window is one of REQUESTS; fly actions are (forward, right, up) unit steps.
    Catches an action that calls something LabState lacks or passes the wrong arguments."""
    from app.lab.keys import Fly
    extra = {"left drag": (10.0, 20.0), "right drag": (10.0, 20.0), "wheel": (1.0,)}
    s = LabState(load_scene(BLOCKS))
    for name, act in ACTIONS.items():
        if isinstance(act, Fly):
            assert sorted(map(abs, act.step)) == [0, 0, 1], name
            continue
        act(s, *extra.get(name, ()))
        assert s.requests <= set(REQUESTS), name
    bound = [name for line in KEYS for name in line.actions]
    assert len(bound) == len(set(bound)), "a key is bound on two lines of the key list"


def test_key_list_is_the_table():
    text = key_help().splitlines()
    assert text[0] == "keys:" and len(text) == len(KEYS) + 1
    for line, shown in zip(KEYS, text[1:]):
        assert shown.split() == [*line.label.split(), *line.help.split()]


def test_shift_falls_back_to_the_plain_key_where_it_has_no_action_of_its_own():
    s = LabState(load_scene(TERRAIN))
    assert press(s, "shift+L") == "lighting = off"
    assert press(s, "shift+1") == "light 0 (directional) off"
    assert press(s, "shift+F5").startswith("grid 8x8")
    assert press(s, "shift+escape") is None and s.requests == {"quit"}
    assert press(s, "ctrl_left") is None and press(s, "nonsense") is None


def test_shift_flies_four_times_faster_and_release_with_shift_stops():
    base = load_scene(TERRAIN)
    s = LabState(base)
    eye0, at0 = np.array(base.camera.eye), np.array(base.camera.at)
    r0 = np.linalg.norm(at0 - eye0)
    s.on_key("W", "press")
    s.on_key("shift", "press")                        # Shift pressed while W is held
    s.update(0.25)
    s.on_key("shift+W", "release")                    # W let go while Shift is down
    s.on_key("shift", "release")
    s.update(0.25)
    moved = np.linalg.norm(np.array(s.scene().camera.eye) - eye0)
    assert moved == pytest.approx(FLY_SPEED * r0 * 0.25 * 4)
    # Key repeat keeps flying; the toggles ignore it.
    s.on_key("A", "repeat")
    s.update(0.1)
    assert s.scene().camera.eye[0] < base.camera.eye[0]


# --- the camera keeps the scene in view ------------------------------------------------------------

def _terrain_box() -> np.ndarray:
    """terrain_gouraud's box by hand: 2x2 blocks of 32 cells of 32 units, waves of amplitude 70."""
    return np.array([[x, y, z] for x in (0.0, 2048.0) for y in (-70.0, 70.0) for z in (0.0, 2048.0)])


def _view_depths(scene, points) -> np.ndarray:
    return (np.c_[points, np.ones(len(points))] @ scene.view)[:, 2]


def test_far_plane_of_d3dx_projections():
    assert far_plane(d3d.perspective_fov_lh(0.8, 4 / 3, 10.0, 6000.0)) == pytest.approx(6000.0)
    zn, zf = 2.0, 300.0                               # D3DXMatrixOrthoLH(w, h, zn, zf) written out
    ortho = np.array([[0.1, 0, 0, 0], [0, 0.1, 0, 0], [0, 0, 1 / (zf - zn), 0], [0, 0, zn / (zn - zf), 1]])
    assert far_plane(ortho) == pytest.approx(zf)
    infinite = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 1.0], [0, 0, -zn, 0]])   # zf -> inf
    assert far_plane(infinite) == math.inf


def test_zoom_out_stops_before_the_far_plane_clips_the_terrain(renderer):
    base = load_scene(TERRAIN)
    far = base.camera.far
    s = LabState(base)
    r0 = s.rig.distance
    for _ in range(100):
        s.on_scroll(-1)
    scene = s.scene(160, 120)
    depth = _view_depths(scene, _terrain_box())
    assert depth.max() < far, "part of the terrain lies beyond the far plane"
    assert depth.max() > 0.99 * far, "the zoom stopped well short of the far plane"
    assert s.rig.distance > 2 * r0
    img = renderer.render(scene)
    clear = np.array([0x30, 0x38, 0x48])             # [target] clear = 0xFF303848 (A R G B)
    covered = (img[:, :, :3] != clear).any(axis=2).mean()
    # Without the limit the eye goes to 1000x its distance, where the far plane clips everything.
    s.rig.zoom(-100)
    blank = renderer.render(s.scene(160, 120))
    assert not (blank[:, :, :3] != clear).any(), "premise: the unlimited zoom blanks the frame"
    assert covered > 0.05
    # Zooming in still works from the limit.
    s2 = LabState(base)
    for _ in range(100):
        s2.on_scroll(-1)
    out = s2.rig.distance
    s2.on_scroll(1)
    assert s2.rig.distance == pytest.approx(out * 0.85)


def test_zoom_limit_follows_the_terrain_and_an_explicit_projection():
    s = LabState(load_scene(TERRAIN))
    for _ in range(5):
        press(s, "B")                                 # a 5th block: the terrain reaches to x = 3072
    for _ in range(100):
        s.on_scroll(-1)
    scene = s.scene()
    box = np.array([[x, y, z] for x in (0.0, 3072.0) for y in (-70.0, 70.0) for z in (0.0, 2048.0)])
    assert _view_depths(scene, box).max() < scene.camera.far
    # A [transform] projection keeps its own far plane (50 here), and the zoom keeps the draw inside it.
    view = d3d.look_at_lh((0.0, 3.0, -5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    proj = d3d.perspective_fov_lh(0.8, 4 / 3, 0.5, 50.0)
    tri = [[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0]]
    s = LabState(parse_scene({"transform": {"view": view.tolist(), "projection": proj.tolist()},
                              "draw": [{"positions": tri}]}, "explicit.toml"))
    for _ in range(100):
        s.on_scroll(-1)
    depth = _view_depths(s.scene(), np.array(tri))
    assert 0.95 * 50.0 < depth.max() < 50.0
    np.testing.assert_array_equal(s.scene().projection, proj.astype(np.float32))   # as loaded: a D3DMATRIX


def _ground(eye) -> float:
    """terrain_gouraud's height field by docs/scene-format.md's formula: 70 sin(2πx/700) cos(2πz/520)."""
    return 70.0 * math.sin(2 * math.pi * eye[0] / 700.0) * math.cos(2 * math.pi * eye[2] / 520.0)


def test_orbit_stops_above_the_terrain():
    base = load_scene(TERRAIN)
    s = LabState(base)
    r0, margin = s.rig.distance, GROUND_MARGIN * s.rig.distance
    s.on_drag("left", 0, -100000)                     # drag up: the eye sweeps down toward the ground
    eye = s.rig.eye
    assert s.rig.distance == pytest.approx(r0)
    assert _ground(eye) + margin - 1e-6 <= eye[1] <= _ground(eye) + margin + 0.5
    # Turning around at that height never takes the eye under a wave crest.
    for _ in range(60):
        s.on_drag("left", 20, -50)
        assert s.rig.eye[1] >= _ground(s.rig.eye) + margin - 1e-6
    # Up again is always allowed.
    s.on_drag("left", 0, 100)
    assert s.rig.eye[1] > _ground(s.rig.eye) + margin + 100


def test_an_eye_below_the_terrain_may_climb_but_not_sink():
    s = LabState(load_scene(TERRAIN))
    s.rig.eye = np.array([1024.0, -500.0, -600.0])   # as a [camera] under the ground would start
    s.on_drag("left", 0, -40)                         # further down: refused
    np.testing.assert_array_equal(s.rig.eye, [1024.0, -500.0, -600.0])
    s.on_drag("left", 0, 40)                          # up: allowed, though still below
    assert s.rig.eye[1] > -500.0


def test_orbit_without_a_height_field_is_free():
    view = d3d.look_at_lh((0.0, 3.0, -5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    s = LabState(parse_scene({"transform": {"view": view.tolist()},
                              "draw": [{"positions": [[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0]]}]},
                             "explicit.toml"))
    s.on_drag("left", 0, -100000)
    assert s.rig.eye[1] < -1.0


# --- screenshots -----------------------------------------------------------------------------------

def test_screenshot_into_a_vanished_folder_is_one_line_and_the_lab_goes_on(gl_context, tmp_path):
    shots = tmp_path / "shots"
    shots.mkdir()
    view = LabView(gl_context)
    try:
        s = LabState(load_scene(TERRAIN), shot_dir=shots)
        said, errs = [], []
        press(s, "P")
        view.draw(s, 64, 48)
        first = after_frame(s, view, TERRAIN, said.append, errs.append)
        first_bytes = first.read_bytes()
        shots.rename(tmp_path / "moved")
        press(s, "P")
        view.draw(s, 64, 48)
        assert after_frame(s, view, TERRAIN, said.append, errs.append) is None
        assert errs == [f"screenshot not saved: {shots / 'lab-terrain_gouraud-002.png'}: "
                        "No such file or directory"]
        assert not s.requests and len(said) == 1
        shots.mkdir()
        press(s, "P")
        view.draw(s, 64, 48)
        third = after_frame(s, view, TERRAIN, said.append, errs.append)
        assert third == shots / "lab-terrain_gouraud-002.png" and len(errs) == 1
        np.testing.assert_array_equal(read_png(third), view.read())
        assert (tmp_path / "moved" / first.name).read_bytes() == first_bytes
        assert sorted(p.name for p in tmp_path.rglob("*")) == sorted(
            ["moved", first.name, "shots", third.name])   # no temporary file left anywhere
    finally:
        view.release()


def test_write_image_writes_the_format_the_suffix_names(tmp_path):
    from PIL import Image

    from app.files import write_image
    rgba = np.zeros((32, 64, 4), np.uint8)
    rgba[:, :32] = (200, 40, 10, 255)
    rgba[:, 32:] = (10, 40, 200, 128)                 # alpha the JPEG must drop, not blend in
    for name, fmt, mode in (("a.png", "PNG", "RGBA"), ("b.jpg", "JPEG", "RGB"), ("c.JPEG", "JPEG", "RGB")):
        write_image(tmp_path / name, rgba)
        with Image.open(tmp_path / name) as im:
            assert (im.format, im.mode, im.size) == (fmt, mode, (64, 32)), name
    np.testing.assert_array_equal(read_png(tmp_path / "a.png"), rgba)
    back = read_png(tmp_path / "b.jpg").astype(int)  # lossy: compare away from the colour edge
    assert np.abs(back[:, :24, :3] - (200, 40, 10)).max() <= 8
    assert np.abs(back[:, 40:, :3] - (10, 40, 200)).max() <= 8
    with pytest.raises(ValueError, match=r"\.png, \.jpg, \.jpeg"):
        write_image(tmp_path / "d.bmp", rgba)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.jpg", "c.JPEG"]
