"""`web SCENE -o OUT.html` in a real browser: Debian's Chromium, headless, WebGL2 on SwiftShader, one
browser for the module (tests/web/chromium.py). Each page's frame is read back from its render target
(readPixels, rows top first, as Renderer.render returns them) and compared with `render` (llvmpipe).

Tolerance, measured with tests/tools/measure_web_fuzz.py as the goldens' is (assets/golden/README.md):
every lit scene has hundreds to thousands of pixels 1 LSB apart (two compilers' float32 rounding:
SwiftShader against llvmpipe), so max_diff = 1 + 1; over that only rasterisation flips, single pixels
on triangle edges taking the neighbouring triangle's colour (on the silhouettes; with flat shading also
on inner edges, where neighbours differ: SwiftShader's edge rule, not the page's reordered vertices, see
test_flat_drawn_from_reordered_indices_covers_the_same_pixels): max_pixels is twice the most measured
over max_diff, + 2.
"""
from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest

from app.compare.diff import compare
from app.d3d import view_lights
from app.gl.blocks import draw_block, lights_block
from app.plan.variants import VariantKey, slot_order, state_lights
from app.gl.variants import assemble, retarget
from app.lab.camera import ORBIT_RADIANS_PER_PIXEL, scene_corners
from app.lab.state import LabState
from app.resources import ROOT
from app.scene import load_scene
from app.web import build_page

from chromium import CHROMIUM, Browser

# Every test here drives a headless Chromium (a subprocess, about a second a page): slow, for make test-fast.
pytestmark = [pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (Debian: apt-get install chromium)"),
              pytest.mark.slow]

SCENES = ROOT / "assets" / "scenes"
MAX_DIFF = 2
# Pixels over MAX_DIFF, the most measured (tests/tools/measure_web_fuzz.py, Chromium 156, SwiftShader,
# against llvmpipe on Mesa 22): silhouette flips, and with flat shading inner-edge flips too.
MEASURED = {"lab/blocks_flat": 481, "lab/blocks_gouraud": 20, "lab/blocks_materials": 14, "lab/blocks_perpixel": 20,
            "lab/heightmap_gouraud": 28, "lab/terrain_flat": 678, "lab/terrain_gouraud": 23,
            "lab/terrain_perpixel": 27, "lights/directional": 8, "lights/lamp_off_for_one": 8, "lights/point": 8, "lights/spot": 8,
            "lights/spot_gouraud": 8, "states/projective_world": 0, "states/sources_reflect_nonlocal": 8,
            "states/unlit_strip_fan": 0, "states/xyzrhw": 0,
            # the numerical hard cases: none over max_diff but terrain_far's silhouette flips
            **{f"hard/{p.stem}": 0 for p in (SCENES / "hard").glob("*.toml")}, "hard/terrain_far": 4,
            # test_a_draws_own_view_stays_while_the_camera_orbits' scene: 0 at load, 2 after its orbit
            "own_view": 2}
SHIPPED = sorted(p for d in ("lab", "lights", "states", "hard") for p in (SCENES / d).glob("*.toml"))


def name_of(path) -> str:
    return f"{path.parent.name}/{path.stem}"


def max_pixels(name: str) -> int:
    return 2 * MEASURED[name] + 2


@pytest.fixture(scope="module")
def browser():
    with Browser(timeout=180) as b:
        yield b


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """path -> the page of that scene (written once per module)."""
    folder, made = tmp_path_factory.mktemp("pages"), {}

    def page(path, scene=None):
        if path not in made:
            out = folder / f"{path.parent.name}-{path.stem}.html"
            out.write_text(build_page(scene or load_scene(path)), encoding="utf-8")
            made[path] = out
        return made[path]
    return page


def open_page(browser, file, query="?bare", **kw):
    page = browser.page(file.as_uri() + query, **kw)
    page.wait("window.d3d9gl")
    error = page.eval("window.d3d9gl.error || null")
    assert error is None, error
    return page


def frame(page, scene) -> np.ndarray:
    data = base64.b64decode(page.eval("d3d9gl.frame()"))
    return np.frombuffer(data, np.uint8).reshape(scene.target.height, scene.target.width, 4)


