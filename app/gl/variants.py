"""GLSL assembly of a shader variant: a VariantKey (app/plan/variants.py) as #defines in front of the
files in shaders/, the std140 declarations (blocks.py) and, for a specialised per-pixel variant, its
lights' values as flat varyings (per_pixel_values)."""
from __future__ import annotations

from functools import lru_cache

from ..plan.variants import Drops, VariantKey
from ..resources import SHADER_DIR
from .blocks import LIGHT, glsl_declarations

GLSL_VERSION = "#version 330 core"
# The GLSL dialects a variant can be written in (`glsl --target`, the web page): their first lines. GLSL ES
# has no default float precision in the fragment stage and may default to mediump elsewhere; D3D9's
# pipeline is float32 throughout (and the FLT_MAX guards need float32's range), so both stages ask for
# highp floats and ints, which every GLSL ES 3.00 implementation provides in both stages.
TARGETS = {"330": GLSL_VERSION,
           "es300": "#version 300 es\nprecision highp float;\nprecision highp int;"}


# --- per-pixel values as flat varyings ---------------------------------------------------------------
#
# Mesa's llvmpipe before 23.x loads every uniform in a fragment shader lane by lane (a gather with a
# bounds check per component), which made those loads most of a per-pixel light's cost. A specialised
# per-pixel variant therefore builds each light it evaluates field by field (per_pixel_values): a term
# light_drops leaves out is a constant, and the rest come from flat varyings that the vertex stage fills
# from the Lights and Draw blocks (the same bits: flat varyings are not interpolated), as many whole
# lights, then material values, as the varying budget holds; whatever does not fit is read from the
# blocks as before.

STRUCT_FIELDS = tuple(name for name, _, _, _ in LIGHT)      # struct Light's vec4 members, in order
# The Draw block's values a fragment stage reads, as (macro, block member, components).
MATERIAL_VALUES = {"diffuse": ("MAT_DIFFUSE", "u_mat_diffuse", "xyzw"),
                   "specular": ("MAT_SPECULAR", "u_mat_specular", "xyz"),     # Cs.a: not per pixel
                   "ambient": ("MAT_AMBIENT", "u_mat_ambient", "xyz"),
                   "emissive": ("MAT_EMISSIVE", "u_mat_emissive", "xyz"),
                   "global_ambient": ("GLOBAL_AMBIENT", "u_global_ambient", "xyz"),
                   "base": ("BASE_COLOR", "u_base_color", "xyz"),
                   "power": ("MAT_POWER", "u_mat_power", "")}


def light_components(key: VariantKey, i: int) -> dict:
    """{(field, component): None (read it) or a GLSL constant} for light slot i of a per-pixel variant:
    what its light function reads, and the value of a term it may leave out."""
    t = key.light_types[i]
    drops = key.light_drops[i] if key.light_drops else Drops()
    read = {("ambient", c): "0.0" if drops.ambient else None for c in "xyz"}
    if key.fvf.normal:
        read.update({("diffuse", c): None for c in "xyz"})
        if key.specular:
            read.update({("specular", c): None for c in "xyz"})
    if t == "directional":
        return {**read, **{("direction", c): None for c in "xyz"}}
    read.update({("position", c): None for c in "xyz"})
    read[("position", "w")] = "3.402823466e+38" if drops.range_cut else None
    read.update({("attenuation", "x"): None, ("attenuation", "y"): "0.0" if drops.attenuation1 else None,
                 ("attenuation", "z"): "0.0" if drops.attenuation2 else None})
    if t == "spot":
        read.update({("direction", c): None for c in "xyzw"})
        read.update({("cone", c): None for c in "xy"})
    return read


def material_reads(key: VariantKey) -> list:
    """The Draw block values d3d_lighting reads for this key (MATERIAL_VALUES keys)."""
    cd, cs, ca, ce = key.sources
    out = ["diffuse"] if cd == "material" else []
    if key.specular and cs == "material":
        out.append("specular")
    if key.specular and key.fvf.normal and key.light_types:
        out.append("power")
    if ca == "material":
        out.append("ambient")
    if ca == "material" and ce == "material":
        out.append("base")
    else:
        out += (["emissive"] if ce == "material" else []) + ["global_ambient"]
    return out


