"""Every validation rule of the spec and the scene contract: bad input is one clear SceneError.

Rules: docs/d3d9-lighting.md ("Validation") and docs/scene-format.md (unknown keys,
types, required keys, enums, FVF consistency). Each case feeds one bad value to the loader and checks the
table and key the message names; every case also goes through the CLI (`app.cli.main`, in process), which
must exit 2 with one line on stderr, no traceback and no output file (tests/cli/test_smoke.py runs one
bad scene through a real process).
"""
from __future__ import annotations

import copy
import math
import os
import re
from pathlib import Path

import pytest
import tomli_w

from app import d3d
from app.cli import main
from app.scene import SceneError, load_scene, parse_scene

NAN, INF = math.nan, math.inf
DELETE = object()                      # a mutation value: remove the key
FLT_MAX = d3d.FLT_MAX

# A small valid scene: one point light, one indexed triangle with normals and vertex colours.
BASE = {
    "target": {"width": 8, "height": 8, "clear": 0xFF000000},
    "render_state": {"ambient": 0x00101010},
    "material": {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]},
    "light": [{"type": "point", "diffuse": [1.0, 1.0, 1.0, 1.0], "position": [0.0, 0.0, 0.0],
               "range": 100.0, "attenuation0": 1.0}],
    "draw": [{"fvf": "xyz|normal|diffuse", "positions": [[-1.0, -1.0, 2.0], [-1.0, 1.0, 2.0], [1.0, -1.0, 2.0]],
              "normals": [[0.0, 0.0, -1.0] for _ in range(3)], "diffuse": [0xFFFFFFFF] * 3, "indices": [0, 1, 2]}],
}
# The same plus a block over a flat height field.
BLOCKS = {**BASE, "heightfield": {"kind": "flat"}, "block": [{"cells": 2, "cell_width": 1.0}]}
CAMERA = {"eye": [0.0, 0.0, -5.0], "at": [0.0, 0.0, 0.0]}
SPOT = {"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0], "range": 10.0,
        "attenuation0": 1.0, "theta": 0.5, "phi": 1.0, "falloff": 1.0}
IDENTITY = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]


# --- building scenes ---------------------------------------------------------------------------------

def mutate(base, *edits) -> dict:
    """A deep copy of `base` with edits applied: (path tuple, value); value DELETE removes the key."""
    d = copy.deepcopy(base)
    for path, value in edits:
        node = d
        for k in path[:-1]:
            if isinstance(node, dict) and k not in node:
                node[k] = {}
            node = node[k]
        if value is DELETE:
            del node[path[-1]]
        else:
            node[path[-1]] = copy.deepcopy(value)
    return d


_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def toml_text(data: dict) -> str:
    """A scene dict as TOML, the values written by tomli-w. Every array of tables is written as [[t]]
    headers: tomli-w inlines short ones (`block = [{...}]`), and the loader needs the [[draw]] and
    [[block]] headers to tell their file order."""
    parts = [tomli_w.dumps({k: v for k, v in data.items() if not _tables(v)})]
    for k, v in data.items():
        for t in (v if _tables(v) else []):
            parts.append(f"[[{k}]]\n" + tomli_w.dumps({a: b for a, b in t.items() if not isinstance(b, dict)}))
            parts += [f"[{k}.{a}]\n" + tomli_w.dumps(b) for a, b in t.items() if isinstance(b, dict)]
    return "\n".join(parts)


def error_of(data, path="scene.toml") -> SceneError:
    with pytest.raises(SceneError) as exc:
        parse_scene(data, path)
    return exc.value


def check_error(e: SceneError, table: str, key, fragment: str = "") -> None:
    assert (e.table, e.key) == (table, key), str(e)
    where = f"[{table}]" if table else "(top level)"
    assert str(e).startswith(f"{e.file}: {where}{' ' + key if key else ''}: "), str(e)
    assert fragment.lower() in e.message.lower(), str(e)
    assert "\n" not in str(e)


# --- the rule table ----------------------------------------------------------------------------------
# (id, scene dict, table, key, fragment of the message)

L0 = ("light", 0)
D0 = ("draw", 0)
B0 = ("block", 0)


def light(**fields):
    return ((("light",), [fields]))


