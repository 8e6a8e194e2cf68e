"""The scene file's sections ([target], [camera], [[light]], [[draw]], [[block]], ...) parsed into the
scene model (docs/scene-format.md), with every rule of the spec's validation list.

The parsers check every key against the contract and raise SceneError with one line naming the file,
the table and the key, so the renderers can trust what they are given and never see a NaN they did not
make themselves.
"""
from __future__ import annotations

import math
import re
from dataclasses import fields, replace
from pathlib import Path
from typing import Optional

import numpy as np

from .. import d3d
from ..d3d import rules
from ..d3d import FVF, Light, LightSlot, Material, RenderState
from .model import Block, Camera, Draw, HeightFieldSpec, Scene, Target
from ..files import shown
from .heightfield import read_heightmap
from .reader import Reader, SceneError, read_toml, tname


_LIGHT_FIELDS = tuple(f.name for f in fields(Light))            # the file's keys are the model's fields
_MATERIAL_KEYS = frozenset(f.name for f in fields(Material))
_RENDER_STATE_KEYS = frozenset(RenderState.__dataclass_fields__)
_PER_DRAW_KEYS = frozenset({"world", "view", "projection", "render_state", "material", "light"})
# Every table's allowed keys, in one place: the parsers check against it, and the docs generate a schema
# from it. "draw.light" is a [[draw.light]] entry; heightfield.<kind> are the keys of each kind.
TABLE_KEYS = {
    "": frozenset({"target", "transform", "camera", "render_state", "material", "light", "draw",
                   "heightfield", "block"}),
    "target": frozenset({"width", "height", "clear", "clear_z"}),
    "transform": frozenset({"world", "view", "projection"}),
    "camera": frozenset({"eye", "at", "up", "fov_y", "near", "far"}),
    "render_state": _RENDER_STATE_KEYS,
    "material": _MATERIAL_KEYS,
    "light": frozenset({"index", "enabled", *_LIGHT_FIELDS}),
    "draw": frozenset({"primitive", "fvf", "positions", "normals", "diffuse", "specular", "indices",
                       *_PER_DRAW_KEYS}),
    "draw.render_state": _RENDER_STATE_KEYS,
    "draw.material": _MATERIAL_KEYS,
    "draw.light": frozenset({"index", "enabled", *_LIGHT_FIELDS}),
    "block": frozenset({"cells", "cell_width", "origin", "diffuse", "gradient", *_PER_DRAW_KEYS}),
    "block.render_state": _RENDER_STATE_KEYS,
    "block.material": _MATERIAL_KEYS,
    "block.light": frozenset({"index", "enabled", *_LIGHT_FIELDS}),
    "heightfield.flat": frozenset({"kind", "height"}),
    "heightfield.waves": frozenset({"kind", "height", "amplitude", "wavelength", "phase"}),
    "heightfield.heightmap": frozenset({"kind", "height", "image", "spacing", "scale", "origin"}),
}
POSITIVE = rules.Bounds(0.0, lo_open=True)
_ORDER_RE = re.compile(r"""^\s*\[\[\s*(["']?)(draw|block)\1\s*\]\]""", re.MULTILINE)


def load_scene(path) -> Scene:
    """Read and validate a scene file; any problem is a SceneError naming file, table and key."""
    data, text = read_toml(path)
    order = [kind for _, kind in _ORDER_RE.findall(text)]
    return parse_scene(data, path, order=order)


