"""The porters' export (app/gl/export.py, `python -m app glsl`), checked the way a porter would use it:
the written files compile alone in a fresh context (not the renderer's) with the attributes and the
block layout variants.json states, as GL itself reports them; and variants.json alone, with each draw's
FVF bytes and indices, redraws exactly the pixels `render` draws."""
from __future__ import annotations

import base64
import ctypes
import json

import moderngl
import numpy as np
import pytest

from app.files import write_text
from app.gl.contexts import create_context, gl_proc_address, make_current
from app.gl.export import export_glsl, to_json
from app.resources import ROOT
from app.scene import frame_draws, load_scene

SCENES = ROOT / "assets" / "scenes"
SHIPPED = ["lab/terrain_gouraud",               # 4 blocks, one variant
           "lab/terrain_flat",                  # flat: the first vertex provokes
           "states/sources_reflect_nonlocal",   # colour sources, reflect specular, non-local viewer
           "lights/spot",                       # per pixel (flat varyings where uniforms are gathered)
           "lab/blocks_perpixel",               # several variants in one frame, per pixel
           "states/unlit_strip_fan",            # unlit strip and fan, flat and gouraud, no diffuse
           "states/xyzrhw"]                     # pre-transformed vertices

# No shipped scene fills with points or lines, culls clockwise or turns depth writes off: this one does.
# C (z 0.9, drawn always, writes no depth, culls clockwise: one of its two triangles) is partly covered
# by D (z 0.95, LESSEQUAL), which passes only where C wrote no depth.
FILLS = """
[target]
width = 64
height = 48
clear = 0xFF102030

[render_state]
lighting = false
cullmode = "none"

[[draw]]
fvf = "xyz|diffuse"
positions = [[-0.9, -0.9, 0.5], [-0.9, 0.9, 0.5], [0.9, -0.9, 0.5]]
diffuse = [0xFFFF0000, 0xFF00FF00, 0xFF0000FF]
render_state = { fillmode = "wireframe" }

[[draw]]
primitive = "trianglestrip"
fvf = "xyz|diffuse"
positions = [[0.1, 0.1, 0.5], [0.1, 0.9, 0.5], [0.5, 0.1, 0.5], [0.5, 0.9, 0.5], [0.9, 0.1, 0.5], [0.9, 0.9, 0.5]]
diffuse = [0xFFFFFF00, 0xFF00FFFF, 0xFFFF00FF, 0xFFFFFFFF, 0xFF808080, 0xFF00FF00]
render_state = { fillmode = "point", shademode = "flat" }

[[draw]]
fvf = "xyz|diffuse"
positions = [[-0.8, 0.0, 0.9], [-0.8, 0.8, 0.9], [-0.1, 0.0, 0.9], [-0.8, -0.8, 0.9], [-0.1, -0.8, 0.9], [-0.8, -0.1, 0.9]]
diffuse = [0xFFFF8000, 0xFFFF8000, 0xFFFF8000, 0xFF0080FF, 0xFF0080FF, 0xFF0080FF]
render_state = { cullmode = "cw", zfunc = "always", zwriteenable = false }

[[draw]]
fvf = "xyz|diffuse"
positions = [[-1.0, -0.5, 0.95], [-1.0, 0.5, 0.95], [0.0, -0.5, 0.95]]
diffuse = [0xFF40FF40, 0xFF40FF40, 0xFF40FF40]
"""

# GL's numbers and moderngl's names for them, from the GL 3.3 spec (not from app/).
GL_TYPES = {0x1406: "float", 0x8B50: "vec2", 0x8B52: "vec4", 0x1404: "int", 0x8B55: "ivec4",
            0x8B5B: "mat3", 0x8B5C: "mat4"}
