"""`glsl --target es300`: the GLSL ES 3.00 a porter to WebGL2 or OpenGL ES gets, checked by Khronos'
reference compiler (glslangValidator, Debian's glslang-tools), not by our own GL driver: every shipped
scene's variants, each pair linked as one program (so the stages' varyings agree)."""
from __future__ import annotations

import shutil
import subprocess

import pytest

from app.gl.export import export_glsl
from app.gl.variants import GLSL_VERSION, retarget
from app.resources import ROOT
from app.scene import load_scene

SCENES = sorted((ROOT / "assets" / "scenes").rglob("*.toml"))
GLSLANG = shutil.which("glslangValidator")
needs_glslang = pytest.mark.skipif(GLSLANG is None, reason="glslangValidator not installed "
                                                           "(Debian: apt-get install glslang-tools)")


def glslang(*files) -> subprocess.CompletedProcess:
    """Compile and link (-l) the files as GLSL ES (their #version says so): the stage from the suffix."""
    return subprocess.run([GLSLANG, "-l", *map(str, files)], capture_output=True, text=True, timeout=60)


@needs_glslang
@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_shipped_scene_exports_glsl_es_that_glslang_accepts(renderer, tmp_path, path):
    """Catches GLSL that only a desktop driver accepts (an implicit int->float conversion, a missing
    precision: a GLSL ES fragment stage has no default float precision), a version line left at 330 (the
    first line is checked), and stages whose in/out varyings disagree (linked as one program)."""
    export = export_glsl(renderer, load_scene(path), target="es300")
    assert export.manifest["glsl"] == "#version 300 es"
    for name, text in export.files.items():
        assert text.startswith("#version 300 es\nprecision highp float;\nprecision highp int;\n// variant: ")
        (tmp_path / name).write_text(text)
    for variant in export.manifest["variants"]:
        vs, fs = (tmp_path / variant["files"][s] for s in ("vertex", "fragment"))
        done = glslang(vs, fs)
        assert done.returncode == 0, f"{variant['label']}:\n{done.stdout}{done.stderr}"


@needs_glslang
def test_glslang_rejects_es_without_the_precision_lines(renderer, tmp_path):
    """The check above can fail: the same fragment stage with only the version line changed (no
    precision) is refused, so passing means the precision lines are there and needed."""
    export = export_glsl(renderer, load_scene(ROOT / "assets" / "scenes" / "lights" / "spot.toml"))
    frag = export.files["v1.frag"]
    assert frag.startswith(GLSL_VERSION + "\n")
    bare = tmp_path / "bare.frag"
    bare.write_text(frag.replace(GLSL_VERSION, "#version 300 es", 1))
    assert glslang(bare).returncode != 0
    good = tmp_path / "good.frag"
    good.write_text(retarget(frag, "es300"))
    assert glslang(good).returncode == 0


def test_retarget_refuses_what_is_not_an_assembled_stage():
    """Catches retarget prepending a second #version to a source it did not recognise."""
    with pytest.raises(ValueError, match="not an assembled stage"):
        retarget("#version 450\nvoid main() {}\n", "es300")