CASES = [
    # D3D9 SetLight: D3DERR_INVALIDCALL cases
    ("light-type-unknown", mutate(BASE, (L0 + ("type",), "area")), "light[0]", "type", "must be one of"),
    ("light-type-not-string", mutate(BASE, (L0 + ("type",), 1)), "light[0]", "type", "must be one of"),
    ("light-type-missing", mutate(BASE, (L0 + ("type",), DELETE)), "light[0]", "type", "required"),
    *[(f"light-{a}-negative", mutate(BASE, (L0 + (a,), -0.5)), "light[0]", a, ">= 0")
      for a in ("attenuation0", "attenuation1", "attenuation2")],
    ("light-range-negative", mutate(BASE, (L0 + ("range",), -1.0)), "light[0]", "range", ">= 0"),
    ("light-range-nan", mutate(BASE, (L0 + ("range",), NAN)), "light[0]", "range", "finite"),
    ("light-range-inf", mutate(BASE, (L0 + ("range",), INF)), "light[0]", "range", "finite"),
    ("light-range-minus-inf", mutate(BASE, (L0 + ("range",), -INF)), "light[0]", "range", "finite"),
    ("light-range-over-sqrt-flt-max", mutate(BASE, (L0 + ("range",), d3d.MAX_RANGE * 1.0001)), "light[0]",
     "range", "<="),
    ("light-range-over-flt-max", mutate(BASE, (L0 + ("range",), 1e39)), "light[0]", "range", "32-bit"),
    ("spot-theta-negative", mutate(BASE, (("light",), [{**SPOT, "theta": -0.1}])), "light[0]", "theta", ">= 0"),
    # angles in D3DLIGHT9 are radians, and the messages say so (bug: "must be <= 3.14159, got 60": which unit?)
    ("spot-phi-in-degrees", mutate(BASE, (("light",), [{**SPOT, "theta": 30.0, "phi": 60.0}])), "light[0]", "phi",
     "must be <= 3.14159 radians, got 60 radians; that looks like degrees: D3DLIGHT9's angles are radians (60° = "
     "1.0472 radians)"),
    ("spot-theta-in-degrees", mutate(BASE, (("light",), [{**SPOT, "theta": 30.0, "phi": 1.0}])), "light[0]", "phi",
     "must be >= theta (30 radians) for a spot light, got 1 radians; that looks like degrees"),
    ("spot-theta-negative-says-radians", mutate(BASE, (("light",), [{**SPOT, "theta": -0.5}])), "light[0]", "theta",
     "must be >= 0 radians, got -0.5 radians"),
    ("spot-phi-below-theta", mutate(BASE, (("light",), [{**SPOT, "theta": 0.8, "phi": 0.7}])), "light[0]", "phi",
     ">= theta"),
    ("spot-phi-over-pi", mutate(BASE, (("light",), [{**SPOT, "phi": math.pi + 1e-6}])), "light[0]", "phi",
     "<= 3.14159"),
    ("spot-theta-over-pi", mutate(BASE, (("light",), [{**SPOT, "theta": 3.5, "phi": 3.0}])), "light[0]", "phi",
     ">= theta"),
    ("spot-direction-zero", mutate(BASE, (("light",), [{**SPOT, "direction": [0.0, 0.0, 0.0]}])), "light[0]",
     "direction", "non-zero"),
    ("spot-direction-missing", mutate(BASE, (("light",), [{k: v for k, v in SPOT.items() if k != "direction"}])),
     "light[0]", "direction", "non-zero"),
    ("directional-direction-zero", mutate(BASE, (("light",), [{"type": "directional", "diffuse": [1.0] * 4,
                                                              "direction": [0.0, 0.0, 0.0]}])),
     "light[0]", "direction", "non-zero"),
    ("directional-direction-missing", mutate(BASE, (("light",), [{"type": "directional", "diffuse": [1.0] * 4}])),
     "light[0]", "direction", "non-zero"),
    ("point-attenuation-all-zero", mutate(BASE, (L0 + ("attenuation0",), 0.0), (L0 + ("attenuation1",), 0.0),
                                          (L0 + ("attenuation2",), 0.0)), "light[0]", "attenuation0", "all zero"),
    ("point-attenuation-omitted", mutate(BASE, (L0 + ("attenuation0",), DELETE)), "light[0]", "attenuation0",
     "all zero"),
    ("spot-attenuation-all-zero", mutate(BASE, (("light",), [{**SPOT, "attenuation0": 0.0}])), "light[0]",
     "attenuation0", "all zero"),
    # 1e-46 is no float32 but zero: the light D3D9 holds divides by zero at the light (bug: the checks
    # across fields read the file's values, not the float32 ones the GPU gets)
    ("point-attenuation-float32-zero", mutate(BASE, (L0 + ("attenuation0",), 1e-46)), "light[0]", "attenuation0",
     "all zero"),
    ("nine-lights-enabled", mutate(BASE, (("light",), [{}] * 9)), "light[8]", "enabled", "at most 8"),
    ("nine-lights-sparse-indices", mutate(BASE, (("light",), [{"index": 7 * i} for i in range(9)])), "light[8]",
     "enabled", "9 lights enabled"),
    ("light-index-twice", mutate(BASE, (("light",), [{"index": 3}, {"index": 3}])), "light[1]", "index", "twice"),
    ("light-index-negative", mutate(BASE, (L0 + ("index",), -1)), "light[0]", "index", "integer"),
    # index buffers
    ("index-out-of-range", mutate(BASE, (D0 + ("indices",), [0, 1, 3])), "draw[0]", "indices[2]", "0..2"),
    ("index-negative", mutate(BASE, (D0 + ("indices",), [0, -1, 2])), "draw[0]", "indices[1]", "0..2"),
    ("index-over-16-bit", mutate(BASE, (D0 + ("indices",), [0, 1, 65536])), "draw[0]", "indices[2]", "0..2"),
    ("index-float", mutate(BASE, (D0 + ("indices",), [0, 1, 2.0])), "draw[0]", "indices", "integers"),
    ("index-count-not-multiple-of-3", mutate(BASE, (D0 + ("indices",), [0, 1, 2, 0])), "draw[0]", "indices",
     "multiple of 3"),
    ("vertex-count-not-multiple-of-3", mutate(BASE, (D0, {"positions": [[0.0, 0.0, 1.0]] * 5})), "draw[0]",
     "positions", "multiple of 3"),                                           # 3k + 2 (the indices above: 3k + 1)
    ("strip-too-short", mutate(BASE, (D0, {"primitive": "trianglestrip", "positions": [[0.0, 0.0, 1.0]] * 2})),
     "draw[0]", "positions", "at least 3"),
    ("indices-empty", mutate(BASE, (D0 + ("indices",), [])), "draw[0]", "indices", "at least 3"),
    ("too-many-vertices-for-16-bit", mutate(BASE, (D0, {"positions": [[0.0, 0.0, 1.0]] * 65537,
                                                       "indices": [0, 1, 2]})), "draw[0]", "indices", "16-bit"),
    # non-finite numbers and numbers a 32-bit float cannot hold
    ("position-too-big-for-float32", mutate(BASE, (D0 + ("positions",), [[0.0, 0.0, 1e39]] * 3)), "draw[0]",
     "positions[0][2]", "32-bit"),
    ("camera-fov-overflows-projection", mutate(BASE, (("camera",), {**CAMERA, "fov_y": 1e-300})), "camera",
     "fov_y", "overflows 32-bit"),
    ("world-view-overflows", mutate(BASE, (("transform",), {"world": [[1e30, 0.0, 0.0, 0.0], [0.0, 1e30, 0.0, 0.0],
                                                                     [0.0, 0.0, 1e30, 0.0], IDENTITY[3]],
                                                           "view": [[1e30, 0.0, 0.0, 0.0], [0.0, 1e30, 0.0, 0.0],
                                                                    [0.0, 0.0, 1e30, 0.0], IDENTITY[3]]})),
     "transform", "world", "overflows"),
    ("draw-world-normal-matrix-overflows", mutate(BASE, (D0 + ("world",), [[1e-39, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0],
                                                                          [0.0, 0.0, 1.0, 0.0], IDENTITY[3]])),
     "draw[0]", "world", "singular"),
    ("block-too-wide-for-float32", mutate(BLOCKS, (B0 + ("cell_width",), 3e38)), "block[0]", "cell_width",
     "overflows"),
    ("block-too-high-for-float32", mutate(BLOCKS, (("heightfield",), {"kind": "waves", "amplitude": 3e38}),
                                          (B0 + ("origin",), [0.0, 3e38, 0.0])), "block[0]", "origin", "overflows"),
    # unknown keys everywhere
    ("unknown-top-level", mutate(BASE, (("lights",), [])), "", "lights", "unknown key"),
    ("unknown-target", mutate(BASE, (("target", "widht"), 8)), "target", "widht", "unknown key"),
    ("unknown-transform", mutate(BASE, (("transform", "wrold"), IDENTITY)), "transform", "wrold", "unknown key"),
    ("unknown-camera", mutate(BASE, (("camera",), {**CAMERA, "fov": 45.0})), "camera", "fov", "unknown key"),
    ("unknown-render-state", mutate(BASE, (("render_state", "lightning"), True)), "render_state", "lightning",
     "unknown key"),
    ("unknown-material", mutate(BASE, (("material", "shininess"), 2.0)), "material", "shininess", "unknown key"),
    ("unknown-light", mutate(BASE, (L0 + ("color",), [1.0, 1.0, 1.0, 1.0])), "light[0]", "color", "unknown key"),
    ("unknown-light-in-default-light", mutate(BASE, (("light",), [{"enabeld": True}])), "light[0]", "enabeld",
     "unknown key"),
    ("unknown-draw", mutate(BASE, (D0 + ("normal",), [[0.0, 0.0, -1.0]] * 3)), "draw[0]", "normal", "unknown key"),
    ("unknown-draw-render-state", mutate(BASE, (D0 + ("render_state",), {"cull": "none"})),
     "draw[0].render_state", "cull", "unknown key"),
    ("unknown-block", mutate(BLOCKS, (B0 + ("size",), 4)), "block[0]", "size", "unknown key"),
    ("unknown-block-render-state", mutate(BLOCKS, (B0 + ("render_state",), {"shade": "flat"})),
     "block[0].render_state", "shade", "unknown key"),
    ("unknown-heightfield", mutate(BLOCKS, (("heightfield", "amplitude"), 3.0)), "heightfield", "amplitude",
     "unknown key"),
    ("unknown-heightfield-waves", mutate(BLOCKS, (("heightfield",), {"kind": "waves", "image": "x.png"})),
     "heightfield", "image", "unknown key"),
    # wrong types
    ("string-for-number", mutate(BASE, (L0 + ("range",), "100")), "light[0]", "range", "must be a number"),
    ("bool-for-number", mutate(BASE, (("material", "power"), True)), "material", "power", "must be a number"),
    ("bool-for-number-in-vector", mutate(BASE, (L0 + ("position",), [0.0, True, 0.0])), "light[0]", "position[1]",
     "must be a number"),
    ("bool-for-number-in-positions", mutate(BASE, (D0 + ("positions",), [[0.0, 0.0, True]] * 3)), "draw[0]",
     "positions[0][2]", "must be a number, got a boolean"),
    ("string-in-positions", mutate(BASE, (D0 + ("positions",), [[0.0, 0.0, "1"]] * 3)), "draw[0]",
     "positions[0][2]", "must be a number, got a string"),
    ("table-in-normals", mutate(BASE, (D0 + ("normals",), [[0.0, 0.0, -1.0], [0.0, {}, -1.0], [0.0, 0.0, -1.0]])),
     "draw[0]", "normals[1][1]", "must be a number, got a table"),
    ("ragged-positions", mutate(BASE, (D0 + ("positions",), [[0.0, 0.0, 1.0], [0.0, 1.0], [1.0, 0.0, 1.0]])),
     "draw[0]", "positions[1]", "array of 3 numbers"),
    ("bool-for-integer", mutate(BASE, (("target", "width"), True)), "target", "width", "integer"),
    ("float-for-integer", mutate(BASE, (("target", "width"), 8.0)), "target", "width", "integer"),
    ("float-for-d3dcolor", mutate(BASE, (("target", "clear"), 1.0)), "target", "clear", "D3DCOLOR"),
    ("float-for-d3dcolor-ambient", mutate(BASE, (("render_state", "ambient"), 0.5)), "render_state", "ambient",
     "D3DCOLOR"),
    ("float-array-for-vertex-colors", mutate(BASE, (D0 + ("diffuse",), [1.0, 1.0, 1.0])), "draw[0]", "diffuse",
     "integers"),
    ("float-for-block-diffuse", mutate(BLOCKS, (B0 + ("diffuse",), 1.0)), "block[0]", "diffuse", "D3DCOLOR"),
    ("d3dcolor-over-32-bit", mutate(BASE, (("target", "clear"), 0x1FF000000)), "target", "clear", "0xFFFFFFFF"),
    ("d3dcolor-negative", mutate(BASE, (D0 + ("diffuse",), [0, -1, 0])), "draw[0]", "diffuse[1]", "0..4294967295"),
    ("int-for-bool", mutate(BASE, (("render_state", "lighting"), 1)), "render_state", "lighting", "true or false"),
    ("string-for-bool", mutate(BASE, (D0 + ("render_state",), {"specularenable": "yes"})),
     "draw[0].render_state", "specularenable", "true or false"),
    ("array-for-table", mutate(BASE, (("material",), [1.0])), "", "material", "must be a table"),
    ("table-for-array-of-tables", mutate(BASE, (("light",), {"type": "point"})), "", "light", "array of tables"),
    ("number-for-fvf", mutate(BASE, (D0 + ("fvf",), 7)), "draw[0]", "fvf", "string"),
    ("number-for-matrix", mutate(BASE, (("transform", "world"), 1.0)), "transform", "world", "4 rows of 4"),
    ("matrix-three-rows", mutate(BASE, (("transform", "view"), IDENTITY[:3])), "transform", "view", "4 rows of 4"),
    ("matrix-string-entry", mutate(BASE, (("transform", "projection"), [IDENTITY[0], IDENTITY[1], [0.0, 0.0, "1", 0.0],
                                                                        IDENTITY[3]])),
     "transform", "projection[2][2]", "must be a number"),
    # camera and transform.view / projection
    ("camera-and-view", mutate(BASE, (("camera",), CAMERA), (("transform", "view"), IDENTITY)), "transform",
     "view", "not both"),
    ("camera-and-projection", mutate(BASE, (("camera",), CAMERA), (("transform", "projection"), IDENTITY)),
     "transform", "projection", "not both"),
    ("camera-eye-missing", mutate(BASE, (("camera",), {"at": [0.0, 0.0, 1.0]})), "camera", "eye", "required"),
    ("camera-at-missing", mutate(BASE, (("camera",), {"eye": [0.0, 0.0, 1.0]})), "camera", "at", "required"),
    ("camera-at-equals-eye", mutate(BASE, (("camera",), {"eye": [1.0, 2.0, 3.0], "at": [1.0, 2.0, 3.0]})),
     "camera", "at", "differ"),
    ("camera-up-parallel", mutate(BASE, (("camera",), {"eye": [0.0, 0.0, 0.0], "at": [0.0, 5.0, 0.0]})),
     "camera", "up", "parallel"),
    ("camera-far-not-beyond-near", mutate(BASE, (("camera",), {**CAMERA, "near": 10.0, "far": 10.0})),
     "camera", "far", "greater than near"),
    ("camera-near-zero", mutate(BASE, (("camera",), {**CAMERA, "near": 0.0})), "camera", "near", "> 0"),
    ("camera-fov-180", mutate(BASE, (("camera",), {**CAMERA, "fov_y": 180.0})), "camera", "fov_y", "below 180"),
    ("camera-eye-two-numbers", mutate(BASE, (("camera",), {**CAMERA, "eye": [0.0, 1.0]})), "camera", "eye",
     "array of 3"),
    # missing required keys
    ("draw-positions-missing", mutate(BASE, (D0 + ("positions",), DELETE)), "draw[0]", "positions", "required"),
    ("draw-positions-empty", mutate(BASE, (D0, {"positions": []})), "draw[0]", "positions", "empty"),
    ("block-cells-missing", mutate(BLOCKS, (B0 + ("cells",), DELETE)), "block[0]", "cells", "required"),
    ("block-without-heightfield", mutate(BLOCKS, (("heightfield",), DELETE)), "heightfield", None, "required"),
    ("heightmap-image-missing", mutate(BLOCKS, (("heightfield",), {"kind": "heightmap"})), "heightfield", "image",
     "required"),
    ("heightmap-image-not-string", mutate(BLOCKS, (("heightfield",), {"kind": "heightmap", "image": 3})),
     "heightfield", "image", "required"),
    ("heightmap-image-not-found", mutate(BLOCKS, (("heightfield",), {"kind": "heightmap", "image": "no/such.png"})),
     "heightfield", "image", "no such image file"),
    # enums
    *[(f"bad-{k}", mutate(BASE, (("render_state", k), v)), "render_state", k, "must be one of")
      for k, v in (("shademode", "smooth"), ("cullmode", "back"), ("zfunc", "lequal"), ("fillmode", "filled"),
                   ("specular_model", "phong"), ("diffusematerialsource", "vertex"),
                   ("ambientmaterialsource", 1))],
    ("bad-zfunc-per-draw", mutate(BASE, (D0 + ("render_state",), {"zfunc": "<="})), "draw[0].render_state",
     "zfunc", "must be one of"),
    ("bad-primitive", mutate(BASE, (D0 + ("primitive",), "quadlist")), "draw[0]", "primitive", "must be one of"),
    ("bad-heightfield-kind", mutate(BLOCKS, (("heightfield",), {"kind": "noise"})), "heightfield", "kind",
     "must be one of"),
    ("bad-fvf-part", mutate(BASE, (D0 + ("fvf",), "xyz|normal|diffuse|tex1")), "draw[0]", "fvf", "unknown part"),
    ("bad-fvf-empty-part", mutate(BASE, (D0 + ("fvf",), "xyz||normal|diffuse")), "draw[0]", "fvf", "unknown part"),
    ("fvf-without-xyz", mutate(BASE, (D0 + ("fvf",), "normal|diffuse")), "draw[0]", "fvf", "must include xyz"),
    # FVF and arrays that must agree
    ("normals-without-fvf-normal", mutate(BASE, (D0 + ("fvf",), "xyz|diffuse")), "draw[0]", "normals",
     "fvf (xyz|diffuse) has no normal"),
    ("fvf-normal-without-normals", mutate(BASE, (D0 + ("normals",), DELETE)), "draw[0]", "normals",
     "fvf has normal"),
    ("diffuse-without-fvf-diffuse", mutate(BASE, (D0 + ("fvf",), "xyz|normal")), "draw[0]", "diffuse",
     "has no diffuse"),
    ("fvf-diffuse-without-diffuse", mutate(BASE, (D0 + ("diffuse",), DELETE)), "draw[0]", "diffuse",
     "fvf has diffuse"),
    ("specular-without-fvf-specular", mutate(BASE, (D0 + ("specular",), [0] * 3)), "draw[0]", "specular",
     "has no specular"),
    ("fvf-specular-without-specular", mutate(BASE, (D0 + ("fvf",), "xyz|normal|diffuse|specular")), "draw[0]",
     "specular", "fvf has specular"),
    ("normals-count-mismatch", mutate(BASE, (D0 + ("normals",), [[0.0, 0.0, -1.0]] * 2)), "draw[0]", "normals",
     "has 2 entries, positions has 3"),
    ("diffuse-count-mismatch", mutate(BASE, (D0 + ("diffuse",), [0xFFFFFFFF] * 4)), "draw[0]", "diffuse",
     "has 4 entries, positions has 3"),
    ("specular-count-mismatch", mutate(BASE, (D0 + ("fvf",), "xyz|normal|diffuse|specular"),
                                       (D0 + ("specular",), [0])), "draw[0]", "specular", "has 1 entries"),
    ("normals-four-numbers", mutate(BASE, (D0 + ("normals",), [[0.0, 0.0, -1.0, 0.0]] * 3)), "draw[0]", "normals[0]",
     "array of 3 numbers"),
    ("material-color-three-numbers", mutate(BASE, (("material", "diffuse"), [1.0, 1.0, 1.0])), "material",
     "diffuse", "array of 4"),
    ("light-position-two-numbers", mutate(BASE, (L0 + ("position",), [0.0, 0.0])), "light[0]", "position",
     "array of 3"),
    ("block-gradient-one-color", mutate(BLOCKS, (B0 + ("gradient",), [0xFF000000])), "block[0]", "gradient",
     "low D3DCOLOR, high D3DCOLOR"),
    ("block-diffuse-and-gradient", mutate(BLOCKS, (B0 + ("diffuse",), 0xFFFFFFFF),
                                          (B0 + ("gradient",), [0xFF000000, 0xFFFFFFFF])), "block[0]", "gradient",
     "not both"),
    # 16-bit block grids
    ("block-cells-too-many", mutate(BLOCKS, (B0 + ("cells",), 256)), "block[0]", "cells", "16-bit"),
    ("block-cells-zero", mutate(BLOCKS, (B0 + ("cells",), 0)), "block[0]", "cells", ">= 1"),
    ("block-cell-width-zero", mutate(BLOCKS, (B0 + ("cell_width",), 0.0)), "block[0]", "cell_width", "> 0"),
    ("waves-wavelength-zero", mutate(BLOCKS, (("heightfield",), {"kind": "waves", "wavelength": [0.0, 1.0]})),
     "heightfield", "wavelength[0]", "> 0"),
    ("waves-slope-overflows", mutate(BLOCKS, (("heightfield",), {"kind": "waves", "amplitude": 64.0,
                                                                 "wavelength": [512.0, 1e-300]})),
     "heightfield", "wavelength[1]", "slope"),
    ("target-width-zero", mutate(BASE, (("target", "width"), 0)), "target", "width", "1..16384"),
    ("target-clear-z-over-one", mutate(BASE, (("target", "clear_z"), 1.5)), "target", "clear_z", "<= 1"),
]
CASE_IDS = [c[0] for c in CASES]
assert len(set(CASE_IDS)) == len(CASE_IDS)