GL_ACTIVE_UNIFORMS, GL_ACTIVE_UNIFORM_BLOCKS, GL_UNIFORM_BLOCK_DATA_SIZE = 0x8B86, 0x8A36, 0x8A40
GL_UNIFORM_TYPE, GL_UNIFORM_SIZE, GL_UNIFORM_BLOCK_INDEX = 0x8A37, 0x8A38, 0x8A3A
GL_UNIFORM_OFFSET, GL_UNIFORM_ARRAY_STRIDE, GL_UNIFORM_MATRIX_STRIDE = 0x8A3B, 0x8A3C, 0x8A3D
MODES = {"GL_TRIANGLES": moderngl.TRIANGLES, "GL_TRIANGLE_STRIP": moderngl.TRIANGLE_STRIP,
         "GL_TRIANGLE_FAN": moderngl.TRIANGLE_FAN}
DEPTH_FUNCS = {"GL_NEVER": "0", "GL_LESS": "<", "GL_EQUAL": "==", "GL_LEQUAL": "<=", "GL_GREATER": ">",
               "GL_NOTEQUAL": "!=", "GL_GEQUAL": ">=", "GL_ALWAYS": "1"}
POLYGON_MODES = {"GL_POINT": 0x1B00, "GL_LINE": 0x1B01, "GL_FILL": 0x1B02}
PROVOKING = {"GL_FIRST_VERTEX_CONVENTION": 0x8E4D, "GL_LAST_VERTEX_CONVENTION": 0x8E4E}
VERTEX_TYPES = {("GL_FLOAT", False): "f", ("GL_UNSIGNED_BYTE", True): "f1"}    # moderngl's format letters
MEMBER_WORDS = {"float": (1, 0), "vec2": (2, 0), "vec4": (4, 0), "int": (1, 0), "ivec4": (4, 0),
                "mat3": (3, 3), "mat4": (4, 4)}                                # (words per column, columns)


@pytest.fixture(scope="module")
def own_context(renderer):
    """A second llvmpipe context of its own: nothing compiled or set by the renderer is in it."""
    ctx = create_context(backend="egl", device="software")
    assert ctx is not renderer.ctx
    yield ctx
    make_current(ctx)
    ctx.release()
    renderer.make_current()


def scene_path(name, tmp_path):
    if name == "fills":
        path = tmp_path / "fills.toml"
        path.write_text(FILLS)
        return path
    return SCENES / f"{name}.toml"


def written(renderer, path, out):
    """Export the scene, write it as the command does, and read it back: (variants.json, {file: text})."""
    exported = export_glsl(renderer, load_scene(path), scene_name=str(path))
    for name, text in exported.files.items():
        write_text(out / name, text)
    write_text(out / "variants.json", to_json(exported.manifest))
    manifest = json.loads((out / "variants.json").read_text())
    return manifest, {name: (out / name).read_text() for name in exported.files}


def gl(ctx, name, *argtypes):
    return ctypes.CFUNCTYPE(None, *argtypes)(gl_proc_address(ctx, name))


