"""The two std140 uniform blocks, Lights and Draw: one table for their layout, and their bytes.

The tables below are the only place the blocks are written down. The GLSL declarations (struct Light,
`uniform Lights`, `uniform Draw`) are generated from them (glsl_declarations, put in front of
shaders/d3d9_lighting.glsl by variants.assemble), the word offsets lights_block and draw_block write
are computed from them by std140's rules, and the porters' export reads them
(uniform_blocks). GL's own reflection of the compiled programs checks the offsets
(tests/gl/test_export.py).
"""
from __future__ import annotations

import numpy as np

from .. import d3d
from ..plan.variants import LIGHT_TYPE_ORDER, SOURCE_CODES
from ..scene import Draw

LIGHT_SLOTS = d3d.MAX_ACTIVE_LIGHTS      # the Lights block's slots: D3D9's eight active lights
LIGHTS_BINDING, DRAW_BINDING = 0, 1      # uniform block binding points of "Lights" and "Draw"

# (member, GLSL type, array length or None, comment). One D3DLIGHT9, moved to view space on the CPU
# (float64, then float32).
LIGHT = (
    ("diffuse", "vec4", None, "rgb used"),
    ("specular", "vec4", None, "rgb used (Specular.a plays no part)"),
    ("ambient", "vec4", None, "rgb used"),
    ("position", "vec4", None, "xyz: view space; w: Range"),
    ("direction", "vec4", None, "xyz: view space, unit length, where the light points; w: Falloff"),
    ("attenuation", "vec4", None, "Attenuation0, 1, 2"),
    ("cone", "vec4", None, "cos(Theta/2), cos(Phi/2)"),
)
# The .w components that carry a value of their own, as lights_block writes them.
LIGHT_W = {"range": "position", "falloff": "direction"}