# Non-finite values at every numeric place a scene has: (path to the number, key the message names).
NUMBER_PLACES = [
    (L0 + ("range",), "light[0]", "range"),
    (L0 + ("attenuation0",), "light[0]", "attenuation0"),
    (L0 + ("attenuation1",), "light[0]", "attenuation1"),
    (L0 + ("attenuation2",), "light[0]", "attenuation2"),
    (L0 + ("falloff",), "light[0]", "falloff"),
    (L0 + ("theta",), "light[0]", "theta"),
    (L0 + ("phi",), "light[0]", "phi"),
    (L0 + ("position", 1), "light[0]", "position[1]"),
    (L0 + ("direction", 2), "light[0]", "direction[2]"),
    (L0 + ("diffuse", 0), "light[0]", "diffuse[0]"),
    (L0 + ("specular", 3), "light[0]", "specular[3]"),
    (L0 + ("ambient", 2), "light[0]", "ambient[2]"),
    (("material", "power"), "material", "power"),
    (("material", "diffuse", 1), "material", "diffuse[1]"),
    (("material", "emissive", 0), "material", "emissive[0]"),
    (("target", "clear_z"), "target", "clear_z"),
    (("transform", "world", 3, 0), "transform", "world[3][0]"),
    (("transform", "view", 1, 2), "transform", "view[1][2]"),
    (("transform", "projection", 2, 3), "transform", "projection[2][3]"),
    (D0 + ("positions", 1, 2), "draw[0]", "positions[1][2]"),
    (D0 + ("normals", 2, 0), "draw[0]", "normals[2][0]"),
    (D0 + ("world", 3, 1), "draw[0]", "world[3][1]"),
    (("camera", "eye", 0), "camera", "eye[0]"),
    (("camera", "at", 2), "camera", "at[2]"),
    (("camera", "up", 1), "camera", "up[1]"),
    (("camera", "fov_y"), "camera", "fov_y"),
    (("camera", "near"), "camera", "near"),
    (("camera", "far"), "camera", "far"),
    (B0 + ("origin", 1), "block[0]", "origin[1]"),
    (B0 + ("cell_width",), "block[0]", "cell_width"),
    (("heightfield", "height"), "heightfield", "height"),
    (("heightfield", "amplitude"), "heightfield", "amplitude"),
    (("heightfield", "wavelength", 1), "heightfield", "wavelength[1]"),
    (("heightfield", "phase", 0), "heightfield", "phase[0]"),
]


