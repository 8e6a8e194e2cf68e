"""Device: IDirect3DDevice9's fixed-function calls as a thin recorder over the scene model.

Set* calls change the device state, checked by d3d.rules (the rules the scene loader applies too, so a
frame the device accepts is a file the loader accepts); a refused call leaves the state as it was. Each
Draw*UP call copies its vertices and indices at the call, together with the states, transforms, lights
and material in force, as one scene-model Draw; Present() turns the frame
into one Scene (the state most draws share is the frame's, a draw carries its own where it differs) and
renders it with the same Renderer as `render` (screen.py: the context, back buffer and window). scene()
and save_scene() give that Scene and its file.
"""
from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path
from typing import Optional

import numpy as np

from .. import d3d
from ..d3d import DEFAULT_LIGHT, FVF, Light, LightSlot, Material, RenderState, rules
from ..diagnostics import diagnose
from ..files import count as count_of
from ..scene import Draw, DrawState, Scene, Target
from . import scenefile
from .screen import Screen
from .constants import (D3DCLEAR_TARGET, D3DCLEAR_ZBUFFER, D3DFMT_INDEX16, D3DTS_PROJECTION, D3DTS_VIEW,
                        D3DTS_WORLD, LIGHT_TYPES, PRIMITIVES, RENDER_STATES, TRANSFORMS, allowed)
from .structs import (D3D9Warning, D3DLIGHT9, D3DMATERIAL9, D3DError, from_model, fvf_format, fvf_name, model_fields,
                      number)

MAX_DWORD = 0xFFFFFFFF


def _digest(value):
    """A hashable digest of a scene-model value (dataclasses, arrays, tuples): equal digests, equal frames.
    The diagnostics of a frame depend on nothing else, so an unchanged frame is not diagnosed again."""
    if isinstance(value, np.ndarray):
        return (value.shape, value.dtype.str, hash(np.ascontiguousarray(value).tobytes()))
    if is_dataclass(value):
        return (type(value).__name__, *(_digest(getattr(value, f.name)) for f in fields(value)))
    if isinstance(value, (tuple, list)):
        return tuple(_digest(v) for v in value)
    return value


def _most_common(values: list, same):
    """The value most draws share (the first of those tied): the scene file's default for it."""
    groups = []                                    # [value, count], in first-use order
    for v in values:
        for g in groups:
            if same(g[0], v):
                g[1] += 1
                break
        else:
            groups.append([v, 1])
    return max(groups, key=lambda g: g[1])[0]


@dataclass(frozen=True, eq=False)
class Frame:
    target: Target
    draws: tuple                   # Draws, in call order, each with the full DrawState in force at it
    state: DrawState               # in force at Present (the frame's, when it has no draws)
    render_state: RenderState
    world: np.ndarray

    def scene(self, path: Path) -> Scene:
        """The frame as one scene: the View, Projection, material and lights most draws share are the
        frame's, and a draw carries its own only where it differs (so the scene file stays readable)."""
        states = [(d.view, d.projection, d.material, d.lights) for d in self.draws] or [
            (self.state.view, self.state.projection, self.state.material, self.state.lights)]
        eq = lambda a, b: a is b or a == b
        view = _most_common([s[0] for s in states], lambda a, b: a is b or np.array_equal(a, b))
        proj = _most_common([s[1] for s in states], lambda a, b: a is b or np.array_equal(a, b))
        material = _most_common([s[2] for s in states], eq)
        lights = _most_common([s[3] for s in states], eq)
        own = lambda mine, frame, same: None if same(mine, frame) else mine
        arr = lambda a, b: a is b or np.array_equal(a, b)
        draws = tuple(replace(d, view=own(d.view, view, arr), projection=own(d.projection, proj, arr),
                              material=own(d.material, material, eq), lights=own(d.lights, lights, eq))
                      for d in self.draws)
        return Scene(path=path, target=self.target, world=draws[0].world if draws else self.world, view=view,
                     projection=proj, camera=None,
                     render_state=draws[0].render_state if draws else self.render_state,
                     material=material, lights=lights, items=draws, heightfield=None)


