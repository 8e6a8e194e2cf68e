"""A scene as one self-contained WebGL2 page: the lab in a browser, with nothing installed.

Everything the page draws is decided here, in Python, by the project's own pieces, and embedded: the
shader variants of every state the keys reach (VariantKey.for_draw and variants.assemble, as GLSL ES
3.00: variants.retarget), looked up by the script in a table; the block bytes (draw_block per draw
under its own state, Scene.state_at: its material, Projection, View; lights_block per light slot of
each set of lights a draw has: the frame's, or its own); the meshes of every grid size and terrain G
and B reach, with the lab's words for each (LabState builds them). The script (page.js) only picks
among them, sets the Draw block's state words, turns light slots over as LabState does, and after a
camera move recomputes the view-dependent words (World·View, the normal matrix, the lights'
view-space position and direction) in float64 as the renderer does, for the draws without a View of
their own (the lab's camera moves the frame's View only).

So the first frame is `render`'s frame (the same vertex bytes, block bytes and lighting code, D3D9's
pixel centres and y mirror in the vertex stage), up to SwiftShader against llvmpipe: tests/web/
measures that in a real browser.
"""
from __future__ import annotations

import base64
import itertools
import json
from collections import deque
from pathlib import Path

import numpy as np

from .. import d3d
from ..gl.export import GL_FORMATS
from ..gl.blocks import (DRAW_FIELD, DRAW_WORDS, LIGHT_FIELD, LIGHT_WORDS, LIGHTS_COUNT, LIGHTS_TYPES, LIGHTS_WORDS,
                         draw_block, lights_block)
from ..gl.renderer import ATTRIBUTE_FORMATS, ATTRIBUTE_SIZES
from ..plan.variants import LIGHT_TYPE_ORDER, VariantKey
from ..gl.variants import assemble, retarget
from ..lab.camera import (FAR_MARGIN, GROUND_MARGIN, ORBIT_RADIANS_PER_PIXEL, PAN_PER_PIXEL, ZOOM_PER_WHEEL_STEP,
                          CameraRig, far_plane, ground, scene_corners)
from ..lab.keys import KEYS
from ..lab.state import SHADE_CYCLE, LabState
from ..scene import Scene

HERE = Path(__file__).resolve().parent
MAX_PAGE_BYTES = 64 * 2**20      # a page for a class's link, not a download: larger ones are refused
TERRAIN_BLOCKS = 4               # B adds the lecture's four terrain blocks one by one
SHADES = ("flat", "gouraud", "phong", "perpixel")
TOGGLED = ("shademode", "lighting", "specularenable", "localviewer", "normalizenormals")   # by M, L, C, V, N
LIBRARY_LINE = "\n#line 1 1\n"         # where variants.assemble puts the lighting library after the #defines
# The render states a page's script reads per draw (the keys override some of them, as the lab does).
STATE_FIELDS = ("shademode", "lighting", "specularenable", "specular_model", "localviewer", "normalizenormals",
                "fillmode", "cullmode", "zenable", "zwriteenable", "zfunc")
# The lab's key lines the page offers (keys.py's labels); its other keys need Python or desktop GL.
PAGE_KEYS = ("left drag", "right drag", "wheel", "R", "M", "L", "1 .. 8", "C", "V", "N", "G", "B",
             "Shift+B, Backspace")
# Where the page's key does less than the lab's: B adds only the lecture's four blocks.
PAGE_HELP = {"B": f"add the next terrain block (the first {TERRAIN_BLOCKS}, from the first block)"}


class PageError(ValueError):
    """A scene the page cannot draw as `render` does, or a page too large (one line)."""


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def _attributes(draw) -> tuple:
    """(stride, [[GLSL name, size, GL type, normalized, offset]]) of the draw's FVF bytes, as the
    renderer's vertex_layout binds them (the script skips an attribute its program does not declare)."""
    out, offset = [], 0
    for field in draw.vertices.dtype.names:
        fmt, name = ATTRIBUTE_FORMATS[field]
        if field == "position" and draw.fvf.rhw:
            fmt = "4f"
        size, gl_type, normalized = GL_FORMATS[fmt]
        out.append([name, size, gl_type, normalized, offset])
        offset += ATTRIBUTE_SIZES[fmt]
    return draw.vertices.dtype.itemsize, out


