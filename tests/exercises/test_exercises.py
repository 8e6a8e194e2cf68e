"""The lecture's two exercises written with the device API (app/exercises) render pixel-identical to
their shipped scene files (assets/scenes/lab/blocks_*.toml, terrain_*.toml), so the TOML scenes and the
API cannot drift apart; the terrain has no seam; the frames round-trip through save_scene; and the
command lines write what `render` writes.

The exercises build their vertices themselves, the lecture's way (NumPy, world coordinates, normals from
the surface); the scene files go through [[block]] and app/scene/blocks.py. Two independent paths.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from app.device import Device
from app.exercises import blocks, terrain
from app.exercises.run import SHADES
from app.files import read_png
from app.resources import ROOT, SCENE_DIR
from app.scene import frame_draws, load_scene

EXERCISES = {"blocks": blocks, "terrain": terrain}
CASES = [(name, shade) for name in EXERCISES for shade in SHADES]


def exercise_frame(name: str, shade: str, width: int = 640, height: int = 480, create=None):
    """(the frame, its scene) as `python -m app.exercises.NAME --shade SHADE` draws it."""
    module = EXERCISES[name]
    with Device(width, height, device="software", title=name) as device:
        module.setup(device, SHADES[shade])
        made = (create or (module.create_blocks if name == "blocks" else module.create_terrain))()
        image = blocks.render(device, made)
        return image, device.scene()


@pytest.mark.parametrize("name, shade", CASES, ids=[f"{n}_{s}" for n, s in CASES])
def test_exercise_renders_its_shipped_scene(renderer, name, shade):
    image, _ = exercise_frame(name, shade)
    expected = renderer.render(load_scene(SCENE_DIR / "lab" / f"{name}_{shade}.toml"))
    diff = np.abs(image.astype(int) - expected).max(axis=2)
    assert int((diff > 0).sum()) == 0, f"{int((diff > 0).sum())} pixels differ, by up to {diff.max()}"


@pytest.mark.parametrize("name", EXERCISES)
def test_exercise_draws_the_scene_files_blocks_bit_for_bit(name):
    """Why the pixels agree: the exercise's DrawIndexedPrimitiveUP calls carry the same vertex streams
    and 16-bit indices as the scene file's [[block]]s (28-byte XYZ|NORMAL|DIFFUSE vertices)."""
    _, scene = exercise_frame(name, "gouraud", 64, 48)
    expected = frame_draws(load_scene(SCENE_DIR / "lab" / f"{name}_gouraud.toml"))
    cells = [8, 16, 32, 64] if name == "blocks" else [32] * 4
    assert [d.vertex_count for d in scene.items] == [(c + 1) ** 2 for c in cells]
    for got, want in zip(scene.items, expected, strict=True):
        assert got.vertices.dtype.itemsize == 28 and got.indices.dtype == np.uint16
        assert got.primitive == want.primitive == "trianglelist" and got.fvf == want.fvf
        np.testing.assert_array_equal(got.indices, want.indices)
        for field in ("position", "normal", "diffuse"):
            np.testing.assert_array_equal(got.vertices[field], want.vertices[field], err_msg=field)
        np.testing.assert_array_equal(got.world, want.world)


def test_terrain_blocks_are_made_one_after_another_row_by_row():
    made = [terrain.create_terrain(k) for k in range(1, 5)]
    corners = [tuple(b.vertices["position"][0, [0, 2]]) for b in made[-1]]
    assert [len(m) for m in made] == [1, 2, 3, 4]
    assert corners == [(0.0, 0.0), (1024.0, 0.0), (0.0, 1024.0), (1024.0, 1024.0)]


def test_terrain_blocks_share_their_edges_bit_for_bit():
    """Where two blocks meet, both hold the same vertices: position, normal and colour."""
    a, b, c, _ = terrain.create_terrain()
    grid = [blk.vertices.reshape(33, 33) for blk in (a, b, c)]      # rows along +z, columns along +x
    assert grid[0][:, -1].tobytes() == grid[1][:, 0].tobytes()       # a's right edge is b's left edge
    assert grid[0][-1, :].tobytes() == grid[2][0, :].tobytes()       # a's far edge is c's near edge


@pytest.mark.parametrize("shade", SHADES)
def test_terrain_of_four_blocks_renders_as_one_64x64_block(shade):
    """No seam in position or lighting: the 2x2 terrain equals one block over the same ground."""
    one = lambda: [blocks.Block(64, 0.0, 0.0, terrain.GROUND, terrain.height_color)]
    four, _ = exercise_frame("terrain", shade, 320, 240)
    single, _ = exercise_frame("terrain", shade, 320, 240, create=one)
    np.testing.assert_array_equal(four, single)


