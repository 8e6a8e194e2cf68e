"""`glsl SCENE -o DIR`: the files it writes, and every way it refuses (one line, exit 2 or 3, nothing
written, no input overwritten). What the files hold is checked by replaying them: tests/gl/test_export.py."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from app.resources import ROOT

STRIP_FAN = ROOT / "assets" / "scenes" / "states" / "unlit_strip_fan.toml"    # 3 draws, 3 variants


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def test_glsl_writes_two_files_per_variant_and_variants_json(cli, tmp_path):
    """Catches a missing or misnamed file, a variant or draw left out of variants.json, a draw listed
    twice, and a size option that does not reach the target."""
    out = tmp_path / "a" / "b"                                  # parents created too
    rc, stdout, err = cli("glsl", STRIP_FAN, "-o", out, "--backend", "egl", "--width", 80, "--height", 60)
    assert (rc, err) == (0, "")
    names = ["v1.vert", "v1.frag", "v2.vert", "v2.frag", "v3.vert", "v3.frag"]
    assert stdout == f"{STRIP_FAN} -> {out}: 3 variants ({', '.join(names)}), 3 draws, variants.json\n"
    assert sorted(p.name for p in out.iterdir()) == sorted(names + ["variants.json"])   # no temporaries
    manifest = json.loads((out / "variants.json").read_text())
    assert manifest["scene"] == str(STRIP_FAN)
    assert (manifest["target"]["width"], manifest["target"]["height"]) == (80, 60)
    assert manifest["target"]["clear_color"] == "0xFF404040"
    assert [v["id"] for v in manifest["variants"]] == ["v1", "v2", "v3"]
    assert [v["draws"] for v in manifest["variants"]] == [[0], [1], [2]]
    assert [d["variant"] for d in manifest["draws"]] == ["v1", "v2", "v3"]
    assert [d["primitive"] for d in manifest["draws"]] == ["trianglestrip", "trianglefan", "trianglelist"]
    for v in manifest["variants"]:
        for f in v["files"].values():
            assert (out / f).read_text().startswith("#version 330 core\n// variant: " + v["label"] + "\n")
    # the fan's D3DCOLORs: two BGRA byte quads after the three floats of the position
    fan = manifest["variants"][1]
    assert fan["stride"] == 20
    assert [(a["name"], a["type"], a["normalized"], a["offset"]) for a in fan["attributes"]] == [
        ("in_position", "GL_FLOAT", False, 0), ("in_diffuse", "GL_UNSIGNED_BYTE", True, 12),
        ("in_specular", "GL_UNSIGNED_BYTE", True, 16)]
    # again into the same folder: replaced, not refused
    rc, _, err = cli("glsl", STRIP_FAN, "-o", out, "--backend", "egl")
    assert (rc, err) == (0, "") and json.loads((out / "variants.json").read_text())["target"]["width"] == 160


def test_a_bad_scene_is_one_line_exit_2_and_writes_nothing(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[target]\nwidht = 64\n")
    rc, stdout, err = cli("glsl", bad, "-o", tmp_path / "out")
    assert (rc, stdout) == (2, "")
    assert one_error_line(err).startswith(f"error: {bad}: [target] widht")
    assert not (tmp_path / "out").exists()


def test_an_output_folder_that_is_the_scene_is_refused(cli, tmp_path):
    """Catches -o pointing at the scene file being taken as a folder to write into (or over)."""
    scene = tmp_path / "scene.toml"
    scene.write_bytes(STRIP_FAN.read_bytes())
    rc, _, err = cli("glsl", scene, "-o", scene)
    assert rc == 2 and one_error_line(err) == (f"error: {scene}: is the input {scene}; give a folder for the "
                                               "GLSL files")
    assert scene.read_bytes() == STRIP_FAN.read_bytes()
    other = tmp_path / "file"
    other.write_text("x")
    rc, _, err = cli("glsl", scene, "-o", other)
    assert rc == 2 and one_error_line(err) == f"error: {other}: is not a folder; give a folder for the GLSL files"
    assert other.read_text() == "x"


@pytest.mark.parametrize("name", ["variants.json", "v1.vert"])
def test_an_output_file_that_is_an_input_is_refused_and_kept(cli, tmp_path, name):
    """Catches the manifest (checked before the context opens) or a shader file (known only once the frame
    is planned) replacing the scene: here the scene itself lives in the output folder under that name."""
    out = tmp_path / "out"
    out.mkdir()
    scene = out / name
    scene.write_bytes(STRIP_FAN.read_bytes())
    rc, _, err = cli("glsl", scene, "-o", out, "--backend", "egl")
    assert rc == 2 and one_error_line(err).startswith(f"error: {scene}: is the input {scene}")
    assert scene.read_bytes() == STRIP_FAN.read_bytes()
    assert [p.name for p in out.iterdir()] == [name]                     # nothing else written


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only folder")
def test_an_unwritable_output_folder_is_refused(cli, tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o555)
    try:
        rc, _, err = cli("glsl", STRIP_FAN, "-o", out)
        assert rc == 2 and "is not writable" in one_error_line(err)
    finally:
        out.chmod(0o755)


def test_no_context_is_one_line_exit_3_and_writes_no_file(tmp_path):
    """No EGL vendor at all (a machine without Mesa's EGL): exit 3, one line, no file in the folder."""
    env = dict(os.environ, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "app", "glsl", str(STRIP_FAN), "-o", str(out), "--backend", "egl"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120, env=env)
    assert p.returncode == 3 and "no headless OpenGL 3.3 context" in one_error_line(p.stderr)
    assert list(out.iterdir()) == []


def test_target_es300_writes_the_same_variants_as_glsl_es(cli, tmp_path):
    """Catches --target reaching only the files or only variants.json, an ES export that picks other
    variants than the desktop one, and a changed default (330 stays the default)."""
    rc, _, err = cli("glsl", STRIP_FAN, "-o", tmp_path / "gl", "--backend", "egl")
    assert (rc, err) == (0, "")
    rc, _, err = cli("glsl", STRIP_FAN, "-o", tmp_path / "es", "--backend", "egl", "--target", "es300")
    assert (rc, err) == (0, "")
    gl, es = (json.loads((tmp_path / d / "variants.json").read_text()) for d in ("gl", "es"))
    assert (gl["glsl"], es["glsl"]) == ("#version 330 core", "#version 300 es")
    assert gl["variants"] == es["variants"] and gl["draws"] == es["draws"]
    for v in es["variants"]:
        for f in v["files"].values():
            desktop, ported = ((tmp_path / d / f).read_text() for d in ("gl", "es"))
            assert desktop.startswith("#version 330 core\n")
            assert ported == desktop.replace("#version 330 core\n", "#version 300 es\nprecision highp float;\n"
                                                                     "precision highp int;\n", 1)
    rc, _, err = cli("glsl", STRIP_FAN, "-o", tmp_path / "x", "--target", "es")
    assert rc == 2 and "invalid choice: 'es'" in err
