"""docs/scene.schema.json is the loader's own key tables as a JSON Schema, and it is true: the committed
file equals a fresh generation (a key added to the loader without regenerating fails here), it is a valid
draft-4 schema, every shipped scene and every scene example of docs/scene-format.md validates against
it, and it refuses a misspelt key (or a key of another height-field kind) in every table, as the loader
does."""
from __future__ import annotations

import copy
import re
import json
import tomllib

import jsonschema
import pytest

from app.resources import ROOT, shipped_scenes
from app.scene import SceneError, parse_scene
from app.scene import schema
from app.scene.sections import TABLE_KEYS

COMMITTED = ROOT / "docs" / "scene.schema.json"
SCHEMA = json.loads(COMMITTED.read_text(encoding="utf-8"))
VALIDATOR = jsonschema.Draft4Validator(SCHEMA)


def test_the_committed_schema_is_a_fresh_generation():
    assert COMMITTED.read_text(encoding="utf-8") == schema.text(), \
        "docs/scene.schema.json is stale: run python -m app.scene.schema -o docs/scene.schema.json"


def test_it_is_a_valid_draft_4_schema():
    jsonschema.Draft4Validator.check_schema(SCHEMA)


@pytest.mark.parametrize("path", shipped_scenes(), ids=lambda p: p.relative_to(ROOT / "assets" / "scenes").as_posix())
def test_every_shipped_scene_validates(path):
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    errors = [f"{'/'.join(map(str, e.path))}: {e.message}" for e in VALIDATOR.iter_errors(data)]
    assert not errors, errors


def test_every_key_of_the_loader_is_in_the_schema():
    """Each table's properties are exactly the loader's keys, so the editor completes every one."""
    defs = SCHEMA["definitions"]
    assert set(SCHEMA["properties"]) == set(TABLE_KEYS[""])
    for table, keys in TABLE_KEYS.items():
        if table == "":
            continue
        if table.startswith("heightfield."):
            kind = table.split(".", 1)[1]
            entry = next(e for e in defs["heightfield"]["oneOf"] if e["properties"]["kind"] == {"enum": [kind]})
            assert set(entry["properties"]) == set(keys), table
        else:
            assert set(defs[table]["properties"]) == set(keys), table
            assert defs[table]["additionalProperties"] is False


BASE = ROOT / "assets" / "scenes" / "lab" / "terrain_gouraud.toml"


def misspelt(data: dict, where: tuple, key: str) -> dict:
    data = copy.deepcopy(data)
    t = data
    for step in where:
        t = t[step]
    t[key[:-1] + ("x" if key[-1] != "x" else "y")] = t.pop(key) if key in t else 1
    return data


def scene_with_everything() -> dict:
    """terrain_gouraud plus a draw with its own material, light and render state: a table of every kind."""
    data = tomllib.loads(BASE.read_text(encoding="utf-8"))
    data["transform"] = {"world": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}
    data["draw"] = [{"positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "render_state": {"lighting": False},
                     "material": {"power": 2.0}, "light": [{"index": 0, "enabled": False}]}]
    return data


CASES = [((), "camera"), (("target",), "clear"), (("camera",), "fov_y"), (("render_state",), "ambient"),
         (("material",), "power"), (("light", 0), "direction"), (("heightfield",), "amplitude"),
         (("block", 0), "cells"), (("draw", 0), "positions"), (("draw", 0, "render_state"), "lighting"),
         (("draw", 0, "material"), "power"), (("draw", 0, "light", 0), "enabled"), (("transform",), "world")]


@pytest.mark.parametrize("where, key", CASES, ids=lambda c: "/".join(map(str, c)) if isinstance(c, tuple) else c)
def test_a_misspelt_key_is_refused_by_schema_and_loader_alike(where, key):
    good = scene_with_everything()
    assert not list(VALIDATOR.iter_errors(good))
    bad = misspelt(good, where, key)
    assert list(VALIDATOR.iter_errors(bad)), f"the schema takes a misspelt {key!r} in {where}"
    with pytest.raises(SceneError, match="unknown key"):
        parse_scene(bad, BASE)


def test_a_key_of_another_height_field_kind_is_refused():
    data = tomllib.loads(BASE.read_text(encoding="utf-8"))          # kind = "waves"
    data["heightfield"]["image"] = "island.png"
    assert list(VALIDATOR.iter_errors(data))
    data["heightfield"] = {"amplitude": 3.0}                          # no kind: "flat"
    assert list(VALIDATOR.iter_errors(data))
    data["heightfield"] = {"height": 3.0}
    assert not list(VALIDATOR.iter_errors(data))


DOC = (ROOT / "docs" / "scene-format.md").read_text(encoding="utf-8")
EXAMPLE = re.compile(r"(?:^<!--\s*(?P<mark>[^\n]*?)\s*-->\n)?^```toml[^\n]*\n(?P<body>.*?)^```", re.M | re.S)


def test_the_examples_of_the_scene_format_page_validate():
    examples = [m.group("body") for m in EXAMPLE.finditer(DOC) if not (m.group("mark") or "").startswith("refused")]
    assert len(examples) >= 5
    for body in examples:
        errors = [e.message for e in VALIDATOR.iter_errors(tomllib.loads(body))]
        assert not errors, (body[:200], errors)


def test_every_key_of_the_loader_is_documented():
    """A key the loader takes that docs/scene-format.md never names (as `key`)."""
    keys = set().union(*TABLE_KEYS.values())
    missing = sorted(k for k in keys if f"`{k}`" not in DOC and f"[{k}]" not in DOC and f"[[{k}]]" not in DOC)
    assert not missing, f"docs/scene-format.md does not name {', '.join(missing)}"
