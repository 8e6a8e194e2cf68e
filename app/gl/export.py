"""A scene's shaders for porters: every variant its frame compiles, as the renderer compiled it.

Nothing here decides anything the renderer decides. The export plans the frame with the renderer
(Renderer.plan) and reads back what the plan holds: the program of each draw and the exact strings
given to glShaderSource (Renderer.program_sources), the vertex layout its vertex array was built with
(renderer.vertex_layout), the bytes of its two std140 blocks, its raster state. The only work done here
is naming: GL's names for those states and formats, and the blocks' members decoded from their bytes
at the offsets the renderer writes them (blocks.uniform_blocks). So the export cannot drift from what
`render` draws: tests/gl/test_export.py replays it in a fresh context and requires the same pixels.
"""
from __future__ import annotations

import base64
import dataclasses
import json

import moderngl
import numpy as np

from ..scene import Scene
from .blocks import uniform_blocks
from .raster import POLYGON_MODES
from .renderer import Renderer, fragment_uniforms_gathered, vertex_layout
from .variants import TARGETS, retarget

# GL's names for the values the renderer hands moderngl.
GL_MODES = {moderngl.TRIANGLES: "GL_TRIANGLES", moderngl.TRIANGLE_STRIP: "GL_TRIANGLE_STRIP",
            moderngl.TRIANGLE_FAN: "GL_TRIANGLE_FAN"}
GL_DEPTH_FUNCS = {"0": "GL_NEVER", "<": "GL_LESS", "==": "GL_EQUAL", "<=": "GL_LEQUAL", ">": "GL_GREATER",
                  "!=": "GL_NOTEQUAL", ">=": "GL_GEQUAL", "1": "GL_ALWAYS"}
GL_CULL_FACES = {"back": "GL_BACK", "front": "GL_FRONT"}
GL_POLYGON_MODES = {v: f"GL_{'LINE' if k == 'wireframe' else 'POINT' if k == 'point' else 'FILL'}"
                    for k, v in POLYGON_MODES.items()}
GL_PROVOKING = {moderngl.FIRST_VERTEX_CONVENTION: "GL_FIRST_VERTEX_CONVENTION",
                moderngl.LAST_VERTEX_CONVENTION: "GL_LAST_VERTEX_CONVENTION"}
# moderngl's vertex formats as glVertexAttribPointer takes them: (size, type, normalized).
GL_FORMATS = {"3f": (3, "GL_FLOAT", False), "4f": (4, "GL_FLOAT", False), "4f1": (4, "GL_UNSIGNED_BYTE", True)}
ATTRIBUTE_NOTES = {"diffuse": "D3DCOLOR: BGRA bytes, normalized ubyte4, swizzled .bgra in the shader",
                   "specular": "D3DCOLOR: BGRA bytes, normalized ubyte4, swizzled .bgra in the shader"}
RHW_NOTE = "D3DFVF_XYZRHW: x, y in back-buffer pixels (D3D pixel centres on integers), z, rhw"
# (words, int?, columns) of each std140 member type: a matrix's columns each start on 16 bytes.
MEMBER_TYPES = {"float": (1, False, 0), "vec2": (2, False, 0), "vec4": (4, False, 0), "int": (1, True, 0),
                "ivec4": (4, True, 0), "mat3": (3, False, 3), "mat4": (4, False, 4)}
MATRIX_STRIDE = 16

CONVENTIONS = {
    "numbers": "block values are float32 (shortest decimal that reads back as the same float32) or int32; "
               "a non-finite float is the string \"inf\", \"-inf\" or \"nan\"",
    "matrices": "a matN is a list of its N columns as GLSL indexes it (M[column][row]), each column starting "
                "on 16 bytes; GLSL's column j is the D3D matrix's column j (the D3D row-major matrix uploaded "
                "transposed), so GLSL's `v * M` is D3D's row vector times matrix, v·M",
    "space": "lights, positions and normals in D3D's left-handed view space; the vertex stage maps D3D "
             "clip space to GL's (x shifted half a pixel, y mirrored, z from 0..w to -w..w)",
    "bindings": "GLSL 330 and GLSL ES 300 have no binding qualifier: glUniformBlockBinding(program, index of name, binding); "
                "attributes are bound by name (glGetAttribLocation)",
    "target": "the fragment stages are compiled for a fixed-point colour buffer (TARGET_CLAMPS 1): they leave "
              "saturation to it, as GL's RGBA8 does on write",
    "state": "everything not listed is GL's default: no blending, no scissor, no stencil, point size 1",
}


