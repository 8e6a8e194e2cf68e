"""`shots` writes DIR/index.html: one thumbnail per rendered scene linking to its PNG, with what it shows,
its path under the scenes folder, size, shade modes, lights and variant keys, the lab scenes first, and
every failed scene listed with its error. Checked by parsing the page with the standard library's
html.parser, on a batch with a broken scene and hostile file names, given out of the gallery's order."""
from __future__ import annotations

import shutil
import subprocess
import sys
from html.parser import HTMLParser
from urllib.parse import unquote, urlsplit

import pytest

from app.cli.gallery import GROUPS, Shot, gallery_order, group, scene_label
from app.resources import ROOT, SCENE_DIR
from app.scene import description

VOID = {"img", "meta", "br", "hr", "link", "input"}


class Node:
    def __init__(self, tag, attrs, parent=None):
        self.tag, self.attrs, self.parent, self.children = tag, dict(attrs), parent, []

    def text(self) -> str:
        return "".join(c if isinstance(c, str) else c.text() for c in self.children)

    def find_all(self, tag):
        for c in self.children:
            if isinstance(c, Node):
                if c.tag == tag:
                    yield c
                yield from c.find_all(tag)


class Tree(HTMLParser):
    """A minimal DOM: enough to ask which links a figure holds and what its <dt>/<dd> say."""

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.root = self.cur = Node("#root", [])
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        node = Node(tag, attrs, self.cur)
        self.cur.children.append(node)
        if tag not in VOID:
            self.cur = node

    def handle_endtag(self, tag):
        n = self.cur
        while n is not self.root and n.tag != tag:
            n = n.parent
        if n is not self.root:      # close the matching element (and any left open inside it)
            self.cur = n.parent

    def handle_data(self, data):
        self.cur.children.append(data)


def fields(figure: Node) -> dict:
    """{'size': '160x120', 'shade': ..., 'lights': ..., 'variants': [dd texts]} of one figure."""
    out, key = {}, None
    for node in figure.find_all("dl").__next__().children:
        if not isinstance(node, Node):
            continue
        if node.tag == "dt":
            key = node.text()
            out[key] = []
        elif node.tag == "dd":
            out[key].append(node.text())
    return {k: (v[0] if k != "variants" and len(v) == 1 else v) for k, v in out.items()}


