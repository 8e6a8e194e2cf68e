"""`python -m app check` and `reference`: the GL renderer agrees with the NumPy reference on scenes,
the JSON shape CI reads, the tolerance's edges, and exit code 2 without a traceback on bad scenes."""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np
import pytest

from app.cli import check
from app.compare.agreement import agreement
from app.files import read_png
from app.reference import render
from app.scene import load_scene

from app.resources import ROOT
KEYS = {"pixels", "coverage_mismatch", "max_diff", "over_1lsb", "gl_ms", "reference_ms"}

LIT_SCENE = """
[target]
width = 96
height = 64
clear = 0xFF203040
[render_state]
ambient = 0x00101010
specularenable = true
cullmode = "none"
[material]
diffuse = [1.0, 1.0, 1.0, 1.0]
ambient = [1.0, 1.0, 1.0, 1.0]
specular = [0.5, 0.5, 0.5, 1.0]
power = 8.0
[[light]]
type = "point"
diffuse = [1.0, 0.8, 0.6, 1.0]
specular = [1.0, 1.0, 1.0, 1.0]
position = [0.3, 0.4, -1.0]
range = 10.0
attenuation0 = 0.5
attenuation1 = 0.2
[[draw]]
primitive = "trianglestrip"
fvf = "xyz|normal|diffuse"
positions = [[-0.9, -0.8, 0.5], [-0.7, 0.9, 0.3], [0.8, -0.9, 0.7], [0.9, 0.8, 0.4]]
normals = [[0.0, 0.0, -1.0], [0.3, 0.0, -1.0], [0.0, 0.3, -1.0], [-0.2, -0.2, -1.0]]
diffuse = [0xFFFF8040, 0xFF40FF80, 0xFF8040FF, 0xFFFFFFFF]
[[draw]]
fvf = "xyz|diffuse"
positions = [[-0.5, -0.5, 0.2], [0.0, 0.6, 0.6], [0.6, -0.4, 0.9]]
diffuse = [0xFFFF0000, 0xFF00FF00, 0xFF0000FF]
[draw.render_state]
lighting = false
shademode = "flat"
"""