@dataclasses.dataclass
class Export:
    files: dict          # file name -> text, the shader sources in variant order
    manifest: dict       # variants.json


def export_glsl(renderer: Renderer, scene: Scene, draws=None, scene_name: str = "", target: str = "330") -> Export:
    """The shaders and variants.json of the frame `renderer.render(scene, draws=draws)` draws; `target`
    (TARGETS): "330" the strings compiled here, "es300" the same stages as GLSL ES 3.00 (variants.retarget)."""
    if target not in TARGETS:
        raise ValueError(f"target must be one of {tuple(TARGETS)}, got {target!r}")
    renderer.make_current()
    plan = renderer.plan(scene, draws=draws)
    blocks = uniform_blocks()
    names_by_binding = {binding: name for name, (binding, _, _) in blocks.items()}
    variants, files, draw_list = {}, {}, []
    for index, step in enumerate(plan.steps):
        prog = step.vao.program
        variant = variants.get(prog.glo)
        if variant is None:
            vid = f"v{len(variants) + 1}"
            vs, fs = renderer.program_sources(prog)
            if target != "330":
                vs, fs = retarget(vs, target), retarget(fs, target)
            files[f"{vid}.vert"], files[f"{vid}.frag"] = vs, fs
            used = [name for name in blocks if prog.get(name, None) is not None]
            variant = variants[prog.glo] = {
                "id": vid, "label": step.key.label, "defines": step.key.defines(),
                "files": {"vertex": f"{vid}.vert", "fragment": f"{vid}.frag"}, "draws": [],
                **vertex_attributes(step.draw, prog),
                "uniform_blocks": [block_layout(name, blocks[name]) for name in used]}
        variant["draws"].append(index)
        used = {b["name"] for b in variant["uniform_blocks"]}
        values = {}
        for binding, _, data in step.blocks:
            name = names_by_binding[binding]
            if name in used:
                values[name] = {"values": decode_block(data, blocks[name][2]),
                                "base64": base64.b64encode(data).decode("ascii")}
        draw = step.draw
        draw_list.append({"index": index, "where": draw.where, "variant": variant["id"],
                          "primitive": draw.primitive, "mode": GL_MODES[step.mode],
                          "vertex_count": draw.vertex_count,
                          "index_count": None if draw.indices is None else len(draw.indices),
                          "call": (f"glDrawElements({GL_MODES[step.mode]}, {step.count}, GL_UNSIGNED_SHORT, 0)"
                                   if draw.indices is not None else f"glDrawArrays({GL_MODES[step.mode]}, 0, "
                                   f"{step.count})"),
                          "raster_state": gl_raster_state(step.state), "uniforms": values})
    info = renderer.ctx.info
    t = scene.target
    manifest = {
        "scene": scene_name, "glsl": TARGETS[target].partition("\n")[0],
        "gl_renderer": info.get("GL_RENDERER", "?"), "gl_version": info.get("GL_VERSION", "?"),
        "fragment_uniforms_gathered": fragment_uniforms_gathered(info),
        "target": {"width": t.width, "height": t.height, "clear_color": f"0x{t.clear:08X}",
                   "clear_rgba": [float(c) for c in plan.clear[:4]], "clear_depth": float(plan.clear[4]),
                   "color_format": "GL_RGBA8", "depth_format": "GL_DEPTH_COMPONENT24",
                   "viewport": [0, 0, t.width, t.height],
                   "read_back": "glReadPixels rows in memory order are the image top row first (the vertex "
                                "stage mirrors y): do not flip"},
        "conventions": CONVENTIONS,
        "variants": list(variants.values()),
        "draws": draw_list}
    return Export(files, manifest)


