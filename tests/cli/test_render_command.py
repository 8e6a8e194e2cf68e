"""`render` and `shots` in process: the PNG they write, one-line argument errors (exit 2), outputs they
refuse before rendering, and the command list. Bad scenes through them: tests/scene/test_scene_validation.py;
their warnings: tests/diagnostics/test_diagnostics.py."""
from __future__ import annotations

import pytest
from PIL import Image
import numpy as np

from app.resources import ROOT

TERRAIN = ROOT / "assets" / "scenes" / "lab" / "terrain_gouraud.toml"


def test_render_writes_an_rgba_png_atomically(cli, tmp_path):
    out = tmp_path / "t.png"
    rc, stdout, stderr = cli("render", TERRAIN, "-o", out, "--width", 160, "--height", 120, "--backend", "egl")
    assert (rc, stderr) == (0, "") and stdout == f"{TERRAIN} -> {out} (160x120)\n"
    with Image.open(out) as im:
        assert im.mode == "RGBA" and im.size == (160, 120)
        img = np.asarray(im)
    # top row is sky (the clear colour 0xFF303848), bottom row is lit terrain
    assert tuple(img[0, 80]) == (0x30, 0x38, 0x48, 0xFF)
    assert tuple(img[-1, 80]) != (0x30, 0x38, 0x48, 0xFF)
    assert [p.name for p in tmp_path.iterdir()] == ["t.png"]       # the temporary file was renamed away


def test_help_lists_every_command(cli):
    rc, out, _ = cli("--help")
    assert rc == 0
    for cmd in ("render", "shots", "reference", "check", "glsl", "web", "diff", "explain", "lab", "bench"):
        assert f"    {cmd} " in out or f"    {cmd}\n" in out, cmd


@pytest.mark.parametrize("args, fragment", [
    (("render", TERRAIN, "-o", "out.png", "--device", "fastest"), "argument --device: must be auto, software"),
    (("render", TERRAIN), "the following arguments are required: -o/--output"),
    (("render", TERRAIN, "-o", "out.png", "--width", "0"), "argument --width: must be in 1..16384"),
    (("shots", "-o", "out", "--height", "x"), "argument --height: must be an integer"),
])
def test_argument_errors_are_one_line_exit_2(cli, args, fragment):
    rc, out, err = cli(*args)
    assert (rc, out) == (2, "")
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], err


def test_render_refuses_a_folder_as_output_before_rendering(cli, tmp_path):
    rc, _, err = cli("render", TERRAIN, "-o", tmp_path)
    assert (rc, err) == (2, f"error: {tmp_path}: is a folder; give a file name for the output\n")