def assert_close(actual, expected, name, what=""):
    r = compare(actual, expected, MAX_DIFF)
    assert r.differing_pixels <= max_pixels(name), (
        f"{name}{what}: {r.differing_pixels} pixels differ by more than {MAX_DIFF} (max {r.max_difference}), "
        f"allowed {max_pixels(name)}")


@pytest.mark.parametrize("path", SHIPPED, ids=name_of)
def test_first_frame_equals_render(browser, pages, renderer, path):
    """Catches anything that moves pixels between the page and `render`: D3D9's pixel centres or y
    mirror lost, a D3DCOLOR read as RGBA, a vertex attribute at the wrong offset, a block member at the
    wrong word, the clear colour or depth, cull/depth state, flat shading from the wrong vertex (the
    reordered indices where WEBGL_provoking_vertex is missing), an index buffer bound into another
    draw's vertex array (which drew the smaller blocks of lab/blocks_* with the wrong triangles); and, on
    the hard cases, SwiftShader's float32 straying where D3D9's results are on an edge (huge or tiny
    attenuation and powers, overflowing products, a light on a vertex, range and cone edges)."""
    scene = load_scene(path)
    page = open_page(browser, pages(path))
    try:
        assert_close(frame(page, scene), renderer.render(scene), name_of(path))
    finally:
        page.close()


# Key presses as the keyboard sends them (code, key, shift), in the lab's names.
KEYS = {"M": ("KeyM", "m", False), "shift+M": ("KeyM", "M", True), "L": ("KeyL", "l", False),
        "C": ("KeyC", "c", False), "V": ("KeyV", "v", False), "N": ("KeyN", "n", False),
        "G": ("KeyG", "g", False), "B": ("KeyB", "b", False), "shift+B": ("KeyB", "B", True),
        **{str(i): (f"Digit{i}", str(i), False) for i in range(1, 9)}}


@pytest.mark.parametrize("path, keys", [
    (SCENES / "lab" / "terrain_gouraud.toml", (None, "4", "C", "L")),   # slots 0, 1, 2: directional, point, spot
    (SCENES / "lights" / "lamp_off_for_one.toml", (None, "2", "1", "2")),   # block[1]: its own lights
    (SCENES / "lab" / "blocks_materials.toml", (None, "G", "1"))], ids=lambda v: name_of(v) if hasattr(v, "stem") else "")
def test_blocks_are_the_renderers_bytes(browser, pages, path, keys):
    """Each draw's Lights block (its lights in slot order, their types and count) and Draw block (with
    the uber variant's state words) are the renderer's bytes for that draw's state (Scene.state_at of
    the lab's scene), before any camera move and after key presses: slot 3 (D3D9's default directional
    light) switched on beside a directional, a point and a spot light; on lamp_off_for_one slot 1 turned
    over in the frame's lights and in block[1]'s own (on there while off elsewhere). Catches lights put
    in index order instead of slot order (by type, then index), a light record at the wrong offset, a
    missing default light, one Lights block for every draw (block[1] lit by the lamp it has off), a key
    that misses a draw's own slot or turns a slot over twice, a draw's own material lost (the frame's
    in its Draw block, after G too), a state word of the Draw block
    written from the wrong state or at the wrong word."""
    scene = load_scene(path)
    state = LabState(scene)
    page = open_page(browser, pages(path))
    try:
        size = (scene.target.width, scene.target.height)
        for key in keys:
            if key is not None:
                page.key(*KEYS[key])
                state.on_key(key)
            lab = state.scene()
            for i, d in enumerate(state.frame_draws()[0]):
                at = lab.state_at(d)
                lights = base64.b64decode(page.eval(f"d3d9gl.lightsBlock({i})"))
                assert lights == lights_block(state_lights(at)), (key, d.where)
                got = base64.b64decode(page.eval(f"d3d9gl.drawBlock({i})"))
                assert got == draw_block(at, d, d.world @ at.view, size), (key, d.where)
    finally:
        page.close()


