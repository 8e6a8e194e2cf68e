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

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Optional

import numpy as np

from . import d3d
from .scene import Block, Draw, Scene

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENE = ROOT / "assets" / "scenes" / "lab" / "terrain_gouraud.toml"

SHADE_CYCLE = ("flat", "gouraud", "perpixel")
GRID_SIZES = (8, 16, 32, 64)
MAX_TERRAIN_BLOCKS = 64          # 8x8 blocks; the spiral keeps going past the lecture's 2x2
ORBIT_RADIANS_PER_PIXEL = 0.005
ZOOM_PER_WHEEL_STEP = 0.85
FLY_SPEED = 0.5                  # of the starting eye-target distance, per second
FAST = 4.0                       # Shift while flying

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


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


# --- camera -----------------------------------------------------------------------------------------

class CameraRig:
    """Eye, target and up in world space (float64), with orbit, zoom, pan and fly moves."""

    def __init__(self, eye, at, up):
        self.eye = np.array(eye, dtype=np.float64)
        self.at = np.array(at, dtype=np.float64)
        self.up = np.array(up, dtype=np.float64)
        self.start_distance = max(float(np.linalg.norm(self.at - self.eye)), 1e-6)

    @classmethod
    def from_scene(cls, scene: Scene) -> "CameraRig":
        if scene.camera is not None:
            c = scene.camera
            return cls(c.eye, c.at, c.up)
        # An explicit transform.view: the eye and axes from its inverse, the target in front of the eye
        # at the depth of the geometry's centre.
        try:
            inv = np.linalg.inv(scene.view)
        except np.linalg.LinAlgError:
            inv = np.identity(4)
        if not np.all(np.isfinite(inv)):
            inv = np.identity(4)
        eye = inv[3, :3] / inv[3, 3] if inv[3, 3] else inv[3, :3]
        forward = _unit(inv[2, :3])
        up = _unit(inv[1, :3])
        if not np.linalg.norm(forward) > 0:
            forward = np.array([0.0, 0.0, 1.0])
        if not np.linalg.norm(np.cross(up, forward)) > 1e-9:
            up = np.array([0.0, 1.0, 0.0]) if abs(forward[1]) < 0.99 else np.array([0.0, 0.0, 1.0])
        depth = float((_scene_center(scene) - eye) @ forward)
        if not depth > 1e-6:
            depth = float(np.linalg.norm(_scene_center(scene) - eye)) or 1.0
        return cls(eye, eye + forward * depth, up)

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(self.at - self.eye))

    def _axes(self):
        forward = _unit(self.at - self.eye)
        right = _unit(np.cross(self.up, forward))      # left-handed: x = up x z, as D3DXMatrixLookAtLH
        return forward, right, np.cross(forward, right)

    def orbit(self, yaw: float, pitch: float) -> None:
        """Turn the eye around the target: yaw about `up`, pitch toward/away from it (clamped)."""
        axis = _unit(self.up)
        offset = self.eye - self.at
        r = np.linalg.norm(offset)
        if not r > 0:
            return
        vertical = offset @ axis
        horizontal = offset - vertical * axis
        h = np.linalg.norm(horizontal)
        if h > 1e-12 * r:
            horizontal /= h
        else:
            horizontal = _unit(np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 0.0, 1.0]))
        theta = math.atan2(h, vertical)                     # angle between offset and up
        theta = min(max(theta - pitch, 0.02), math.pi - 0.02)
        horizontal = horizontal * math.cos(yaw) + np.cross(axis, horizontal) * math.sin(yaw)
        self.eye = self.at + r * (math.cos(theta) * axis + math.sin(theta) * horizontal)

    def zoom(self, steps: float) -> None:
        offset = self.eye - self.at
        r = np.linalg.norm(offset)
        if not r > 0:
            return
        new_r = min(max(r * ZOOM_PER_WHEEL_STEP ** steps, 1e-3 * self.start_distance), 1e3 * self.start_distance)
        self.eye = self.at + offset * (new_r / r)

    def move(self, forward: float, right: float, upward: float) -> None:
        """Fly: eye and target move together along the view's axes (world units)."""
        f, r, _ = self._axes()
        delta = f * forward + r * right + _unit(self.up) * upward
        self.eye = self.eye + delta
        self.at = self.at + delta

    def pan(self, dx_pixels: float, dy_pixels: float) -> None:
        _, r, u = self._axes()
        scale = self.distance * 0.0015
        delta = (-r * dx_pixels + u * dy_pixels) * scale
        self.eye = self.eye + delta
        self.at = self.at + delta


