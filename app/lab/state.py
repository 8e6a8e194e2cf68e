"""`python -m app lab [SCENE]`: the lecture's lab in a window, drawn by the same Renderer as `render`.

The window shows one scene and lets the user change what the lecture teaches while it runs: the shade
mode, lighting, each of the 8 light slots, specular, local viewer, normalize normals, wireframe, the grid
size of the blocks (8/16/32/64 cells) and the dynamic terrain (32x32 blocks created one key press at a
time). The camera orbits (mouse drag), zooms (wheel) and flies (WASD/arrows).

Everything the keys change lives in LabState, a plain object with no GL and no window: it takes key
names, drags and wheel steps in its own words (keys.py holds the table of what each does), and scene()
turns the state into a Scene (dataclasses.replace on the loaded one) each frame, so key handling is
tested without a window. LabView (view.py) is the GL side, window.py the glfw loop that translates
glfw's codes into key names.
"""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Optional

import numpy as np

from .. import d3d
from ..files import count
from ..plan.options import DrawOptions
from ..resources import SCENE_DIR
from ..scene import Block, Draw, Scene
from .camera import (FAST, FLY_SPEED, GROUND_MARGIN, ORBIT_RADIANS_PER_PIXEL, CameraRig, far_plane,
                     ground_clearance, scene_corners)
from .keys import ACTIONS, Fly, action, base_key

DEFAULT_SCENE = SCENE_DIR / "lab" / "terrain_gouraud.toml"
SHADE_CYCLE = ("flat", "gouraud", "perpixel")
GRID_SIZES = (8, 16, 32, 64)
MAX_TERRAIN_BLOCKS = 64          # 8x8 blocks; the spiral keeps going past the lecture's 2x2
REQUESTS = ("screenshot", "state", "help", "quit")   # what a key can ask of the window