def parse_scene(data: dict, path, order: Optional[list] = None) -> Scene:
    """Validate an already-parsed TOML table. `order` lists "draw"/"block" in file order."""
    path = Path(path)
    r = Reader(path)
    if not isinstance(data, dict):
        raise SceneError(path, "", None, "a scene must be a TOML table")
    r.no_unknown(data, TABLE_KEYS[""], "")

    target = parse_target(r, r.table(data, "target", ""))
    transform = r.table(data, "transform", "")
    r.no_unknown(transform, TABLE_KEYS["transform"], "transform")
    world = r.matrix(transform, "world", "transform")
    camera, view, projection = _view_and_projection(r, data, transform, target)

    state = parse_render_state(r, r.table(data, "render_state", ""), RenderState(), "render_state")
    material = parse_material(r, r.table(data, "material", ""))
    lights = _lights(r, r.array_of_tables(data, "light", ""))

    heightfield = None
    if "heightfield" in data:
        heightfield = _heightfield(r, r.table(data, "heightfield", ""))

    draw_tables = r.array_of_tables(data, "draw", "")
    block_tables = r.array_of_tables(data, "block", "")
    frame = dict(world=world, view=view, state=state, lights=tuple(lights))
    draws = [_draw(r, t, i, frame) for i, t in enumerate(draw_tables)]
    blocks = [_block(r, t, i, frame) for i, t in enumerate(block_tables)]
    if blocks and heightfield is None:
        raise SceneError(path, "heightfield", None, "required when the scene has [[block]] tables")
    _check_world_views(r, (draws, draw_tables), (blocks, block_tables), transform, camera, view, heightfield)
    items = _in_file_order(path, order, draws, blocks)
    return Scene(path=path, target=target, world=world, view=view, projection=projection, camera=camera,
                 render_state=state, material=material, lights=tuple(lights), items=tuple(items),
                 heightfield=heightfield)


def _view_and_projection(r: Reader, data: dict, transform: dict, target: Target) -> tuple:
    """(camera or None, View, Projection): from [camera] (D3DX's LookAtLH and PerspectiveFovLH, which must
    fit float32) or from transform.view and transform.projection, never both."""
    if data.get("camera") is None:
        return None, r.matrix(transform, "view", "transform"), r.matrix(transform, "projection", "transform")
    for k in ("view", "projection"):
        if k in transform:
            raise SceneError(r.path, "transform", k, "give either [camera] or transform.view/projection, not both")
    camera = _camera(r, r.table(data, "camera", ""))
    view, projection = camera.view(), camera.projection(target.width, target.height)
    if not d3d.fits_float32(view):
        raise r.err("camera", "eye", "the view matrix (D3DXMatrixLookAtLH) overflows 32-bit floats")
    if not d3d.fits_float32(projection):
        bad = "fov_y" if not d3d.fits_float32(projection[:2, :2]) else "far"
        raise r.err("camera", bad, "the projection (D3DXMatrixPerspectiveFovLH) overflows 32-bit floats "
                                   f"(fov_y {camera.fov_y:g}, near {camera.near:g}, far {camera.far:g})")
    return camera, view, projection


def _check_world_views(r: Reader, draws: tuple, blocks: tuple, transform: dict, camera, view, heightfield) -> None:
    """What the GPU gets is float32: each item's World·View (and, with normals, its inverse-transpose)
    must fit, blamed on the key that made it. `draws`, `blocks`: (items, their tables)."""
    view_key = ("camera", "eye") if camera is not None else ("transform", "view")
    first_block = blocks[0][0] if blocks[0] else None
    for items_, tables in (draws, blocks):
        for item, t in zip(items_, tables):
            blame = (item.where, "world") if "world" in t else (item.where, "view") if "view" in t else (
                ("transform", "world") if "world" in transform else view_key)
            item_view = view if item.view is None else item.view
            if isinstance(item, Block):
                _check_block_extent(r, item, t, heightfield)
                wv = d3d.translation(*first_block.origin) @ item.world @ item_view   # as app.scene.block_draw
                has_normal = True
            elif item.fvf.rhw:
                continue                       # pre-transformed: World and View never touch it
            else:
                wv = item.world @ item_view
                has_normal = item.fvf.normal
            check_world_view(r, wv, has_normal, *blame)


def _in_file_order(path: Path, order: Optional[list], draws: list, blocks: list) -> list:
    """TOML keeps [[draw]] and [[block]] apart; the file order between them comes from the headers
    (`order`, from load_scene's look at the raw text)."""
    if order is None or not draws or not blocks:
        return draws + blocks
    if sorted(order) != sorted(["draw"] * len(draws) + ["block"] * len(blocks)):
        raise SceneError(path, "draw", None, "cannot tell the file order of draws and blocks: write "
                                             "each as its own [[draw]] / [[block]] table")
    it = {"draw": iter(draws), "block": iter(blocks)}
    return [next(it[kind]) for kind in order]


