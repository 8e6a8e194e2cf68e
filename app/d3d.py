"""Direct3D 9 types, constants and defaults, named as in d3d9types.h.

Everything here is plain data (no GL, no TOML) so that the scene loader, the GL renderer and the NumPy
reference all share one definition of what D3D9 means by a light, a material, a render state or an FVF.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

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
FVF_PARTS = ("xyz", "normal", "diffuse", "specular")  # D3DFVF bit order = memory order


def d3dcolor_bytes(dwords) -> np.ndarray:
    """The bytes of D3DCOLOR DWORDs as they lie in memory: B, G, R, A (little-endian 0xAARRGGBB)."""
    return np.asarray(dwords, dtype="<u4").reshape(-1, 1).view(np.uint8).reshape(-1, 4)


def d3dcolor_to_rgba(dwords) -> np.ndarray:
    """D3DCOLOR DWORDs as float64 RGBA in 0..1, the colour a D3D9 device sees (for the reference)."""
    bgra = d3dcolor_bytes(dwords).astype(np.float64) / 255.0
    return bgra[:, [2, 1, 0, 3]]


@dataclass(frozen=True)
class FVF:
    """A flexible vertex format: which of D3DFVF_XYZ|NORMAL|DIFFUSE|SPECULAR a vertex carries."""
    normal: bool = False
    diffuse: bool = False
    specular: bool = False

    @classmethod
    def parse(cls, text: str) -> "FVF":
        parts = [p.strip() for p in text.lower().split("|")]
        return cls(normal="normal" in parts, diffuse="diffuse" in parts, specular="specular" in parts)

    @property
    def name(self) -> str:
        return "|".join(p for p in FVF_PARTS if p == "xyz" or getattr(self, p))

    @property
    def dtype(self) -> np.dtype:
        """The vertex as D3D lays it out in memory, byte for byte, in FVF order with no padding."""
        fields = [("position", "<f4", (3,))]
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


# --- D3DX matrix helpers (row vectors, left-handed), float64 -----------------------------------------

def look_at_lh(eye, at, up) -> np.ndarray:
    """D3DXMatrixLookAtLH."""
    eye, at, up = (np.asarray(v, dtype=np.float64) for v in (eye, at, up))
    z = at - eye
    z /= np.linalg.norm(z)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.identity(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    m[3, :3] = [-x @ eye, -y @ eye, -z @ eye]
    return m


def perspective_fov_lh(fov_y_radians: float, aspect: float, zn: float, zf: float) -> np.ndarray:
    """D3DXMatrixPerspectiveFovLH: clip z runs 0..1 from near to far."""
    ys = 1.0 / np.tan(fov_y_radians / 2.0)
    xs = ys / aspect
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = xs, ys
    m[2, 2] = zf / (zf - zn)
    m[2, 3] = 1.0
    m[3, 2] = -zn * zf / (zf - zn)
    return m


def translation(x: float, y: float, z: float) -> np.ndarray:
    """D3DXMatrixTranslation."""
    m = np.identity(4)
    m[3, :3] = (x, y, z)
    return m


def normal_matrix(world_view: np.ndarray) -> np.ndarray:
    """The 3x3 that carries row-vector normals into view space: inverse-transpose of World·View.

    When World·View is singular D3D9 falls back to the matrix itself. "Singular" is judged at float32
    precision and independent of scale: |det| against the product of the row lengths (Hadamard's bound,
    which |det| reaches for orthogonal rows), so a rank-2 matrix whose float64 determinant is a rounding
    residue (1e-17) counts as singular instead of giving an "inverse" of 1e16.
    """
    m3 = np.asarray(world_view, dtype=np.float64)[:3, :3]
    bound = float(np.prod(np.linalg.norm(m3, axis=1)))
    if not abs(float(np.linalg.det(m3))) > FLT_EPSILON * bound:
        return m3.copy()
    return np.linalg.inv(m3).T