def _frozen(m: np.ndarray) -> np.ndarray:
    m = np.array(m, dtype=np.float64)
    m.flags.writeable = False
    return m


def _refuse(call: str, problem: Optional[rules.Problem], name) -> None:
    """A rule's Problem as D3DError(call, the argument, the message); name(field) is the argument's
    name for the model's field ("phi" -> "light.Phi"), with the entry appended."""
    if problem is not None:
        raise D3DError(call, problem.at(name(problem.field)), problem.message)


def _uint(call: str, argument: str, value, lo: int = 0, hi: int = MAX_DWORD) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise D3DError(call, argument, f"must be an integer, got {type(value).__name__}")
    if not lo <= value <= hi:
        raise D3DError(call, argument, f"must be in {lo}..{hi}, got {value}")
    return int(value)


def _bool(call: str, argument: str, value) -> bool:
    if isinstance(value, (bool, np.bool_, int, np.integer)) and value in (0, 1):
        return bool(value)
    raise D3DError(call, argument, f"must be TRUE or FALSE (1 or 0), got {value!r}")


def _vertex_count(primitive: str, primitive_count: int) -> int:
    return 3 * primitive_count if primitive == "trianglelist" else primitive_count + 2


def _reads(primitive: str, primitive_count: int, what: str) -> str:
    """'513 triangles of a trianglelist read 1539 indices': what primitive_count asks of the data."""
    n = _vertex_count(primitive, primitive_count)
    one = primitive_count == 1
    return f"{count_of(primitive_count, 'triangle')} of a {primitive} read{'s' * one} {n} {what}"


