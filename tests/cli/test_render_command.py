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
    assert (rc, err) == (2, f"error: {tmp_path}: is a folder; give a file name for the PNG\n")


def test_shots_refuses_two_scenes_with_one_output(cli, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for d in "ab":
        (tmp_path / d / "x.toml").write_text("[target]\nwidth = 8\nheight = 8\n")
    rc, _, err = cli("shots", tmp_path / "a" / "x.toml", tmp_path / "b" / "x.toml", "-o", tmp_path / "out")
    assert rc == 2 and "would overwrite the output of" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()        # refused before anything, the folder included
