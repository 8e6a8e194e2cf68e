"""One real `python -m app COMMAND` process per command: what a shell or a CI script sees (exit status,
stdout, one stderr line, files on disk). Everything else about the commands is tested in process
through app.cli.main (tests/cli/test_*_command.py); `bench --quick` runs as a process in tests/bench,
and `lab` needs a display (tests/lab starts Xvfb for it)."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from app.files import read_png, write_png
from app.resources import ROOT

SCENE = ROOT / "assets" / "scenes" / "lights" / "point.toml"


def run(*args):
    p = subprocess.run([sys.executable, "-m", "app", *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    return p.returncode, p.stdout, p.stderr


def test_render(tmp_path):
    out = tmp_path / "point.png"
    rc, stdout, stderr = run("render", SCENE, "-o", out, "--width", 64, "--height", 48, "--device", "software")
    assert (rc, stderr) == (0, "")
    assert f"-> {out} (64x48)" in stdout
    img = read_png(out)
    assert img.shape == (48, 64, 4) and len(np.unique(img.reshape(-1, 4), axis=0)) > 10


def test_shots_reports_a_bad_scene_and_renders_the_rest(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[material]\npower = 'high'\n")
    rc, stdout, stderr = run("shots", SCENE, bad, "-o", tmp_path / "out", "--width", 32, "--height", 24)
    assert rc == 1
    assert stderr.splitlines() == [f"[2/2] error: {bad}: [material] power: must be a number, got a string"]
    assert "1 of 2 scenes rendered" in stdout
    assert read_png(tmp_path / "out" / "lights" / "point.png").shape == (24, 32, 4)


def test_reference(tmp_path):
    out = tmp_path / "ref.png"
    rc, stdout, stderr = run("reference", SCENE, "-o", out, "--width", 32, "--height", 24)
    assert (rc, stderr) == (0, "") and "reference" in stdout
    assert read_png(out).shape == (24, 32, 4)


def test_check_json():
    rc, stdout, stderr = run("check", SCENE, "--json", "--width", 64, "--height", 48, "--device", "software")
    assert (rc, stderr) == (0, "")
    result = json.loads(stdout)               # exactly one JSON document on stdout
    assert result["ok"] is True and result["pixels"] > 100


def test_diff_mismatch(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    img = np.full((4, 5, 4), 100, np.uint8)
    write_png(b, img)
    img[1, 2, 0] += 3
    write_png(a, img)
    assert run("diff", a, b) == (1, "max difference: 3, differing pixels: 1\n", "")


def test_explain():
    rc, stdout, stderr = run("explain", SCENE)
    assert (rc, stderr) == (0, "")
    assert stdout.startswith(f"scene: {SCENE}") and "#define LIGHT_CALLS point_light(LIGHT0, P, N, E, s);" in stdout
