"""`web SCENE -o OUT.html`: the file it writes, and every way it refuses: what `render` refuses in the same
words, exit 2, one line, nothing written, no input overwritten. What the page draws is checked in a real
browser (tests/web/)."""
from __future__ import annotations

import json
import re
import shutil

import pytest

from app.resources import ROOT

SCENES = ROOT / "assets" / "scenes"
STRIP_FAN = SCENES / "states" / "unlit_strip_fan.toml"


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def page_data(html: str) -> dict:
    m = re.search(r'<script type="application/json" id="scene-data">(.*?)</script>', html, re.S)
    return json.loads(m.group(1))


def test_web_writes_one_page_atomically(cli, tmp_path):
    """Catches a missing or half-written page, a temporary file left beside it, a size option that does
    not reach the page, and a summary line that names the wrong file."""
    out = tmp_path / "page.html"
    rc, stdout, err = cli("web", STRIP_FAN, "-o", out, "--width", 80, "--height", 60)
    assert (rc, err) == (0, "")
    size = out.stat().st_size
    assert stdout == f"{STRIP_FAN} -> {out} (80x60, {size / 2**20:.2f} MiB)\n"
    assert [p.name for p in tmp_path.iterdir()] == ["page.html"]
    html = out.read_text(encoding="utf-8")
    assert html.startswith("<!doctype html>") and html.rstrip().endswith("</html>")
    data = page_data(html)
    assert (data["width"], data["height"], data["scene"]) == (80, 60, "unlit_strip_fan")
    assert len(data["meshes"]) == 3 and data["config"] in data["configs"]


def test_the_shipped_pages_stay_small(tmp_path, cli):
    """Catches the page's data growing past what a class's link should carry (measured: 0.1 to 2.3 MiB;
    the terrain's meshes for every grid size and the four terrain blocks are the bulk)."""
    for path in [SCENES / "lab" / "blocks_perpixel.toml", SCENES / "lab" / "terrain_gouraud.toml"]:
        out = tmp_path / f"{path.stem}.html"
        rc, _, err = cli("web", path, "-o", out, "-q")
        assert (rc, err) == (0, "")
        assert out.stat().st_size < 4 * 2**20, path


@pytest.mark.parametrize("text, where", [
    ("[target]\nwidht = 64\n", "[target] widht"),
    ("[[draw]]\nfvf = \"xyz|normal\"\npositions = [[0, 0, 0]]\n", "[draw"),
])
def test_a_bad_scene_is_refused_in_renders_words(cli, tmp_path, text, where):
    """Catches `web` checking scenes on its own (other words, another exit code, a traceback) instead of
    with the loader `render` uses, and a page written for a scene `render` refuses."""
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    rc_r, _, err_r = cli("render", bad, "-o", tmp_path / "x.png")
    rc_w, out_w, err_w = cli("web", bad, "-o", tmp_path / "x.html")
    assert (rc_w, out_w) == (rc_r, "") == (2, "")
    assert one_error_line(err_w) == one_error_line(err_r) and where in err_w
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_an_output_that_is_an_input_is_refused_and_kept(cli, tmp_path):
    """Catches the page written over the scene file or over its height map image (both inputs), and an
    output folder taken as a file; the words are render's (render refuses a .toml name by its suffix
    before it could call it an input, so the scene's own refusal is checked by its words)."""
    folder = tmp_path / "scenes" / "lab"
    shutil.copytree(SCENES / "lab", folder)
    shutil.copytree(ROOT / "assets" / "heightmaps", tmp_path / "heightmaps")
    scene = folder / "heightmap_gouraud.toml"
    image = tmp_path / "heightmaps" / "island.png"
    before = scene.read_bytes(), image.read_bytes()
    rc, _, err = cli("web", scene, "-o", scene)
    assert rc == 2 and one_error_line(err).startswith(f"error: {scene}: is the input {scene};")
    for out in (image, folder):
        rc_r, _, err_r = cli("render", scene, "-o", out)
        rc_w, _, err_w = cli("web", scene, "-o", out)
        assert rc_w == rc_r == 2 and one_error_line(err_w) == one_error_line(err_r), out
    assert (scene.read_bytes(), image.read_bytes()) == before


