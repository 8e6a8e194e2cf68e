"""The lab with state that changes between draws: keys 1-8 turn a light slot over in every draw that has
it (the frame's lights and a draw's own), and the title says that draws differ."""
from __future__ import annotations

from app.lab.state import LabState
from app.resources import SCENE_DIR
from app.scene import frame_draws, load_scene

LAMP_OFF = SCENE_DIR / "lights" / "lamp_off_for_one.toml"


def enabled(scene, draw) -> dict:
    return {s.index: s.enabled for s in scene.state_at(draw).lights}


def test_light_key_turns_the_slot_over_in_every_draw_that_has_it():
    """Bug: a key that toggles only the frame's [[light]], leaving a draw's own copy of the slot as it was
    (the block would keep its lamp state whatever the user presses), or that forgets the draws' toggles."""
    s = LabState(load_scene(LAMP_OFF))
    terrain, block = frame_draws(s.scene())
    assert enabled(s.scene(), terrain) == {0: True, 1: True} and enabled(s.scene(), block) == {0: True, 1: False}
    s.toggle_light(0)                                     # the sun: off for both
    sc = s.scene()
    terrain, block = s.frame_draws()[0]
    assert enabled(sc, terrain) == {0: False, 1: True} and enabled(sc, block) == {0: False, 1: False}
    s.toggle_light(1)                                     # the lamp: off on the terrain, ON for the block
    sc = s.scene()
    terrain, block = s.frame_draws()[0]
    assert enabled(sc, terrain) == {0: False, 1: False} and enabled(sc, block) == {0: False, 1: True}


def test_title_says_when_draws_differ():
    """Bug: a title that shows the frame's lights as if every draw had them."""
    assert "lights 0 1 (draws differ)" in LabState(load_scene(LAMP_OFF)).title()
    assert "draws differ" not in LabState(load_scene(SCENE_DIR / "lights" / "point.toml")).title()


def test_light_keys_reach_the_terrain_made_from_a_block_with_its_own_lights(tmp_path):
    """B builds the terrain from the first block; when that block carries its own lights, keys 1-8 turn
    its slots over in every terrain block too (bug: the terrain's blocks kept the template's lights as
    the file gave them, in the frame drawn and in the scene saved, whatever the user pressed)."""
    text = LAMP_OFF.read_text()
    head, _, blocks = text.partition("[[block]]")
    # the lamp-off block first: it is the template
    own = ('[[block]]\ncells = 8\norigin = [0.0, 0.0, 0.0]\ndiffuse = 0xFFC0C8D8\n'
           '[[block.light]]\nindex = 1\nenabled = false\n')
    path = tmp_path / "template_with_own_lights.toml"
    path.write_text(head + own)
    s = LabState(load_scene(path))
    s.add_block()
    s.add_block()

    def lamp(scene, draws):
        return {scene.state_at(d).lights[1].enabled for d in draws}

    sc = s.scene()
    assert lamp(sc, s.frame_draws()[0]) == {False} and lamp(sc, frame_draws(sc)) == {False}
    s.toggle_light(1)
    sc = s.scene()
    assert lamp(sc, s.frame_draws()[0]) == {True}        # what the window draws
    assert lamp(sc, frame_draws(sc)) == {True}           # what `shot` saves and the page packs
    s.toggle_light(1)
    sc = s.scene()
    assert lamp(sc, s.frame_draws()[0]) == {False} and lamp(sc, frame_draws(sc)) == {False}