def _scene_center(scene: Scene) -> np.ndarray:
    """The centre of the scene's bounding box in world space (blocks and draws)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for it in scene.items:
        if isinstance(it, Block):
            span = it.cells * it.cell_width
            pts = np.array([it.origin, np.add(it.origin, (span, 0.0, span))])
            world = it.world
        else:
            pts = it.vertices["position"].astype(np.float64)
            world = it.world
        p = np.c_[pts, np.ones(len(pts))] @ world
        p = p[:, :3] / np.where(p[:, 3:] == 0, 1.0, p[:, 3:])
        lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
    if not np.all(np.isfinite(lo)):
        return np.zeros(3)
    return (lo + hi) / 2


# --- state ------------------------------------------------------------------------------------------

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
        t = self.terrain.template
        out = []
        for bx, bz in sorted(self.terrain.blocks, key=lambda k: (k[1], k[0])):
            origin = (t.origin[0] + bx * self.terrain.size, t.origin[1], t.origin[2] + bz * self.terrain.size)
            out.append(replace(t, origin=origin, where=f"terrain[{bx},{bz}]",
                               render_state=self._state(t.render_state)))
        return out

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
            from .geometry import frame_draws
            scene = self.scene()
            if self.terrain is None:
                self._draws = (frame_draws(scene), "up")
            else:
                cache = self._terrain_draws
                for key in sorted(self.terrain.blocks, key=lambda k: (k[1], k[0])):
                    if key not in cache:       # keep each block's Draw, and so its static buffers
                        d = self.terrain.blocks[key]
                        cache[key] = replace(d, render_state=self._state(d.render_state)) if self.overrides else d
                terrain = [cache[k] for k in sorted(cache, key=lambda k: (k[1], k[0]))]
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
        from .geometry import HeightField, Terrain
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


# --- GL side ----------------------------------------------------------------------------------------

FLIP_VS = """#version 330 core
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
"""
FLIP_FS = """#version 330 core
uniform sampler2D u_image;
out vec4 f_color;
void main() {
    // One texel per pixel, rows mirrored: GL memory row 0 holds D3D's top row.
    ivec2 size = textureSize(u_image, 0);
    ivec2 p = ivec2(gl_FragCoord.xy);
    f_color = vec4(texelFetch(u_image, ivec2(p.x, size.y - 1 - p.y), 0).rgb, 1.0);
}
"""


class LabView:
    """Draws LabState frames offscreen with the shared Renderer, shows them, reads screenshots."""

    def __init__(self, ctx):
        from .renderer import Renderer
        self.ctx = ctx
        self.renderer = Renderer(ctx)
        self.fbo = None
        self.texture = None
        self.depth = None
        self._static_ids = frozenset()
        self._flip = None
        self._flip_vao = None

    def _target(self, size):
        if self.fbo is None or self.fbo.size != size:
            self._release_target()
            self.texture = self.ctx.texture(size, 4)
            self.depth = self.ctx.depth_renderbuffer(size)
            self.fbo = self.ctx.framebuffer(color_attachments=[self.texture], depth_attachment=self.depth)
        return self.fbo

    def _release_target(self):
        for o in (self.fbo, self.texture, self.depth):
            if o is not None:
                o.release()
        self.fbo = self.texture = self.depth = None

    def draw(self, state: LabState, width: int, height: int) -> Scene:
        scene = state.scene(width, height)
        draws, upload = state.frame_draws()
        ids = frozenset(map(id, draws)) if upload == "static" else frozenset()
        if not ids >= self._static_ids:
            self.renderer.release_static()       # blocks or states changed: drop the old buffers
        self._static_ids = ids
        with self.ctx:   # the renderer makes its context current for each frame, and so do we
            fbo = self._target((width, height))
        self.renderer.draw_frame(scene, upload=upload, draws=draws, fbo=fbo)
        return scene

    def read(self) -> np.ndarray:
        """The last frame as (H, W, 4) uint8 RGBA, top row first (as Renderer.render returns it)."""
        w, h = self.fbo.size
        with self.ctx:
            data = self.fbo.read(components=4, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 4).copy()

    def present(self, width: int, height: int) -> None:
        """Copy the offscreen image to the window's framebuffer, mirrored so it stands upright."""
        import moderngl
        ctx = self.ctx
        with ctx:
            if self._flip is None:
                self._flip = ctx.program(vertex_shader=FLIP_VS, fragment_shader=FLIP_FS)
                self._flip_vao = ctx.vertex_array(self._flip, [])
            ctx.screen.use()
            ctx.viewport = (0, 0, width, height)
            ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            ctx.wireframe = False
            self.texture.use(0)
            self._flip["u_image"].value = 0
            self._flip_vao.render(moderngl.TRIANGLE_STRIP, vertices=4)

    def release(self):
        self.renderer.release()
        with self.ctx:
            self._release_target()
            for o in (self._flip_vao, self._flip):
                if o is not None:
                    o.release()
        self._flip = self._flip_vao = None


# --- the command ------------------------------------------------------------------------------------