def full_scene(path: tuple) -> dict:
    """A valid scene that has a number at `path` (so the place exists to be spoiled)."""
    d = copy.deepcopy(BLOCKS)
    d["light"] = [{**SPOT, "position": [0.0, 0.0, 0.0], "specular": [0.0] * 4, "ambient": [0.0] * 4}]
    d["material"].update(power=2.0, emissive=[0.0] * 4)
    d["target"]["clear_z"] = 1.0
    d["draw"][0]["world"] = copy.deepcopy(IDENTITY)
    d["block"][0]["origin"] = [0.0, 0.0, 0.0]
    if path[0] == "camera":
        d["camera"] = {**CAMERA, "up": [0.0, 1.0, 0.0], "fov_y": 45.0, "near": 1.0, "far": 100.0}
    else:
        d["transform"] = {k: copy.deepcopy(IDENTITY) for k in ("world", "view", "projection")}
    if path[0] == "heightfield":
        d["heightfield"] = {"kind": "waves", "height": 0.0, "amplitude": 1.0, "wavelength": [8.0, 8.0],
                            "phase": [0.0, 0.0]}
    return d


def nonfinite_cases():
    for path, table, key in NUMBER_PLACES:
        for value in (NAN, INF, -INF):
            yield pytest.param(path, value, table, key, id=f"{table}.{key}={value}")


