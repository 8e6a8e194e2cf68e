"""The C structs of the device API (D3DLIGHT9, D3DMATERIAL9, FVF vertices) and D3DError.

The structs are plain mutable records, zero by default like a ZeroMemory'd C struct; they are checked
when they are handed to the device (SetLight, SetMaterial), by the rules the scene loader applies too
(app/d3d/rules.py). Their shape is the scene model's Light and Material (c_struct), so the two cannot
drift apart. They take only their D3D9 field names (strict): `light.range = 5` would otherwise add an
attribute that no one reads and leave Range at zero, a black frame without a word.
"""
from __future__ import annotations

import difflib
import functools
import re
from dataclasses import fields, make_dataclass

import numpy as np

from ..d3d import FVF, Light, Material, d3d9_name
from ..d3d.rules import as_float, short, vector_length
from .constants import (D3DERR_INVALIDCALL, D3DFVF_DIFFUSE, D3DFVF_NORMAL, D3DFVF_SPECULAR, D3DFVF_XYZ,
                        D3DFVF_XYZRHW)


class D3DError(Exception):
    """What D3D9 answers with D3DERR_INVALIDCALL: one line naming the call, the argument and the rule."""

    def __init__(self, call: str, argument: str, message: str, hresult: int = D3DERR_INVALIDCALL):
        message = re.sub(r"\s*\n\s*", " ", message)      # a value's repr (a NumPy array's) on one line
        self.call, self.argument, self.message, self.hresult = call, argument, message, hresult
        super().__init__(f"{call}: {argument}: {message}" if argument else f"{call}: {message}")


class D3D9Warning(UserWarning):
    """A diagnostic of a presented frame: the lecture's cautions in the words `explain` prints for it
    (app/diagnostics), issued once per device. warnings.simplefilter("error", D3D9Warning) raises them,
    "ignore" silences them."""


class FieldNameError(AttributeError, TypeError):
    """A name that is not a field of the struct (AttributeError as an attribute, TypeError as a keyword)."""


def _field_meant(cls, name: str) -> str:
    names = [f.name for f in fields(cls)]
    meant = [n for n in names if n.lower() == str(name).lower()] or difflib.get_close_matches(str(name), names, 1)
    hint = f"did you mean {meant[0]}? " if meant else ""
    return f"{cls.__name__} has no field {name!r}; {hint}its fields are {', '.join(names)}"


def strict(cls):
    """The dataclass `cls`, refusing any name but its fields: as a constructor keyword, an attribute to
    set or an attribute to read, with an error that names the field meant."""
    names = frozenset(f.name for f in fields(cls))
    init = cls.__init__

    @functools.wraps(init)
    def __init__(self, *args, **kwargs):
        for name in kwargs:
            if name not in names:
                raise FieldNameError(_field_meant(cls, name))
        init(self, *args, **kwargs)

    def __setattr__(self, name, value):
        if name not in names:
            raise FieldNameError(_field_meant(cls, name))
        object.__setattr__(self, name, value)

    def __getattr__(self, name):          # only called for a name that is not there
        if name.startswith("__"):
            raise AttributeError(name)
        raise FieldNameError(_field_meant(cls, name))

    cls.__init__, cls.__setattr__, cls.__getattr__ = __init__, __setattr__, __getattr__
    return cls


def c_struct(model, name: str, doc: str, **c_fields):
    """The C struct of a scene-model type: the model's fields in the model's order under D3D9's names
    (d3d.d3d9_name: Light.attenuation0 is D3DLIGHT9.Attenuation0), zero by default like a ZeroMemory'd
    struct, mutable, strict. The model is the one definition of the shape; `c_fields` gives a field whose
    C type differs ({"Type": ("int", 0)}: a D3DLIGHTTYPE, where the model holds the light type's name)."""
    spec = [(d3d9_name(f.name), *c_fields.get(d3d9_name(f.name), (f.type, f.default))) for f in fields(model)]
    return strict(make_dataclass(name, spec, namespace={"__doc__": doc, "__module__": __name__}))


D3DLIGHT9 = c_struct(Light, "D3DLIGHT9", """typedef struct _D3DLIGHT9 { Type, Diffuse, Specular, Ambient,
    Position, Direction, Range, Falloff, Attenuation0, Attenuation1, Attenuation2, Theta, Phi }: colours
    are D3DCOLORVALUE (r, g, b, a), angles full cone angles in radians. Type 0 (a zeroed struct) is no
    light type: SetLight refuses it, as D3D9 does.""", Type=("int", 0))

D3DMATERIAL9 = c_struct(Material, "D3DMATERIAL9", """typedef struct _D3DMATERIAL9 { Diffuse, Ambient,
    Specular, Emissive, Power }; the device's default material is this, all zeros.""")


