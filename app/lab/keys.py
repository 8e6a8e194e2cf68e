"""The lab's keys: one table that the key list (--help, start-up, H) and LabState's dispatch both read.

Keys are named in the lab's own words, not glfw's: letters and F keys as printed on them ("M", "F5"),
digits "1", other keys in lower case ("escape", "page_up", "backspace", "kp_1" on the keypad), with
"shift+" in front while Shift is down ("shift+M"). A shifted name with no line of its own acts as the
key without Shift. The mouse is named the same way: "left drag", "right drag", "wheel". The window
(window.py) turns glfw's codes into these names.

An action is (LabState method, its arguments...); a drag adds (dx, dy) in pixels, the wheel its steps.
"fly" keys act while held (LabState.update), every other key once per press.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Keys:
    """One line of the key list: how it shows its keys, what they do, and each key's action."""
    label: str
    help: str
    actions: dict                # key name -> (LabState method, arguments...)


def _lights() -> dict:
    top = {str(i): ("toggle_light", i - 1) for i in range(1, 9)}
    return {**top, **{f"kp_{i}": ("toggle_light", i - 1) for i in range(1, 9)}}


FORWARD, BACK, RIGHT, LEFT, UP, DOWN = (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)

KEYS = (
    Keys("left drag", "orbit the camera around its target (not below the terrain)",
         {"left drag": ("orbit",)}),
    Keys("right drag", "pan: move the camera and its target sideways", {"right drag": ("pan",)}),
    Keys("wheel", "zoom: move the eye toward / away from the target (out only while the far plane clips nothing)",
         {"wheel": ("zoom",)}),
    Keys("W A S D, arrows", "fly forward / left / back / right (hold Shift: 4x faster)",
         {"W": ("fly", *FORWARD), "up": ("fly", *FORWARD), "S": ("fly", *BACK), "down": ("fly", *BACK),
          "D": ("fly", *RIGHT), "right": ("fly", *RIGHT), "A": ("fly", *LEFT), "left": ("fly", *LEFT)}),
    Keys("Q E, PgDn PgUp", "fly down / up",
         {"Q": ("fly", *DOWN), "page_down": ("fly", *DOWN), "E": ("fly", *UP), "page_up": ("fly", *UP)}),
    Keys("R", "reset the camera to the scene's (Shift+R: reset everything)",
         {"R": ("reset_camera",), "shift+R": ("reset",)}),
    Keys("M", "shade mode: flat -> gouraud -> perpixel (Shift+M: backwards)  D3DRS_SHADEMODE",
         {"M": ("cycle_shade", 1), "shift+M": ("cycle_shade", -1)}),
    Keys("L", "lighting on/off  D3DRS_LIGHTING", {"L": ("toggle", "lighting")}),
    Keys("1 .. 8", "light slot 0 .. 7 on/off  LightEnable (an unset slot gets D3D9's default light)", _lights()),
    Keys("C", "specular on/off  D3DRS_SPECULARENABLE", {"C": ("toggle", "specularenable")}),
    Keys("V", "local viewer on/off  D3DRS_LOCALVIEWER", {"V": ("toggle", "localviewer")}),
    Keys("N", "normalize normals on/off  D3DRS_NORMALIZENORMALS", {"N": ("toggle", "normalizenormals")}),
    Keys("F", "wireframe on/off  D3DRS_FILLMODE", {"F": ("toggle_wireframe",)}),
    Keys("G", "grid size 8 -> 16 -> 32 -> 64 cells per block, footprint kept (Shift+G: backwards)",
         {"G": ("cycle_grid", 1), "shift+G": ("cycle_grid", -1)}),
    Keys("F5 F6 F7 F8", "grid size 8 / 16 / 32 / 64;  0: as in the scene file",
         {"F5": ("set_grid", 8), "F6": ("set_grid", 16), "F7": ("set_grid", 32), "F8": ("set_grid", 64),
          "0": ("set_grid", None), "kp_0": ("set_grid", None)}),
    Keys("B", "add the next terrain block (from the first block, static buffers; 2x2 first)",
         {"B": ("add_block",)}),
    Keys("Shift+B, Backspace", "back to the scene's own blocks",
         {"shift+B": ("clear_terrain",), "backspace": ("clear_terrain",)}),
    Keys("P, F12, PrtSc", "screenshot to PNG (the offscreen image, as `render` writes it)",
         {"P": ("request", "screenshot"), "F12": ("request", "screenshot"),
          "print_screen": ("request", "screenshot")}),
    Keys("I", "print the whole state: render states, lights, grid, terrain, camera",
         {"I": ("request", "state")}),
    Keys("H", "print this key list again", {"H": ("request", "help")}),
    Keys("Esc", "quit", {"escape": ("request", "quit")}),
)

ACTIONS = {name: action for line in KEYS for name, action in line.actions.items()}


def action(name: str):
    """The action of a key name; "shift+X" falls back to X's when it has none of its own."""
    return ACTIONS.get(name) or ACTIONS.get(base_key(name))


def base_key(name: str) -> str:
    """The key without its modifiers: "shift+M" -> "M"."""
    return name.rpartition("+")[2]


def key_help() -> str:
    width = max(len(line.label) for line in KEYS)
    return "keys:\n" + "\n".join(f"  {line.label:<{width}}  {line.help}" for line in KEYS)
