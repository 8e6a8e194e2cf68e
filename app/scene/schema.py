"""docs/scene.schema.json: a JSON Schema of scene files, generated from the loader's own tables.

Editors that check TOML against a JSON Schema (taplo, Even Better TOML) then complete and check scene
keys as they are typed. Which keys each table takes comes from sections.TABLE_KEYS, the one list the
loader checks against; the allowed strings of the render states, light types, primitives, vertex
formats and height-field kinds come from app.d3d and that table. Written here is only what each key's
value looks like (a number, a D3DCOLOR, 4 rows of 4 numbers): a key the loader takes that has no value
here fails the generation, and tests/docs/test_schema.py fails until the committed file is
regenerated. A schema says less than the loader (a spot's phi >= theta, indices within the vertices,
8 lights at most are the loader's); it takes the lower-case spelling of enumerations.

    python -m app.scene.schema [-o docs/scene.schema.json]
"""
from __future__ import annotations

import argparse
import json
import math

from dataclasses import fields

from .. import d3d
from ..d3d import rules
from ..files import write_text
from .sections import TABLE_KEYS

NUMBER = {"type": "number"}
BOOLEAN = {"type": "boolean"}
COLOR = {"type": "integer", "minimum": 0, "maximum": 0xFFFFFFFF,
         "description": "a D3DCOLOR, 0xAARRGGBB (write it as hex)"}


def vector(n: int, item: dict = NUMBER) -> dict:
    return {"type": "array", "items": item, "minItems": n, "maxItems": n}


def number(minimum=None, maximum=None, *, above=None, below=None, description=None) -> dict:
    """A number within bounds, in draft 4's words (exclusive bounds are booleans beside the bound)."""
    out = {"type": "number"}
    for key, inclusive, exclusive in (("minimum", minimum, above), ("maximum", maximum, below)):
        if exclusive is not None:
            out[key], out["exclusive" + key.capitalize()] = exclusive, True
        elif inclusive is not None:
            out[key] = inclusive
    if description:
        out["description"] = description
    return out


def bounded(b: rules.Bounds) -> dict:
    """A number within d3d.rules' Bounds (the loader's and the device's), angles described as such."""
    low = {"above": b.lo} if b.lo_open else {"minimum": b.lo}
    return number(maximum=b.hi, **low, description="radians, full cone angle" if b.unit == "radians" else None)


def integer(lo: int, hi: int) -> dict:
    return {"type": "integer", "minimum": lo, "maximum": hi}


def array_of(item: dict, **more) -> dict:
    return {"type": "array", "items": item, **more}


def ref(table: str) -> dict:
    return {"$ref": f"#/definitions/{table}"}


COLORVALUE = {**vector(4), "description": "a D3DCOLORVALUE: [r, g, b, a] floats"}
MATRIX = {**vector(4, vector(4)), "description": "a D3DMATRIX: 4 rows of 4 numbers, translation in row 4"}
_PART = "(%s)" % "|".join(d3d.FVF_PARTS)
FVF = {"type": "string", "pattern": rf"^\s*{_PART}\s*(\|\s*{_PART}\s*)*$",
       "description": "D3DFVF parts joined by |: xyz or xyzrhw, with any of normal, diffuse, specular"}
KINDS = [t.split(".", 1)[1] for t in TABLE_KEYS if t.startswith("heightfield.")]

def model_fields(model, bounds: dict, skip=()) -> dict:
    """A Light's or Material's fields: colours as D3DCOLORVALUEs, vectors, numbers within the bounds
    SetLight enforces (d3d.rules: the loader's and the device's)."""
    out = {}
    for f in fields(model):
        if f.name not in skip:
            n = rules.vector_length(model, f.name)
            out[f.name] = COLORVALUE if n == 4 else vector(n) if n else bounded(bounds.get(f.name, rules.ANY))
    return out


