"""`python -m app lab [SCENE]`: the lecture's lab in a window, drawn by the same Renderer as `render`.

The window shows one scene and lets the user change what the lecture teaches while it runs: the shade
mode, lighting, each of the 8 light slots, specular, local viewer, normalize normals, wireframe, the grid
size of the blocks (8/16/32/64 cells) and the dynamic terrain (32x32 blocks created one key press at a
time). The camera orbits (mouse drag), zooms (wheel) and flies (WASD/arrows).

Everything the keys change lives in LabState, a plain object with no GL and no window: its on_key /
on_mouse_button / on_cursor / on_scroll methods take glfw's constants, and scene() turns the state into
a Scene (dataclasses.replace on the loaded one) each frame, so key handling is tested without a window.
LabView is the GL side: it draws the frame into an offscreen framebuffer of the window's framebuffer
size, shows that image flipped onto the window (the renderer's vertex shader puts D3D's top row in GL
memory row 0) and reads screenshots from the same offscreen image, so a screenshot equals `render`.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Optional

from .. import d3d
from ..resources import SCENE_DIR
from ..scene import Block, Draw, Scene
from .camera import FAST, FLY_SPEED, ORBIT_RADIANS_PER_PIXEL, CameraRig

DEFAULT_SCENE = SCENE_DIR / "lab" / "terrain_gouraud.toml"
SHADE_CYCLE = ("flat", "gouraud", "perpixel")
GRID_SIZES = (8, 16, 32, 64)
MAX_TERRAIN_BLOCKS = 64          # 8x8 blocks; the spiral keeps going past the lecture's 2x2

# Key list: (keys, what they do). --help, the start-up print and H all show this one list.
KEY_HELP = (
    ("left drag", "orbit the camera around its target"),
    ("right drag", "pan: move the camera and its target sideways"),
    ("wheel", "zoom: move the eye toward / away from the target"),
    ("W A S D, arrows", "fly forward / left / back / right (hold Shift: 4x faster)"),
    ("Q E, PgDn PgUp", "fly down / up"),
    ("R", "reset the camera to the scene's (Shift+R: reset everything)"),
    ("M", "shade mode: flat -> gouraud -> perpixel (Shift+M: backwards)  D3DRS_SHADEMODE"),
    ("L", "lighting on/off  D3DRS_LIGHTING"),
    ("1 .. 8", "light slot 0 .. 7 on/off  LightEnable (an unset slot gets D3D9's default light)"),
    ("C", "specular on/off  D3DRS_SPECULARENABLE"),
    ("V", "local viewer on/off  D3DRS_LOCALVIEWER"),
    ("N", "normalize normals on/off  D3DRS_NORMALIZENORMALS"),
    ("F", "wireframe on/off  D3DRS_FILLMODE"),
    ("G", "grid size 8 -> 16 -> 32 -> 64 cells per block, footprint kept (Shift+G: backwards)"),
    ("F5 F6 F7 F8", "grid size 8 / 16 / 32 / 64;  0: as in the scene file"),
    ("B", "add the next terrain block (from the first block, static buffers; 2x2 first)"),
    ("Shift+B, Backspace", "back to the scene's own blocks"),
    ("P, F12", "screenshot to PNG (the offscreen image, as `render` writes it)"),
    ("H", "print this key list again"),
    ("Esc", "quit"),
)


def key_help() -> str:
    width = max(len(k) for k, _ in KEY_HELP)
    return "keys:\n" + "\n".join(f"  {k:<{width}}  {what}" for k, what in KEY_HELP)


class LabState:
    """What the user has changed, on top of the loaded scene; scene() gives the frame to draw.

    on_key & co. return a one-line description of what they changed (or None); the window prints it.
    """

    def __init__(self, scene: Scene, shot_dir=".", shot_stem: Optional[str] = None):
        import glfw
        self._glfw = glfw
        self.base = scene
        self.shot_dir = Path(shot_dir)
        self.shot_stem = shot_stem or f"lab-{Path(scene.path).stem}"
        self.blocks = [it for it in scene.items if isinstance(it, Block)]
        self.held: set = set()
        self.drag = None                # (button, x, y) while a mouse button is down
        self.cursor = None
        self.want_screenshot = False
        self.want_help = False
        self.want_quit = False
        self.shots: list = []
        self.reset()

    # --- resetting --------------------------------------------------------------------------------

    def reset(self) -> None:
        self.overrides: dict = {}       # RenderState field -> value, applied to every draw and block
        self.lights = tuple(self.base.lights)
        self.grid: Optional[int] = None
        self.terrain = None             # geometry.Terrain while the dynamic-terrain exercise runs
        self.version = 0                # bumped whenever the geometry or its states change
        self._draws = None
        self._terrain_draws: dict = {}  # terrain block key -> its Draw with the lab's states
        self.reset_camera()

    def reset_camera(self) -> None:
        self.rig = CameraRig.from_scene(self.base)
        self.moved = False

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

    def _block(self, b: Block) -> Block:
        return replace(self._resized(b), render_state=self._state(b.render_state))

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
        return [replace(b, render_state=self._state(b.render_state))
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
        return replace(d, render_state=self._state(d.render_state)) if self.overrides else d

    def frame_draws(self):
        """(draws, upload) for this frame; the same Draw objects until the state changes.

        The scene's own blocks go up per frame like DrawIndexedPrimitiveUP (as `render` draws them);
        the terrain's blocks are made once and drawn from static buffers.
        """
        if self._draws is None:
            from ..scene import frame_draws
            scene = self.scene()
            if self.terrain is None:
                self._draws = (frame_draws(scene), "up")
            else:
                cache = self._terrain_draws
                for key in self.terrain.keys():
                    if key not in cache:       # keep each block's Draw, and so its static buffers
                        d = self.terrain.blocks[key]
                        cache[key] = replace(d, render_state=self._state(d.render_state)) if self.overrides else d
                terrain = [cache[k] for k in self.terrain.keys()]
                self._draws = (self._with_terrain(scene.items, terrain), "static")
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
        slots[index] = replace(slot, enabled=not slot.enabled)
        self.lights = tuple(sorted(slots.values(), key=lambda s: s.index))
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
        return f"terrain block {key} added: {len(self.terrain.blocks)} blocks"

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

    # --- events (glfw constants) ------------------------------------------------------------------

    def _move_keys(self) -> dict:
        g = self._glfw
        return {g.KEY_W: (1, 0, 0), g.KEY_UP: (1, 0, 0), g.KEY_S: (-1, 0, 0), g.KEY_DOWN: (-1, 0, 0),
                g.KEY_D: (0, 1, 0), g.KEY_RIGHT: (0, 1, 0), g.KEY_A: (0, -1, 0), g.KEY_LEFT: (0, -1, 0),
                g.KEY_E: (0, 0, 1), g.KEY_PAGE_UP: (0, 0, 1), g.KEY_Q: (0, 0, -1), g.KEY_PAGE_DOWN: (0, 0, -1)}

    def on_key(self, key: int, action: int, mods: int = 0) -> Optional[str]:
        g = self._glfw
        moves = self._move_keys()
        if action == g.RELEASE:
            self.held.discard(key)
            return None
        if key in moves or key in (g.KEY_LEFT_SHIFT, g.KEY_RIGHT_SHIFT):
            self.held.add(key)
            return None
        if action != g.PRESS:            # toggles act once per press, not on key repeat
            return None
        shift = bool(mods & g.MOD_SHIFT)
        back = -1 if shift else 1
        lights = {getattr(g, f"KEY_{i}"): i - 1 for i in range(1, 9)}
        lights.update({getattr(g, f"KEY_KP_{i}"): i - 1 for i in range(1, 9)})
        if key in lights:
            return self.toggle_light(lights[key])
        if key == g.KEY_M:
            return self.cycle_shade(back)
        if key == g.KEY_L:
            return self.toggle("lighting")
        if key == g.KEY_C:
            return self.toggle("specularenable")
        if key == g.KEY_V:
            return self.toggle("localviewer")
        if key == g.KEY_N:
            return self.toggle("normalizenormals")
        if key == g.KEY_F:
            return self.toggle_wireframe()
        if key == g.KEY_G:
            return self.cycle_grid(back)
        grids = {g.KEY_F5: 8, g.KEY_F6: 16, g.KEY_F7: 32, g.KEY_F8: 64, g.KEY_0: None, g.KEY_KP_0: None}
        if key in grids:
            return self.set_grid(grids[key])
        if key == g.KEY_B:
            return self.clear_terrain() if shift else self.add_block()
        if key == g.KEY_BACKSPACE:
            return self.clear_terrain()
        if key in (g.KEY_P, g.KEY_F12, g.KEY_PRINT_SCREEN):
            self.want_screenshot = True
            return None
        if key == g.KEY_R:
            if shift:
                self.reset()
                return "everything reset to the scene file"
            self.reset_camera()
            return "camera reset"
        if key == g.KEY_H:
            self.want_help = True
            return None
        if key == g.KEY_ESCAPE:
            self.want_quit = True
            return None
        return None

    def on_mouse_button(self, button: int, action: int, mods: int = 0) -> None:
        g = self._glfw
        if action == g.PRESS and button in (g.MOUSE_BUTTON_LEFT, g.MOUSE_BUTTON_RIGHT):
            x, y = self.cursor if self.cursor is not None else (0.0, 0.0)
            self.drag = (button, x, y)
        elif action == g.RELEASE and self.drag is not None and self.drag[0] == button:
            self.drag = None

    def on_cursor(self, x: float, y: float) -> None:
        g = self._glfw
        self.cursor = (float(x), float(y))
        if self.drag is None:
            return
        button, x0, y0 = self.drag
        dx, dy = x - x0, y - y0
        self.drag = (button, float(x), float(y))
        if dx == 0 and dy == 0:
            return
        if button == g.MOUSE_BUTTON_LEFT:
            self.rig.orbit(dx * ORBIT_RADIANS_PER_PIXEL, dy * ORBIT_RADIANS_PER_PIXEL)
        else:
            self.rig.pan(dx, dy)
        self.moved = True

    def on_scroll(self, xoffset: float, yoffset: float) -> None:
        if yoffset:
            self.rig.zoom(yoffset)
            self.moved = True

    def update(self, dt: float) -> None:
        """Advance time: fly while movement keys are held."""
        g = self._glfw
        if not self.held or dt <= 0:
            return
        moves = self._move_keys()
        f = r = u = 0.0
        for k in self.held:
            if k in moves:
                df, dr, du = moves[k]
                f, r, u = f + df, r + dr, u + du
        if f == r == u == 0:
            return
        speed = FLY_SPEED * self.rig.start_distance * dt
        if self.held & {g.KEY_LEFT_SHIFT, g.KEY_RIGHT_SHIFT}:
            speed *= FAST
        self.rig.move(f * speed, r * speed, u * speed)
        self.moved = True

    # --- title ------------------------------------------------------------------------------------

    def title(self, fps: Optional[float] = None) -> str:
        st = self.render_state
        on = [str(s.index) for s in self.lights if s.enabled]
        parts = [f"D3D9 lab: {Path(self.base.path).name}", st.shademode,
                 f"lighting {_onoff(st.lighting)}", f"lights {' '.join(on) if on else 'none'}",
                 f"specular {_onoff(st.specularenable)}", f"local viewer {_onoff(st.localviewer)}",
                 f"normalize {_onoff(st.normalizenormals)}", st.fillmode]
        if self.blocks:
            cells = self.grid if self.grid is not None else (
                self.blocks[0].cells if len({b.cells for b in self.blocks}) == 1 else "file")
            parts.append(f"grid {cells}")
            if self.terrain is not None:
                parts.append(f"terrain {len(self.terrain.blocks)} blocks")
        if fps is not None:
            parts.append(f"{fps:.1f} fps")
        return " | ".join(parts)


def _onoff(v) -> str:
    if isinstance(v, bool):
        return "on" if v else "off"
    return str(v)
