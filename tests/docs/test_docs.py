"""The scene examples of README.md and docs/ are true: every TOML block loads as a scene file (those
marked `<!-- whole scene -->` also render, with GL and the NumPy reference agreeing, and are not a blank
frame; those marked `<!-- refused: MESSAGE -->` are refused with that message). The Python blocks are
run by tests/test_docs_code.py.

A key renamed in the loader, a default or a message changed breaks a page here before it misleads a
reader.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from app.compare.agreement import agreement
from app.reference import render as reference_render
from app.resources import ASSET_DIR, ROOT
from app.scene import SceneError, load_scene

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"(?:^<!--\s*(?P<mark>[^\n]*?)\s*-->\n)?^```(?P<lang>\w*)[^\n]*\n(?P<body>.*?)^```", re.M | re.S)


def blocks(lang: str):
    out = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for m in BLOCK.finditer(text):
            if m.group("lang") == lang:
                line = text.count("\n", 0, m.start("body")) + 1
                out.append(pytest.param(page, m.group("mark") or "", m.group("body"),
                                        id=f"{page.relative_to(ROOT).as_posix()}:{line}"))
    return out


TOML = blocks("toml")


def test_the_pages_have_examples():
    pages = {p.values[0].name for p in TOML}
    assert {"scene-format.md", "README.md"} <= pages
    assert sum(1 for p in TOML if p.values[1] == "whole scene") >= 5


def scene_file(tmp_path: Path, body: str) -> Path:
    """The block as a scene file in a folder beside the shipped height maps, as the shipped scenes are."""
    (tmp_path / "heightmaps").symlink_to(ASSET_DIR / "heightmaps", target_is_directory=True)
    (tmp_path / "scenes").mkdir()
    path = tmp_path / "scenes" / "example.toml"
    path.write_text(body, encoding="utf-8")
    return path


@pytest.mark.parametrize("page, mark, body", TOML)
def test_toml_example(page, mark, body, tmp_path, renderer):
    path = scene_file(tmp_path, body)
    if mark.startswith("refused:"):
        with pytest.raises(SceneError) as e:
            load_scene(path)
        assert mark.removeprefix("refused:").strip() in str(e.value)
        return
    scene = load_scene(path)
    if mark != "whole scene":
        assert mark == "", f"unknown mark {mark!r}"
        return
    gl, gl_cov, _ = renderer.render_with_coverage(scene)
    ref, ref_cov = reference_render(scene)
    result = agreement(gl, gl_cov, ref, ref_cov)
    assert result["ok"], result
    clear = np.frombuffer(np.uint32(scene.target.clear).tobytes(), np.uint8)[[2, 1, 0, 3]]
    drawn = np.any(gl != clear, axis=2)
    assert drawn.sum() >= 0.05 * drawn.size, "the example draws (almost) nothing"
    assert len(np.unique(gl.reshape(-1, 4), axis=0)) > 2, "the example is flat: one colour and the clear"


def test_device_api_page_names_every_public_name_and_method():
    """A name exported by app.device, or a Device method, that docs/device-api.md never mentions."""
    import app.device as d3d9
    text = (ROOT / "docs" / "device-api.md").read_text(encoding="utf-8")
    methods = [n for n in vars(d3d9.Device) if not n.startswith("_")]
    missing = [n for n in [*d3d9.__all__, *methods] if not re.search(rf"(?<![\w]){re.escape(n)}(?![\w])", text)]
    assert not missing, f"docs/device-api.md does not mention {', '.join(missing)}"