# --- the loader names the table and the key ------------------------------------------------------------

def test_base_scenes_are_valid():
    assert parse_scene(BASE, "s.toml").items
    assert len(parse_scene(BLOCKS, "s.toml").items) == 2
    for path, _, _ in NUMBER_PLACES:
        parse_scene(full_scene(path), "s.toml")


@pytest.mark.parametrize("name, data, table, key, fragment", CASES, ids=CASE_IDS)
def test_rule(name, data, table, key, fragment):
    check_error(error_of(data), table, key, fragment)


@pytest.mark.parametrize("path, value, table, key", list(nonfinite_cases()))
def test_nonfinite_number_is_refused(path, value, table, key):
    data = full_scene(path)
    data = mutate(data, (path, value))
    check_error(error_of(data), table, key, "finite")


@pytest.mark.parametrize("literal", ["nan", "+nan", "-nan", "inf", "+inf", "-inf"])
def test_toml_nan_and_inf_literals(tmp_path, literal):
    """TOML itself allows nan and inf: the loader refuses them wherever a number goes."""
    for text, table, key in (
            (f"[[light]]\ntype = 'point'\nattenuation0 = 1.0\nrange = {literal}\n", "light[0]", "range"),
            (f"[material]\ndiffuse = [1.0, {literal}, 1.0, 1.0]\n", "material", "diffuse[1]"),
            (f"[[draw]]\npositions = [[0.0, 0.0, 1.0], [0.0, 1.0, {literal}], [1.0, 0.0, 1.0]]\n", "draw[0]",
             "positions[1][2]"),
            (f"[transform]\nworld = [[1.0,0,0,0],[0,1.0,0,0],[0,0,1.0,0],[0,0,{literal},1.0]]\n", "transform",
             "world[3][2]")):
        f = tmp_path / "s.toml"
        f.write_text(text)
        with pytest.raises(SceneError) as exc:
            load_scene(f)
        check_error(exc.value, table, key, "finite")