def introspect(ctx, glo: int) -> dict:
    """{block name: (data size, {member: (GLSL type, byte offset, matrix stride)})} as GL reports the
    linked program's uniform blocks; an array member is listed element by element."""
    u, i, p = ctypes.c_uint, ctypes.c_int, ctypes.POINTER
    get_program = gl(ctx, "glGetProgramiv", u, u, p(i))
    uniform_name = gl(ctx, "glGetActiveUniformName", u, u, i, p(i), ctypes.c_char_p)
    uniforms_iv = gl(ctx, "glGetActiveUniformsiv", u, i, p(u), u, p(i))
    block_name = gl(ctx, "glGetActiveUniformBlockName", u, u, i, p(i), ctypes.c_char_p)
    block_iv = gl(ctx, "glGetActiveUniformBlockiv", u, u, u, p(i))
    n, nb = i(), i()
    get_program(glo, GL_ACTIVE_UNIFORMS, ctypes.byref(n))
    get_program(glo, GL_ACTIVE_UNIFORM_BLOCKS, ctypes.byref(nb))
    blocks = {}
    for b in range(nb.value):
        buf, size = ctypes.create_string_buffer(256), i()
        block_name(glo, b, 256, None, buf)
        block_iv(glo, b, GL_UNIFORM_BLOCK_DATA_SIZE, ctypes.byref(size))
        blocks[b] = (buf.value.decode(), size.value, {})
    indices = (u * n.value)(*range(n.value))
    props = {}
    for pname in (GL_UNIFORM_TYPE, GL_UNIFORM_SIZE, GL_UNIFORM_BLOCK_INDEX, GL_UNIFORM_OFFSET,
                  GL_UNIFORM_ARRAY_STRIDE, GL_UNIFORM_MATRIX_STRIDE):
        out = (i * n.value)()
        uniforms_iv(glo, n.value, indices, pname, out)
        props[pname] = list(out)
    for k in range(n.value):
        buf = ctypes.create_string_buffer(256)
        uniform_name(glo, k, 256, None, buf)
        name, block = buf.value.decode(), props[GL_UNIFORM_BLOCK_INDEX][k]
        if block < 0:
            continue
        kind = GL_TYPES[props[GL_UNIFORM_TYPE][k]]
        offset, count = props[GL_UNIFORM_OFFSET][k], props[GL_UNIFORM_SIZE][k]
        for e in range(count):
            element = name if count == 1 else f"{name[:-3]}[{e}]"
            blocks[block][2][element] = (kind, offset + e * props[GL_UNIFORM_ARRAY_STRIDE][k],
                                         props[GL_UNIFORM_MATRIX_STRIDE][k])
    return {name: (size, members) for name, size, members in blocks.values()}


@pytest.mark.parametrize("name", SHIPPED + ["fills"])
def test_files_compile_alone_with_the_layout_variants_json_states(renderer, own_context, tmp_path, name):
    """Catches a file that is not the whole compiled string (no #version, #defines or lighting library:
    it would not compile alone), attribute names or sizes variants.json gets wrong, and block members,
    offsets, types or sizes that drift from the GLSL declarations (the renderer's word offsets against
    shaders/d3d9_lighting.glsl), since GL itself reports the layout here."""
    manifest, files = written(renderer, scene_path(name, tmp_path), tmp_path)
    make_current(own_context)
    assert manifest["variants"]
    for v in manifest["variants"]:
        vs, fs = files[v["files"]["vertex"]], files[v["files"]["fragment"]]
        assert vs.startswith("#version 330 core\n") and fs.startswith("#version 330 core\n")
        for k, value in v["defines"].items():
            assert f"\n#define {k} {value}\n" in vs and f"\n#define {k} {value}\n" in fs, (v["id"], k)
        prog = own_context.program(vertex_shader=vs, fragment_shader=fs)
        active = {m: prog[m] for m in prog if isinstance(prog[m], moderngl.Attribute)}
        assert {a["name"]: a["size"] for a in v["attributes"]} == {m: a.dimension for m, a in active.items()}
        layout = introspect(own_context, prog.glo)
        assert {b["name"] for b in v["uniform_blocks"]} == set(layout)
        assert sorted(b["binding"] for b in v["uniform_blocks"]) == sorted({b["binding"] for b in v["uniform_blocks"]})
        for b in v["uniform_blocks"]:
            size, members = layout[b["name"]]
            assert b["size"] == size == prog[b["name"]].size
            assert {m["name"]: (m["type"], m["offset"], m.get("matrix_stride", 0)) for m in b["members"]} == members
        prog.release()
    renderer.make_current()


def compiled_sources(ctx, glo: int) -> dict:
    """{"vertex"|"fragment": source} of a linked program, as GL kept it (glGetShaderSource)."""
    u, i, p = ctypes.c_uint, ctypes.c_int, ctypes.POINTER
    attached = gl(ctx, "glGetAttachedShaders", u, i, p(i), p(u))
    shader_iv = gl(ctx, "glGetShaderiv", u, u, p(i))
    shader_source = gl(ctx, "glGetShaderSource", u, i, p(i), ctypes.c_char_p)
    n, shaders = i(), (u * 4)()
    attached(glo, 4, ctypes.byref(n), shaders)
    out = {}
    for sh in shaders[: n.value]:
        kind, length = i(), i()
        shader_iv(sh, 0x8B4F, ctypes.byref(kind))                    # GL_SHADER_TYPE
        shader_iv(sh, 0x8B88, ctypes.byref(length))                  # GL_SHADER_SOURCE_LENGTH
        buf = ctypes.create_string_buffer(length.value)
        shader_source(sh, length.value, None, buf)
        out[{0x8B31: "vertex", 0x8B30: "fragment"}[kind.value]] = buf.value.decode()
    return out