@pytest.mark.slow
def test_exercise_frame_round_trips_through_save_scene(renderer, tmp_path):
    with Device(320, 240, device="software", title="terrain") as device:
        terrain.setup(device, SHADES["flat"])
        image = blocks.render(device, terrain.create_terrain())
        device.save_scene(tmp_path / "terrain.toml")
    np.testing.assert_array_equal(renderer.render(load_scene(tmp_path / "terrain.toml")), image)


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return {**env, **extra}


@pytest.mark.slow
def test_command_line_writes_what_render_writes(tmp_path):
    run = lambda *args: subprocess.run([sys.executable, "-m", *args], cwd=tmp_path, env=_env(), capture_output=True,
                                       text=True, timeout=180)
    ex = run("app.exercises.blocks", "--shade", "perpixel", "--width", "200", "--height", "150", "--device", "software")
    assert ex.returncode == 0 and ex.stderr == "", ex.stderr
    assert ex.stdout.splitlines() == ["blocks -> blocks.png (200x150)"]            # the default output name
    ref = run("app", "render", str(SCENE_DIR / "lab" / "blocks_perpixel.toml"), "-o", "ref.png", "--width", "200",
              "--height", "150", "--device", "software", "-q")
    assert ref.returncode == 0, ref.stderr
    np.testing.assert_array_equal(read_png(tmp_path / "blocks.png"), read_png(tmp_path / "ref.png"))


def test_command_line_bad_output_is_one_line_and_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "app.exercises.terrain", "-o", str(tmp_path)], cwd=tmp_path,
                       env=_env(), capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.splitlines() == [f"error: {tmp_path}: is a folder; give a file name for the output"]
    assert list(tmp_path.iterdir()) == []


def _exercise(tmp_path, *args, timeout=120):
    return subprocess.run([sys.executable, "-m", "app.exercises.blocks", *map(str, args)], cwd=tmp_path, env=_env(),
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("args, line", [
    (("--width", "x"), "error: python -m app.exercises.blocks: argument --width: must be an integer, got 'x' "
                       "(see --help)"),
    (("--height", "0"), "error: python -m app.exercises.blocks: argument --height: must be in 1..16384, got 0 "
                        "(see --help)"),
    (("-o", "missing/x.png"), "error: missing/x.png: output folder missing does not exist"),
    (("-o", "x.bmp"), "error: -o x.bmp: cannot write a .bmp image; the name must end in .png, .jpg, .jpeg "
                      "(PNG as `render` writes it, or RGB JPEG)"),
])
def test_command_line_errors_are_one_line_exit_2_before_any_work(tmp_path, args, line):
    """The CLI's manners (bugs caught: argparse's usage block and 'invalid int value'; a missing -o folder
    reported after the frame, as a temporary file's name '.x.png.p2mjx2zs.tmp')."""
    r = _exercise(tmp_path, *args)
    assert (r.returncode, r.stdout, r.stderr.splitlines()) == (2, "", [line])
    assert list(tmp_path.iterdir()) == []


def test_command_line_writes_jpeg_under_a_jpg_name(tmp_path):
    r = _exercise(tmp_path, "-o", "b.jpg", "--width", 64, "--height", 48, "--device", "software")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "b.jpg").read_bytes()[:3] == b"\xff\xd8\xff"


def test_help_is_complete(tmp_path):
    """Bug caught: the description stopped at "as the lecture's C++ is:" and the keys --window uses, the
    output formats and the exit codes were nowhere."""
    r = _exercise(tmp_path, "--help")
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    for words in ("출력하시오", "DrawIndexedPrimitiveUP", ".jpg/.jpeg as RGB JPEG", "exit codes: 0 done; 2 bad",
                  "130 Ctrl+C", "keys:", "Esc"):
        assert words in text, words


def test_ctrl_c_is_one_line_and_exit_130(tmp_path):
    """Bug caught: a KeyboardInterrupt traceback from deep inside the renderer."""
    code = ("import signal, sys; from app.exercises import blocks, run; real = run.Device.Present\n"
            "def present(self):\n    signal.raise_signal(signal.SIGINT)\n    return real(self)\n"
            "run.Device.Present = present\nsys.exit(blocks.main(['--width', '32', '--height', '24']))\n")
    # SIGINT's default disposition in the child: a background job (nohup, `make test &`) starts with it
    # ignored, and the Ctrl+C below would never arrive
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                       timeout=120, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert (r.returncode, r.stdout, r.stderr) == (130, "", "error: interrupted (Ctrl+C)\n")
    assert list(tmp_path.iterdir()) == []