def app_cli(*args):
    p = subprocess.run([sys.executable, "-m", "app", *map(str, args)], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    return p.returncode, p.stdout, p.stderr


@pytest.fixture
def lit_scene(tmp_path):
    path = tmp_path / "lit.toml"
    path.write_text(LIT_SCENE)
    return path


def test_check_agrees_on_a_lit_scene(lit_scene):
    code, out, err = app_cli("check", lit_scene, "--backend", "egl")
    assert code == 0, out + err
    assert "OK" in out and "pixels compared" in out


def test_check_json_is_one_object_with_the_agreement(lit_scene):
    code, out, err = app_cli("check", lit_scene, "--json", "--width", "80", "--height", "60")
    assert code == 0, out + err
    result = json.loads(out)          # exactly one JSON document on stdout
    assert isinstance(result, dict) and KEYS <= set(result)
    assert result["width"] == 80 and result["height"] == 60
    assert result["pixels"] > 1000 and result["coverage_mismatch"] == 0
    assert result["max_diff"] <= 1 and result["over_1lsb"] == 0
    assert result["gl_ms"] > 0 and result["reference_ms"] > 0 and result["ok"] is True


@pytest.mark.parametrize("scene", ["lab/terrain_gouraud.toml"])   # every scene: tests/test_agreement.py
def test_check_agrees_on_the_lab_scenes(scene):
    path = ROOT / "assets" / "scenes" / scene
    if not path.is_file():
        pytest.skip(f"{scene} not in this checkout")
    code, out, err = app_cli("check", path, "--json", "--width", "320", "--height", "240")
    result = json.loads(out)
    assert code == 0 and result["ok"], result
    assert result["coverage_mismatch"] <= 7 and result["over_1lsb"] <= result["pixels"] // 1000


def test_bad_scene_exits_2_without_a_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[material]\ndiffuse = [1.0, 2.0]\n")
    for cmd in (["check", bad], ["check", bad, "--json"], ["reference", bad, "-o", tmp_path / "x.png"],
                ["check", tmp_path / "missing.toml"]):
        code, out, err = app_cli(*cmd)
        assert code == 2, (cmd, out, err)
        assert err.startswith("error: ") and "Traceback" not in err and err.count("\n") == 1
        assert out == ""
    assert not (tmp_path / "x.png").exists()


def test_reference_writes_the_reference_png(lit_scene, tmp_path):
    out_png = tmp_path / "ref.png"
    code, out, err = app_cli("reference", lit_scene, "-o", out_png, "--width", "48", "--height", "32")
    assert code == 0, err
    img = read_png(out_png)
    expected, _ = render(load_scene(lit_scene).with_size(48, 32))
    assert img.shape == (32, 48, 4) and np.array_equal(img, expected)


def test_reference_refuses_a_missing_output_folder(lit_scene, tmp_path):
    code, out, err = app_cli("reference", lit_scene, "-o", tmp_path / "nope" / "ref.png")
    assert code == 2 and err.startswith("error: ") and "Traceback" not in err


# --- the tolerance ------------------------------------------------------------------------------------

def frames(h=100, w=100):
    img = np.full((h, w, 4), 100, np.uint8)
    cov = np.ones((h, w), bool)
    return img, cov, img.copy(), cov.copy()


def test_agreement_limits():
    gl, gcov, ref, rcov = frames()            # 10000 pixels: coverage limit 1, LSB limit 10
    assert agreement(gl, gcov, ref, rcov)["ok"]
    ref[0, :20, 0] += 1                         # 1 LSB is always fine
    r = agreement(gl, gcov, ref, rcov)
    assert r["ok"] and r["max_diff"] == 1 and r["over_1lsb"] == 0
    ref[1, :10, 2] += 2                         # 10 pixels over 1 LSB: at the limit
    r = agreement(gl, gcov, ref, rcov)
    assert r["ok"] and r["over_1lsb"] == 10 and r["max_diff"] == 2
    ref[2, 0, 1] = 0                            # the 11th
    r = agreement(gl, gcov, ref, rcov)
    assert not r["ok"] and r["over_1lsb"] == 11 and r["max_diff"] == 100


def test_coverage_limit():
    gl, gcov, ref, rcov = frames()
    rcov[5, 5] = False
    r = agreement(gl, gcov, ref, rcov)
    assert r["ok"] and r["coverage_mismatch"] == 1 and r["pixels"] == 9999
    gcov[6, 6] = False
    r = agreement(gl, gcov, ref, rcov)
    assert not r["ok"] and r["coverage_mismatch"] == 2


def test_gl_coverage_from_two_clears(renderer, lit_scene):
    sc = load_scene(lit_scene)
    img, cov, ms = renderer.render_with_coverage(sc)
    _, ref_cov = render(sc)
    assert ms > 0 and cov.any() and not cov.all()
    assert np.array_equal(cov, ref_cov)
    clear = np.array([0x20, 0x30, 0x40, 0xFF], np.uint8)
    assert np.all(img[~cov] == clear)


def test_check_exits_1_outside_tolerance(lit_scene, monkeypatch, capsys):
    import app.reference as reference

    def shifted(scene, draws=None):
        img, cov = render(scene, draws)
        return np.roll(img, 3, axis=1), np.roll(cov, 3, axis=1)
    monkeypatch.setattr(reference, "render", shifted)
    args = argparse.Namespace(scene=str(lit_scene), json=True, width=None, height=None, backend="egl",
                              device="auto")
    assert check.cmd_check(args) == 1
    result = json.loads(capsys.readouterr().out)
    assert result["ok"] is False and result["coverage_mismatch"] > 0