# What each key's value looks like, by table. Tables nested in a draw or block ("draw.material") take
# the values of the table of that name; render_state's come from app.d3d.
VALUES = {
    "": {"target": ref("target"), "transform": ref("transform"), "camera": ref("camera"),
         "render_state": ref("render_state"), "material": ref("material"),
         "light": array_of(ref("light")), "draw": array_of(ref("draw")), "heightfield": ref("heightfield"),
         "block": array_of(ref("block"))},
    "target": {"width": integer(1, rules.MAX_TARGET_SIZE), "height": integer(1, rules.MAX_TARGET_SIZE),
               "clear": COLOR, "clear_z": bounded(rules.CLEAR_Z)},
    "transform": {"world": MATRIX, "view": MATRIX, "projection": MATRIX},
    "camera": {"eye": vector(3), "at": vector(3), "up": vector(3),
               "fov_y": number(above=0, below=180, description="degrees"),
               "near": number(above=0), "far": NUMBER},
    "material": model_fields(d3d.Material, {}),
    "light": {"index": integer(0, 0xFFFFFFFF), "enabled": BOOLEAN, "type": {"enum": list(d3d.D3DLIGHTTYPES)},
              **model_fields(d3d.Light, rules.LIGHT_BOUNDS, skip=("type",))},
    "draw": {"primitive": {"enum": list(d3d.PRIMITIVES)}, "fvf": FVF,
             "positions": array_of({"type": "array", "items": NUMBER, "minItems": 3, "maxItems": 4}, minItems=1),
             "normals": array_of(vector(3)), "diffuse": array_of(COLOR), "specular": array_of(COLOR),
             "indices": array_of(integer(0, d3d.MAX_INDEX16_VERTICES - 1))},
    "block": {"cells": integer(1, math.isqrt(d3d.MAX_INDEX16_VERTICES) - 1),
              "cell_width": number(above=0), "origin": vector(3), "diffuse": COLOR,
              "gradient": vector(2, COLOR)},
    "heightfield": {"height": NUMBER, "amplitude": NUMBER,
                    "wavelength": vector(2, number(above=0)), "phase": vector(2),
                    "image": {"type": "string", "minLength": 1,
                              "description": "a grayscale PNG, relative to the scene file"},
                    "spacing": number(above=0), "scale": NUMBER, "origin": vector(2)},
}
# The keys a draw or block takes for itself alone.
PER_DRAW = {"world": MATRIX, "view": MATRIX, "projection": MATRIX}


def value(table: str, key: str) -> dict:
    """The schema of `key` in `table` (a TABLE_KEYS name)."""
    owner, _, nested = table.rpartition(".") if table.count(".") else ("", "", table)
    if owner in ("draw", "block"):               # draw.material, block.light, ...
        table = nested
    elif owner == "heightfield":
        table = "heightfield"
    if table == "render_state":
        if key in d3d.RENDER_STATE_BOOLS:
            return BOOLEAN
        if key in d3d.RENDER_STATE_COLORS:
            return COLOR
        return {"enum": list(d3d.RENDER_STATE_CHOICES[key])}
    if table in ("draw", "block") and key not in VALUES[table]:
        if key in PER_DRAW:
            return PER_DRAW[key]
        sub = f"{table}.{key}"
        return array_of(ref(sub)) if key == "light" else ref(sub)
    try:
        return VALUES[table][key]
    except KeyError:
        raise KeyError(f"the loader takes [{table}] {key}, but the schema generator has no value for it "
                       "(app/scene/schema.py VALUES)") from None


def table_schema(table: str) -> dict:
    keys = sorted(TABLE_KEYS[table])
    return {"type": "object", "properties": {k: value(table, k) for k in keys}, "additionalProperties": False}


def heightfield_schema() -> dict:
    """One of the kinds, each with only its own keys; no kind is "flat", as the loader reads it."""
    kinds = []
    for kind in KINDS:
        keys = sorted(TABLE_KEYS[f"heightfield.{kind}"])
        props = {k: {"enum": [kind]} if k == "kind" else value("heightfield", k) for k in keys}
        entry = {"type": "object", "properties": props, "additionalProperties": False}
        if kind != "flat":
            entry["required"] = ["kind"]
        kinds.append(entry)
    return {"oneOf": kinds, "description": "the height field every [[block]] samples; kind: "
                                           + ", ".join(KINDS) + " (default flat)"}


def generate() -> dict:
    definitions = {}
    for table in TABLE_KEYS:
        if table == "" or table.startswith("heightfield."):
            continue
        definitions[table] = table_schema(table)
    definitions["heightfield"] = heightfield_schema()
    top = table_schema("")
    return {"$schema": "http://json-schema.org/draft-04/schema#",
            "title": "d3d9gl scene file",
            "description": "One Direct3D 9 frame: target, transforms, render states, material, lights and "
                           "draws (docs/scene-format.md). Generated by app/scene/schema.py from the "
                           "loader's key tables; the loader has the last word.",
            "type": "object", "properties": top["properties"], "additionalProperties": False,
            "definitions": dict(sorted(definitions.items()))}


def text() -> str:
    return json.dumps(generate(), indent=2, ensure_ascii=False) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m app.scene.schema",
                                description="Write the JSON Schema of scene files (generated from the "
                                            "loader's key tables).")
    p.add_argument("-o", "--output", help="file to write (default: stdout), e.g. docs/scene.schema.json")
    args = p.parse_args(argv)
    if args.output:
        write_text(args.output, text())
    else:
        print(text(), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
