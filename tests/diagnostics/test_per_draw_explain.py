"""explain and the diagnostics with state that changes between draws: per draw its material and its lights
in view space, only where a draw differs; a light judged by the vertices of the draws it is on for."""
from __future__ import annotations

from app.diagnostics import diagnose
from app.diagnostics.explain import explain
from app.resources import SCENE_DIR
from app.scene import load_scene, parse_scene

TRI = {"fvf": "xyz|normal", "normals": [[0.0, 0.0, -1.0]] * 3}
MATERIAL = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]}


def tri(x0, **extra):
    return {**TRI, "positions": [[x0, 0.0, 0.5], [x0, 1.0, 0.5], [x0 + 1.0, 0.0, 0.5]], **extra}


def test_explain_is_unchanged_for_a_frame_without_per_draw_state():
    """Today's output stays as it is: no per-draw section where no draw differs."""
    text = explain(load_scene(SCENE_DIR / "lights" / "point.toml"))
    assert "state that changes between draws" not in text and "its own" not in text


def test_explain_shows_a_draws_own_lights_in_its_view_space():
    """lamp_off_for_one: the block's own lights (the lamp disabled), and only the block listed. Catches an
    explain that prints the frame's lights for every draw (the block would show the lamp on)."""
    text = explain(load_scene(SCENE_DIR / "lights" / "lamp_off_for_one.toml"))
    section = text.split("state that changes between draws")[1].split("shader variants")[0]
    assert "block[1]: its own lights" in section and "block[0]" not in section
    assert "1 enabled in view space" in section and "disabled: light[1]" in section
    assert "light[0] -> slot 0: directional" in section and "point" not in section


def test_explain_names_each_draws_own_material_in_its_terms():
    """blocks_materials: four materials, so four groups of terms even though the variant is the same, each
    naming its block's material. Catches terms that quote the frame's [material] for every block."""
    text = explain(load_scene(SCENE_DIR / "lab" / "blocks_materials.toml"))
    assert text.count("its own material") == 4
    assert "Cd = [block[2].material] diffuse (0.38, 0.56, 0.82, 1)" in text
    # blocks 0-2 share a variant (src=mat everywhere; block 3 is out of the lamp's range): 2 variants,
    # 4 groups of terms
    assert "shader variants: 2 (4 groups of terms: the same variant under another material)" in text


def test_a_light_off_for_the_draw_it_would_reach_warns_for_the_draws_it_is_on_for():
    """A point lamp (range 0.5) sits at draw 0's triangle but is off there and on only for draw 1, 10 units
    away: it lights nothing. Counting draw 0's vertices (where it is off) would hide this."""
    lamp = {"index": 0, "type": "point", "diffuse": [1, 1, 1, 1], "position": [0.2, 0.2, 0.4], "range": 0.5,
            "attenuation0": 1.0, "enabled": True}
    sun = {"index": 1, "type": "directional", "diffuse": [1, 1, 1, 1], "direction": [0, 0, 1]}
    scene = parse_scene({"material": MATERIAL, "light": [lamp, sun],
                         "draw": [tri(0.0, light=[{"index": 0, "enabled": False}]), tri(10.0)]}, "lamp.toml")
    lines = [d for d in diagnose(scene) if d.startswith("light[0]")]
    assert len(lines) == 1 and "reaches none of the 3 lit vertices of draw[1]" in lines[0], lines
    # with the lamp on for draw 0 too, it reaches a vertex: silent
    both = parse_scene({"material": MATERIAL, "light": [lamp, sun], "draw": [tri(0.0), tri(10.0)]}, "lamp.toml")
    assert not [d for d in diagnose(both) if d.startswith("light[0]")]


def test_a_draw_with_no_light_of_its_own_is_the_one_named_black():
    """The frame has a light, but draw 1 turns it off, with no ambient and no emissive: that draw is black."""
    sun = {"type": "directional", "diffuse": [1, 1, 1, 1], "direction": [0, 0, 1]}
    scene = parse_scene({"material": MATERIAL, "light": [sun],
                         "draw": [tri(0.0), tri(2.0, light=[{"index": 0, "enabled": False}])]}, "dark.toml")
    (line,) = [d for d in diagnose(scene) if "no enabled light" in d]
    assert line.startswith("draw[1]: ") and "these draws will be black" in line