@pytest.mark.parametrize("name", ["lights/spot", "states/xyzrhw"])
def test_the_files_are_the_strings_render_compiled(renderer, tmp_path, name):
    """Catches an export that assembles the sources again (with another varying budget, TARGET_CLAMPS or
    key) instead of writing what the renderer's programs were compiled from: GL's own copy of each
    program's shader sources, for every draw of the frame render draws, is the file."""
    path = scene_path(name, tmp_path)
    manifest, files = written(renderer, path, tmp_path)
    scene = load_scene(path)
    renderer.render(scene)
    variants = {v["id"]: v for v in manifest["variants"]}
    for d, step in zip(manifest["draws"], renderer.plan(scene).steps):
        got = compiled_sources(renderer.ctx, step.vao.program.glo)
        v = variants[d["variant"]]
        assert got == {stage: files[v["files"][stage]] for stage in ("vertex", "fragment")}


def pack(block: dict, values: dict) -> bytes:
    """A block's bytes from its decoded members, each at its listed offset (std140: matrix columns at the
    listed matrix stride)."""
    data = bytearray(block["size"])
    for m in block["members"]:
        words, columns = MEMBER_WORDS[m["type"]]
        kind = "<i4" if m["type"] in ("int", "ivec4") else "<f4"
        value = np.asarray(values[m["name"]], dtype=np.float64 if kind == "<f4" else np.int64)
        cols = value.reshape(columns, words) if columns else value.reshape(1, words)
        for c, col in enumerate(cols):
            at = m["offset"] + c * m.get("matrix_stride", 0)
            data[at: at + 4 * words] = col.astype(kind).tobytes()
    return bytes(data)