def parse_target(r: Reader, t: dict) -> Target:
    r.no_unknown(t, TABLE_KEYS["target"], "target")
    width, height = r.integer(t, "width", "target", 640), r.integer(t, "height", "target", 480)
    r.check("target", rules.size_problem(width, height))
    return Target(width=width, height=height, clear=r.color(t, "clear", "target", 0xFF000000),
                  clear_z=r.number(t, "clear_z", "target", 1.0, rules.CLEAR_Z))


def _camera(r: Reader, t: dict) -> Camera:
    tb = "camera"
    r.no_unknown(t, TABLE_KEYS["camera"], tb)
    eye = r.vector(t, "eye", tb, 3, required=True)
    at = r.vector(t, "at", tb, 3, required=True)
    up = r.vector(t, "up", tb, 3, (0.0, 1.0, 0.0))
    fov = r.number(t, "fov_y", tb, 45.0, POSITIVE)
    if fov >= 180.0:
        raise r.err(tb, "fov_y", f"must be below 180 degrees, got {fov:g}")
    near = r.number(t, "near", tb, 1.0, POSITIVE)
    far = r.number(t, "far", tb, 1000.0)
    if not far > near:
        raise r.err(tb, "far", f"must be greater than near ({near:g}), got {far:g}")
    z = np.subtract(at, eye)
    if not np.linalg.norm(z) > 0:
        raise r.err(tb, "at", "must differ from eye")
    if not np.linalg.norm(np.cross(up, z)) > 1e-12 * np.linalg.norm(z) * max(np.linalg.norm(up), 1e-300):
        raise r.err(tb, "up", "must not be zero or parallel to the view direction (at - eye)")
    return Camera(eye=eye, at=at, up=up, fov_y=fov, near=near, far=far)


def parse_render_state(r: Reader, t: dict, base: RenderState, tb: str) -> RenderState:
    r.no_unknown(t, TABLE_KEYS["render_state"], tb)
    changes = {}
    for k in t:
        if k in d3d.RENDER_STATE_BOOLS:
            changes[k] = r.boolean(t, k, tb, None)
        elif k in d3d.RENDER_STATE_COLORS:
            changes[k] = r.color(t, k, tb)
        else:
            changes[k] = r.choice(t, k, tb, d3d.RENDER_STATE_CHOICES[k], None)
    return base.updated(**changes)


def _fields(r: Reader, t: dict, tb: str, model, skip=()) -> dict:
    """The fields of a Light or Material as the table gives them, their types checked and their values
    not yet (d3d.rules does, for the device too); a field left out is zero, as in a ZeroMemory'd struct."""
    out = {}
    for f in fields(model):
        if f.name not in skip:
            n = rules.vector_length(model, f.name)
            out[f.name] = r.raw_vector(t, f.name, tb, n, f.default) if n else r.raw_number(t, f.name, tb, f.default)
    return out


def parse_material(r: Reader, t: dict, tb: str = "material") -> Material:
    """A D3DMATERIAL9 checked as SetMaterial checks it, every field as D3D9 holds it (float32)."""
    r.no_unknown(t, TABLE_KEYS["material"], tb)
    material = Material(**_fields(r, t, tb, Material))
    r.check(tb, rules.material_problem(material))
    return rules.held(material)