def lab_frame(renderer, state: LabState) -> np.ndarray:
    draws, options = state.frame_draws()
    return renderer.render(state.scene(), options, draws=draws)


def test_keys_change_the_frame_as_the_lab_does(browser, pages, renderer):
    """After each real key press the page's words are the lab's (LabState.summary, the lab's title) and
    its frame is `render` of the scene with that state changed (LabState.scene and its draws). Catches a
    key wired to the wrong state, a light slot off by one or D3D9's default light missing in an unset
    slot, lighting or specular not reaching the Draw block, flat shading after M drawn from the last
    vertex, G's meshes or B's terrain blocks not the lab's, panel words that drift from the lab's, and a
    variant looked up for another state or other lights (each draw's sources against VariantKey.for_draw
    of its state and the enabled lights, assembled as the renderer does)."""
    path = SCENES / "lab" / "terrain_gouraud.toml"
    scene = load_scene(path)
    state = LabState(scene)
    page = open_page(browser, pages(path))
    page.eval("document.getElementById('frame').focus()")
    tolerance = {"flat": "lab/terrain_flat", "gouraud": "lab/terrain_gouraud", "perpixel": "lab/terrain_perpixel"}
    try:
        for key in ("L", "L", "1", "4", "C", "V", "N", "M", "M", "G", "G", "B", "B", "shift+M", "shift+B"):
            page.key(*KEYS[key])
            line = state.on_key(key)
            words = page.eval("d3d9gl.words()")
            assert words == state.summary(), key
            title, _, log = page.eval("d3d9gl.panel()")
            head, _, tail = title.partition(" fps - ")
            assert head.rsplit(", ", 1)[0] == ", ".join(state.summary()[:3]) and tail == "terrain_gouraud", key
            assert log == line, key
            shade = state.render_state.shademode
            types = [v.type for v in slot_order(view_lights(state.lights, scene.view))]
            for i, d in enumerate(state.frame_draws()[0]):
                vs, fs = page.eval(f"d3d9gl.sources({i})")
                expected = VariantKey.for_draw(d.fvf, d.render_state, types)
                assert vs == retarget(assemble(expected, "vert").strip(), "es300"), (key, d.where)
                assert fs == retarget(assemble(expected, "frag", target_clamps=True).strip(), "es300"), key
            assert_close(frame(page, state.scene()), lab_frame(renderer, state), tolerance[shade], f" after {key}")
    finally:
        page.close()


def test_mouse_orbit_pan_and_zoom_move_the_camera_as_render_sees_it(browser, pages, renderer):
    """Real mouse drags and a wheel turn move the page's camera; its frame then is `render` with that
    eye, target and up (the view the lab's scene() builds). Catches the view-dependent words the page
    recomputes after a move (World·View transposed, the normal matrix, the lights' view-space position
    and direction) in the wrong order or layout, and a drag or wheel that moves nothing."""
    path = SCENES / "lights" / "spot.toml"
    scene = load_scene(path)
    page = open_page(browser, pages(path))
    try:
        before = page.eval("d3d9gl.camera()")
        page.mouse("mousePressed", 100, 100, button="left", clickCount=1)
        page.mouse("mouseMoved", 140, 90, button="left", buttons=1)
        page.mouse("mouseReleased", 140, 90, button="left", clickCount=1)
        page.mouse("mousePressed", 100, 100, button="right", clickCount=1)
        page.mouse("mouseMoved", 90, 110, button="right", buttons=2)
        page.mouse("mouseReleased", 90, 110, button="right", clickCount=1)
        page.mouse("mouseWheel", 100, 100, button="none", deltaX=0, deltaY=-100)
        cam = page.eval("d3d9gl.camera()")
        assert cam["moved"] and cam["eye"] != before["eye"] and cam["at"] != before["at"]
        state = LabState(scene)
        state.rig.eye, state.rig.at, state.rig.up = (np.array(cam[k], np.float64) for k in ("eye", "at", "up"))
        state.moved = True
        moved = state.scene()
        assert not np.array_equal(moved.view, scene.view)
        assert_close(frame(page, moved), renderer.render(moved), "lights/spot", " after orbit, pan and zoom")
    finally:
        page.close()


