"""The D3D9 constants of the device API, with their d3d9types.h values, and what each render state value
means in the scene model (app.d3d.RenderState): the one table SetRenderState, GetRenderState and the
exercises' window read.

This project's own extras, outside D3D9, end in _EXT and use values D3D9 never gives (0x10000 and up).
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Optional

from ..d3d import CMPFUNCS, RenderState

D3DERR_INVALIDCALL = 0x8876086C
TRUE, FALSE = 1, 0

# D3DRENDERSTATETYPE
D3DRS_ZENABLE = 7
D3DRS_FILLMODE = 8
D3DRS_SHADEMODE = 9
D3DRS_ZWRITEENABLE = 14
D3DRS_CULLMODE = 22
D3DRS_ZFUNC = 23
D3DRS_SPECULARENABLE = 29
D3DRS_LIGHTING = 137
D3DRS_AMBIENT = 139
D3DRS_COLORVERTEX = 141
D3DRS_LOCALVIEWER = 142
D3DRS_NORMALIZENORMALS = 143
D3DRS_DIFFUSEMATERIALSOURCE = 145
D3DRS_SPECULARMATERIALSOURCE = 146
D3DRS_AMBIENTMATERIALSOURCE = 147
D3DRS_EMISSIVEMATERIALSOURCE = 148
D3DRS_SPECULARMODEL_EXT = 0x10000        # halfway vector (D3D9) or the lecture's (E·R)^Power

D3DSHADE_FLAT, D3DSHADE_GOURAUD, D3DSHADE_PHONG = 1, 2, 3
D3DSHADE_PERPIXEL_EXT = 0x10000          # true per-pixel lighting (D3D9's PHONG renders as GOURAUD)
D3DSPECULAR_HALFWAY_EXT, D3DSPECULAR_REFLECT_EXT = 0, 1
D3DFILL_POINT, D3DFILL_WIREFRAME, D3DFILL_SOLID = 1, 2, 3
D3DCULL_NONE, D3DCULL_CW, D3DCULL_CCW = 1, 2, 3
(D3DCMP_NEVER, D3DCMP_LESS, D3DCMP_EQUAL, D3DCMP_LESSEQUAL, D3DCMP_GREATER, D3DCMP_NOTEQUAL,
 D3DCMP_GREATEREQUAL, D3DCMP_ALWAYS) = range(1, 9)
D3DMCS_MATERIAL, D3DMCS_COLOR1, D3DMCS_COLOR2 = 0, 1, 2
D3DZB_FALSE, D3DZB_TRUE = 0, 1

D3DLIGHT_POINT, D3DLIGHT_SPOT, D3DLIGHT_DIRECTIONAL = 1, 2, 3
D3DTS_VIEW, D3DTS_PROJECTION, D3DTS_WORLD = 2, 3, 256
D3DPT_TRIANGLELIST, D3DPT_TRIANGLESTRIP, D3DPT_TRIANGLEFAN = 4, 5, 6
D3DFMT_INDEX16 = 101
D3DFVF_XYZ, D3DFVF_XYZRHW, D3DFVF_NORMAL, D3DFVF_DIFFUSE, D3DFVF_SPECULAR = 0x002, 0x004, 0x010, 0x040, 0x080
D3DCLEAR_TARGET, D3DCLEAR_ZBUFFER = 1, 2



def _values(*pairs) -> dict:
    """{value: (name, model value)} from (constant name, model value) pairs, values from this module."""
    return {globals()[name]: (name, model) for name, model in pairs}


def allowed(values: dict) -> str:
    """'D3DLIGHT_POINT (1), D3DLIGHT_SPOT (2) or D3DLIGHT_DIRECTIONAL (3)', for messages."""
    parts = [f"{name} ({v})" for v, (name, _) in values.items()]
    return ", ".join(parts[:-1]) + " or " + parts[-1]


# The D3D9 values as the scene model names them.
LIGHT_TYPES = _values(("D3DLIGHT_POINT", "point"), ("D3DLIGHT_SPOT", "spot"),
                      ("D3DLIGHT_DIRECTIONAL", "directional"))
PRIMITIVES = _values(("D3DPT_TRIANGLELIST", "trianglelist"), ("D3DPT_TRIANGLESTRIP", "trianglestrip"),
                     ("D3DPT_TRIANGLEFAN", "trianglefan"))
TRANSFORMS = _values(("D3DTS_WORLD", "world"), ("D3DTS_VIEW", "view"), ("D3DTS_PROJECTION", "projection"))


@dataclass(frozen=True)
class State:
    """One D3DRS_* state: its RenderState field and what each DWORD means there (None: a D3DCOLOR)."""
    name: str
    field: str
    values: Optional[dict]            # DWORD -> (constant name, RenderState value)

    def dword(self, model_value) -> int:
        """The DWORD GetRenderState answers for a RenderState value."""
        if self.values is None:
            return int(model_value)
        return next(v for v, (_, m) in self.values.items() if m == model_value)


_BOOL = _values(("FALSE", False), ("TRUE", True))
_SOURCES = _values(("D3DMCS_MATERIAL", "material"), ("D3DMCS_COLOR1", "color1"), ("D3DMCS_COLOR2", "color2"))

RENDER_STATES = {globals()[s.name]: s for s in (
    State("D3DRS_ZENABLE", "zenable", _values(("D3DZB_FALSE", False), ("D3DZB_TRUE", True))),
    State("D3DRS_FILLMODE", "fillmode", _values(("D3DFILL_POINT", "point"), ("D3DFILL_WIREFRAME", "wireframe"),
                                                ("D3DFILL_SOLID", "solid"))),
    State("D3DRS_SHADEMODE", "shademode", _values(("D3DSHADE_FLAT", "flat"), ("D3DSHADE_GOURAUD", "gouraud"),
                                                  ("D3DSHADE_PHONG", "phong"), ("D3DSHADE_PERPIXEL_EXT", "perpixel"))),
    State("D3DRS_ZWRITEENABLE", "zwriteenable", _BOOL),
    State("D3DRS_CULLMODE", "cullmode", _values(("D3DCULL_NONE", "none"), ("D3DCULL_CW", "cw"),
                                                ("D3DCULL_CCW", "ccw"))),
    State("D3DRS_ZFUNC", "zfunc", _values(*((f"D3DCMP_{f.upper()}", f) for f in CMPFUNCS))),
    State("D3DRS_SPECULARENABLE", "specularenable", _BOOL),
    State("D3DRS_LIGHTING", "lighting", _BOOL),
    State("D3DRS_AMBIENT", "ambient", None),
    State("D3DRS_COLORVERTEX", "colorvertex", _BOOL),
    State("D3DRS_LOCALVIEWER", "localviewer", _BOOL),
    State("D3DRS_NORMALIZENORMALS", "normalizenormals", _BOOL),
    State("D3DRS_DIFFUSEMATERIALSOURCE", "diffusematerialsource", _SOURCES),
    State("D3DRS_SPECULARMATERIALSOURCE", "specularmaterialsource", _SOURCES),
    State("D3DRS_AMBIENTMATERIALSOURCE", "ambientmaterialsource", _SOURCES),
    State("D3DRS_EMISSIVEMATERIALSOURCE", "emissivematerialsource", _SOURCES),
    State("D3DRS_SPECULARMODEL_EXT", "specular_model", _values(("D3DSPECULAR_HALFWAY_EXT", "halfway"),
                                                               ("D3DSPECULAR_REFLECT_EXT", "reflect"))),
)}
STATE_OF_FIELD = {s.field: number for number, s in RENDER_STATES.items()}
assert set(STATE_OF_FIELD) == {f.name for f in fields(RenderState)}, "a RenderState field without its D3DRS"


def render_state_dword(field: str, model_value) -> tuple:
    """(D3DRS_*, DWORD) that SetRenderState takes for a RenderState field and value: the lab's switches
    as device calls."""
    number = STATE_OF_FIELD[field]
    return number, RENDER_STATES[number].dword(model_value)

# What `from app.device import *` gives of this module: the D3D9 names, not the tables.
__all__ = [n for n, v in list(globals().items()) if (n.startswith("D3D") or n in ("TRUE", "FALSE"))
           and isinstance(v, int)]