def per_pixel_values(key: VariantKey, varying_vec4s: int) -> tuple:
    """(vertex-stage lines, fragment-stage lines) for a specialised per-pixel variant: a flat varying
    array v_light[] filled by the vertex stage (LIGHT_COPIES), and the fragment stage's LIGHTi and MAT_*
    macros built from it, from the blocks and from constants; to go in front of the lighting library.
    `varying_vec4s`: the vec4 varyings the context allows between the stages. ([], []) where not per pixel."""
    if key.uber or key.shade != "perpixel" or not key.lighting:
        return [], []
    budget = 4 * (varying_vec4s - 1 - int(key.fvf.normal) - int(key.uses_color(1)) - int(key.uses_color(2)))
    packed = []                          # (block expression, component) in v_light order
    lights, mats = [], []
    for i in range(len(key.light_types)):
        reads = light_components(key, i)
        mine = [(f"u_light[{i}].{f}", c) for (f, c), const in reads.items() if const is None]
        flat = len(packed) + len(mine) <= budget
        if flat:
            packed += mine
        lights.append((i, reads, flat))
    for name in material_reads(key):
        _, member, comps = MATERIAL_VALUES[name]
        mine = [(member, c) for c in comps] if comps else [(member, "")]
        flat = len(packed) + len(mine) <= budget
        if flat:
            packed += mine
        mats.append((name, flat))
    where = {p: f"v_light[{k // 4}].{'xyzw'[k % 4]}" for k, p in enumerate(packed)}
    frag = []
    for i, reads, flat in lights:
        def comp(f, c):
            const = reads.get((f, c), "0.0")
            return const if const is not None else where[(f"u_light[{i}].{f}", c)] if flat else f"u_light[{i}].{f}.{c}"
        members = [f"vec4({', '.join(comp(f, c) for c in 'xyzw')})" for f in STRUCT_FIELDS]
        frag.append(f"#define LIGHT{i} Light({', '.join(members)})")
    for name, flat in mats:
        macro, member, comps = MATERIAL_VALUES[name]
        if flat and comps:
            frag.append(f"#define {macro} vec4({', '.join(where[(member, c)] for c in comps)}"
                        f"{', 0.0' if len(comps) == 3 else ''})")
        elif flat:
            frag.append(f"#define {macro} {where[(member, '')]}")
    if not packed:
        return [], frag
    n = (len(packed) + 3) // 4
    copies = []
    for k in range(n):
        parts = [f"{m}.{c}" if c else m for m, c in packed[4 * k: 4 * k + 4]]
        copies.append(f"v_light[{k}] = vec4({', '.join(parts + ['0.0'] * (4 - len(parts)))});")
    vert = [f"flat out vec4 v_light[{n}];", f"#define LIGHT_COPIES {' '.join(copies)}"]
    return vert, [f"flat in vec4 v_light[{n}];"] + frag


def retarget(source: str, target: str) -> str:
    """An assembled stage (first line GLSL_VERSION) in another dialect of TARGETS: the shaders use only
    what GLSL 3.30 core and GLSL ES 3.00 share, so the first lines are all that differ."""
    head, sep, rest = source.partition("\n")
    if head != GLSL_VERSION:
        raise ValueError(f"not an assembled stage: first line {head!r}")
    return TARGETS[target] + sep + rest


@lru_cache(maxsize=None)
def _read(name: str) -> str:
    return (SHADER_DIR / name).read_text()


def assemble(key: VariantKey, stage: str, feedback: bool = False, varying_vec4s: int = 0,
             target_clamps: bool = False) -> str:
    """GLSL source for one stage ("vert" or "frag"): version, defines, lighting library, stage file.
    `feedback`: the vertex stage writes colour0, colour1 and D3D's clip position (v_color0, v_color1,
    v_clip) for transform feedback. `varying_vec4s`: how many vec4 varyings the context allows between
    the stages (0: none for flat light values, every light from the Lights block). `target_clamps`: the
    colour buffer is fixed-point and saturates on write, so the output merge need not clamp."""
    vert, frag = per_pixel_values(key, varying_vec4s)
    lines = [GLSL_VERSION, f"// variant: {key.label}"]
    lines += [f"#define {k} {v}" for k, v in {**key.defines(), "FEEDBACK": int(feedback),
                                               "TARGET_CLAMPS": int(target_clamps)}.items()]
    lines += vert if stage == "vert" else frag
    return ("\n".join(lines) + "\n" + glsl_declarations() + "#line 1 1\n" + _read("d3d9_lighting.glsl")
            + "\n#line 1 2\n" + _read(f"d3d9.{stage}"))