ODD_NAME = "spot <&> #1 'x' \"y\""        # HTML specials and URL specials (#, space, quotes)
BAD_NAME = "bad<i>"


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("gallery")
    odd = tmp / "extra" / f"{ODD_NAME}.toml"
    odd.parent.mkdir()
    shutil.copyfile(SCENE_DIR / "lights" / "spot.toml", odd)
    bad = tmp / "extra" / f"{BAD_NAME}.toml"
    bad.write_text((SCENE_DIR / "lights" / "point.toml").read_text() + "\n[render_state2]\nx = 1\n")
    out = tmp / "out"
    scenes = [SCENE_DIR / "states" / "unlit_strip_fan.toml", SCENE_DIR / "lab" / "terrain_gouraud.toml", bad, odd]
    p = subprocess.run([sys.executable, "-m", "app", "shots", *map(str, scenes), "-o", str(out), "-q",
                        "--backend", "egl", "--device", "software", "--width", "160", "--height", "120"],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    index = out / "index.html"
    assert index.is_file(), p.stderr
    raw = index.read_text(encoding="utf-8")
    return {"proc": p, "out": out, "raw": raw, "tree": Tree(raw).root, "bad": bad, "tmp": tmp}


def test_the_batch_fails_for_the_broken_scene_and_still_writes_the_gallery(batch):
    assert batch["proc"].returncode == 1, batch["proc"].stderr
    assert "3 of 4 scenes rendered" in batch["proc"].stdout
    assert not list(batch["out"].glob(".index.html.*")), "a temporary file of the atomic write was left"


def test_every_png_written_is_linked_and_every_link_exists(batch):
    out = batch["out"]
    written = {p.relative_to(out).as_posix() for p in out.rglob("*.png")}
    assert len(written) == 3
    refs = [a.attrs["href"] for a in batch["tree"].find_all("a")]
    refs += [i.attrs["src"] for i in batch["tree"].find_all("img")]
    targets = set()
    for ref in refs:
        parts = urlsplit(ref)
        assert not parts.scheme and not parts.netloc and not ref.startswith("/"), f"not a relative link: {ref}"
        assert not parts.fragment and not parts.query, f"{ref}: '#' or '?' in a file name must be quoted"
        path = (out / unquote(parts.path)).resolve()
        assert path.is_file(), f"link to a missing file: {ref}"
        assert out.resolve() in path.parents
        targets.add(path.relative_to(out.resolve()).as_posix())
    assert targets == written
    # each figure: the thumbnail and its caption point at the same PNG
    for fig in batch["tree"].find_all("figure"):
        assert len({a.attrs["href"] for a in fig.find_all("a")} | {i.attrs["src"] for i in fig.find_all("img")}) == 1


def test_each_scene_is_shown_once_rendered_or_failed(batch):
    tree = batch["tree"]
    shown = [next(f.find_all("figcaption")).children[0].text() for f in tree.find_all("figure")]
    # given as states, lab, (bad), odd: the lab scene comes first, the scene from elsewhere last
    assert shown == ["lab/terrain_gouraud", "states/unlit_strip_fan", ODD_NAME]
    failed = [li.text() for div in tree.find_all("div") if div.attrs.get("class") == "failed"
              for li in div.find_all("li")]
    assert len(failed) == 1 and failed[0].startswith(BAD_NAME)
    # the error shown is the one line shots printed, naming the file and the unknown table, with the
    # file named by its file name instead of the absolute path it was given by
    line = next(ln for ln in batch["proc"].stderr.splitlines() if "error:" in ln)
    error = line.split("error: ", 1)[1]
    assert str(batch["bad"]) in error and "render_state2" in error
    assert failed[0].endswith(": " + error.replace(str(batch["bad"]), f"{BAD_NAME}.toml"))


def test_no_absolute_path_of_this_machine_is_shown(batch):
    raw = batch["raw"]
    for folder in (batch["tmp"], ROOT, SCENE_DIR):
        assert str(folder) not in raw, f"the page shows this machine's folder {folder}"


def test_each_card_says_what_the_scene_shows_and_names_it_under_the_scenes_folder(batch):
    cards = {}
    for fig in batch["tree"].find_all("figure"):
        cap = next(fig.find_all("figcaption"))
        what = [p.text() for p in cap.find_all("p") if p.attrs.get("class") == "what"]
        small = [d.text() for d in cap.find_all("div") if d.attrs.get("class") == "small"]
        cards[cap.children[0].text()] = (what, small)
    # the first sentence of lab/terrain_gouraud.toml's opening comment, read off the file by eye
    assert cards["lab/terrain_gouraud"] == (
        ["The lab's second exercise: four 32x32 blocks made at run time and drawn as one terrain (2x2, cell "
         "width 32, rolling waves), lit by a sun, a point lamp and a spot, shaded gouraud."],
        ["lab/terrain_gouraud.toml"])
    assert cards["states/unlit_strip_fan"][1] == ["states/unlit_strip_fan.toml"]
    assert cards["states/unlit_strip_fan"][0][0].startswith("LIGHTING FALSE: colour0 is the vertex diffuse")
    assert cards[ODD_NAME][1] == [f"{ODD_NAME}.toml"]      # from elsewhere: its file name only


@pytest.mark.parametrize("text, expected", [
    ("# One light. More words.\n[target]\n", "One light."),
    ("\ufeff\n\n#   Split over\n# two lines: a, b.\n# Then more.\n", "Split over two lines: a, b."),
    ("#No full stop at all\n[target]\n# later comment.\n", "No full stop at all"),
    ("# Values 0..1 and 1.5 stay. End.\n", "Values 0..1 and 1.5 stay."),
    ("[target]\n# a comment after a table is not the description.\n", ""),
    ("", ""),
])
def test_description_is_the_first_sentence_of_the_opening_comment(tmp_path, text, expected):
    p = tmp_path / "s.toml"
    p.write_text(text, encoding="utf-8")
    assert description(p) == expected
    assert description(tmp_path / "missing.toml") == ""


def test_gallery_order_is_lab_lights_states_hard_then_the_rest(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine").mkdir()
    files = [SCENE_DIR / "hard" / "grazing.toml", tmp_path / "mine" / "a.toml", SCENE_DIR / "states" / "xyzrhw.toml",
             SCENE_DIR / "lab" / "blocks_flat.toml", SCENE_DIR / "lights" / "point.toml",
             SCENE_DIR / "lab" / "terrain_flat.toml", tmp_path.parent / "b.toml"]
    shots = [Shot(name=str(i), scene=scene_label(f), group=group(f)) for i, f in enumerate(files)]
    assert [s.scene for s in gallery_order(shots)] == [
        "lab/blocks_flat.toml", "lab/terrain_flat.toml", "lights/point.toml", "states/xyzrhw.toml",
        "hard/grazing.toml", "mine/a.toml", "b.toml"]
    assert GROUPS == ("lab", "lights", "states", "hard")


def test_names_and_errors_are_escaped(batch):
    raw = batch["raw"]
    assert "<i>" not in raw and "<&>" not in raw and BAD_NAME not in raw
    assert "bad&lt;i&gt;" in raw


def test_scene_facts_derived_by_hand(batch):
    figs = {next(f.find_all("figcaption")).children[0].text(): fields(f) for f in batch["tree"].find_all("figure")}
    # states/unlit_strip_fan: lighting off everywhere, no [[light]]; a flat strip, then a fan and a list at
    # the default gouraud; the fan alone has a specular colour with specularenable on.
    unlit = figs["states/unlit_strip_fan"]
    assert unlit["size"] == "160x120"
    assert unlit["shade"] == "flat, gouraud"
    assert unlit["lights"] == "none (lighting off)"
    assert unlit["variants"] == ["xyz|diffuse/flat/unlit/lights=none/alpha=1/src=mat,mat,mat,mat (draw[0])",
                                 "xyz|diffuse|specular/gouraud/unlit/lights=none/spec=halfway/alpha=1/src=mat,mat,mat,mat"
                                 " (draw[1])",
                                 "xyz/gouraud/unlit/lights=none/alpha=1/src=mat,mat,mat,mat (draw[2])"]
    # lab/terrain_gouraud: a sun, a point lamp and a spot; four blocks sharing one variant (docs/porting.md's
    # `explain` output), grouped into one entry
    terrain = figs["lab/terrain_gouraud"]
    assert terrain["size"] == "160x120"
    assert terrain["shade"] == "gouraud"
    assert terrain["lights"] == "3: 1 directional, 1 point, 1 spot"
    assert terrain["variants"] == ["xyz|normal|diffuse/gouraud/lit/lights=d+p+s/spec=halfway/bounded/alpha=1/src=c1,mat,mat,mat "
                                   "(block[0], block[1], block[2], block[3])"]
    spot = figs[ODD_NAME]
    assert spot["shade"] == "perpixel" and spot["lights"] == "1: 1 spot"


def test_thumbnails_keep_the_aspect_ratio(batch):
    for img in batch["tree"].find_all("img"):
        w, h = int(img.attrs["width"]), int(img.attrs["height"])
        assert (w, h) == (240, 180)      # 160x120 frames, scaled to the 240-pixel thumbnail width


def test_a_batch_where_everything_fails_lists_every_scene(tmp_path):
    scenes = []
    for name in ("one", "two"):
        p = tmp_path / f"{name}.toml"
        p.write_text("[target]\nwidth = -1\n")
        scenes.append(p)
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "app", "shots", *map(str, scenes), "-o", str(out), "-q",
                        "--backend", "egl", "--device", "software"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 1, p.stderr
    tree = Tree((out / "index.html").read_text(encoding="utf-8")).root
    assert not list(tree.find_all("figure")) and not list(tree.find_all("img"))
    items = [li.text() for li in tree.find_all("li")]
    assert [t.split(": ", 1)[0] for t in items] == ["one", "two"]
    assert all("width" in t for t in items)
    assert "0 of 2 scenes rendered, 2 failed" in next(tree.find_all("h1")).text()