def _programs(draws, lightsets) -> dict:
    """The specialised variants every key press can ask for, as the renderer assembles them (GLSL ES
    3.00): {"classes": per draw, its class (FVF and the render states no key changes), "table": {"class|
    shademode|LCVN|d p s counts of enabled lights by type": variant}, "variants": [[vertex head, fragment
    head]] (indexes into "heads"), "heads": the distinct first parts of the stages (version, the variant's
    #defines), each as indexes into "lines" (its lines, joined by newlines), "tails": {"vert", "frag"}: the
    rest (the lighting library and the stage file), the same for every variant}.

    A variant here evaluates every enabled light (guards on, nothing dropped): exactly what the renderer's
    variant of the draw computes, which leaves out only lights and terms it proved add exactly zero
    (variants.py), so one key per state serves every camera position."""
    counts = {t: max(sum(1 for s in ls["slots"] if s["type"] == t) for ls in lightsets) for t in LIGHT_TYPE_ORDER}
    triples = [c for c in itertools.product(*(range(counts[t] + 1) for t in LIGHT_TYPE_ORDER))
               if sum(c) <= d3d.MAX_ACTIVE_LIGHTS]
    classes, per_draw = {}, []
    for draw in draws:
        base = draw.render_state.updated(**{f: getattr(d3d.RenderState(), f) for f in TOGGLED})
        per_draw.append(classes.setdefault((draw.fvf, base), len(classes)))
    heads, variants, by_key, table, tails = {}, [], {}, {}, {}
    for (fvf, base), cid in classes.items():
        for shade, *flags in itertools.product(SHADES, *([(False, True)] * 4)):
            st = base.updated(shademode=shade, **dict(zip(TOGGLED[1:], flags)))
            for triple in triples:
                types = [t for t, n in zip(LIGHT_TYPE_ORDER, triple) for _ in range(n)]
                key = VariantKey.for_draw(fvf, st, types)
                vid = by_key.get(key)
                if vid is None:
                    pair = []
                    for stage, clamps in (("vert", False), ("frag", True)):
                        head, sep, tail = retarget(assemble(key, stage, target_clamps=clamps).strip(),
                                                   "es300").partition(LIBRARY_LINE)
                        assert tails.setdefault(stage, sep + tail) == sep + tail
                        pair.append(heads.setdefault(head, len(heads)))
                    vid = by_key[key] = len(variants)
                    variants.append(pair)
                flags_text = "".join(str(int(f)) for f in flags)
                table[f"{cid}|{shade}|{flags_text}|{''.join(map(str, triple))}"] = vid
    lines: dict = {}
    coded = [[lines.setdefault(line, len(lines)) for line in head.split("\n")] for head in heads]
    return {"classes": per_draw, "table": table, "variants": variants, "heads": coded, "lines": list(lines),
            "tails": tails}


def _configs(scene: Scene) -> tuple:
    """The grid sizes and terrains G and B reach from the scene, as the lab makes them: ({config id:
    {draws: [draw ids], words: the lab's words for them, next: {key: [config id, the lab's line]}}},
    [the distinct Draws], in first-use order). The draws carry the scene's own render states and
    per-draw state; the keys' overrides and light toggles are the script's (keys 1-8 reach the terrain's
    blocks' own lights too, as the lab's do)."""
    state = LabState(scene)
    draws, draw_ids, configs = [], {}, {}

    def ident(s: LabState) -> tuple:
        return s.grid, 0 if s.terrain is None else len(s.terrain.blocks)

    def copy_at(where: tuple) -> LabState:
        s = LabState(scene)
        grid, blocks = where
        if grid is not None:
            s.set_grid(grid)
        for _ in range(blocks):
            s.add_block()
        return s

    todo, seen = deque([ident(state)]), set()
    while todo:
        where = todo.popleft()
        if where in seen:
            continue
        seen.add(where)
        s = copy_at(where)
        ids = []
        for d in s.frame_draws()[0]:
            k = (d.primitive, d.fvf.name, d.vertices.tobytes(), None if d.indices is None else d.indices.tobytes(),
                 d.world.tobytes(), d.render_state, _bytes(d.view), _bytes(d.projection), d.material, d.lights)
            if k not in draw_ids:
                draw_ids[k] = len(draws)
                draws.append(d)
            ids.append(draw_ids[k])
        cid = f"c{len(configs)}"
        configs[where] = {"id": cid, "draws": ids, "words": s.summary()[7:], "next": {}}
        moves = {"G": ("cycle_grid", 1), "shift+G": ("cycle_grid", -1), "B": ("add_block",),
                 "shift+B": ("clear_terrain",)}
        for key, (method, *args) in moves.items():
            if method == "add_block" and where[1] >= TERRAIN_BLOCKS:
                configs[where]["next"][key] = [None, f"the page holds the terrain's first {TERRAIN_BLOCKS} blocks"]
                continue
            t = copy_at(where)
            line = getattr(t, method)(*args)
            configs[where]["next"][key] = [ident(t), line]
            todo.append(ident(t))
    ids = {where: c.pop("id") for where, c in configs.items()}
    for c in configs.values():
        c["next"] = {k: [None if w is None else ids[w], line] for k, (w, line) in c["next"].items()}
    return {ids[where]: c for where, c in configs.items()}, draws