def _light_entry(r: Reader, t: dict, tb: str, default_index: Optional[int], base: dict) -> LightSlot:
    """One [[light]] or [[draw.light]] table as the slot it leaves: SetLight + LightEnable, or (only
    index and enabled) LightEnable on the slot in `base` (D3D9's default light where there is none)."""
    kind = "draw.light" if "." in tb else "light"
    r.no_unknown(t, TABLE_KEYS[kind], tb)
    if default_index is None and "index" not in t:
        raise r.err(tb, "index", "required: the light slot this draw changes")
    index = r.integer(t, "index", tb, default_index, lo=0, hi=0xFFFFFFFF)
    given = [k for k in _LIGHT_FIELDS if k in t]
    if not given and default_index is None:          # a draw's LightEnable(index, enabled)
        if "enabled" not in t:
            raise r.err(tb, "enabled", "required without light fields (LightEnable(index, enabled) for "
                                       "this draw); or give type and fields for a SetLight")
        old = base.get(index)
        return LightSlot(index=index, enabled=r.boolean(t, "enabled", tb, True),
                         light=old.light if old is not None else d3d.DEFAULT_LIGHT)
    enabled = r.boolean(t, "enabled", tb, True)
    if not given:
        light = d3d.DEFAULT_LIGHT
    elif "type" not in t:
        raise r.err(tb, "type", f"required when light fields are given ({', '.join(given)}); "
                                "omit every field for D3D9's default light")
    else:
        light = parse_light(r, t, tb)
    return LightSlot(index=index, enabled=enabled, light=light)


def _light_slots(r: Reader, tables: list, tb: str, base: dict) -> tuple:
    """The slots in force after `tables` change `base` ({index: LightSlot}), in index order: at most 8
    may be on."""
    slots, seen = dict(base), set()
    for i, t in enumerate(tables):
        etb = f"{tb}[{i}]"
        slot = _light_entry(r, t, etb, i if tb == "light" else None, base)
        if slot.index in seen:
            raise r.err(etb, "index", f"light index {slot.index} is given twice")
        seen.add(slot.index)
        slots[slot.index] = slot
    on = [s for s in slots.values() if s.enabled]
    if len(on) > d3d.MAX_ACTIVE_LIGHTS:
        raise r.err(f"{tb}[{max(len(tables) - 1, 0)}]", "enabled",
                    f"{len(on)} lights enabled; D3D9 hardware allows at most {d3d.MAX_ACTIVE_LIGHTS}")
    return tuple(sorted(slots.values(), key=lambda s: s.index))


def _lights(r: Reader, tables: list) -> list:
    return list(_light_slots(r, tables, "light", {}))


def _draw_lights(r: Reader, t: dict, tb: str, frame_lights: tuple) -> Optional[tuple]:
    """The whole light tuple in force at a draw with [[draw.light]] tables (None: the frame's). A light
    that the draw's View takes out of float range is lit as D3D9 computes it (d3d.to_view), not refused."""
    tables = r.array_of_tables(t, "light", tb)
    if not tables:
        return None
    return _light_slots(r, tables, f"{tb}.light", {s.index: s for s in frame_lights})


def parse_light(r: Reader, t: dict, tb: str) -> Light:
    """A D3DLIGHT9 checked as strictly as D3D9's SetLight (D3DERR_INVALIDCALL), naming the field, every
    field as D3D9 holds it (float32). Fields left out are zero, as in a ZeroMemory'd D3DLIGHT9."""
    kind = r.choice(t, "type", tb, d3d.D3DLIGHTTYPES, None)
    light = Light(type=kind, **_fields(r, t, tb, Light, skip=("type",)))
    r.check(tb, rules.light_problem(light))
    return rules.held(light)


def check_world_view(r: Reader, wv: np.ndarray, has_normal: bool, table: str, key: str) -> None:
    if (msg := rules.world_view_problem(wv, has_normal)) is not None:
        raise r.err(table, key, msg)


def _check_block_extent(r: Reader, b: Block, t: dict, hf: HeightFieldSpec) -> None:
    """The block's vertices (world space, before the anchor is taken off) must fit 32-bit floats."""
    span = b.cells * b.cell_width
    for j in (0, 2):
        if not abs(b.origin[j]) + span <= d3d.FLT_MAX:
            raise r.err(b.where, "cell_width", f"origin + cells * cell_width overflows 32-bit floats "
                                               f"(origin[{j}] {b.origin[j]:g}, span {span:g})")
    lo, hi = hf.range
    if not max(abs(b.origin[1] + lo), abs(b.origin[1] + hi)) <= d3d.FLT_MAX:
        raise r.err(b.where, "origin", f"origin[1] plus the height field's heights ({lo:g}..{hi:g}) "
                                       "overflows 32-bit floats")