def test_a_missing_output_folder_is_refused(cli, tmp_path):
    rc, _, err = cli("web", STRIP_FAN, "-o", tmp_path / "no" / "page.html")
    assert rc == 2 and one_error_line(err) == (f"error: {tmp_path / 'no' / 'page.html'}: output folder "
                                               f"{tmp_path / 'no'} does not exist")


def test_a_page_over_the_limit_is_refused_in_one_line(cli, tmp_path, monkeypatch):
    """Catches a page of any size written (the limit is 64 MiB; lowered here so a shipped scene passes
    it) and a refusal that leaves a partial file."""
    import app.web.page as page
    monkeypatch.setattr(page, "MAX_PAGE_BYTES", 200_000)
    out = tmp_path / "page.html"
    rc, _, err = cli("web", SCENES / "lab" / "terrain_gouraud.toml", "-o", out, "-q")
    line = one_error_line(err)
    assert rc == 2 and line.startswith(f"error: {SCENES / 'lab' / 'terrain_gouraud.toml'}: the page would be over "
                                       "0.190735 MiB in vertex and index data alone")
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(page, "MAX_PAGE_BYTES", 1_300_000)     # the meshes fit (1.2 MB), the page does not
    rc, _, err = cli("web", SCENES / "lab" / "terrain_gouraud.toml", "-o", out, "-q")
    assert rc == 2 and re.search(r"the page would be 1\.\d MiB, over 1\.23978 MiB;", one_error_line(err))
    assert list(tmp_path.iterdir()) == []


def test_a_fill_mode_webgl2_cannot_draw_is_refused(cli, tmp_path):
    """WebGL2 has no glPolygonMode: catches a wireframe scene drawn solid without a word."""
    scene = tmp_path / "wire.toml"
    scene.write_text(STRIP_FAN.read_text() + '\n[render_state]\nfillmode = "wireframe"\n'
                     if "[render_state]" not in STRIP_FAN.read_text() else
                     STRIP_FAN.read_text().replace("[render_state]\n", '[render_state]\nfillmode = "wireframe"\n', 1))
    rc, _, err = cli("web", scene, "-o", tmp_path / "wire.html")
    assert rc == 2 and "fillmode 'wireframe': WebGL2 fills only solid triangles" in one_error_line(err)
    assert not (tmp_path / "wire.html").exists()


def test_shots_web_writes_each_page_beside_its_png_and_the_gallery_links_it(cli, tmp_path):
    """Catches --web writing no page, a page elsewhere than beside its PNG, a page at the file's size
    when --width/--height changed the PNG's, and a gallery without the link (or with one to nothing)."""
    out = tmp_path / "out"
    scenes = [SCENES / "states" / "xyzrhw.toml", SCENES / "lights" / "point.toml"]
    rc, stdout, err = cli("shots", *scenes, "-o", out, "--web", "-q", "--backend", "egl", "--width", 64,
                          "--height", 48)
    assert (rc, err) == (0, ""), err
    assert "states/xyzrhw.png + page" in stdout
    pages = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.html") if p.name != "index.html")
    assert pages == ["lights/point.html", "states/xyzrhw.html"]
    for rel in pages:
        data = page_data((out / rel).read_text(encoding="utf-8"))
        assert (data["width"], data["height"]) == (64, 48)
    index = (out / "index.html").read_text(encoding="utf-8")
    links = re.findall(r'href="([^"]+\.html)"', index)
    assert sorted(links) == pages and all((out / link).is_file() for link in links)
    rc, _, _ = cli("shots", scenes[0], "-o", tmp_path / "plain", "-q", "--backend", "egl")
    assert rc == 0 and not [p for p in (tmp_path / "plain").rglob("*.html") if p.name != "index.html"]
