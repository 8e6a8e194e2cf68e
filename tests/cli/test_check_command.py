"""`check SCENE` and `reference SCENE`: the text and the JSON shape CI reads, exit 1 outside the
tolerance, exit 2 without a traceback on bad scenes, the reference PNG. Whether GL and the reference agree
on every shipped scene: tests/compare/test_agreement.py; the tolerance's edges: the same file."""
from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from app.cli import check
from app.files import read_png
from app.reference import render
from app.scene import load_scene

KEYS = {"pixels", "coverage_mismatch", "max_diff", "over_1lsb", "gl_ms", "reference_ms"}


def test_check_text_says_ok(cli, lit_scene):
    code, out, err = cli("check", lit_scene, "--backend", "egl")
    assert (code, err) == (0, ""), out + err
    assert out.startswith(f"{lit_scene} (96x64, ") and "pixels compared" in out and out.rstrip().endswith(": OK")


def test_check_json_is_one_object_with_the_agreement(cli, lit_scene):
    code, out, err = cli("check", lit_scene, "--json", "--width", "80", "--height", "60")
    assert code == 0, out + err
    result = json.loads(out)          # exactly one JSON document on stdout
    assert isinstance(result, dict) and KEYS <= set(result)
    assert result["width"] == 80 and result["height"] == 60
    assert result["pixels"] > 1000 and result["coverage_mismatch"] == 0
    assert result["max_diff"] <= 1 and result["over_1lsb"] == 0
    assert result["gl_ms"] > 0 and result["reference_ms"] > 0 and result["ok"] is True


def test_bad_scene_exits_2_without_a_traceback(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[material]\ndiffuse = [1.0, 2.0]\n")
    for cmd in (["check", bad], ["check", bad, "--json"], ["reference", bad, "-o", tmp_path / "x.png"],
                ["check", tmp_path / "missing.toml"]):
        code, out, err = cli(*cmd)
        assert code == 2, (cmd, out, err)
        assert err.startswith("error: ") and "Traceback" not in err and err.count("\n") == 1
        assert out == ""
    assert not (tmp_path / "x.png").exists()


def test_reference_writes_the_reference_png(cli, lit_scene, tmp_path):
    out_png = tmp_path / "ref.png"
    code, out, err = cli("reference", lit_scene, "-o", out_png, "--width", "48", "--height", "32")
    assert code == 0, err
    img = read_png(out_png)
    expected, _ = render(load_scene(lit_scene).with_size(48, 32))
    assert img.shape == (32, 48, 4) and np.array_equal(img, expected)


def test_reference_refuses_a_missing_output_folder(cli, lit_scene, tmp_path):
    code, out, err = cli("reference", lit_scene, "-o", tmp_path / "nope" / "ref.png")
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_check_exits_1_outside_tolerance(lit_scene, monkeypatch, capsys):
    import app.reference as reference

    def shifted(scene, *args, **kwargs):
        img, cov = render(scene, *args, **kwargs)
        return np.roll(img, 3, axis=1), np.roll(cov, 3, axis=1)
    monkeypatch.setattr(reference, "render", shifted)
    args = argparse.Namespace(scene=str(lit_scene), json=True, width=None, height=None, backend="egl",
                              device="auto")
    assert check.cmd_check(args) == 1
    result = json.loads(capsys.readouterr().out)
    assert result["ok"] is False and result["coverage_mismatch"] > 0