def test_shots_refuses_two_scenes_with_one_output(cli, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for d in "ab":
        (tmp_path / d / "x.toml").write_text("[target]\nwidth = 8\nheight = 8\n")
    rc, _, err = cli("shots", tmp_path / "a" / "x.toml", tmp_path / "b" / "x.toml", "-o", tmp_path / "out")
    assert rc == 2 and "would overwrite the output of" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()        # refused before anything, the folder included


LOST_LIGHT = """
[target]
width = 8
height = 8
clear = 0xFF303848
[transform]             # z to w and w to z: the light's direction (0, 0, 1) has nothing left in view space
view = [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0], [0, 0, 1.0, 0]]
[render_state]
cullmode = "none"
[material]
diffuse = [1.0, 1.0, 1.0, 1.0]
ambient = [1.0, 1.0, 1.0, 1.0]
[[light]]
type = "directional"
diffuse = [0.9, 0.9, 0.9, 1.0]
ambient = [0.25098039215686274, 0.25098039215686274, 0.25098039215686274, 1.0]
direction = [0.0, 0.0, 1.0]
[[draw]]
fvf = "xyz|normal"
positions = [[-4.0, -4.0, 2.0], [-4.0, 12.0, 2.0], [12.0, -4.0, 2.0]]
normals = [[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]
"""


def test_a_light_that_view_turns_degenerate_renders_with_a_warning(cli, tmp_path):
    """Bug caught: the loader refused the file ("has no direction left") that the device accepted call by
    call, so a saved frame could not be rendered. D3D9 lights it with L = 0: its ambient only, 0x40 = 64
    (its diffuse 0.9 would add 230), in render, reference and process alike."""
    scene = tmp_path / "lost.toml"
    scene.write_text(LOST_LIGHT)
    for command in ("render", "reference"):
        out = tmp_path / f"{command}.png"
        rc, _, err = cli(command, scene, "-o", out, *(("--backend", "egl") if command == "render" else ()))
        assert rc == 0, err
        assert "light[0]: the directional light's direction (0, 0, 1) becomes zero or overflows" in err, err
        with Image.open(out) as im:
            assert tuple(np.asarray(im)[4, 4]) == (64, 64, 64, 255), command
    rc, out, err = cli("process", scene, "--json", "--backend", "egl")
    assert rc == 0, err
    assert {v["diffuse"] for v in __import__("json").loads(out)["draws"][0]["vertices"]} == {"0xFF404040"}
    rc, out, err = cli("explain", scene)
    assert rc == 0 and "light[0] -> slot 0: directional (its direction is lost in view space: ambient only)" in out
    # GL's own fixed function (the legacy path) gets the light as ambient only, never a zero direction
    out = tmp_path / "legacy.png"
    rc, _, err = cli("render", scene, "-o", out, "--path", "legacy", "-q")
    assert rc == 0, err
    with Image.open(out) as im:
        assert tuple(np.asarray(im)[4, 4]) == (64, 64, 64, 255)


def _magic(path) -> bytes:
    return path.read_bytes()[:3]


PNG_MAGIC, JPEG_MAGIC = b"\x89PN", b"\xff\xd8\xff"


@pytest.mark.parametrize("command", ("render", "reference"))
def test_an_image_output_holds_the_format_its_name_promises(cli, tmp_path, command):
    """Bug caught: `render -o x.jpg` wrote PNG bytes under a .jpg name (a viewer or a web page that
    trusts the suffix fails on it). .jpg/.jpeg get RGB JPEG, .png PNG; the JPEG is the PNG's colours
    within JPEG's loss."""
    small = ("--width", 64, "--height", 48)
    for name, magic in (("x.png", PNG_MAGIC), ("x.jpg", JPEG_MAGIC), ("x.JPEG", JPEG_MAGIC)):
        rc, _, err = cli(command, TERRAIN, "-o", tmp_path / name, *small)
        assert rc == 0, err
        assert _magic(tmp_path / name) == magic, name
    with Image.open(tmp_path / "x.png") as a, Image.open(tmp_path / "x.jpg") as b:
        assert b.mode == "RGB"
        diff = np.abs(np.asarray(a)[..., :3].astype(int) - np.asarray(b).astype(int))
        assert diff.mean() < 8                    # measured 5.2 at 64x48; swapped channels give tens


@pytest.mark.parametrize("command", ("render", "reference", "diff"))
@pytest.mark.parametrize("name", ("x.bmp", "x", "x.webp"))
def test_other_image_suffixes_are_refused_before_any_work(cli, tmp_path, command, name):
    missing = tmp_path / "missing.toml"          # refused before the inputs are even read
    args = (command, missing, missing, "-o", tmp_path / name) if command == "diff" else (
        command, missing, "-o", tmp_path / name)
    rc, out, err = cli(*args)
    suffix = name[1:] if name.startswith("x.") else ""
    assert (rc, out) == (2, "")
    assert err == (f"error: -o {tmp_path / name}: cannot write a {suffix or 'suffix-less'} image; the name must "
                   "end in .png, .jpg, .jpeg (PNG as `render` writes it, or RGB JPEG)\n"), err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_diff_writes_a_jpeg_heat_map_under_a_jpg_name(cli, tmp_path):
    from app.files import write_png
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    write_png(a, np.zeros((4, 6, 4), np.uint8))
    write_png(b, np.zeros((4, 6, 4), np.uint8))
    assert cli("diff", a, b, "-o", tmp_path / "d.jpg")[0] == 0
    assert _magic(tmp_path / "d.jpg") == JPEG_MAGIC
