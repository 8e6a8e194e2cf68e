"""Direct3D 9 types, constants and defaults, named as in d3d9types.h.

Everything here is plain data (no GL, no TOML) so that the scene loader, the GL renderer and the NumPy
reference all share one definition of what D3D9 means by a light, a material, a render state or an FVF.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["MAX_ACTIVE_LIGHTS", "MAX_INDEX16_VERTICES", "FLT_MAX", "FLT_EPSILON", "MAX_RANGE",
           "D3DLIGHTTYPES", "SHADEMODES", "SPECULAR_MODELS", "MATERIALSOURCES", "CULLMODES", "FILLMODES",
           "CMPFUNCS", "PRIMITIVES", "FVF_PARTS", "FVF", "Light", "d3d9_name", "DEFAULT_LIGHT", "LightSlot", "Material",
           "RenderState", "RENDER_STATE_CHOICES", "RENDER_STATE_BOOLS", "RENDER_STATE_COLORS",
           "material_source"]

MAX_ACTIVE_LIGHTS = 8          # D3DCAPS9.MaxActiveLights on every D3D9 hardware driver
MAX_INDEX16_VERTICES = 65536   # D3DFMT_INDEX16 can address vertices 0..65535
FLT_MAX = float(np.finfo(np.float32).max)
FLT_EPSILON = float(np.finfo(np.float32).eps)
MAX_RANGE = float(np.sqrt(FLT_MAX))  # D3DLIGHT9.Range is invalid above sqrt(FLT_MAX)

D3DLIGHTTYPES = ("point", "spot", "directional")
SHADEMODES = ("flat", "gouraud", "phong", "perpixel")
SPECULAR_MODELS = ("halfway", "reflect")
MATERIALSOURCES = ("material", "color1", "color2")
CULLMODES = ("none", "cw", "ccw")
FILLMODES = ("point", "wireframe", "solid")
CMPFUNCS = ("never", "less", "equal", "lessequal", "greater", "notequal", "greaterequal", "always")
PRIMITIVES = ("trianglelist", "trianglestrip", "trianglefan")
FVF_PARTS = ("xyz", "xyzrhw", "normal", "diffuse", "specular")  # D3DFVF bit order = memory order


@dataclass(frozen=True)
class FVF:
    """A flexible vertex format: D3DFVF_XYZ (or D3DFVF_XYZRHW, pre-transformed) and which of
    D3DFVF_NORMAL|DIFFUSE|SPECULAR a vertex carries."""
    normal: bool = False
    diffuse: bool = False
    specular: bool = False
    rhw: bool = False            # D3DFVF_XYZRHW: [x, y, z, rhw] in back-buffer pixels, never transformed or lit

    @classmethod
    def parse(cls, text: str) -> "FVF":
        parts = [p.strip() for p in text.lower().split("|")]
        return cls(normal="normal" in parts, diffuse="diffuse" in parts, specular="specular" in parts,
                   rhw="xyzrhw" in parts)

    @property
    def name(self) -> str:
        position = "xyzrhw" if self.rhw else "xyz"
        return "|".join([position] + [p for p in FVF_PARTS[2:] if getattr(self, p)])

    @property
    def dtype(self) -> np.dtype:
        """The vertex as D3D lays it out in memory, byte for byte, in FVF order with no padding."""
        fields = [("position", "<f4", (4 if self.rhw else 3,))]
        if self.normal:
            fields.append(("normal", "<f4", (3,)))
        if self.diffuse:
            fields.append(("diffuse", "<u4"))
        if self.specular:
            fields.append(("specular", "<u4"))
        return np.dtype(fields)


@dataclass(frozen=True)
class Light:
    """D3DLIGHT9. Colours are D3DCOLORVALUE (r, g, b, a); angles are full cone angles in radians."""
    type: str = "directional"
    diffuse: tuple = (0.0, 0.0, 0.0, 0.0)
    specular: tuple = (0.0, 0.0, 0.0, 0.0)
    ambient: tuple = (0.0, 0.0, 0.0, 0.0)
    position: tuple = (0.0, 0.0, 0.0)
    direction: tuple = (0.0, 0.0, 0.0)
    range: float = 0.0
    falloff: float = 0.0
    attenuation0: float = 0.0
    attenuation1: float = 0.0
    attenuation2: float = 0.0
    theta: float = 0.0
    phi: float = 0.0


def d3d9_name(field: str) -> str:
    """A Light or Material field's name in D3D9's struct: the same word, capitalised
    (Light.attenuation0 is D3DLIGHT9.Attenuation0). The scene file's keys are the model's names."""
    return field[:1].upper() + field[1:]


# LightEnable(i, TRUE) on an index that was never SetLight creates this light.
DEFAULT_LIGHT = Light(type="directional", diffuse=(1.0, 1.0, 1.0, 0.0), direction=(0.0, 0.0, 1.0))


@dataclass(frozen=True)
class LightSlot:
    """One SetLight index and its LightEnable flag."""
    index: int
    enabled: bool
    light: Light


@dataclass(frozen=True)
class Material:
    """D3DMATERIAL9; the device's default material is all zeros (lit geometry renders black)."""
    diffuse: tuple = (0.0, 0.0, 0.0, 0.0)
    ambient: tuple = (0.0, 0.0, 0.0, 0.0)
    specular: tuple = (0.0, 0.0, 0.0, 0.0)
    emissive: tuple = (0.0, 0.0, 0.0, 0.0)
    power: float = 0.0


@dataclass(frozen=True)
class RenderState:
    """The D3DRS_* states this project models, lower-case names without the prefix, D3D9 defaults."""
    lighting: bool = True
    ambient: int = 0x00000000
    shademode: str = "gouraud"
    specularenable: bool = False
    specular_model: str = "halfway"
    localviewer: bool = True
    normalizenormals: bool = False
    colorvertex: bool = True
    diffusematerialsource: str = "color1"
    specularmaterialsource: str = "color2"
    ambientmaterialsource: str = "material"
    emissivematerialsource: str = "material"
    cullmode: str = "ccw"
    fillmode: str = "solid"
    zenable: bool = True
    zwriteenable: bool = True
    zfunc: str = "lessequal"

    def updated(self, **changes) -> "RenderState":
        return replace(self, **changes)


# Allowed values for each enumerated render state, and the type of the others.
RENDER_STATE_CHOICES = {
    "shademode": SHADEMODES,
    "specular_model": SPECULAR_MODELS,
    "diffusematerialsource": MATERIALSOURCES,
    "specularmaterialsource": MATERIALSOURCES,
    "ambientmaterialsource": MATERIALSOURCES,
    "emissivematerialsource": MATERIALSOURCES,
    "cullmode": CULLMODES,
    "fillmode": FILLMODES,
    "zfunc": CMPFUNCS,
}
RENDER_STATE_BOOLS = ("lighting", "specularenable", "localviewer", "normalizenormals", "colorvertex",
                      "zenable", "zwriteenable")
RENDER_STATE_COLORS = ("ambient",)


def material_source(state: RenderState, which: str, fvf: FVF) -> str:
    """Where D3D9 takes Cd/Cs/Ca/Ce from for this vertex format: "material", "color1" or "color2".

    A vertex colour is used only when COLORVERTEX is TRUE and the vertex has that colour; otherwise the
    source falls back to the material, as D3D9 does.
    """
    src = getattr(state, f"{which}materialsource")
    if src == "color1" and state.colorvertex and fvf.diffuse:
        return "color1"
    if src == "color2" and state.colorvertex and fvf.specular:
        return "color2"
    return "material"
