"""The lab's keys: one table that the key list (--help, start-up, H) and LabState's dispatch both read.

Keys are named in the lab's own words, not glfw's: letters and F keys as printed on them ("M", "F5"),
digits "1", other keys in lower case ("escape", "page_up", "backspace", "kp_1" on the keypad), with
"shift+" in front while Shift is down ("shift+M"). A shifted name with no line of its own acts as the
key without Shift. The mouse is named the same way: "left drag", "right drag", "wheel". The window
(window.py) turns glfw's codes into these names.

An action is a callable of the LabState: `act(state)` for a key, `act(state, dx, dy)` for a drag (pixels),
`act(state, steps)` for the wheel. A Fly action moves the camera while its key is held (LabState.update),
every other key acts once per press.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Keys:
    """One line of the key list: how it shows its keys, what they do, and each key's action."""
    label: str
    help: str
    actions: dict                # key name -> action (a callable of the LabState, or a Fly)


@dataclass(frozen=True)
class Fly:
    """Held, it moves the eye and the target along the view's axes: (forward, right, up) unit steps,
    summed over the held keys and scaled by the time held (LabState.update)."""
    step: tuple


def _toggle(name: str) -> Callable:
    return lambda s: s.toggle(name)


def _request(what: str) -> Callable:
    return lambda s: s.request(what)


def _set_grid(cells) -> Callable:
    return lambda s: s.set_grid(cells)


def _lights() -> dict:
    def toggle(index):
        return lambda s: s.toggle_light(index)
    top = {str(i): toggle(i - 1) for i in range(1, 9)}
    return {**top, **{f"kp_{i}": toggle(i - 1) for i in range(1, 9)}}


FORWARD, BACK, RIGHT, LEFT, UP, DOWN = (Fly((1, 0, 0)), Fly((-1, 0, 0)), Fly((0, 1, 0)), Fly((0, -1, 0)),
                                        Fly((0, 0, 1)), Fly((0, 0, -1)))

KEYS = (
    Keys("left drag", "orbit the camera around its target (not below the terrain)",
         {"left drag": lambda s, dx, dy: s.orbit(dx, dy)}),
    Keys("right drag", "pan: move the camera and its target sideways",
         {"right drag": lambda s, dx, dy: s.pan(dx, dy)}),
    Keys("wheel", "zoom: move the eye toward / away from the target (out only while the far plane clips nothing)",
         {"wheel": lambda s, steps: s.zoom(steps)}),
    Keys("W A S D, arrows", "fly forward / left / back / right (hold Shift: 4x faster)",
         {"W": FORWARD, "up": FORWARD, "S": BACK, "down": BACK, "D": RIGHT, "right": RIGHT, "A": LEFT,
          "left": LEFT}),
    Keys("Q E, PgDn PgUp", "fly down / up", {"Q": DOWN, "page_down": DOWN, "E": UP, "page_up": UP}),
    Keys("R", "reset the camera to the scene's (Shift+R: reset everything)",
         {"R": lambda s: s.reset_camera(), "shift+R": lambda s: s.reset()}),
    Keys("M", "shade mode: flat -> gouraud -> perpixel (Shift+M: backwards)  D3DRS_SHADEMODE",
         {"M": lambda s: s.cycle_shade(1), "shift+M": lambda s: s.cycle_shade(-1)}),
    Keys("L", "lighting on/off  D3DRS_LIGHTING", {"L": _toggle("lighting")}),
    Keys("1 .. 8", "light slot 0 .. 7 on/off  LightEnable (an unset slot gets D3D9's default light)", _lights()),
    Keys("C", "specular on/off  D3DRS_SPECULARENABLE", {"C": _toggle("specularenable")}),
    Keys("V", "local viewer on/off  D3DRS_LOCALVIEWER", {"V": _toggle("localviewer")}),
    Keys("N", "normalize normals on/off  D3DRS_NORMALIZENORMALS", {"N": _toggle("normalizenormals")}),
    Keys("F", "wireframe on/off  D3DRS_FILLMODE", {"F": lambda s: s.toggle_wireframe()}),
    Keys("G", "grid size 8 -> 16 -> 32 -> 64 cells per block, footprint kept (Shift+G: backwards)",
         {"G": lambda s: s.cycle_grid(1), "shift+G": lambda s: s.cycle_grid(-1)}),
    Keys("F5 F6 F7 F8", "grid size 8 / 16 / 32 / 64;  0: as in the scene file",
         {"F5": _set_grid(8), "F6": _set_grid(16), "F7": _set_grid(32), "F8": _set_grid(64),
          "0": _set_grid(None), "kp_0": _set_grid(None)}),
    Keys("B", "add the next terrain block (from the first block, static buffers; 2x2 first)",
         {"B": lambda s: s.add_block()}),
    Keys("Shift+B, Backspace", "back to the scene's own blocks",
         {"shift+B": lambda s: s.clear_terrain(), "backspace": lambda s: s.clear_terrain()}),
    Keys("P, F12, PrtSc", "screenshot to PNG (the offscreen image, as `render` writes it)",
         {"P": _request("screenshot"), "F12": _request("screenshot"), "print_screen": _request("screenshot")}),
    Keys("I", "print the whole state: render states, lights, grid, terrain, camera", {"I": _request("state")}),
    Keys("H", "print this key list again", {"H": _request("help")}),
    Keys("Esc", "quit", {"escape": _request("quit")}),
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
