"""What D3D9 accepts, checked on typed values: the one home of the rules both front ends enforce.

A front end first turns its own representation into the model's types (the loader a TOML table, the
device a D3DLIGHT9 or a NumPy array; type errors are its own), then asks here. Each check returns None
or a Problem: the field in the model's names and what is allowed. Each front end names the field its
own way: the loader as the file's key (`[light] phi`), the device as the call's argument
(`SetLight: light.Phi`), so a frame the device accepts is a file the loader accepts, with the same words.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Optional

import numpy as np

from .d3dx import normal_matrix
from .lights import f32, fits_float32
from .types import D3DLIGHTTYPES, FLT_MAX, MAX_RANGE, Light, Material

PI_F32 = f32(math.pi)          # D3DX_PI as D3D9 holds it: a spot's Phi may be up to this
MAX_TARGET_SIZE = 16384        # a back buffer's width and height: 1..16384, as the loader and the device allow
MATRIX_SHAPE = "must be 4 rows of 4 numbers (D3DMATRIX order, translation in row 4)"


@dataclass(frozen=True)
class Problem:
    """A broken rule: `field` in the model's names ("phi", "diffuse", "positions"), `index` the entry of a
    vector, matrix or array ((2,) for diffuse[2], (row, column) for a matrix or a vertex stream)."""
    field: str
    message: str
    index: tuple = ()

    def at(self, name: str) -> str:
        """The field's name as a front end spells it, with the entry: at("light.Diffuse") -> "light.Diffuse[2]"."""
        return name + "".join(f"[{i}]" for i in self.index)


@dataclass(frozen=True)
class Bounds:
    """[lo, hi] of a number (lo excluded when lo_open); `unit` ("radians") is said with the bounds."""
    lo: Optional[float] = None
    hi: Optional[float] = None
    lo_open: bool = False
    unit: str = ""


ANY = Bounds()
CLEAR_Z = Bounds(0.0, 1.0)     # what Clear may set the depth buffer to
# D3DLIGHT9's number fields that SetLight bounds (D3DERR_INVALIDCALL outside); Falloff takes any value.
LIGHT_BOUNDS = {"range": Bounds(0.0, MAX_RANGE), "attenuation0": Bounds(0.0), "attenuation1": Bounds(0.0),
                "attenuation2": Bounds(0.0), "theta": Bounds(0.0, unit="radians"),
                "phi": Bounds(0.0, PI_F32, unit="radians")}


def degrees_hint(v: float, unit: str) -> str:
    """'; that looks like degrees (...)' for an angle in radians that only makes sense as degrees."""
    if unit == "radians" and v > 2.0 * math.pi:
        return f"; that looks like degrees: D3DLIGHT9's angles are radians ({v:g}° = {math.radians(v):.6g} radians)"
    return ""


def number_problem(v: float, bounds: Bounds = ANY) -> Optional[str]:
    """A number D3D9 holds as float32: finite, within float32's range and within `bounds`."""
    if not math.isfinite(v):
        return f"must be a finite number, got {v}"
    if abs(v) > FLT_MAX:
        return f"must fit a 32-bit float (|x| <= {FLT_MAX:.6g}), got {v:g}"
    lo, hi, u = bounds.lo, bounds.hi, f" {bounds.unit}" if bounds.unit else ""
    if lo is not None and (v <= lo if bounds.lo_open else v < lo):
        return f"must be {'>' if bounds.lo_open else '>='} {lo:g}{u}, got {v:g}{u}"
    if hi is not None and v > hi:
        return f"must be <= {hi:g}{u}, got {v:g}{u}{degrees_hint(v, bounds.unit)}"
    return None


def component_problem(x: float) -> Optional[str]:
    """One entry of a vector or matrix: a finite 32-bit float."""
    return None if math.isfinite(x) and abs(x) <= FLT_MAX else f"must be a finite 32-bit float, got {x:g}"


def integer_problem(v: int, lo: Optional[int], hi: Optional[int]) -> Optional[str]:
    if (lo is None or v >= lo) and (hi is None or v <= hi):
        return None
    allowed = f"in {lo}..{hi}" if lo is not None and hi is not None else f">= {lo}" if lo is not None else f"<= {hi}"
    return f"must be an integer {allowed}, got {v}"


def d3dcolor_problem(v) -> Optional[str]:
    """A D3DCOLOR is an integer 0..0xFFFFFFFF; a float or a boolean is none, whatever its value."""
    ok = isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and 0 <= v <= 0xFFFFFFFF
    return None if ok else f"must be a D3DCOLOR integer 0x00000000..0xFFFFFFFF, got {v!r}"


def as_float(x) -> float:
    """float(x), with integers beyond float64 as infinity (refused then as no 32-bit float)."""
    try:
        return float(x)
    except OverflowError:
        return math.copysign(math.inf, x)