def register(subparsers) -> None:
    from .cli import int_arg, positive_int
    p = subparsers.add_parser(
        "lab", help="the lab in a window: change shading, lights and grids live",
        description="Open a window (glfw, GL 3.3 core) that draws a scene with the same renderer as\n"
                    "`render`, with keys for what the lecture teaches. Needs a display (X11; Xvfb works).\n"
                    "The frame is drawn offscreen at the window's framebuffer size and shown flipped;\n"
                    "screenshots come from that image, so they equal `render` at the same size.",
        epilog=key_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", nargs="?", default=str(DEFAULT_SCENE),
                   help="scene file (.toml; default assets/scenes/lab/terrain_gouraud.toml)")
    p.add_argument("--width", type=positive_int, help="window width (default: [target] width, 640)")
    p.add_argument("--height", type=positive_int, help="window height (default: [target] height, 480)")
    p.add_argument("--frames", type=int_arg(1), help="render this many frames, then exit (tests, CI)")
    p.add_argument("--screenshot", metavar="PATH",
                   help="save the last frame to PATH as a PNG on exit, exactly as `render` writes it")
    p.add_argument("--shot-dir", default=".", help="folder for P/F12 screenshots (default: current)")
    p.add_argument("--hidden", action="store_true", help="do not show the window (a display is still needed)")
    p.add_argument("-q", "--quiet", action="store_true", help="no key list, diagnostics or change log")
    p.set_defaults(func=cmd_lab)


def write_shot(path: Path, image: np.ndarray, scene_path, say=print) -> None:
    """Write a frame as `render` does (app.images.write_png, atomic) and say so in its words."""
    from .images import write_png
    write_png(path, image)
    say(f"{scene_path} -> {path} ({image.shape[1]}x{image.shape[0]})")


def after_frame(state: LabState, view: LabView, scene_path, say=print) -> Optional[Path]:
    """What a key asked for once the frame is drawn: a screenshot of it, the key list."""
    path = None
    if state.want_screenshot:
        state.want_screenshot = False
        path = state.screenshot_path()
        write_shot(path, view.read(), scene_path, say)
        state.shots.append(path)
    if state.want_help:
        state.want_help = False
        say(key_help())
    return path


def cmd_lab(args) -> int:
    from .cli import check_output_dir, check_output_file, warn
    from .contexts import ContextError, GlfwError, create_window
    from .scene import load_scene

    scene = load_scene(args.scene)
    width = args.width or scene.target.width
    height = args.height or scene.target.height
    shot = Path(args.screenshot) if args.screenshot else None
    if shot is not None:
        check_output_file(shot)
    shot_dir = Path(args.shot_dir)
    check_output_dir(shot_dir)
    warn(scene, args)
    state = LabState(scene, shot_dir=shot_dir)
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    say(key_help())

    import glfw
    try:
        window, ctx = create_window(width, height, state.title(), visible=not args.hidden)
    except GlfwError as e:
        raise ContextError(f"no window: {e}") from None
    except Exception as e:   # moderngl.create_context reports failures as plain Exceptions
        glfw.terminate()
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise ContextError(f"no GL 3.3 context in the window: {first}") from None
    view = None
    try:
        def on_key(win, key, scancode, action, mods):
            msg = state.on_key(key, action, mods)
            if msg:
                say(msg)
        glfw.set_key_callback(window, on_key)
        glfw.set_mouse_button_callback(window, lambda win, b, a, m: state.on_mouse_button(b, a, m))
        glfw.set_cursor_pos_callback(window, lambda win, x, y: state.on_cursor(x, y))
        glfw.set_scroll_callback(window, lambda win, x, y: state.on_scroll(x, y))
        view = LabView(ctx)
        say(f"window {width}x{height}, framebuffer {'x'.join(map(str, glfw.get_framebuffer_size(window)))}, "
            f"{ctx.info.get('GL_RENDERER', '?')} ({ctx.info.get('GL_VERSION', '?')})")

        frames, drawn = args.frames, 0
        start = last = last_title = time.perf_counter()
        window_frames, title, fps = 0, None, None
        while not glfw.window_should_close(window) and not state.want_quit:
            if frames is not None and drawn >= frames:
                break
            glfw.poll_events()
            now = time.perf_counter()
            state.update(now - last)
            last = now
            fw, fh = glfw.get_framebuffer_size(window)
            if fw <= 0 or fh <= 0:           # minimised
                glfw.wait_events_timeout(0.1)
                continue
            view.draw(state, fw, fh)
            view.present(fw, fh)
            glfw.swap_buffers(window)
            drawn += 1
            window_frames += 1
            after_frame(state, view, args.scene, say)
            now = time.perf_counter()
            if now - last_title >= 0.5:
                fps, last_title, window_frames = window_frames / (now - last_title), now, 0
            t = state.title(fps)
            if t != title:                  # the state or the fps changed
                glfw.set_window_title(window, t)
                title = t
        elapsed = time.perf_counter() - start
        if drawn:
            say(f"{drawn} frames in {elapsed:.2f} s ({drawn / elapsed:.1f} fps)" if elapsed > 0 else
                f"{drawn} frames")
        if shot is not None and view.fbo is not None:
            write_shot(shot, view.read(), args.scene, say)
    except GlfwError as e:
        raise ContextError(str(e)) from None
    finally:
        if view is not None:
            view.release()
        glfw.destroy_window(window)
        glfw.terminate()
    return 0