def _bytes(m):
    return None if m is None else np.asarray(m, np.float64).tobytes()


class _LightSets:
    """The distinct sets of light slots the page's draws use, each lit by one View: the frame's lights
    (the scene's, and D3D9's default light in the slots 0..7 it leaves unset, where keys 1-8 add it) or
    a draw's own (Draw.lights: every slot in force at it), in the frame's View (following the camera) or
    the draw's own (fixed: the lab's camera moves only the frame's View). Each slot carries its Lights
    block record in that View (lights_block) and its world-space position and direction, for the script
    to move after a camera move. Keys 1-8 turn a slot over in every set that has it, as LabState does."""

    def __init__(self, scene: Scene):
        self.scene, self.sets, self.ids = scene, [], {}
        frame = {s.index: s for s in scene.lights}
        for i in range(8):
            frame.setdefault(i, d3d.LightSlot(index=i, enabled=False, light=d3d.DEFAULT_LIGHT))
        self.frame_slots = tuple(frame[i] for i in sorted(frame))
        self.frame = self.of(None, None)

    def of(self, lights, view) -> int:
        """The id of the set `lights` (None: the frame's) under `view` (None: the frame's)."""
        key = (lights, _bytes(view))
        if key not in self.ids:
            slots = self.frame_slots if lights is None else lights
            at = self.scene.view if view is None else view
            records = []
            for s in slots:
                record = lights_block([d3d.to_view(s.light, at, s.index)])[: 4 * LIGHT_WORDS]
                records.append({"index": s.index, "enabled": bool(s.enabled), "type": s.light.type,
                                "record": _b64(record), "position": [float(x) for x in s.light.position],
                                "direction": [float(x) for x in s.light.direction]})
            self.ids[key] = len(self.sets)
            self.sets.append({"follows_camera": view is None, "slots": records})
        return self.ids[key]


def _ground(scene: Scene, margin: float):
    """What the lab's orbit keeps the eye above (lab.camera.ground), for the script to evaluate in float64
    as HeightField does; None without blocks."""
    found = ground(scene)
    if found is None:
        return None
    to_block, base, field = found
    s = field.spec
    out = {"to_block": _matrix(to_block), "base": float(base), "margin": float(margin), "kind": s.kind,
           "height": float(s.height)}
    if s.kind == "waves":
        out.update(amplitude=float(s.amplitude), wavelength=[float(w) for w in s.wavelength],
                   phase=[float(p) for p in s.phase])
    elif s.kind == "heightmap":
        rows, cols = field.samples.shape
        out.update(origin=[float(o) for o in s.origin], spacing=float(s.spacing), rows=rows, cols=cols,
                   samples=_b64(np.ascontiguousarray(field.samples, "<f8").tobytes()))
    return out


def _matrix(m) -> list:
    return [float(x) for x in np.asarray(m, np.float64).reshape(16)]