class LabState:
    """What the user has changed, on top of the loaded scene; scene() gives the frame to draw.

    on_key returns a one-line description of what it changed (or None): the change log the window
    prints. What a key asks of the window (a screenshot, the key list, the state line, quitting) waits
    in `requests` until the window has done it.
    """

    def __init__(self, scene: Scene, shot_dir=".", shot_stem: Optional[str] = None):
        self.base = scene
        self.shot_dir = Path(shot_dir)
        self.shot_stem = shot_stem or f"lab-{Path(scene.path).stem}"
        self.blocks = [it for it in scene.items if isinstance(it, Block)]
        self.far = far_plane(scene.projection)      # the projection's far is the scene's, never changed
        self.held: set = set()          # key names (without shift+) that are down
        self.requests: set = set()
        self.shots: list = []
        self.reset()
        self._clearance = ground_clearance(scene, GROUND_MARGIN * self.rig.start_distance)

    # --- resetting --------------------------------------------------------------------------------

    def reset(self) -> str:
        self.overrides: dict = {}       # RenderState field -> value, applied to every draw and block
        self.lights = tuple(self.base.lights)
        self.flipped: set = set()       # light indices keys 1-8 turned over, in every draw that has them
        self.grid: Optional[int] = None
        self.terrain = None             # app.scene.Terrain while the dynamic-terrain exercise runs
        self.version = 0                # bumped whenever the geometry or its states change
        self._draws = None
        self._terrain_draws: dict = {}  # terrain block key -> its Draw with the lab's states
        self.reset_camera()
        return "everything reset to the scene file"

    def reset_camera(self) -> str:
        self.rig = CameraRig.from_scene(self.base)
        self.moved = False
        return "camera reset"

    def _changed(self, states: bool = True) -> None:
        """Something the frame's draws depend on changed; `states`: their render states or blocks."""
        self.version += 1
        self._draws = None
        if states:
            self._terrain_draws = {}

    # --- effective state --------------------------------------------------------------------------

    @property
    def render_state(self) -> d3d.RenderState:
        return self.base.render_state.updated(**self.overrides)

    def _state(self, st: d3d.RenderState) -> d3d.RenderState:
        return st.updated(**self.overrides) if self.overrides else st

    def _resized(self, b: Block) -> Block:
        """The block at the lab's grid size, its footprint (cells x cell_width) kept."""
        if self.grid is not None and b.cells != self.grid:
            b = replace(b, cells=self.grid, cell_width=b.cells * b.cell_width / self.grid)
        return b

    def _own_lights(self, lights: Optional[tuple]) -> Optional[tuple]:
        """A draw's own light slots with the lab's toggles applied (None: the frame's, toggled already)."""
        if lights is None or not self.flipped:
            return lights
        return tuple(replace(s, enabled=not s.enabled) if s.index in self.flipped else s for s in lights)

    def _block(self, b: Block) -> Block:
        return replace(self._resized(b), render_state=self._state(b.render_state), lights=self._own_lights(b.lights))

    def _template(self) -> Block:
        """The terrain's first block: the scene's first block at the current grid size."""
        return self._resized(self.blocks[0])

    @staticmethod
    def _with_terrain(items, terrain: list) -> list:
        """The scene's items with its blocks replaced by the terrain's, where the first block stood."""
        out, placed = [], False
        for it in items:
            if not isinstance(it, Block):
                out.append(it)
            elif not placed:
                out.extend(terrain)
                placed = True
        return out

    @property
    def terrain_blocks(self) -> list:
        """The terrain's blocks as [[block]] tables, in the order they are drawn."""
        if self.terrain is None:
            return []
        return [replace(b, render_state=self._state(b.render_state), lights=self._own_lights(b.lights))
                for b in (self.terrain.block(*k) for k in self.terrain.keys())]

    def scene(self, width: Optional[int] = None, height: Optional[int] = None) -> Scene:
        """The frame as a Scene: the loaded one with the lab's states, lights, blocks and camera."""
        s = self.base
        if self.terrain is None:
            items = tuple(self._block(it) if isinstance(it, Block) else self._draw(it) for it in s.items)
        else:
            items = tuple(self._with_terrain([it if isinstance(it, Block) else self._draw(it) for it in s.items],
                                             self.terrain_blocks))
        s = replace(s, render_state=self.render_state, lights=self.lights, items=items)
        if self.moved:
            eye, at, up = (tuple(float(x) for x in v) for v in (self.rig.eye, self.rig.at, self.rig.up))
            if s.camera is not None:
                cam = replace(s.camera, eye=eye, at=at, up=up)
                s = replace(s, camera=cam, view=cam.view(),
                            projection=cam.projection(s.target.width, s.target.height))
            else:
                s = replace(s, view=d3d.look_at_lh(eye, at, up))
        if width is not None or height is not None:
            s = s.with_size(width or s.target.width, height or s.target.height)
        return s

    def _draw(self, d: Draw) -> Draw:
        if not self.overrides and (d.lights is None or not self.flipped):
            return d
        return replace(d, render_state=self._state(d.render_state), lights=self._own_lights(d.lights))

    def frame_draws(self):
        """(draws, DrawOptions) for this frame; the same Draw objects until the state changes.

        The scene's own blocks go up per frame like DrawIndexedPrimitiveUP (as `render` draws them);
        the terrain's blocks are made once and drawn from static buffers.
        """
        if self._draws is None:
            from ..scene import frame_draws
            scene = self.scene()
            if self.terrain is None:
                self._draws = (frame_draws(scene), DrawOptions())
            else:
                cache = self._terrain_draws
                for key in self.terrain.keys():
                    if key not in cache:       # keep each block's Draw, and so its static buffers
                        cache[key] = self._draw(self.terrain.blocks[key])
                terrain = [cache[k] for k in self.terrain.keys()]
                self._draws = (self._with_terrain(scene.items, terrain), DrawOptions(upload="static"))
        return self._draws

    # --- changes ----------------------------------------------------------------------------------

    def set_state(self, **changes) -> str:
        self.overrides.update(changes)
        self._changed()
        return ", ".join(f"{k} = {_onoff(v)}" for k, v in changes.items())

    def toggle(self, name: str) -> str:
        return self.set_state(**{name: not getattr(self.render_state, name)})

    def cycle_shade(self, step: int = 1) -> str:
        cur = self.render_state.shademode
        cur = "gouraud" if cur == "phong" else cur
        return self.set_state(shademode=SHADE_CYCLE[(SHADE_CYCLE.index(cur) + step) % len(SHADE_CYCLE)])

    def toggle_wireframe(self) -> str:
        return self.set_state(fillmode="solid" if self.render_state.fillmode == "wireframe" else "wireframe")

    def toggle_light(self, index: int) -> str:
        slots = {s.index: s for s in self.lights}
        slot = slots.get(index)
        if slot is None:
            slot = d3d.LightSlot(index=index, enabled=False, light=d3d.DEFAULT_LIGHT)
        if not slot.enabled and sum(s.enabled for s in self.lights) >= d3d.MAX_ACTIVE_LIGHTS:
            return f"light {index} stays off: D3D9 hardware enables at most {d3d.MAX_ACTIVE_LIGHTS} lights"
        flipped = self.flipped ^ {index}
        for it in self.base.items:         # a draw with its own lights: the slot turns over there too
            mine = {s.index: s for s in it.lights or ()}
            if index in mine and not mine[index].enabled ^ (index in self.flipped) and sum(
                    s.enabled ^ (s.index in self.flipped) for s in mine.values()) >= d3d.MAX_ACTIVE_LIGHTS:
                return (f"light {index} stays off: {it.where} would have more than {d3d.MAX_ACTIVE_LIGHTS} "
                        "lights on")
        self.flipped = flipped
        slots[index] = replace(slot, enabled=not slot.enabled)
        self.lights = tuple(sorted(slots.values(), key=lambda s: s.index))
        if any(it.lights is not None for it in self.base.items):
            # the draws carry their lights: make them again, the terrain's too when its template does
            self._changed(states=self.terrain is not None and self._template().lights is not None)
        return f"light {index} ({slots[index].light.type}) {_onoff(slots[index].enabled)}"

    def set_grid(self, cells: Optional[int]) -> str:
        if not self.blocks:
            return "this scene has no [[block]] to change the grid of"
        self.grid = cells
        if self.terrain is not None:
            self._rebuild_terrain(len(self.terrain.blocks))
        self._changed()
        if cells is None:
            return "grid as in the scene file"
        n = cells + 1
        return f"grid {cells}x{cells} cells per block ({n * n} vertices, {2 * cells * cells} triangles)"

    def cycle_grid(self, step: int = 1) -> str:
        if not self.blocks:
            return self.set_grid(None)
        cur = self.grid if self.grid is not None else self.blocks[0].cells
        if cur in GRID_SIZES:
            nxt = GRID_SIZES[(GRID_SIZES.index(cur) + step) % len(GRID_SIZES)]
        else:
            bigger = [g for g in GRID_SIZES if (g > cur if step > 0 else g < cur)]
            nxt = (bigger[0] if step > 0 else bigger[-1]) if bigger else GRID_SIZES[0 if step > 0 else -1]
        return self.set_grid(nxt)

    def _rebuild_terrain(self, count: int) -> None:
        from ..scene import HeightField, Terrain
        template = self._template()
        self.terrain = Terrain(field=HeightField(self.base.heightfield), template=template,
                               anchor=tuple(template.origin))
        for _ in range(count):
            self.terrain.add_next()

    def add_block(self) -> str:
        if not self.blocks:
            return "this scene has no [[block]] to use as the terrain's template"
        if self.terrain is None:
            self._rebuild_terrain(0)
        if len(self.terrain.blocks) >= MAX_TERRAIN_BLOCKS:
            return f"the terrain has {MAX_TERRAIN_BLOCKS} blocks already"
        before = set(self.terrain.blocks)
        self.terrain.add_next()
        (key,) = set(self.terrain.blocks) - before
        self._changed(states=False)     # the blocks made before keep their Draws and buffers
        return f"terrain block {key} added: {count(len(self.terrain.blocks), 'block')}"

    def clear_terrain(self) -> str:
        if self.terrain is None:
            return None
        self.terrain = None
        self._changed()
        return "back to the scene's own blocks"

    def screenshot_path(self) -> Path:
        n = 1
        while True:
            p = self.shot_dir / f"{self.shot_stem}-{n:03d}.png"
            if not p.exists() and p not in self.shots:
                return p
            n += 1

    def request(self, what: str) -> None:
        """Ask the window for one of REQUESTS once this frame is drawn."""
        self.requests.add(what)

    # --- the camera ---------------------------------------------------------------------------------

    def orbit(self, dx: float, dy: float) -> None:
        """A drag of (dx, dy) pixels turns the eye around the target; it stays above the terrain."""
        self.rig.orbit(dx * ORBIT_RADIANS_PER_PIXEL, dy * ORBIT_RADIANS_PER_PIXEL, self._clearance)
        self.moved = True

    def pan(self, dx: float, dy: float) -> None:
        self.rig.pan(dx, dy)
        self.moved = True

    def zoom(self, steps: float) -> None:
        """The wheel moves the eye; zooming out stops before the far plane would clip the scene.

        The projection stays the scene's own (its near/far, its depth precision: what D3D9 draws with
        that file), so the zoom is what gives way, not the far plane."""
        corners = scene_corners(self.scene()) if math.isfinite(self.far) else None
        self.rig.zoom(steps, math.inf if corners is None else self.rig.zoom_limit(corners, self.far))
        self.moved = True

    def fly(self, forward: float, right: float, upward: float) -> None:
        """Eye and target move together along the view's axes (world units)."""
        self.rig.move(forward, right, upward)
        self.moved = True

    # --- events (key names, drags and wheel steps: keys.py) -------------------------------------------

    def on_key(self, name: str, how: str = "press") -> Optional[str]:
        """A key `name` went down ("press"), repeated ("repeat") or up ("release"). Keys act once per
        press, not on repeat; "fly" keys act while held (update)."""
        key = base_key(name)
        if how == "release":
            self.held.discard(key)
            return None
        self.held.add(key)
        act = action(name)
        if how != "press" or act is None or isinstance(act, Fly):
            return None
        return act(self)

    def on_drag(self, button: str, dx: float, dy: float) -> None:
        """The mouse moved (dx, dy) pixels with `button` ("left", "right") down."""
        act = ACTIONS.get(f"{button} drag")
        if act is not None and (dx or dy):
            act(self, dx, dy)

    def on_scroll(self, steps: float) -> None:
        """The wheel turned `steps` notches (> 0: away from the user, zoom in)."""
        if steps:
            ACTIONS["wheel"](self, steps)

    def update(self, dt: float) -> None:
        """Advance time: fly while "fly" keys are held (Shift held: FAST times faster)."""
        if not self.held or dt <= 0:
            return
        flying = [ACTIONS[k].step for k in self.held if isinstance(ACTIONS.get(k), Fly)]
        if not flying:
            return
        f, r, u = np.sum(flying, axis=0, dtype=np.float64)
        if f == r == u == 0:
            return
        speed = FLY_SPEED * self.rig.start_distance * dt * (FAST if "shift" in self.held else 1.0)
        self.fly(f * speed, r * speed, u * speed)

    # --- title and state line ----------------------------------------------------------------------

    def summary(self) -> list:
        """The state in the order that matters: shade mode, lighting and lights first (the title)."""
        st = self.render_state
        on = [str(s.index) for s in self.lights if s.enabled]
        differ = " (draws differ)" if self.base.per_draw else ""   # some draw has its own lights or material
        parts = [st.shademode, f"lighting {_onoff(st.lighting)}", f"lights {' '.join(on) if on else 'none'}{differ}",
                 f"specular {_onoff(st.specularenable)}", f"local viewer {_onoff(st.localviewer)}",
                 f"normalize {_onoff(st.normalizenormals)}", st.fillmode]
        if self.blocks:
            cells = self.grid if self.grid is not None else (
                self.blocks[0].cells if len({b.cells for b in self.blocks}) == 1 else "file")
            parts.append(f"grid {cells}")
            if self.terrain is not None:
                parts.append(f"terrain {count(len(self.terrain.blocks), 'block')}")
        return parts

    def title(self, fps: Optional[float] = None) -> str:
        """Short, so that a 640-pixel window shows it whole: shade mode, lighting, lights, fps, scene.
        The rest of the state is one key away (I: status())."""
        parts = self.summary()[:3] + ([f"{fps:.0f} fps"] if fps is not None else [])
        return f"{', '.join(parts)} - {Path(self.base.path).stem}"

    def status(self) -> str:
        """The whole state on one line (the I key), the camera as a [camera] table would give it."""
        eye, at = (", ".join(f"{float(x):.6g}" for x in v) for v in (self.rig.eye, self.rig.at))
        return f"{Path(self.base.path).name}: {', '.join(self.summary())}; eye [{eye}], at [{at}]"


def _onoff(v) -> str:
    if isinstance(v, bool):
        return "on" if v else "off"
    return str(v)