def short(v) -> str:
    """A value as a one-line message shows it: its repr on one line (a NumPy array's has newlines), cut at
    40 characters."""
    s = " ".join(repr(v).split())
    return s if len(s) <= 40 else s[:37] + "..."


def vector_length(cls, name: str) -> int:
    """How many numbers a field of Light or Material holds: 4 for a colour, 3 for a position or
    direction, 0 for a single number (the model's defaults say which)."""
    default = cls.__dataclass_fields__[name].default
    return len(default) if isinstance(default, tuple) else 0


def _fields_problem(value, bounds: dict) -> Optional[Problem]:
    """The first field of a Light or Material, in declaration order, that D3D9 would not hold."""
    for f in fields(value):
        v = getattr(value, f.name)
        if isinstance(v, str):
            continue
        if isinstance(v, tuple):
            for i, x in enumerate(v):
                if (msg := component_problem(x)) is not None:
                    return Problem(f.name, msg, (i,))
        elif (msg := number_problem(v, bounds.get(f.name, ANY))) is not None:
            return Problem(f.name, msg)
    return None


def held(value):
    """A Light or Material as D3D9 holds it: every number rounded to float32 (f32)."""
    return replace(value, **{f.name: f32(getattr(value, f.name)) for f in fields(value)
                             if not isinstance(getattr(value, f.name), str)})


def light_problem(light: Light) -> Optional[Problem]:
    """SetLight's rules (D3DERR_INVALIDCALL), field by field in D3DLIGHT9's order, then across fields on
    the values as D3D9 holds them: float32(pi) is a little above pi and a valid Phi, and an Attenuation0
    of 1e-50 is zero."""
    if light.type not in D3DLIGHTTYPES:
        return Problem("type", f"must be one of {', '.join(repr(c) for c in D3DLIGHTTYPES)}, got {light.type!r}")
    if (p := _fields_problem(light, LIGHT_BOUNDS)) is not None:
        return p
    L = held(light)
    if L.type in ("directional", "spot") and not np.linalg.norm(L.direction) > 0:
        return Problem("direction", f"a {L.type} light needs a non-zero direction")
    if L.type in ("point", "spot") and L.attenuation0 == L.attenuation1 == L.attenuation2 == 0.0:
        return Problem("attenuation0", "attenuation0, attenuation1 and attenuation2 are all zero (1/0 at the light)")
    if L.type == "spot" and L.phi < L.theta:
        return Problem("phi", f"must be >= theta ({L.theta:g} radians) for a spot light, got {L.phi:g} "
                              f"radians{degrees_hint(L.theta, 'radians')}")
    return None


def material_problem(material: Material) -> Optional[Problem]:
    """SetMaterial's: every field a finite 32-bit float (Power may be anything else)."""
    return _fields_problem(material, {})


def matrix_problem(m: np.ndarray, field: str) -> Optional[Problem]:
    """A D3DMATRIX (the transform `field`): 16 finite 32-bit floats."""
    for (i, j), x in np.ndenumerate(m):
        if (msg := component_problem(float(x))) is not None:
            return Problem(field, msg, (i, j))
    return None


def rows_problem(a: np.ndarray, field: str, start: int = 0) -> Optional[Problem]:
    """Every entry of the (N, k) array `a` (a vertex stream) a finite 32-bit float; rows are counted from
    `start` (the device's min_vertex_index)."""
    bad = ~np.isfinite(a) | (np.abs(a) > FLT_MAX)
    if not bad.any():
        return None
    i, j = np.argwhere(bad)[0]
    return Problem(field, f"must be a finite 32-bit float, got {a[i, j]:g}", (start + int(i), int(j)))


def rhw_problem(rhw: np.ndarray, start: int = 0) -> Optional[Problem]:
    """rhw = 1/w of pre-transformed vertices drives perspective-correct interpolation: > 0, with 1/rhw
    a finite 32-bit float. Field "positions", entry (vertex, 3)."""
    bad = ~(rhw >= 1.0 / FLT_MAX)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    return Problem("positions", f"rhw (1/w) must be > 0 with 1/rhw a finite 32-bit float (>= {1.0 / FLT_MAX:.3g}), "
                                f"got {rhw[i]:g}", (start + i, 3))


def world_view_problem(world_view: np.ndarray, has_normal: bool) -> Optional[str]:
    """What the GPU gets is float32: World·View, and with normals its inverse-transpose, must fit. The
    caller blames the transform that made it."""
    if not fits_float32(world_view):
        return "World·View overflows 32-bit floats"
    if has_normal and not fits_float32(normal_matrix(world_view)):
        return ("World·View is too close to singular: the inverse-transpose that carries normals overflows "
                "32-bit floats")
    return None


def size_problem(width: int, height: int) -> Optional[Problem]:
    """A back buffer of width x height pixels, each 1..MAX_TARGET_SIZE."""
    for name, v in (("width", width), ("height", height)):
        if (msg := integer_problem(v, 1, MAX_TARGET_SIZE)) is not None:
            return Problem(name, msg)
    return None