LIGHTS = (
    ("u_light", "Light", LIGHT_SLOTS, "the lights that reach the draw, in slot order"),
    ("u_light_type", "ivec4", LIGHT_SLOTS // 4, "uber: the type of slot i is u_light_type[i / 4][i % 4]"),
    ("u_light_count", "int", None, "uber"),
)

DRAW = (
    ("u_world_view", "mat4", None, "uploaded transposed, so `v * M` reads as D3D's row-vector v·M"),
    ("u_projection", "mat4", None, ""),
    ("u_normal_matrix", "mat3", None, "upper-left 3x3 of the inverse-transpose of the 4x4 World·View (CPU)"),
    ("u_mat_diffuse", "vec4", None, "D3DMATERIAL9"),
    ("u_mat_ambient", "vec4", None, ""),
    ("u_mat_specular", "vec4", None, ""),
    ("u_mat_emissive", "vec4", None, ""),
    ("u_global_ambient", "vec4", None, "D3DRS_AMBIENT as a colour (Ga)"),
    ("u_base_color", "vec4", None, "Ce + Ca·Ga, folded on the CPU, for Ca and Ce both from the material"),
    ("u_pixel_offset", "vec2", None, "(1/width, 1/height): D3D pixel centres sit on integers, GL's on +0.5"),
    ("u_mat_power", "float", None, ""),
    ("u_lighting", "int", None, "uber only, from here on"),
    ("u_specular", "int", None, ""),
    ("u_reflect", "int", None, ""),
    ("u_localviewer", "int", None, ""),
    ("u_normalizenormals", "int", None, ""),
    ("u_has_normal", "int", None, ""),
    ("u_sources", "ivec4", None, "diffuse, specular, ambient, emissive material sources"),
)

# std140, in 4-byte words: (base alignment, size) of each type; a mat3 is three vec4-aligned columns,
# an array element and a struct are rounded up to a vec4.
_STD140 = {"float": (1, 1), "int": (1, 1), "vec2": (2, 2), "vec4": (4, 4), "ivec4": (4, 4),
           "mat3": (4, 12), "mat4": (4, 16)}


def _round_up(n: int, to: int) -> int:
    return -(-n // to) * to


def _std140(members, structs=None) -> tuple:
    """({member: word offset}, size in words rounded up to a vec4) of a struct or block; `structs`: the
    size in words of each struct type it holds."""
    offsets, end = {}, 0
    for name, glsl_type, count, _ in members:
        align, size = _STD140[glsl_type] if glsl_type in _STD140 else (4, structs[glsl_type])
        if count is not None:
            align, size = 4, _round_up(size, 4) * count
        offsets[name] = end = _round_up(end, align)
        end += size
    return offsets, _round_up(end, 4)


_LIGHT_OFFSETS, LIGHT_WORDS = _std140(LIGHT)
LIGHT_FIELD = {**_LIGHT_OFFSETS, **{w: _LIGHT_OFFSETS[of] + 3 for w, of in LIGHT_W.items()}}
_LIGHTS_OFFSETS, LIGHTS_WORDS = _std140(LIGHTS, {"Light": LIGHT_WORDS})
LIGHTS_TYPES, LIGHTS_COUNT = _LIGHTS_OFFSETS["u_light_type"], _LIGHTS_OFFSETS["u_light_count"]
_DRAW_OFFSETS, DRAW_WORDS = _std140(DRAW)
DRAW_FIELD = {name[2:]: word for name, word in _DRAW_OFFSETS.items()}     # "world_view": 0, ...


def glsl_declarations() -> str:
    """struct Light and the two blocks as GLSL, with LIGHT_SLOTS as a define the shaders loop to."""
    def members(table, indent="    "):
        out = []
        for name, glsl_type, count, comment in table:
            decl = f"{glsl_type} {name}{f'[{count}]' if count is not None else ''};"
            decl = decl.replace(f"[{LIGHT_SLOTS}]", "[LIGHT_SLOTS]").replace(f"[{LIGHT_SLOTS // 4}]",
                                                                              "[LIGHT_SLOTS / 4]")
            out.append(f"{indent}{decl:<28}// {comment}" if comment else f"{indent}{decl}")
        return "\n".join(out)
    return "\n".join([
        "// Generated from app/gl/blocks.py: the std140 layout lights_block and draw_block write.",
        f"#define LIGHT_SLOTS {LIGHT_SLOTS}",
        "// One D3DLIGHT9, moved to view space on the CPU (float64, then float32).",
        "struct Light {", members(LIGHT), "};",
        "layout(std140) uniform Lights {", members(LIGHTS), "};",
        "layout(std140) uniform Draw {", members(DRAW), "};", ""])


def uniform_blocks() -> dict:
    """{block name: (binding, size in bytes, [(GLSL member name, GLSL type, byte offset)])}: the std140
    layout lights_block and draw_block write, member by member as GL names them (u_light[2].position),
    for the porters' export (app/gl/export.py). A vector's words follow each other; a matrix is its
    columns, each starting on 16 bytes."""
    lights = [(f"u_light[{i}].{m}", t, 4 * (i * LIGHT_WORDS + _LIGHT_OFFSETS[m]))
              for i in range(LIGHT_SLOTS) for m, t, _, _ in LIGHT]
    lights += [(f"u_light_type[{k}]", "ivec4", 4 * LIGHTS_TYPES + 16 * k) for k in range(LIGHT_SLOTS // 4)]
    lights.append(("u_light_count", "int", 4 * LIGHTS_COUNT))
    draw = [(name, t, 4 * _DRAW_OFFSETS[name]) for name, t, _, _ in DRAW]
    return {"Lights": (LIGHTS_BINDING, 4 * LIGHTS_WORDS, lights), "Draw": (DRAW_BINDING, 4 * DRAW_WORDS, draw)}


def _mat4(m: np.ndarray) -> np.ndarray:
    """A D3D row-major matrix for GLSL's `v * M`: column-major storage is the transpose's rows."""
    return np.asarray(m, dtype=np.float64).T.reshape(16)


def lights_block(lights: list) -> bytes:
    """The Lights block (app/gl/blocks.py) for `lights` (ViewLights in slot order): values float64 ->
    float32."""
    w = np.zeros(LIGHTS_WORDS, dtype=np.float64)
    types = np.zeros(LIGHT_SLOTS, dtype=np.int32)
    for i, v in enumerate(lights):
        L, b, f = v.light, i * LIGHT_WORDS, LIGHT_FIELD
        w[b + f["diffuse"]: b + f["diffuse"] + 4] = L.diffuse
        w[b + f["specular"]: b + f["specular"] + 4] = L.specular
        w[b + f["ambient"]: b + f["ambient"] + 4] = L.ambient
        if L.type != "directional":   # D3D9 ignores a directional light's Position (its View may overflow it)
            w[b + f["position"]: b + f["position"] + 3] = v.position
        w[b + f["range"]] = L.range
        w[b + f["direction"]: b + f["direction"] + 3] = v.direction
        w[b + f["falloff"]] = L.falloff
        w[b + f["attenuation"]: b + f["attenuation"] + 3] = (L.attenuation0, L.attenuation1, L.attenuation2)
        w[b + f["cone"]: b + f["cone"] + 2] = (v.cos_half_theta, v.cos_half_phi)
        types[i] = LIGHT_TYPE_ORDER.index(L.type)
    out = w.astype(np.float32)
    ints = out.view(np.int32)
    ints[LIGHTS_TYPES: LIGHTS_TYPES + LIGHT_SLOTS] = types
    ints[LIGHTS_COUNT] = len(lights)
    return out.tobytes()


def draw_block(state, draw: Draw, world_view: np.ndarray, size) -> bytes:
    """The Draw block (app/gl/blocks.py) of `draw` under `state` (Scene.state_at: its View, Projection,
    material): transforms, material, D3DRS_AMBIENT, Ce + Ca·Ga (folded in float32, as the shader would
    compute it, for draws where both come from the material) and, for the uber variant, the states the
    specialised ones bake in."""
    w = np.zeros(DRAW_WORDS, dtype=np.float64)
    f = DRAW_FIELD
    m, st, fvf = state.material, draw.render_state, draw.fvf
    w[f["world_view"]: f["world_view"] + 16] = _mat4(world_view)
    w[f["projection"]: f["projection"] + 16] = _mat4(state.projection)
    nm = d3d.normal_matrix(world_view)
    for c in range(3):                                   # std140 mat3: three vec4-aligned columns
        w[f["normal_matrix"] + 4 * c: f["normal_matrix"] + 4 * c + 3] = nm[:, c]
    ga = d3d.d3dcolor_to_rgba([st.ambient])[0]
    for name, value in (("mat_diffuse", m.diffuse), ("mat_ambient", m.ambient), ("mat_specular", m.specular),
                        ("mat_emissive", m.emissive), ("global_ambient", ga)):
        w[f[name]: f[name] + 4] = value
    with np.errstate(over="ignore"):           # float32, as the shader would (an inf saturates, as FLT_MAX)
        f32 = lambda v: np.asarray(v, np.float64).astype(np.float32)
        base = f32(m.emissive[:3]) + f32(m.ambient[:3]) * f32(ga[:3])
    w[f["base_color"]: f["base_color"] + 3] = np.clip(base.astype(np.float64), -d3d.FLT_MAX, d3d.FLT_MAX)
    w[f["pixel_offset"]: f["pixel_offset"] + 2] = (1.0 / size[0], 1.0 / size[1])
    w[f["mat_power"]] = m.power
    with np.errstate(over="ignore"):
        out = w.astype(np.float32)
    ints = out.view(np.int32)
    for name, value in (("lighting", st.lighting and not fvf.rhw), ("specular", st.specularenable),
                        ("reflect", st.specular_model == "reflect"), ("localviewer", st.localviewer),
                        ("normalizenormals", st.normalizenormals), ("has_normal", fvf.normal)):
        ints[f[name]] = int(value)
    ints[f["sources"]: f["sources"] + 4] = [SOURCE_CODES[d3d.material_source(st, which, fvf)]
                                            for which in ("diffuse", "specular", "ambient", "emissive")]
    return out.tobytes()