def vertex_attributes(draw, prog) -> dict:
    """{"stride", "attributes", "unread"} of the variant's vertex: the FVF bytes as the renderer binds them."""
    attributes, unread = [], []
    for field, fmt, name, offset in vertex_layout(draw, prog):
        if name is None:
            unread.append({"fvf": field, "offset": offset})
            continue
        size, gl_type, normalized = GL_FORMATS[fmt]
        a = {"name": name, "fvf": field, "format": fmt, "size": size, "type": gl_type,
             "normalized": normalized, "offset": offset}
        note = RHW_NOTE if field == "position" and draw.fvf.rhw else ATTRIBUTE_NOTES.get(field)
        if note:
            a["note"] = note
        attributes.append(a)
    return {"fvf": draw.fvf.name, "stride": draw.vertices.dtype.itemsize, "attributes": attributes,
            "unread": unread}


def block_layout(name: str, block: tuple) -> dict:
    binding, size, members = block
    return {"name": name, "binding": binding, "size": size, "layout": "std140",
            "members": [{"name": m, "type": t, "offset": o, **({"matrix_stride": MATRIX_STRIDE}
                                                                if MEMBER_TYPES[t][2] else {})}
                        for m, t, o in members]}


def _number(x):
    if isinstance(x, (np.integer, int)):
        return int(x)
    if not np.isfinite(x):
        return str(np.float32(x))          # "inf", "-inf", "nan": JSON has no such numbers
    return float(str(np.float32(x)))        # the shortest decimal that reads back as this float32


def decode_block(data: bytes, members) -> dict:
    """{member: number, list, or list of columns} of a block's bytes, at the renderer's offsets."""
    floats, ints = np.frombuffer(data, "<f4"), np.frombuffer(data, "<i4")
    out = {}
    for name, kind, offset in members:
        words, is_int, columns = MEMBER_TYPES[kind]
        src, w = (ints if is_int else floats), offset // 4
        if columns:
            out[name] = [[_number(x) for x in src[w + c * MATRIX_STRIDE // 4: w + c * MATRIX_STRIDE // 4 + words]]
                         for c in range(columns)]
        elif words == 1:
            out[name] = _number(src[w])
        else:
            out[name] = [_number(x) for x in src[w: w + words]]
    return out


def gl_raster_state(state) -> dict:
    """The renderer's raster_state() (a RasterState) in GL's names."""
    cull, depth, zwrite, fill, provoking = state.cull, state.depth, state.zwrite, state.fill, state.provoking
    return {"cull_face": GL_CULL_FACES[cull] if cull else None, "front_face": "GL_CCW",
            "depth_test": depth is not None, "depth_func": GL_DEPTH_FUNCS[depth] if depth else None,
            "depth_mask": bool(zwrite), "polygon_mode": GL_POLYGON_MODES[fill],
            "provoking_vertex": GL_PROVOKING[provoking]}


def to_json(obj, indent: int = 0) -> str:
    """JSON for people to read: a value of at most 100 characters holding no object is one line (a
    vector, a matrix, a block member), the rest is indented."""
    one = json.dumps(obj, allow_nan=False)
    if not isinstance(obj, (dict, list)) or (len(one) <= 100 and not _holds_object(obj)):
        return one
    pad, end = "  " * (indent + 1), "  " * indent
    if isinstance(obj, dict):
        inner = [f"{pad}{json.dumps(k)}: {to_json(v, indent + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(inner) + "\n" + end + "}"
    return "[\n" + ",\n".join(pad + to_json(v, indent + 1) for v in obj) + "\n" + end + "]"


def _holds_object(obj) -> bool:
    values = obj.values() if isinstance(obj, dict) else obj
    return any(isinstance(v, dict) or (isinstance(v, list) and _holds_object(v)) for v in values)
