"""Shader variant keys and GLSL assembly: model only what a scene needs.

A key holds exactly the render state that changes the shape of the shader: the vertex format, which
light types sit in which slot, which terms and colour sources are live, the shade mode, LOCALVIEWER and
NORMALIZENORMALS. Values (colours, positions, matrices) are uniforms and never enter the key, so
changing one never recompiles. The key turns into #defines in front of the files in shaders/.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from .. import d3d
from ..d3d import FVF, RenderState
from ..resources import SHADER_DIR

GLSL_VERSION = "#version 330 core"
LIGHT_FUNCTIONS = {"directional": "directional_light", "point": "point_light", "spot": "spot_light"}
SOURCE_CODES = {"material": 0, "color1": 1, "color2": 2}


@dataclass(frozen=True)
class VariantKey:
    fvf: FVF
    shade: str                   # "flat" | "gouraud" | "perpixel" ("phong" renders as gouraud)
    uber: bool = False           # everything live, states read from uniforms at run time
    lighting: bool = True
    light_types: tuple = ()      # type of each enabled light, in index order
    specular: bool = False       # D3DRS_SPECULARENABLE
    specular_model: str = "halfway"
    localviewer: bool = True
    normalizenormals: bool = False
    sources: tuple = ("material", "material", "material", "material")  # Cd, Cs, Ca, Ce after fall-back

    @classmethod
    def for_draw(cls, fvf: FVF, state: RenderState, light_types, uber: bool = False) -> "VariantKey":
        """The smallest key that renders this draw exactly: dead states are normalised away."""
        shade = "gouraud" if state.shademode == "phong" else state.shademode
        if fvf.rhw:
            # Pre-transformed vertices are never lit, whatever LIGHTING says: only the vertex colours
            # remain, and per-pixel lighting of nothing is Gouraud shading of them.
            return cls(fvf=fvf, shade="flat" if shade == "flat" else "gouraud", uber=uber, lighting=False,
                       specular=state.specularenable and not uber)
        if uber:
            return cls(fvf=fvf, shade=shade, uber=True)
        if not state.lighting:
            # Unlit: only the vertex colours and whether the specular colour is added remain.
            return cls(fvf=fvf, shade=shade, lighting=False, specular=state.specularenable)
        specular = state.specularenable
        lit_specular = specular and fvf.normal and bool(light_types)
        sources = tuple(d3d.material_source(state, w, fvf) for w in ("diffuse", "specular", "ambient", "emissive"))
        if not lit_specular:
            sources = (sources[0], "material", sources[2], sources[3])
        return cls(fvf=fvf, shade=shade, lighting=True, light_types=tuple(light_types), specular=specular,
                   specular_model=state.specular_model if lit_specular else "halfway",
                   localviewer=state.localviewer if lit_specular else True,
                   normalizenormals=state.normalizenormals and fvf.normal, sources=sources)

    def defines(self) -> dict:
        d = {"UBER": int(self.uber), "FVF_XYZRHW": int(self.fvf.rhw), "FVF_NORMAL": int(self.fvf.normal),
             "FVF_DIFFUSE": int(self.fvf.diffuse),
             "FVF_SPECULAR": int(self.fvf.specular), "SHADE_FLAT": int(self.shade == "flat"),
             "SHADE_PERPIXEL": int(self.shade == "perpixel")}
        if self.uber:
            return d
        d.update(LIGHTING=int(self.lighting), SPECULARENABLE=int(self.specular),
                 SPECULAR_REFLECT=int(self.specular_model == "reflect"), LOCALVIEWER=int(self.localviewer),
                 NORMALIZENORMALS=int(self.normalizenormals),
                 DIFFUSE_SOURCE=SOURCE_CODES[self.sources[0]], SPECULAR_SOURCE=SOURCE_CODES[self.sources[1]],
                 AMBIENT_SOURCE=SOURCE_CODES[self.sources[2]], EMISSIVE_SOURCE=SOURCE_CODES[self.sources[3]],
                 LIGHT_COUNT=len(self.light_types),
                 LIGHT_CALLS=" ".join(f"{LIGHT_FUNCTIONS[t]}({i}, P, N, s);"
                                      for i, t in enumerate(self.light_types)) or "/* no lights */")
        return d

    @property
    def label(self) -> str:
        if self.uber:
            return f"uber/{self.fvf.name}/{self.shade}"
        lights = "+".join(t[0] for t in self.light_types) or "none"
        bits = [self.fvf.name, self.shade, "lit" if self.lighting else "unlit", f"lights={lights}"]
        if self.specular:
            bits.append(f"spec={self.specular_model}{'' if self.localviewer else ',nonlocal'}")
        if self.normalizenormals:
            bits.append("normalize")
        bits.append("src=" + ",".join(s.replace("material", "mat").replace("color", "c") for s in self.sources))
        return "/".join(bits)


@lru_cache(maxsize=None)
def _read(name: str) -> str:
    return (SHADER_DIR / name).read_text()


def assemble(key: VariantKey, stage: str, feedback: bool = False) -> str:
    """GLSL source for one stage ("vert" or "frag"): version, defines, lighting library, stage file.
    `feedback`: the vertex stage also writes D3D's clip position (v_clip) for transform feedback."""
    lines = [GLSL_VERSION, f"// variant: {key.label}"]
    lines += [f"#define {k} {v}" for k, v in {**key.defines(), "FEEDBACK": int(feedback)}.items()]
    return "\n".join(lines) + "\n#line 1 1\n" + _read("d3d9_lighting.glsl") + "\n#line 1 2\n" + _read(f"d3d9.{stage}")