def test_keys_reach_each_draws_own_lights_as_the_labs_do(browser, pages, renderer):
    """lamp_off_for_one: block[1] has the lamp (slot 1) off for itself. Key 2 turns slot 1 over in the
    frame's lights and in block[1]'s own (the lamp then lights only the raised block), 1 the sun in
    both; after each real key press the words are the lab's ("(draws differ)" in the lights), each
    draw's variant is that of its own enabled lights, and the frame is `render` of the lab's changed
    scene. Catches the page's lights shared by every draw, a key that reaches the frame's lights only
    (or a draw's own only), and a variant looked up with another draw's light counts."""
    path = SCENES / "lights" / "lamp_off_for_one.toml"
    scene = load_scene(path)
    state = LabState(scene)
    page = open_page(browser, pages(path))
    try:
        for key in ("2", "1", "2"):
            page.key(*KEYS[key])
            line = state.on_key(key)
            assert page.eval("d3d9gl.words()") == state.summary() and "(draws differ)" in state.summary()[2], key
            assert page.eval("d3d9gl.panel()")[2] == line, key
            lab = state.scene()
            for i, d in enumerate(state.frame_draws()[0]):
                vs, _ = page.eval(f"d3d9gl.sources({i})")
                types = [v.type for v in state_lights(lab.state_at(d))]
                assert vs == retarget(assemble(VariantKey.for_draw(d.fvf, d.render_state, types), "vert").strip(),
                                      "es300"), (key, d.where)
            assert_close(frame(page, lab), lab_frame(renderer, state), "lights/lamp_off_for_one", f" after {key}")
    finally:
        page.close()


OWN_VIEW = """
[target]
width = 200
height = 150
clear = 0xFF203040
[camera]
eye = [0.0, 4.0, -7.0]
at = [0.0, 0.0, 0.0]
fov_y = 60.0
near = 0.5
far = 60.0
[render_state]
ambient = 0x00202020
specularenable = true
[material]
diffuse = [1.0, 1.0, 1.0, 1.0]
ambient = [1.0, 1.0, 1.0, 1.0]
specular = [0.6, 0.6, 0.6, 1.0]
power = 12.0
[[light]]
index = 0
type = "directional"
diffuse = [0.6, 0.6, 0.7, 1.0]
specular = [1.0, 1.0, 1.0, 1.0]
direction = [0.3, -1.0, 0.5]
[[light]]
index = 1
type = "point"
diffuse = [1.0, 0.5, 0.2, 1.0]
position = [0.0, 1.5, 0.0]
range = 20.0
attenuation0 = 0.5
attenuation1 = 0.2
[heightfield]
kind = "flat"
[[block]]
cells = 8
cell_width = 0.5
origin = [-4.5, 0.0, -2.0]
diffuse = 0xFFD0C8B0
[[block]]
cells = 8
cell_width = 0.5
origin = [0.5, 0.0, -2.0]
diffuse = 0xFFB0C8D0
view = VIEW
"""