def from_model(value, struct, **c_values):
    """The struct holding a model Light or Material (GetLight, GetMaterial); `c_values` for the fields
    whose C value differs (Type=D3DLIGHT_SPOT)."""
    return struct(**{d3d9_name(f.name): getattr(value, f.name) for f in fields(value)
                     if d3d9_name(f.name) not in c_values}, **c_values)


def _number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def number(call: str, argument: str, value) -> float:
    """A number argument as a float (a bool, a string or None refused, naming the argument); its value is
    for d3d.rules to check."""
    if not _number(value):
        raise D3DError(call, argument, f"must be a number, got {type(value).__name__}")
    return as_float(value)


def model_fields(struct, model, call: str, argument: str, skip=("type",)) -> dict:
    """The struct's fields as the model's typed values, not yet checked against D3D9's rules (d3d.rules
    does that for both front ends): a colour as 4 floats, a number as a float. What is no number, or no
    sequence of as many numbers as the field holds, is refused here, naming the field (light.Diffuse)."""
    out = {}
    for f in fields(model):
        if f.name in skip:
            continue
        field, v, n = f"{argument}.{d3d9_name(f.name)}", getattr(struct, d3d9_name(f.name)), vector_length(model, f.name)
        if not n:
            out[f.name] = number(call, field, v)
            continue
        if not isinstance(v, (tuple, list, np.ndarray)) or np.ndim(v) != 1 or len(v) != n:
            raise D3DError(call, field, f"must be an array of {n} numbers, got {short(v)}")
        out[f.name] = tuple(number(call, f"{field}[{i}]", x) for i, x in enumerate(v))
    return out


# The bits this device models: a position (D3DFVF_XYZ, or D3DFVF_XYZRHW for pre-transformed vertices)
# and D3DFVF_NORMAL|DIFFUSE|SPECULAR.
FVF_BITS = {"normal": D3DFVF_NORMAL, "diffuse": D3DFVF_DIFFUSE, "specular": D3DFVF_SPECULAR}
D3DFVF_POSITION_MASK = 0x400E      # d3d9types.h: XYZ 0x2, XYZRHW 0x4, XYZB1..5 0x6..0xE, XYZW 0x4002
FVF_NAMES = {D3DFVF_XYZ: "D3DFVF_XYZ", D3DFVF_XYZRHW: "D3DFVF_XYZRHW", D3DFVF_NORMAL: "D3DFVF_NORMAL",
             D3DFVF_DIFFUSE: "D3DFVF_DIFFUSE", D3DFVF_SPECULAR: "D3DFVF_SPECULAR"}


def fvf_format(bits, call: str = "SetFVF", argument: str = "fvf") -> FVF:
    """The scene model's FVF for D3DFVF_* bits: the one place that maps one to the other.

    Raises D3DError for bits this device does not model (textures, blend weights, point size) and for
    a format without a position."""
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)):
        raise D3DError(call, argument, f"must be an integer of D3DFVF_* bits, got {type(bits).__name__}")
    bits = int(bits)
    position = bits & D3DFVF_POSITION_MASK
    known = D3DFVF_POSITION_MASK | D3DFVF_NORMAL | D3DFVF_DIFFUSE | D3DFVF_SPECULAR
    if bits & ~known or bits < 0 or position not in (0, D3DFVF_XYZ, D3DFVF_XYZRHW):
        odd = bits & ~known if bits & ~known or bits < 0 else position
        raise D3DError(call, argument, f"{bits:#x} has bits this device does not model ({odd:#x}); allowed: "
                                       "D3DFVF_XYZ or D3DFVF_XYZRHW, with D3DFVF_NORMAL (XYZ only), "
                                       "D3DFVF_DIFFUSE, D3DFVF_SPECULAR")
    if not position:
        raise D3DError(call, argument, f"{bits:#x} has no position: include D3DFVF_XYZ or D3DFVF_XYZRHW")
    if position == D3DFVF_XYZRHW and bits & D3DFVF_NORMAL:
        raise D3DError(call, argument, "D3DFVF_XYZRHW vertices are pre-transformed and never lit: no "
                                       "D3DFVF_NORMAL")
    return FVF(rhw=position == D3DFVF_XYZRHW, **{part: bool(bits & bit) for part, bit in FVF_BITS.items()})


def fvf_name(bits: int) -> str:
    """'D3DFVF_XYZ|D3DFVF_NORMAL|D3DFVF_DIFFUSE'."""
    return "|".join(name for bit, name in FVF_NAMES.items() if bits & bit)


def vertex_array(fvf, n: int) -> np.ndarray:
    """n zeroed vertices laid out exactly as the FVF in memory (fields position, normal, diffuse,
    specular; colours are D3DCOLOR uint32), so arr.itemsize is the stride D3D9 wants."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"vertex_array: n must be a non-negative integer, got {n!r}")
    return np.zeros(int(n), dtype=fvf_format(fvf, "vertex_array").dtype)
