"""process and glsl on a frame whose material and lights change between draws: each draw's vertices lit
with its own state (ProcessVertices), each draw's block values in variants.json its own."""
from __future__ import annotations

import json

import tomli_w

FRAME = {
    "material": {"diffuse": [0.5, 0.5, 0.5, 1.0]},
    "light": [{"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}],
    "draw": [{"fvf": "xyz|normal", "positions": [[0.0, 0.0, 0.5], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5]],
              "normals": [[0.0, 0.0, -1.0]] * 3, **extra}
             for extra in ({}, {"material": {"diffuse": [1.0, 0.0, 0.0, 1.0]}},
                           {"light": [{"index": 0, "enabled": False}]})],
}


def test_process_lights_each_draw_with_its_own_material_and_lights(cli, tmp_path):
    """N·L = 1 for every vertex: colour0 = Cd of the material in force (0.5 grey -> 0x80; red), or
    nothing with the light off (only the material's alpha). Catches process reading the frame's state."""
    path = tmp_path / "frame.toml"
    path.write_text(tomli_w.dumps(FRAME))
    rc, out, err = cli("process", path, "--json", "--backend", "egl", "-q")   # -q: its diagnostics aside
    assert (rc, err) == (0, "")
    draws = json.loads(out)["draws"]
    assert [{v["diffuse"] for v in d["vertices"]} for d in draws] == [{"0xFF808080"}, {"0xFFFF0000"},
                                                                       {"0xFF000000"}]


def test_glsl_writes_each_draws_own_block_values(cli, tmp_path):
    """variants.json's Draw block of draw 1 holds its own material, draw 0 and 2 the frame's; draw 2's Lights
    block has no light. Catches an export (or a plan) that writes one frame's values for every draw."""
    path = tmp_path / "frame.toml"
    path.write_text(tomli_w.dumps(FRAME))
    rc, _, err = cli("glsl", path, "-o", tmp_path / "out", "--backend", "egl")
    assert (rc, err) == (0, "")
    manifest = json.loads((tmp_path / "out" / "variants.json").read_text())
    values = [d["uniforms"] for d in manifest["draws"]]
    assert [v["Draw"]["values"]["u_mat_diffuse"] for v in values] == [[0.5, 0.5, 0.5, 1.0], [1.0, 0.0, 0.0, 1.0],
                                                                       [0.5, 0.5, 0.5, 1.0]]
    assert [v["Lights"]["values"]["u_light_count"] for v in values if "Lights" in v] == [1, 1, 0]