class Device:
    """IDirect3DDevice9's fixed-function pipeline: the calls of the lecture, D3D9's names and argument
    order, D3D9's default state. `window=True` shows each presented frame in a glfw window (`window`,
    for callbacks; Esc closes it until a program sets its own key callback, and while a window is open
    Ctrl+C ends the program with one line, exit 130, unless it has its own SIGINT handler); `closed`
    says when the user has closed it (or close() was called). `ctx` is the moderngl context, for tools
    that read the screen."""

    def __init__(self, width: int = 640, height: int = 480, *, window: bool = False, backend: str = "auto",
                 device: str = "auto", title: Optional[str] = None):
        for argument, v in (("width", width), ("height", height)):
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
                raise D3DError("Device", argument, f"must be an integer, got {type(v).__name__}")
        _refuse("Device", rules.size_problem(int(width), int(height)), str)
        self.width, self.height, self.title = int(width), int(height), title
        self._state = RenderState()
        self._transforms = {n: _frozen(np.identity(4)) for n in TRANSFORMS}
        self._lights: dict = {}                     # index -> LightSlot
        self._material = Material()
        self._fvf = 0
        self._in_scene = False
        self._clear = (0xFF000000, 1.0)              # of the last Clear: every frame starts with it
        self._frame_state: Optional[DrawState] = None  # View, Projection, material, lights now in force
        self._draws: list = []                       # the Draws of the frame being recorded
        self._presented: Optional[tuple] = None    # (Frame, its Scene) of the last Present
        self._warned: set = set()                    # the diagnostics issued so far: once per device
        self._diagnosed = None                       # the digest of the last frame diagnosed
        self._screen = Screen(self.width, self.height, window=window, backend=backend, device=device,
                              title=title or "d3d9gl device")
        self.ctx = self._screen.ctx

    @property
    def window(self):
        """The glfw window (None without one), for key and mouse callbacks."""
        return self._screen.window

    # --- render states ----------------------------------------------------------------------------------

    def SetRenderState(self, state, value) -> None:
        call = "SetRenderState"
        info = RENDER_STATES.get(state) if isinstance(state, (int, np.integer)) else None
        if info is None or isinstance(state, bool):
            raise D3DError(call, "state", f"unknown render state {state!r}; this device models "
                                          f"{', '.join(s.name for s in RENDER_STATES.values())}")
        if isinstance(value, (bool, np.bool_)) or isinstance(value, (int, np.integer)):
            value = int(value)
        else:
            raise D3DError(call, info.name, f"must be an integer DWORD, got {type(value).__name__}")
        if info.values is None:                      # a D3DCOLOR
            if (msg := rules.d3dcolor_problem(value)) is not None:
                raise D3DError(call, info.name, msg)
            model = value
        elif value in info.values:
            model = info.values[value][1]
        else:
            raise D3DError(call, info.name, f"must be {allowed(info.values)}, got {value}")
        self._state = self._state.updated(**{info.field: model})

    def GetRenderState(self, state) -> int:
        info = RENDER_STATES.get(state) if isinstance(state, (int, np.integer)) else None
        if info is None or isinstance(state, bool):
            raise D3DError("GetRenderState", "state", f"unknown render state {state!r}")
        return info.dword(getattr(self._state, info.field))

    # --- transforms ------------------------------------------------------------------------------------

    def _transform_name(self, call: str, state) -> str:
        if isinstance(state, bool) or not isinstance(state, (int, np.integer)) or state not in TRANSFORMS:
            raise D3DError(call, "state", f"must be {allowed(TRANSFORMS)}, got {state!r}")
        return TRANSFORMS[state][0]

    def SetTransform(self, state, matrix) -> None:
        call = "SetTransform"
        name = self._transform_name(call, state)
        try:
            m = np.asarray(matrix)
        except (ValueError, TypeError):              # a ragged sequence
            m = None
        if m is None or m.shape != (4, 4) or m.dtype.kind not in "iuf":
            raise D3DError(call, "matrix", rules.MATRIX_SHAPE)
        m = m.astype(np.float64)
        _refuse(call, rules.matrix_problem(m, name), lambda field: "matrix")
        self._transforms[int(state)] = _frozen(d3d.f32(m))       # a D3DMATRIX is 16 float32s
        if state != D3DTS_WORLD:
            self._frame_state = None

    def GetTransform(self, state) -> np.ndarray:
        self._transform_name("GetTransform", state)
        return np.array(self._transforms[int(state)])

    # --- lights and material ---------------------------------------------------------------------------

    def _index(self, call: str, index) -> int:
        return _uint(call, "index", index)

    def SetLight(self, index, light) -> None:
        call = "SetLight"
        index = self._index(call, index)
        if not isinstance(light, D3DLIGHT9):
            raise D3DError(call, "light", f"must be a D3DLIGHT9, got {type(light).__name__}")
        kind = light.Type
        if isinstance(kind, bool) or not isinstance(kind, (int, np.integer)) or kind not in LIGHT_TYPES:
            raise D3DError(call, "light.Type", f"must be {allowed(LIGHT_TYPES)}, got {kind!r}")
        given = Light(type=LIGHT_TYPES[kind][1], **model_fields(light, Light, call, "light"))
        _refuse(call, rules.light_problem(given), lambda field: f"light.{d3d.d3d9_name(field)}")
        old = self._lights.get(index)
        self._lights[index] = LightSlot(index=index, enabled=old.enabled if old else False,
                                        light=rules.held(given))
        self._frame_state = None

    def GetLight(self, index) -> D3DLIGHT9:
        slot = self._slot("GetLight", index)
        kind = next(v for v, (_, name) in LIGHT_TYPES.items() if name == slot.light.type)
        return from_model(slot.light, D3DLIGHT9, Type=kind)

    def _slot(self, call: str, index) -> LightSlot:
        index = self._index(call, index)
        if index not in self._lights:
            raise D3DError(call, "index", f"no light at index {index} (SetLight or LightEnable it first)")
        return self._lights[index]

    def LightEnable(self, index, enable) -> None:
        call = "LightEnable"
        index, enable = self._index(call, index), _bool(call, "enable", enable)
        old = self._lights.get(index)
        on = sorted(i for i, s in self._lights.items() if s.enabled)
        if enable and index not in on and len(on) >= d3d.MAX_ACTIVE_LIGHTS:
            raise D3DError(call, "index", f"would enable a ninth light ({index}; lights {' '.join(map(str, on))} "
                                          f"are on): D3D9 hardware lights at most {d3d.MAX_ACTIVE_LIGHTS}, and "
                                          "drivers leave the ninth unlit without a word")
        self._lights[index] = LightSlot(index=index, enabled=enable, light=old.light if old else DEFAULT_LIGHT)
        self._frame_state = None

    def GetLightEnable(self, index) -> bool:
        return self._slot("GetLightEnable", index).enabled

    def SetMaterial(self, material) -> None:
        call = "SetMaterial"
        if not isinstance(material, D3DMATERIAL9):
            raise D3DError(call, "material", f"must be a D3DMATERIAL9, got {type(material).__name__}")
        given = Material(**model_fields(material, Material, call, "material"))
        _refuse(call, rules.material_problem(given), lambda field: f"material.{d3d.d3d9_name(field)}")
        self._material = rules.held(given)
        self._frame_state = None

    def GetMaterial(self) -> D3DMATERIAL9:
        return from_model(self._material, D3DMATERIAL9)

    # --- vertex format -----------------------------------------------------------------------------------

    def SetFVF(self, fvf) -> None:
        fvf_format(fvf)
        self._fvf = int(fvf)

    def GetFVF(self) -> int:
        return self._fvf

    # --- the frame -----------------------------------------------------------------------------------------

    def Clear(self, count, rects, flags, color, z, stencil) -> None:
        call = "Clear"
        if rects is not None:
            raise D3DError(call, "rects", "must be None (the whole target): this device clears no rectangles")
        if _uint(call, "count", count) != 0:
            raise D3DError(call, "count", f"must be 0 when rects is None, got {count}")
        flags = _uint(call, "flags", flags)
        both = D3DCLEAR_TARGET | D3DCLEAR_ZBUFFER
        if flags == 0 or flags & ~both:
            raise D3DError(call, "flags", f"must be D3DCLEAR_TARGET, D3DCLEAR_ZBUFFER or both, got {flags:#x}"
                                          + (" (this device has no stencil buffer)" if flags & 4 else ""))
        if self._draws and flags != both:
            raise D3DError(call, "flags", "after draws in the same frame only D3DCLEAR_TARGET|D3DCLEAR_ZBUFFER "
                                          "is recorded (it replaces them); this device clears once per frame")
        clear, clear_z = self._clear
        if flags & D3DCLEAR_TARGET:
            if (msg := rules.d3dcolor_problem(color)) is not None:
                raise D3DError(call, "color", msg)
            clear = int(color)
        if flags & D3DCLEAR_ZBUFFER:
            clear_z = number(call, "z", z)
            if (msg := rules.number_problem(clear_z, rules.CLEAR_Z)) is not None:
                raise D3DError(call, "z", msg)
        self._clear = (clear, clear_z)
        self._draws = []                       # a whole-target clear leaves nothing of earlier draws

    def BeginScene(self) -> None:
        if self._in_scene:
            raise D3DError("BeginScene", "", "already inside BeginScene/EndScene")
        self._in_scene = True

    def EndScene(self) -> None:
        if not self._in_scene:
            raise D3DError("EndScene", "", "without BeginScene")
        self._in_scene = False

    # --- draws ---------------------------------------------------------------------------------------------

    def _draw_setup(self, call: str, primitive_type, primitive_count, stride):
        if not self._in_scene:
            raise D3DError(call, "", "outside BeginScene/EndScene")
        if isinstance(primitive_type, bool) or not isinstance(primitive_type, (int, np.integer)) \
                or primitive_type not in PRIMITIVES:
            raise D3DError(call, "type", f"must be {allowed(PRIMITIVES)}, got {primitive_type!r}")
        if self._fvf == 0:
            raise D3DError(call, "", "no vertex format: call SetFVF first")
        fvf = fvf_format(self._fvf, call, "FVF")
        count = _uint(call, "primitive_count", primitive_count, 1)
        size = fvf.dtype.itemsize
        if _uint(call, "stride", stride) != size:
            raise D3DError(call, "stride", f"must be the FVF's vertex size, {size} bytes for {fvf_name(self._fvf)} "
                                           f"(tightly packed, as vertex_array makes them), got {stride}")
        return PRIMITIVES[int(primitive_type)][1], fvf, count

    def _vertices(self, call: str, data, fvf: FVF, first: int, count: int, needed: int,
                  reads: Optional[tuple] = None) -> np.ndarray:
        """vertices first..first+count of `data`, copied (UP semantics); `data` must hold `needed`.
        `reads`: (primitive, primitive_count) when primitive_count alone says how many are read."""
        if isinstance(data, np.ndarray):
            raw = np.ascontiguousarray(data).tobytes()
        elif isinstance(data, (bytes, bytearray, memoryview)):
            raw = memoryview(data).tobytes()
        else:
            raise D3DError(call, "vertex_data", f"must be a vertex_array (NumPy) or bytes, got {type(data).__name__}")
        stride = fvf.dtype.itemsize
        if len(raw) < needed * stride:
            held = f"vertex_data holds {count_of(len(raw) // stride, 'vertex', 'vertices')} of {stride} bytes"
            if reads is not None:
                raise D3DError(call, "primitive_count", f"{_reads(*reads, 'vertices')}; {held}")
            raise D3DError(call, "vertex_data", f"{held}; min_vertex_index + num_vertices = {needed}")
        verts = np.frombuffer(raw, dtype=fvf.dtype, count=count, offset=first * stride).copy()
        for part in ("position", "normal"):
            if part in verts.dtype.names:
                _refuse(call, rules.rows_problem(verts[part].astype(np.float64), part, first),
                        lambda field: f'vertex_data["{field}"]')
        if fvf.rhw:       # rhw = 1/w must be > 0, as the loader says (positions[i][3])
            _refuse(call, rules.rhw_problem(verts["position"][:, 3].astype(np.float64), first),
                    lambda field: 'vertex_data["position"]')
        return verts

    def _indices(self, call: str, data, primitive: str, primitive_count: int) -> np.ndarray:
        count = _vertex_count(primitive, primitive_count)
        if isinstance(data, (bytes, bytearray, memoryview)):
            idx = np.frombuffer(memoryview(data).tobytes(), dtype="<u2")
        else:
            try:
                idx = np.asarray(data)
            except (ValueError, OverflowError):      # a ragged sequence
                raise D3DError(call, "index_data", "must be a flat sequence of integers") from None
            if idx.size and idx.dtype.kind not in "iu":
                raise D3DError(call, "index_data", f"must hold integers (16-bit indices), got {idx.dtype}")
            idx = idx.reshape(-1)
        if len(idx) < count:
            raise D3DError(call, "primitive_count", f"{_reads(primitive, primitive_count, 'indices')}; "
                                                    f"index_data holds {len(idx)}")
        idx = idx[:count].astype(np.int64)
        bad = (idx < 0) | (idx > 0xFFFF)
        if bad.any():
            k = int(np.argmax(bad))
            raise D3DError(call, "index_data", f"index_data[{k}] = {idx[k]} does not fit D3DFMT_INDEX16 (0..65535)")
        return idx

    def DrawPrimitiveUP(self, type, primitive_count, vertex_data, stride) -> None:
        call = "DrawPrimitiveUP"
        primitive, fvf, count = self._draw_setup(call, type, primitive_count, stride)
        n = _vertex_count(primitive, count)
        self._record(call, primitive, fvf, self._vertices(call, vertex_data, fvf, 0, n, n, (primitive, count)),
                     None)

    def DrawIndexedPrimitiveUP(self, type, min_vertex_index, num_vertices, primitive_count, index_data,
                               index_format, vertex_data, stride) -> None:
        call = "DrawIndexedPrimitiveUP"
        primitive, fvf, count = self._draw_setup(call, type, primitive_count, stride)
        first = _uint(call, "min_vertex_index", min_vertex_index)
        num = _uint(call, "num_vertices", num_vertices)
        if index_format != D3DFMT_INDEX16 or isinstance(index_format, bool):
            raise D3DError(call, "index_format", f"must be D3DFMT_INDEX16 ({D3DFMT_INDEX16}), got {index_format!r}")
        idx = self._indices(call, index_data, primitive, count)
        outside = (idx < first) | (idx >= first + num)
        if outside.any():
            k = int(np.argmax(outside))
            raise D3DError(call, "index_data", f"index_data[{k}] = {idx[k]} is outside [min_vertex_index, "
                                               f"min_vertex_index + num_vertices) = [{first}, {first + num})")
        # D3D9 reads vertices first..first+num; 16-bit indices reach at most 65536 - first of them.
        keep = min(num, d3d.MAX_INDEX16_VERTICES - first)
        verts = self._vertices(call, vertex_data, fvf, first, keep, first + num)
        self._record(call, primitive, fvf, verts, (idx - first).astype(np.uint16))

    def _current_frame_state(self) -> DrawState:
        """The state draws share until a Set* call changes it (the same objects: renderers cache by them)."""
        if self._frame_state is None:
            self._frame_state = DrawState(view=self._transforms[D3DTS_VIEW],
                                          projection=self._transforms[D3DTS_PROJECTION],
                                          lights=tuple(self._lights[i] for i in sorted(self._lights)),
                                          material=self._material)
        return self._frame_state

    def _record(self, call: str, primitive: str, fvf: FVF, vertices, indices) -> None:
        state = self._current_frame_state()
        world = self._transforms[D3DTS_WORLD]
        if not fvf.rhw:       # pre-transformed vertices meet neither World nor View nor a light
            if (msg := rules.world_view_problem(world @ state.view, fvf.normal)) is not None:
                raise D3DError(call, "D3DTS_WORLD·D3DTS_VIEW", msg)
        draw = Draw(primitive=primitive, fvf=fvf, vertices=vertices, indices=indices, world=world,
                    render_state=self._state, where=f"draw[{len(self._draws)}]", view=state.view,
                    projection=state.projection, material=state.material, lights=state.lights)
        self._draws.append(draw)

    # --- presenting --------------------------------------------------------------------------------------

    def Present(self) -> np.ndarray:
        """End the frame and render it: the back buffer as (H, W, 4) uint8 RGBA, top row first. With a
        window it is shown too, and the window's events are handled (see `closed`)."""
        call = "Present"
        if self._screen.renderer is None:
            raise D3DError(call, "", "the device is closed")
        if self._in_scene:
            raise D3DError(call, "", "inside BeginScene/EndScene: call EndScene first")
        state = self._current_frame_state()
        frame = Frame(target=Target(self.width, self.height, *self._clear), draws=tuple(self._draws), state=state,
                      render_state=self._state, world=self._transforms[D3DTS_WORLD])
        scene = frame.scene(self._scene_path())
        image = self._screen.present(scene)
        self._presented, self._draws = (frame, scene), []
        self._diagnose(scene)            # last: a warnings filter "error" raises with the frame presented
        return image

    def _diagnose(self, scene: Scene) -> None:
        """Each diagnostic of the frame (what `explain` prints for it) not issued yet by this device, as a
        D3D9Warning attributed to the caller of Present(). warn_explicit without a registry: Python's
        "default" action would otherwise show a line only once per program, not once per device."""
        caller = sys._getframe(2)
        digest = _digest(scene)
        if digest == self._diagnosed:                # the same frame as last time: nothing new to say
            return
        self._diagnosed = digest
        for line in diagnose(scene, list(scene.items)):
            if line not in self._warned:
                self._warned.add(line)
                warnings.warn_explicit(line, D3D9Warning, caller.f_code.co_filename, caller.f_lineno,
                                       caller.f_globals.get("__name__"), None, caller.f_globals)

    @property
    def closed(self) -> bool:
        """True once the user has closed the window (Present keeps rendering and returning frames until
        close()), or once close() was called."""
        return self._screen.window_closed or self._screen.renderer is None

    def _scene_path(self) -> Path:
        return Path(self.title or "device")

    def scene(self) -> Scene:
        """The last presented frame as the scene model (ValueError before any Present): the state most
        draws share is the frame's, and each draw carries its own View, Projection, material and lights
        where they differ (scene-format: "State that changes between draws")."""
        if self._presented is None:
            raise ValueError("scene(): no frame has been presented yet")
        return self._presented[1]

    def save_scene(self, path) -> Path:
        """Write the last presented frame as a scene file; `python -m app render` draws the same pixels."""
        return scenefile.write_scene(path, self.scene())

    # --- lifetime ------------------------------------------------------------------------------------------

    def close(self) -> None:
        self._screen.close()

    def __enter__(self) -> "Device":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Device({self.width}, {self.height}, window={self.window is not None})"