def test_limits_that_are_allowed():
    """The edges of each rule are accepted: they are D3D9-valid."""
    ok = [
        mutate(BASE, (L0 + ("range",), d3d.MAX_RANGE)),                          # Range == sqrt(FLT_MAX)
        mutate(BASE, (L0 + ("range",), 0.0)),
        mutate(BASE, (("light",), [{**SPOT, "theta": 0.0, "phi": 0.0}])),        # theta == phi == 0
        mutate(BASE, (("light",), [{**SPOT, "theta": math.pi, "phi": math.pi}])),
        mutate(BASE, (("light",), [{}] * 8)),                                    # 8 enabled lights
        mutate(BASE, (("light",), [{}] * 8 + [{"enabled": False}] * 3)),         # disabled ones do not count
        mutate(BASE, (L0 + ("attenuation0",), 0.0), (L0 + ("attenuation2",), 1e-30)),
        mutate(BASE, (D0, {"positions": [[0.0, 0.0, 1.0]] * 65536, "indices": [0, 1, 65535]})),
        mutate(BASE, (D0, {"positions": [[0.0, 0.0, 1.0]] * 65538})),           # no indices: no 16-bit limit
        mutate(BLOCKS, (B0 + ("cells",), 255)),                                  # 256^2 = 65536 vertices
        mutate(BASE, (("light",), [{"type": "directional", "direction": [0.0, 0.0, 1e-30]}])),
        mutate(BASE, (D0 + ("fvf",), " XYZ | Normal | diffuse ")),
        mutate(BASE, (("camera",), CAMERA), (("transform", "world"), IDENTITY)),
    ]
    for d in ok:
        parse_scene(d, "s.toml")