def page_data(scene: Scene, name: str = "") -> dict:
    """Everything the page's script needs, as JSON (binary data in base64)."""
    for item in scene.items:
        if item.render_state.fillmode != "solid":
            raise PageError(f"{name or scene.path}: [{item.where}] fillmode {item.render_state.fillmode!r}: "
                            "WebGL2 fills only solid triangles (it has no glPolygonMode); use fillmode = \"solid\"")
    size = (scene.target.width, scene.target.height)
    configs, draws = _configs(scene)
    lightsets = _LightSets(scene)
    meshes, total = [], 0
    for d in draws:
        stride, attributes = _attributes(d)
        vertices = _b64(d.vertices.tobytes())
        indices = None if d.indices is None else _b64(d.indices.astype("<u2").tobytes())
        total += len(vertices) + len(indices or "")
        if total > MAX_PAGE_BYTES:
            raise PageError(f"{name or scene.path}: the page would be over {MAX_PAGE_BYTES / 2**20:g} MiB in vertex "
                            f"and index data alone ({len(draws)} meshes with the grid sizes and terrain blocks of G "
                            "and B); use fewer or smaller [[draw]] and [[block]] tables")
        meshes.append({"where": d.where, "fvf": d.fvf.name, "rhw": bool(d.fvf.rhw), "primitive": d.primitive,
                       "count": d.index_count, "stride": stride, "attributes": attributes,
                       "vertices": vertices, "indices": indices, "world": _matrix(d.world),
                       "draw": _b64(draw_block(st := scene.state_at(d), d, d.world @ st.view, size)),
                       "own_view": d.view is not None, "lights": lightsets.of(d.lights, d.view),
                       "state": {f: getattr(d.render_state, f) for f in STATE_FIELDS}})
    # LabState.toggle_light's check: each of the scene's draws with lights of its own, in file order
    checks = [[it.where, lightsets.of(it.lights, it.view)] for it in scene.items if it.lights is not None]
    rig = CameraRig.from_scene(scene)
    corners = scene_corners(scene)
    clear = d3d.d3dcolor_to_rgba([scene.target.clear])[0]
    far = far_plane(scene.projection)
    help_lines = {**{k.label: k.help for k in KEYS}, **PAGE_HELP}
    return {
        "scene": Path(scene.path).stem, "name": name or str(scene.path),
        "width": size[0], "height": size[1], "clear": [float(c) for c in clear], "clear_z": float(scene.target.clear_z),
        "state": {f: getattr(scene.render_state, f) for f in STATE_FIELDS},
        "shade_cycle": list(SHADE_CYCLE), "max_active_lights": d3d.MAX_ACTIVE_LIGHTS,
        "light_types": list(LIGHT_TYPE_ORDER),
        "layout": {"light_words": LIGHT_WORDS, "light_field": LIGHT_FIELD, "lights_types": LIGHTS_TYPES,
                   "lights_count": LIGHTS_COUNT, "lights_words": LIGHTS_WORDS, "draw_words": DRAW_WORDS,
                   "draw_field": DRAW_FIELD},
        "programs": _programs(draws, lightsets.sets), "meshes": meshes, "configs": configs,
        "config": "c0", "lights": {"sets": lightsets.sets, "frame": lightsets.frame, "checks": checks},
        "differ": scene.per_draw,
        "camera": {"eye": [float(x) for x in rig.eye], "at": [float(x) for x in rig.at],
                   "up": [float(x) for x in rig.up], "view": _matrix(scene.view),
                   "float32_view": scene.camera is not None,    # the lab's moved [camera] view: f32(LookAtLH)
                   "far": far if np.isfinite(far) else None,
                   "corners": None if corners is None else [[float(x) for x in c] for c in corners],
                   "orbit_per_pixel": ORBIT_RADIANS_PER_PIXEL, "zoom_per_step": ZOOM_PER_WHEEL_STEP,
                   "pan_per_pixel": PAN_PER_PIXEL, "far_margin": FAR_MARGIN, "flt_epsilon": d3d.FLT_EPSILON,
                   "ground": _ground(scene, GROUND_MARGIN * rig.start_distance)},
        "keys": [[label, help_lines[label]] for label in PAGE_KEYS],
    }


def build_page(scene: Scene, name: str = "") -> str:
    """The page's HTML: page.html with the scene's data and page.js inlined (no other file, no network)."""
    data = json.dumps(page_data(scene, name), separators=(",", ":"), allow_nan=False)
    data = data.replace("<", "\\u003c")          # "<" occurs only inside strings: no "</script>" in the data
    template = (HERE / "page.html").read_text(encoding="utf-8")
    script = (HERE / "page.js").read_text(encoding="utf-8")
    html = (template.replace("{{TITLE}}", _html_text(Path(scene.path).stem))
            .replace("{{DATA}}", data).replace("{{SCRIPT}}", script))
    if len(html.encode("utf-8")) > MAX_PAGE_BYTES:
        raise PageError(f"{name or scene.path}: the page would be {len(html) / 2**20:.1f} MiB, over "
                        f"{MAX_PAGE_BYTES / 2**20:g} MiB; use fewer or smaller [[draw]] and [[block]] tables")
    return html


def _html_text(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")