def test_a_draws_own_view_stays_while_the_camera_orbits(browser, renderer, tmp_path):
    """A block with a View of its own (a D3D9 program's SetTransform(VIEW) for one object): the lab's
    camera moves the frame's View only, so after an orbit that block stays where its View puts it, lit
    by the lights in its View, while the other block moves. The page's frame after the orbit is `render`
    of the lab's moved scene. Catches a page that recomputes World·View or the lights of every draw
    with the camera's view, or none."""
    from app.d3d import look_at_lh
    view = look_at_lh((1.0, 5.0, -6.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    path = tmp_path / "own_view.toml"
    path.write_text(OWN_VIEW.replace("VIEW", str([[float(x) for x in row] for row in view])))
    scene = load_scene(path)
    assert scene.items[1].view is not None and scene.per_draw
    out = tmp_path / "own_view.html"
    out.write_text(build_page(scene), encoding="utf-8")
    page = open_page(browser, out)
    try:
        before = frame(page, scene)
        assert_close(before, renderer.render(scene), "own_view")
        page.eval("d3d9gl.drag('left', 60, -15)")
        cam = page.eval("d3d9gl.camera()")
        state = LabState(scene)
        state.rig.eye, state.rig.at, state.rig.up = (np.array(cam[k], np.float64) for k in ("eye", "at", "up"))
        state.moved = True
        moved = state.scene()
        assert np.array_equal(moved.state_at(moved.items[1]).view, scene.items[1].view)
        expected = renderer.render(moved)
        assert compare(expected, renderer.render(scene), MAX_DIFF).differing_pixels > 1000   # the orbit shows
        assert_close(frame(page, moved), expected, "own_view", " after an orbit")
    finally:
        page.close()


def test_bare_page_screenshot_is_the_frame(browser, pages):
    """With ?bare a screenshot of the scene's size at the top-left is the frame, 1:1. Catches the canvas
    shown mirrored (the target's row 0 is D3D's top row), scaled, offset by a margin or the panel."""
    from io import BytesIO

    from PIL import Image
    path = SCENES / "states" / "unlit_strip_fan.toml"
    scene = load_scene(path)
    w, h = scene.target.width, scene.target.height
    page = open_page(browser, pages(path), width=w + 40, height=h + 40)
    try:
        img = frame(page, scene)
        shot = np.asarray(Image.open(BytesIO(page.screenshot(w, h))).convert("RGB"))
        assert np.array_equal(shot, img[..., :3])
        assert page.eval("getComputedStyle(document.getElementById('panel')).display") == "none"
    finally:
        page.close()


def test_the_panel_without_bare_shows_the_labs_title_and_fps(browser, pages):
    """Catches a panel hidden outside ?bare, title words other than the lab's, and no fps."""
    path = SCENES / "lab" / "blocks_gouraud.toml"
    state = LabState(load_scene(path))
    page = open_page(browser, pages(path), query="")
    try:
        page.wait("document.getElementById('title').textContent.includes(' fps - ')", timeout=60)
        title, words, _ = page.eval("d3d9gl.panel()")
        head, _, tail = title.partition(" fps - ")
        assert tail == "blocks_gouraud" and head.rsplit(", ", 1)[0] == ", ".join(state.summary()[:3])
        assert float(head.rsplit(", ", 1)[1]) > 0
        assert words == ", ".join(state.summary())
        assert page.eval("getComputedStyle(document.getElementById('panel')).display") != "none"
    finally:
        page.close()


def test_without_webgl2_the_page_says_so_in_one_line(browser, pages):
    """Catches a blank page (or a script error) where the browser has no WebGL2."""
    path = SCENES / "states" / "xyzrhw.toml"
    no_webgl2 = ("const get = HTMLCanvasElement.prototype.getContext;"
                 "HTMLCanvasElement.prototype.getContext = function (kind, ...rest) {"
                 "  return kind === 'webgl2' ? null : get.call(this, kind, ...rest); };")
    page = browser.page(pages(path).as_uri(), before=no_webgl2)
    try:
        page.wait("window.d3d9gl")
        text = page.eval("document.body.innerText").strip()
        assert text.splitlines() == [page.eval("d3d9gl.error")] and "WebGL2" in text
    finally:
        page.close()


def test_the_page_loads_nothing_but_itself(browser, pages):
    """One self-contained file: catches a script, style, font or image fetched from anywhere (a CDN,
    a file beside the page)."""
    path = SCENES / "lab" / "blocks_flat.toml"
    html = pages(path).read_text(encoding="utf-8")
    assert not re.search(r"<[a-z]+[^>]*\s(src|href)\s*=", html, re.I)    # the data escapes every "<"
    for needle in ("http://", "https://", "<link", "@import", "url("):
        assert needle not in html.lower(), needle
    browser.events.clear()
    page = browser.page(pages(path).as_uri() + "?bare", network=True)
    try:
        page.wait("window.d3d9gl")
        page.eval("d3d9gl.frame().length")
        urls = [e["params"]["request"]["url"] for e in browser.events
                if e.get("method") == "Network.requestWillBeSent"]
        assert urls and all(u.split("?")[0] == pages(path).as_uri() for u in urls), urls
    finally:
        page.close()


def test_a_scene_sized_on_the_command_line_draws_at_that_size(browser, pages, renderer, tmp_path):
    """Catches a page that keeps the file's [target] size (canvas, target or pixel offsets) when
    --width/--height changed it."""
    path = SCENES / "lights" / "point.toml"
    scene = load_scene(path).with_size(200, 150)
    out = tmp_path / "small.html"
    out.write_text(build_page(scene), encoding="utf-8")
    page = open_page(browser, out)
    try:
        assert_close(frame(page, scene), renderer.render(scene), "lights/point", " at 200x150")
    finally:
        page.close()



def one_colour_triangles(shade: str, n: int = 16) -> str:
    """A scene of 2·n² jittered triangles, unlit, each one colour at all three vertices (so flat and
    gouraud shading give the same colours), culled as D3D9 culls by default (counter-clockwise)."""
    rng = np.random.default_rng(25)
    xs = np.linspace(-0.95, 0.95, n + 1)
    grid = np.stack(np.meshgrid(xs, xs, indexing="ij"), -1) + rng.uniform(-0.02, 0.02, (n + 1, n + 1, 2))
    positions, colours = [], []
    for i in range(n):
        for j in range(n):
            a, b, c, d = grid[i, j], grid[i + 1, j], grid[i, j + 1], grid[i + 1, j + 1]
            for tri in ((a, c, b), (b, c, d)):          # clockwise on screen (y up in clip space)
                colour = int(rng.integers(0, 1 << 24)) | 0xFF000000
                positions += [[float(v[0]), float(v[1]), 0.5] for v in tri]
                colours += [colour] * 3
    return (f"[target]\nwidth = 160\nheight = 120\n[render_state]\nlighting = false\nshademode = \"{shade}\"\n"
            f"[[draw]]\nfvf = \"xyz|diffuse\"\npositions = {positions}\n"
            f"diffuse = [{', '.join(hex(c) for c in colours)}]\n")


def test_flat_drawn_from_reordered_indices_covers_the_same_pixels(browser, tmp_path):
    """Without WEBGL_provoking_vertex the page draws flat triangles with their vertices rotated (first
    vertex last). With one colour per triangle, flat and gouraud must then be the same pixels in the same
    browser: catches a rotation that reverses the winding (culled triangles), drops or repeats a
    vertex, or moves coverage. (Measured: 0 pixels differ; against llvmpipe the same page differs by
    edge flips either way, so the flat scenes' inner-edge flips are SwiftShader's edge rule, not the
    reordering.)"""
    frames = {}
    for shade in ("flat", "gouraud"):
        path = tmp_path / f"{shade}.toml"
        path.write_text(one_colour_triangles(shade))
        scene = load_scene(path)
        out = tmp_path / f"{shade}.html"
        out.write_text(build_page(scene), encoding="utf-8")
        page = open_page(browser, out)
        try:
            if shade == "flat" and page.eval("d3d9gl.provoking") != "reordered indices":
                pytest.skip("this browser has WEBGL_provoking_vertex: the reordered path is not used")
            frames[shade] = frame(page, scene)
        finally:
            page.close()
    covered = np.any(frames["gouraud"][..., :3] != 0, axis=2).mean()
    assert covered > 0.5, "the triangles were culled: the test would prove nothing"
    assert np.array_equal(frames["flat"], frames["gouraud"])


def test_a_shader_the_browser_refuses_is_one_line_in_the_page(browser, pages):
    """Catches a page left blank (the error only in the console) where a browser's WebGL2 refuses a
    variant: here every compile is made to fail."""
    path = SCENES / "states" / "xyzrhw.toml"
    refuse = ("WebGL2RenderingContext.prototype.getShaderParameter = function () { return false; };"
              "WebGL2RenderingContext.prototype.getShaderInfoLog = function () { return 'ERROR: 0:1: refused\\nmore'; };")
    page = browser.page(pages(path).as_uri(), before=refuse)
    try:
        page.wait("window.d3d9gl")
        text = page.eval("document.body.innerText").strip()
        assert text.startswith("This page could not draw the scene with this browser's WebGL2: ")
        assert len(text.splitlines()) == 1 and "ERROR: 0:1: refused" in text
    finally:
        page.close()


def test_light_keys_reach_the_terrain_of_a_template_with_its_own_lights(browser, pages, renderer, tmp_path):
    """B builds the terrain from the first block, which here has the lamp (slot 1) off for itself; key 2
    then turns the lamp on in every terrain block, as the lab does. Catches the page's terrain blocks
    keeping the template's lights as the file gave them (the lab did so before issue 22's read-through)."""
    text = (SCENES / "lights" / "lamp_off_for_one.toml").read_text()
    path = tmp_path / "template_lamp_off.toml"
    path.write_text(text.partition("[[block]]")[0] + '[[block]]\ncells = 8\norigin = [0.0, 0.0, 0.0]\n'
                    'diffuse = 0xFFC0C8D8\n[[block.light]]\nindex = 1\nenabled = false\n')
    scene = load_scene(path)
    state = LabState(scene)
    page = open_page(browser, pages(path))
    try:
        seen = []
        for key in ("B", "B", "2", "2"):
            page.key(*KEYS[key])
            state.on_key(key)
            lab = state.scene()
            draws = state.frame_draws()[0]
            seen.append({lab.state_at(d).lights[1].enabled for d in draws})
            for i, d in enumerate(draws):
                lights = base64.b64decode(page.eval(f"d3d9gl.lightsBlock({i})"))
                assert lights == lights_block(state_lights(lab.state_at(d))), (key, d.where)
            assert_close(frame(page, lab), lab_frame(renderer, state), "lights/lamp_off_for_one", f" after {key}")
        assert seen == [{False}, {False}, {True}, {False}]        # the lamp did reach the terrain
    finally:
        page.close()


@pytest.mark.parametrize("name", ["lab/terrain_gouraud", "lab/heightmap_gouraud"])
def test_orbit_stops_above_the_terrain_as_the_labs_does(browser, pages, name):
    """Drags that would take the eye under the ground stop it above, where the lab's orbit stops it
    (CameraRig.orbit with the lab's ground_clearance): the waves and the height map's bilinear samples,
    evaluated by the script. Catches a page whose camera goes under the terrain (it had no ground before
    issue 22's read-through), a height field evaluated other than HeightField does, and the block's
    World or origin left out of the clearance."""
    path = SCENES / f"{name}.toml"
    scene = load_scene(path)
    state = LabState(scene)
    page = open_page(browser, pages(path))
    try:
        clamped = 0
        for dx, dy in ((0, -300), (60, -300), (0, -400), (-40, 150), (0, -500)):
            free = state.rig._orbited(dx * ORBIT_RADIANS_PER_PIXEL, dy * ORBIT_RADIANS_PER_PIXEL)
            state.on_drag("left", dx, dy)
            clamped += not np.allclose(state.rig.eye, free)
            page.eval(f"d3d9gl.drag('left', {dx}, {dy})")
            cam = page.eval("d3d9gl.camera()")
            np.testing.assert_allclose(cam["eye"], state.rig.eye, rtol=1e-9, atol=1e-6 * state.rig.start_distance)
            assert state._clearance(np.array(cam["eye"])) >= -1e-6 * state.rig.start_distance
        assert clamped, "no drag reached the ground: the test moved nothing the ground stops"
        # the clearance itself over the whole terrain, samples and cells between them alike
        lo, hi = np.min(scene_corners(scene), axis=0), np.max(scene_corners(scene), axis=0)
        rng = np.random.default_rng(7)
        points = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), size=(200, 3))
        got = page.eval(f"d3d9gl.clearance({json.dumps(points.tolist())})")
        np.testing.assert_allclose(got, [state._clearance(p) for p in points], rtol=0, atol=1e-9 * (1 + np.ptp(points)))
    finally:
        page.close()