def test_an_empty_light_table_is_d3d9s_default_light():
    """LightEnable on a never-set index: directional, diffuse (1, 1, 1, 0), direction (0, 0, 1), rest zero."""
    s = parse_scene(mutate(BASE, (("light",), [{}])), "s.toml")
    assert s.enabled_lights[0].light == d3d.Light(type="directional", diffuse=(1.0, 1.0, 1.0, 0.0),
                                                  direction=(0.0, 0.0, 1.0))


# --- files the loader cannot read ------------------------------------------------------------------

@pytest.mark.parametrize("name, content, fragments", [
    ("bad.toml", b"[target]\nwidth = = 3\n", ("malformed TOML", "line 2")),
    ("nope.toml", None, ("file not found",)),                         # None: no such file
    ("", None, ("directory",)),                                       # "": the folder itself
    ("latin1.toml", b"# caf\xe9\n[target]\nwidth = 8\n", ("UTF-8",)),
], ids=["malformed", "missing", "directory", "not-utf8"])
def test_a_file_the_loader_cannot_read(tmp_path, name, content, fragments):
    f = tmp_path / name
    if content is not None:
        f.write_bytes(content)
    with pytest.raises(SceneError) as exc:
        load_scene(f)
    check_error(exc.value, "", None, fragments[0])
    assert all(frag in str(exc.value) for frag in fragments[1:])


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="running as root: chmod 000 does not stop root from reading the file")
def test_unreadable_file(tmp_path):
    f = tmp_path / "secret.toml"
    f.write_text(toml_text(BASE))
    f.chmod(0)
    try:
        with pytest.raises(SceneError) as exc:
            load_scene(f)
        check_error(exc.value, "", None, "permission denied")
    finally:
        f.chmod(0o644)


def test_heightmap_that_is_not_an_image(tmp_path):
    (tmp_path / "h.png").write_text("not a png")
    data = mutate(BLOCKS, (("heightfield",), {"kind": "heightmap", "image": "h.png"}))
    check_error(error_of(data, tmp_path / "s.toml"), "heightfield", "image", "not a readable image")


def test_heightmap_path_is_relative_to_the_scene(tmp_path):
    from PIL import Image
    (tmp_path / "maps").mkdir()
    Image.new("L", (4, 4), 128).save(tmp_path / "maps" / "h.png")
    data = mutate(BLOCKS, (("heightfield",), {"kind": "heightmap", "image": "maps/h.png"}))
    assert parse_scene(data, tmp_path / "s.toml").heightfield.image == tmp_path / "maps" / "h.png"
    check_error(error_of(data, tmp_path / "sub" / "s.toml"), "heightfield", "image", "no such image file")


def test_toml_round_trip_of_the_helper(tmp_path):
    """What tomli-w writes for the CLI tests below is what the loader reads back, file order included."""
    f = tmp_path / "s.toml"
    f.write_text(toml_text(BLOCKS))
    s = load_scene(f)
    assert [it.where for it in s.items] == ["draw[0]", "block[0]"]


# --- the command line: exit 2, one line, no traceback, no output -----------------------------------

def _cli_render(tmp_path, capsys, scene_file):
    out = tmp_path / "out.png"
    rc = main(["render", str(scene_file), "-o", str(out), "-q"])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err, out


def assert_one_line_error(rc, err, out_file, *fragments):
    assert rc == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0], err
    assert not out_file.exists()
    assert not list(out_file.parent.glob(f".{out_file.name}.*")), "temporary file left behind"


@pytest.mark.parametrize("name, data, table, key, fragment", CASES, ids=CASE_IDS)
def test_rule_through_cli(tmp_path, capsys, name, data, table, key, fragment):
    f = tmp_path / "scene.toml"
    f.write_text(toml_text(data))
    rc, _, err, out = _cli_render(tmp_path, capsys, f)
    where = f"[{table}]" if table else "(top level)"
    assert_one_line_error(rc, err, out, f"{f}: {where}{' ' + key if key else ''}: ")