def _draw_state(r: Reader, t: dict, tb: str, frame: dict) -> dict:
    """World, render states and the state that holds just for this draw or block ([draw.material],
    [[draw.light]], view, projection), as Draw/Block fields; None where the frame's holds."""
    view = r.matrix(t, "view", tb) if "view" in t else frame["view"]
    material = parse_material(r, r.table(t, "material", tb), f"{tb}.material") if "material" in t else None
    return dict(world=r.matrix(t, "world", tb) if "world" in t else frame["world"],
                render_state=parse_render_state(r, r.table(t, "render_state", tb), frame["state"],
                                                f"{tb}.render_state"),
                view=view if "view" in t else None,
                projection=r.matrix(t, "projection", tb) if "projection" in t else None,
                material=material,
                lights=_draw_lights(r, t, tb, frame["lights"]))


def _draw(r: Reader, t: dict, i: int, frame: dict) -> Draw:
    tb = f"draw[{i}]"
    r.no_unknown(t, TABLE_KEYS["draw"], tb)
    primitive = r.choice(t, "primitive", tb, d3d.PRIMITIVES, "trianglelist")
    fvf_text = t.get("fvf", "xyz")
    if not isinstance(fvf_text, str):
        raise r.err(tb, "fvf", f"must be a string like \"xyz|normal|diffuse\" or \"xyzrhw|diffuse\", "
                               f"got {tname(fvf_text)}")
    parts = [p.strip().lower() for p in fvf_text.split("|")]
    for p in parts:
        if p not in d3d.FVF_PARTS:
            raise r.err(tb, "fvf", f"unknown part {p!r}; allowed: {', '.join(d3d.FVF_PARTS)} joined by |")
    if ("xyz" in parts) == ("xyzrhw" in parts):
        raise r.err(tb, "fvf", "must include xyz (D3DFVF_XYZ) or xyzrhw (D3DFVF_XYZRHW, pre-transformed)"
                    if "xyz" not in parts else "give xyz or xyzrhw, not both")
    fvf = FVF.parse(fvf_text)
    if fvf.rhw and fvf.normal:
        raise r.err(tb, "fvf", "xyzrhw vertices are pre-transformed and never lit, so they take no normal "
                               "(use xyzrhw, xyzrhw|diffuse or xyzrhw|diffuse|specular)")

    pos = r.array(t, "positions", tb, 4 if fvf.rhw else 3, required=True)
    n = len(pos)
    if fvf.rhw:
        r.check(tb, rules.rhw_problem(pos[:, 3]))
    verts = np.zeros(n, dtype=fvf.dtype)
    verts["position"] = pos
    for key, has, col in (("normals", fvf.normal, None), ("diffuse", fvf.diffuse, "diffuse"),
                          ("specular", fvf.specular, "specular")):
        part = "normal" if key == "normals" else key
        if has and key not in t:
            raise r.err(tb, key, f"required: fvf has {part}")
        if not has and key in t:
            raise r.err(tb, key, f"given but fvf ({fvf_text}) has no {part}")
        if not has:
            continue
        if key == "normals":
            a = r.array(t, key, tb, 3)
            if len(a) != n:
                raise r.err(tb, key, f"has {len(a)} entries, positions has {n}")
            verts["normal"] = a
        else:
            a = r.int_array(t, key, tb, 0, 0xFFFFFFFF, "D3DCOLOR values")
            if len(a) != n:
                raise r.err(tb, key, f"has {len(a)} entries, positions has {n}")
            verts[col] = a.astype(np.uint32)

    indices = None
    if "indices" in t:
        if n > d3d.MAX_INDEX16_VERTICES:
            raise r.err(tb, "indices", f"{n} vertices cannot be addressed by 16-bit indices "
                                       f"(at most {d3d.MAX_INDEX16_VERTICES})")
        indices = r.int_array(t, "indices", tb, 0, n - 1, f"vertex indices of {n} vertices").astype(np.uint16)
    count = n if indices is None else len(indices)
    what = "indices" if indices is not None else "positions"
    if primitive == "trianglelist" and count % 3:
        raise r.err(tb, what, f"a trianglelist needs a multiple of 3 {'indices' if indices is not None else 'vertices'}, got {count}")
    if count < 3:
        raise r.err(tb, what, f"a {primitive} needs at least 3 vertices, got {count}")
    return Draw(primitive=primitive, fvf=fvf, vertices=verts, indices=indices, where=tb,
                **_draw_state(r, t, tb, frame))