def replay(ctx, manifest: dict, files: dict, draws: list) -> np.ndarray:
    """The frame drawn from variants.json alone, with each draw's FVF bytes and indices as they are."""
    make_current(ctx)
    polygon_mode = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_uint)(gl_proc_address(ctx, "glPolygonMode"))
    t = manifest["target"]
    size = (t["width"], t["height"])
    assert (t["color_format"], t["depth_format"]) == ("GL_RGBA8", "GL_DEPTH_COMPONENT24")
    fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer(size, 4)], depth_attachment=ctx.depth_renderbuffer(size))
    fbo.use()
    ctx.viewport = tuple(t["viewport"])
    fbo.clear(*t["clear_rgba"], depth=t["clear_depth"])
    variants, programs, made = {v["id"]: v for v in manifest["variants"]}, {}, []
    for v in manifest["variants"]:
        prog = programs[v["id"]] = ctx.program(vertex_shader=files[v["files"]["vertex"]],
                                               fragment_shader=files[v["files"]["fragment"]])
        for b in v["uniform_blocks"]:
            prog[b["name"]].binding = b["binding"]
        made.append(prog)
    assert len(manifest["draws"]) == len(draws)
    for d, draw in zip(manifest["draws"], draws):
        v = variants[d["variant"]]
        assert d["index"] in v["draws"] and d["vertex_count"] == draw.vertex_count
        fmt, names, at = [], [], 0
        for a in sorted(v["attributes"], key=lambda a: a["offset"]):
            if a["offset"] > at:
                fmt.append(f"{a['offset'] - at}x")
            fmt.append(f"{a['size']}{VERTEX_TYPES[(a['type'], a['normalized'])]}")
            names.append(a["name"])
            at = a["offset"] + a["size"] * (4 if a["type"] == "GL_FLOAT" else 1)
        if v["stride"] > at:
            fmt.append(f"{v['stride'] - at}x")
        assert v["stride"] == draw.vertices.dtype.itemsize
        vbo = ctx.buffer(draw.vertices.tobytes())
        ibo = None if draw.indices is None else ctx.buffer(draw.indices.astype("<u2").tobytes())
        vao = ctx.vertex_array(programs[v["id"]], [(vbo, " ".join(fmt), *names)], index_buffer=ibo,
                               index_element_size=2)
        count = draw.vertex_count if d["index_count"] is None else d["index_count"]
        assert (d["index_count"] is None) == (draw.indices is None)
        made += [vbo, vao] + ([ibo] if ibo is not None else [])
        for b in v["uniform_blocks"]:
            given = d["uniforms"][b["name"]]
            data = pack(b, given["values"])
            assert data == base64.b64decode(given["base64"]), (d["index"], b["name"])
            buf = ctx.buffer(data)
            buf.bind_to_uniform_block(b["binding"])
            made.append(buf)
        rs = d["raster_state"]
        if rs["cull_face"] is None:
            ctx.disable(moderngl.CULL_FACE)
        else:
            ctx.enable(moderngl.CULL_FACE)
            ctx.front_face = {"GL_CCW": "ccw", "GL_CW": "cw"}[rs["front_face"]]
            ctx.cull_face = {"GL_BACK": "back", "GL_FRONT": "front"}[rs["cull_face"]]
        if rs["depth_test"]:
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = DEPTH_FUNCS[rs["depth_func"]]
        else:
            ctx.disable(moderngl.DEPTH_TEST)
        fbo.depth_mask = rs["depth_mask"]
        polygon_mode(0x0408, POLYGON_MODES[rs["polygon_mode"]])          # GL_FRONT_AND_BACK
        ctx.provoking_vertex = PROVOKING[rs["provoking_vertex"]]
        vao.render(MODES[d["mode"]], vertices=count)
    img = np.frombuffer(fbo.read(components=4, alignment=1), np.uint8).reshape(size[1], size[0], 4).copy()
    polygon_mode(0x0408, POLYGON_MODES["GL_FILL"])
    for o in made + [*fbo.color_attachments, fbo.depth_attachment, fbo]:
        o.release()
    return img


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED + ["fills"])
def test_a_porter_redraws_render_from_variants_json_alone(renderer, own_context, tmp_path, name):
    """Catches any drift between what the export says and what render draws: a decoded value or member
    offset that does not re-pack into the block bytes, a raster state named wrongly in GL terms (cull face,
    depth function or mask, polygon mode, provoking vertex), a vertex format or offset that is not the FVF
    byte layout (D3DCOLOR as BGRA bytes, XYZRHW's four floats), a wrong clear, a draw given the wrong
    variant, or sources that only work with the renderer's state."""
    path = scene_path(name, tmp_path)
    out = tmp_path / "glsl"
    out.mkdir()
    manifest, files = written(renderer, path, out)
    image = replay(own_context, manifest, files, frame_draws(load_scene(path)))
    expected = renderer.render(load_scene(path))
    assert len(np.unique(expected.reshape(-1, 4), axis=0)) > 3            # a frame worth comparing
    differ = np.any(image != expected, axis=2)
    assert not differ.any(), f"{name}: {int(differ.sum())} pixels differ, first at {np.argwhere(differ)[0]}"


def test_the_fills_scene_uses_the_states_it_is_there_for(renderer, tmp_path):
    """The hand-made scene must exercise what no shipped scene does, or its replay proves nothing."""
    manifest, _ = written(renderer, scene_path("fills", tmp_path), tmp_path)
    states = [d["raster_state"] for d in manifest["draws"]]
    assert [s["polygon_mode"] for s in states] == ["GL_LINE", "GL_POINT", "GL_FILL", "GL_FILL"]
    assert [s["cull_face"] for s in states] == [None, None, "GL_FRONT", None]
    assert (states[2]["depth_func"], states[2]["depth_mask"]) == ("GL_ALWAYS", False)
    assert states[1]["provoking_vertex"] == "GL_FIRST_VERTEX_CONVENTION"