@pytest.mark.parametrize("path, value, table, key", list(nonfinite_cases())[::3])
def test_nonfinite_through_cli(tmp_path, capsys, path, value, table, key):
    f = tmp_path / "scene.toml"
    f.write_text(toml_text(mutate(full_scene(path), (path, value))))
    rc, _, err, out = _cli_render(tmp_path, capsys, f)
    assert_one_line_error(rc, err, out, f"[{table}] {key}: ", "finite")


def test_cli_unreadable_inputs(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[[light]\n")
    for path, fragment in ((bad, "malformed TOML"), (tmp_path / "missing.toml", "file not found"),
                           (tmp_path, "is a directory")):
        rc, _, err, out = _cli_render(tmp_path, capsys, path)
        assert_one_line_error(rc, err, out, str(path), fragment)


def test_cli_render_output_folder_missing(tmp_path, capsys, lit_scene):
    out = tmp_path / "no" / "such" / "dir" / "x.png"
    rc = main(["render", str(lit_scene), "-o", str(out)])
    err = capsys.readouterr().err
    assert_one_line_error(rc, err, out, "does not exist")


def _one_line_exit_2(rc, err, *fragments):
    assert rc == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and "Traceback" not in err, err
    assert all(f in err for f in fragments), err


@pytest.mark.parametrize("command, out, fragment", [
    ("render", "file/x.png", "file is not a folder"),
    ("shots", "file", "file: cannot create output folder"),
    ("shots", "file/sub", "sub: cannot create output folder"),
])
def test_cli_output_folder_that_is_a_file(tmp_path, capsys, lit_scene, command, out, fragment):
    """render's folder, or shots' output folder (or one above it), is a file: one line naming it, exit 2,
    the file left as it was."""
    (tmp_path / "file").write_text("x")
    rc = main([command, str(lit_scene), "-o", str(tmp_path / out)])
    _one_line_exit_2(rc, capsys.readouterr().err, f"{tmp_path / out}: ", fragment)
    assert (tmp_path / "file").read_text() == "x"


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="running as root: a chmod 555 folder is still writable for root")
@pytest.mark.parametrize("command, out", [("render", "x.png"), ("shots", "")])
def test_cli_output_folder_not_writable(tmp_path, capsys, lit_scene, command, out):
    """Nothing written into the read-only folder, not even a temporary file."""
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    try:
        rc = main([command, str(lit_scene), "-o", str(d / out)])
        _one_line_exit_2(rc, capsys.readouterr().err, "not writable")
        assert list(d.iterdir()) == []
    finally:
        d.chmod(0o755)


def test_cli_render_output_not_writable_even_for_root(tmp_path, capsys, lit_scene):
    """/proc refuses new files for every user (root included): the write fails after rendering."""
    if not Path("/proc/self").is_dir():
        pytest.skip("no /proc")
    out = Path("/proc/d3d9-lighting-test.png")
    rc = main(["render", str(lit_scene), "-o", str(out), "-q"])
    err = capsys.readouterr().err
    if rc == 3:
        pytest.skip(f"no GL context: {err.strip()}")
    assert rc == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and "Traceback" not in err, err
    assert not out.exists()


def test_cli_shots_creates_a_missing_output_folder(tmp_path, capsys, lit_scene):
    out = tmp_path / "new" / "shots"
    rc = main(["shots", str(lit_scene), "-o", str(out), "-q"])
    cap = capsys.readouterr()
    if rc == 3:
        pytest.skip(f"no GL context: {cap.err.strip()}")
    assert rc == 0, cap.err
    assert (out / "lit.png").is_file()


def test_cli_shots_one_bad_scene_among_good_ones(tmp_path, capsys):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    good1, bad, good2 = scenes / "a.toml", scenes / "b.toml", scenes / "c.toml"
    good1.write_text(toml_text(BASE))
    bad.write_text(toml_text(mutate(BASE, (L0 + ("attenuation1",), -1.0))))
    good2.write_text(toml_text(mutate(BASE, (("target", "clear"), 0xFF203040))))
    out = tmp_path / "shots"
    rc = main(["shots", str(good1), str(bad), str(good2), "-o", str(out), "-q"])
    cap = capsys.readouterr()
    if rc == 3:
        pytest.skip(f"no GL context: {cap.err.strip()}")
    assert rc == 1, cap.err
    err_lines = cap.err.splitlines()
    assert len(err_lines) == 1 and "Traceback" not in cap.err, cap.err
    assert f"{bad}: [light[0]] attenuation1: must be >= 0" in err_lines[0]
    assert sorted(p.name for p in out.iterdir()) == ["a.png", "c.png", "index.html"]   # index.html: the gallery
    assert "2 of 3 scenes rendered" in cap.out
    from app.files import read_png
    assert tuple(read_png(out / "c.png")[0, 0]) == (0x20, 0x30, 0x40, 0xFF)


def test_cli_lit_scene_renders(tmp_path, capsys, lit_scene):
    out = tmp_path / "ok.png"
    rc = main(["render", str(lit_scene), "-o", str(out), "-q"])
    cap = capsys.readouterr()
    if rc == 3:
        pytest.skip(f"no GL context: {cap.err.strip()}")
    assert rc == 0, cap.err
    assert out.is_file() and cap.err == ""