def _block(r: Reader, t: dict, i: int, frame: dict) -> Block:
    tb = f"block[{i}]"
    r.no_unknown(t, TABLE_KEYS["block"], tb)
    max_cells = int(math.isqrt(d3d.MAX_INDEX16_VERTICES)) - 1
    cells = r.integer(t, "cells", tb, None, lo=1, hi=None)
    if cells is None:
        raise r.err(tb, "cells", "required (cells per side, e.g. 8, 16, 32 or 64)")
    if cells > max_cells:
        raise r.err(tb, "cells", f"{cells} cells give {(cells + 1) ** 2} vertices; 16-bit indices address at "
                                 f"most {d3d.MAX_INDEX16_VERTICES} (cells <= {max_cells})")
    cw = r.number(t, "cell_width", tb, 32.0, POSITIVE)
    origin = r.vector(t, "origin", tb, 3, (0.0, 0.0, 0.0))
    diffuse = r.color(t, "diffuse", tb)
    gradient = None
    if "gradient" in t:
        if diffuse is not None:
            raise r.err(tb, "gradient", "give either diffuse or gradient, not both")
        g = t["gradient"]
        if not (isinstance(g, list) and len(g) == 2):
            raise r.err(tb, "gradient", "must be [low D3DCOLOR, high D3DCOLOR]")
        gradient = (r.color({"gradient[0]": g[0]}, "gradient[0]", tb), r.color({"gradient[1]": g[1]}, "gradient[1]", tb))
    if diffuse is None and gradient is None:
        diffuse = 0xFFFFFFFF
    return Block(cells=cells, cell_width=cw, origin=origin, diffuse=diffuse, gradient=gradient, where=tb,
                 **_draw_state(r, t, tb, frame))


def _heightfield(r: Reader, t: dict) -> HeightFieldSpec:
    tb = "heightfield"
    kind = r.choice(t, "kind", tb, ("flat", "waves", "heightmap"), "flat")
    r.no_unknown(t, TABLE_KEYS[f"heightfield.{kind}"], tb)
    spec = HeightFieldSpec(kind=kind, height=r.number(t, "height", tb, 0.0))
    if kind == "waves":
        wl = r.vector(t, "wavelength", tb, 2, (512.0, 384.0))
        amplitude = r.number(t, "amplitude", tb, 64.0)
        for j, w in enumerate(wl):
            if not w > 0:
                raise r.err(tb, f"wavelength[{j}]", f"must be > 0, got {w:g}")
            if not abs(amplitude) * 2.0 * math.pi / w <= d3d.FLT_MAX:   # the slope, and so the normals
                raise r.err(tb, f"wavelength[{j}]", f"too short for amplitude {amplitude:g}: the slope "
                                                    f"amplitude·2π/wavelength overflows 32-bit floats")
        spec = replace(spec, amplitude=amplitude, wavelength=wl, phase=r.vector(t, "phase", tb, 2, (0.0, 0.0)))
    elif kind == "heightmap":
        img = t.get("image")
        if not isinstance(img, str) or not img:
            raise r.err(tb, "image", "required: a grayscale PNG path relative to the scene file")
        p = (r.path.parent / img)
        if not p.exists():
            raise r.err(tb, "image", f"no such image file: {shown(p)}")
        try:
            read_heightmap(p)
        except ValueError as e:
            raise r.err(tb, "image", f"{shown(p)}: {e}" if shown(p) not in str(e) else str(e)) from None
        spec = replace(spec, image=p, spacing=r.number(t, "spacing", tb, 32.0, POSITIVE),
                       scale=r.number(t, "scale", tb, 255.0),
                       origin=r.vector(t, "origin", tb, 2, (0.0, 0.0)))
    return spec