def test_the_devices_diagnostics_print_as_warning_lines(capsys, tmp_path, monkeypatch):
    """The exercises show the device's D3D9Warnings as `render` shows diagnostics: one `warning:` line
    each (here: the exercise with SPECULARENABLE left off, its specular colours set for nothing)."""
    from app.device import D3DRS_SPECULARENABLE, FALSE
    from app.exercises.run import run_exercise
    monkeypatch.chdir(tmp_path)

    def setup_without_specular(device, shade):
        blocks.setup(device, shade)
        device.SetRenderState(D3DRS_SPECULARENABLE, FALSE)
    assert run_exercise("blocks", blocks.__doc__, setup_without_specular, blocks.create_blocks, blocks.CAMERA,
                        blocks.render, ["--width", "32", "--height", "24", "--device", "software"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err and all(line.startswith("warning: ") for line in err), err
    assert any("a specular colour is set but SPECULARENABLE is off" in line for line in err), err


# --- the window: the lab's keys and camera drive the exercise's device calls -------------------------

KEYS = ROOT / "tests" / "tools" / "glfw_keys.py"      # presses keys after given frames


def _window(xvfb, tmp_path, steps, *args):
    return subprocess.run([sys.executable, KEYS, json.dumps(steps), "--count-frames", "app.exercises.terrain",
                           "--window", "--width", "160", "--height", "120", *args],
                          env=xvfb, cwd=tmp_path, capture_output=True, text=True, timeout=180)


def _headless(tmp_path, out, *args):
    r = subprocess.run([sys.executable, "-m", "app.exercises.terrain", "-o", out, "--width", "160", "--height", "120",
                        "--device", "software", *args], env=_env(), cwd=tmp_path, capture_output=True, text=True,
                       timeout=180)
    assert r.returncode == 0, r.stderr
    return read_png(tmp_path / out)


def test_window_frame_equals_the_headless_frame(xvfb, tmp_path):
    r = _window(xvfb, tmp_path, {}, "--frames", "3", "-o", "shot.png")
    assert r.returncode == 0, r.stderr
    assert "keys:" in r.stdout and r.stdout.splitlines()[-2:] == ["terrain -> shot.png (160x120)", "3 frames shown"]
    np.testing.assert_array_equal(read_png(tmp_path / "shot.png"), _headless(tmp_path, "ref.png"))


def test_window_keys_become_device_calls(xvfb, tmp_path):
    """M (shade mode: gouraud -> perpixel) becomes SetRenderState(D3DRS_SHADEMODE, D3DSHADE_PERPIXEL_EXT):
    the last frame is the headless --shade perpixel frame; Esc ends the loop before --frames."""
    r = _window(xvfb, tmp_path, {"2": [["key", "KEY_M"]], "4": [["key", "KEY_ESCAPE"]]}, "--frames", "50", "-o", "shot.png")
    assert r.returncode == 0, r.stderr
    assert "shademode = perpixel" in r.stdout and r.stdout.splitlines()[-1] == "4 frames shown"
    expected = _headless(tmp_path, "ref.png", "--shade", "perpixel")
    np.testing.assert_array_equal(read_png(tmp_path / "shot.png"), expected)


TITLES = r"""
import itertools, runpy, sys, time
import glfw

ticks = itertools.count()
time.perf_counter = lambda: next(ticks) * 0.1            # a clock that moves 0.1 s per reading
real_title, titles = glfw.set_window_title, []
glfw.set_window_title = lambda window, title: (titles.append(title), real_title(window, title))[1]
sys.argv = ["app.exercises.blocks", "--window", "--width", "64", "--height", "48", "--frames", "12"]
try:
    runpy.run_module("app.exercises.blocks", run_name="__main__")
finally:
    print("titles:", titles[-1])
"""


def test_window_title_shows_fps_like_the_labs(xvfb, tmp_path):
    """Bug caught: the exercise's title was the state summary only, without the lab's fps."""
    r = subprocess.run([sys.executable, "-c", TITLES], env=xvfb, cwd=tmp_path, capture_output=True, text=True,
                       timeout=180)
    assert r.returncode == 0, r.stderr
    last = r.stdout.splitlines()[-1]
    assert last.startswith("titles: gouraud") and " fps" in last, last
