"""Diagnostics (the lecture's caveats) and `python -m app explain`.

Every diagnostic is triggered by a small scene that differs from a sound one in exactly the way the
diagnostic is about, and the line it gives must name the table and say what to change. The sound scene,
and every shipped lab scene, must stay silent. `render` prints the diagnostics as warnings on stderr
without changing its exit code, and `--quiet` silences them.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from app import cli
from app.diagnostics import diagnose
from app.scene import load_scene

from app.resources import ROOT

LAB = ROOT / "assets" / "scenes" / "lab"
TERRAIN = LAB / "terrain_gouraud.toml"

TARGET = """
[target]
width = 32
height = 24
clear = {clear}
"""
CAMERA = """
[camera]
eye = [0.0, 0.0, -5.0]
at = [0.0, 0.0, 0.0]
near = 0.5
far = 100.0
"""
STATE = """
[render_state]
ambient = {ambient}
specularenable = {specularenable}
normalizenormals = {normalizenormals}
"""
MATERIAL = """
[material]
diffuse = [1.0, 1.0, 1.0, 1.0]
ambient = [1.0, 1.0, 1.0, 1.0]
specular = [{mat_spec}, {mat_spec}, {mat_spec}, 1.0]
power = 16.0
"""
LIGHTS = """
[[light]]
type = "directional"
diffuse = [0.6, 0.6, 0.6, 1.0]
specular = [{light_spec}, {light_spec}, {light_spec}, 1.0]
direction = [0.2, -0.3, 1.0]

[[light]]
type = "point"
diffuse = [1.0, 0.8, 0.6, 1.0]
position = [0.5, 0.5, -3.0]
range = {point_range}
attenuation0 = 1.0

[[light]]
index = 5
type = "spot"
diffuse = [0.3, 0.5, 1.0, 1.0]
position = [0.0, 0.0, -4.0]
direction = {spot_direction}
range = 50.0
attenuation0 = 1.0
theta = 0.4
phi = 0.8
falloff = 1.0
"""
DRAW = """
[[draw]]
fvf = "{fvf}"
positions = [[-1.0, -1.0, 0.0], [-1.0, 1.0, 0.0], [1.0, -1.0, 0.0]]
{normals}
{diffuse}
{extra}
"""
UNIT_NORMALS = "normals = [[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]"
DIFFUSE = "diffuse = [0xFFFF8040, 0xFF40FF80, 0xFF8040FF]"

SOUND = dict(clear="0xFF303848", ambient="0x000F0F0F", specularenable="true", normalizenormals="false",
             mat_spec="0.5", light_spec="0.4", point_range="100.0", spot_direction="[0.0, 0.0, 1.0]",
             fvf="xyz|normal|diffuse", normals=UNIT_NORMALS, diffuse=DIFFUSE, extra="")


def scene_text(material=True, lights=True, transform="", **changes) -> str:
    v = {**SOUND, **changes}
    parts = [TARGET, CAMERA, transform, STATE, MATERIAL if material else "", LIGHTS if lights else "", DRAW]
    return "".join(parts).format(**v)


@pytest.fixture
def scene_file(tmp_path):
    """scene_file(text) -> path of a scene file holding that text."""
    count = iter(range(1000))

    def write(text: str) -> Path:
        path = tmp_path / f"scene{next(count)}.toml"
        path.write_text(text)
        return path
    return write


@pytest.fixture
def diags(scene_file):
    """diags(**changes) -> the diagnostics of the sound scene with those changes."""
    def run(text=None, **changes):
        return diagnose(load_scene(scene_file(text if text is not None else scene_text(**changes))))
    return run


def only(lines: list, *needles: str) -> str:
    """The one line that contains every needle (fails listing all lines otherwise)."""
    hits = [l for l in lines if all(n in l for n in needles)]
    assert len(hits) == 1, f"expected one line with {needles}, got:\n" + "\n".join(lines)
    return hits[0]


# --- silence -----------------------------------------------------------------------------------------

def test_sound_scene_is_silent(diags):
    assert diags() == []


@pytest.mark.parametrize("path", sorted(LAB.glob("*.toml")), ids=lambda p: p.name)
def test_shipped_lab_scenes_are_silent(path):
    assert diagnose(load_scene(path)) == []


def test_unlit_draw_needs_no_normals_material_or_lights(diags):
    text = scene_text(material=False, lights=False, fvf="xyz|diffuse", normals="", clear="0xFF000000",
                      ambient="0x00000000", specularenable="false",
                      extra="[draw.render_state]\nlighting = false")
    assert diags(text) == []


# --- one test per diagnostic ---------------------------------------------------------------------------

def test_lighting_without_normal_in_fvf(diags):
    line = only(diags(fvf="xyz|diffuse", normals=""), "normal")
    assert line.startswith("draw[0]: ")
    assert "xyz|diffuse" in line and "add normal to fvf" in line


def test_all_zero_material_without_vertex_colour(diags):
    line = only(diags(material=False, fvf="xyz|normal", diffuse=""), "[material]")
    assert line.startswith("draw[0]: ")
    assert "black" in line and "set [material] diffuse/ambient" in line


def test_zero_material_is_fine_when_vertex_diffuse_is_the_source(diags):
    lines = diags(material=False, mat_spec="0.0", specularenable="false")
    assert not [l for l in lines if "[material] diffuse/ambient" in l], lines


def test_zero_material_counts_when_colorvertex_is_off(diags):
    text = scene_text(material=False, mat_spec="0.0", specularenable="false").replace(
        "[render_state]\n", "[render_state]\ncolorvertex = false\n")
    only(diags(text), "draw[0]", "set [material] diffuse/ambient")


def test_no_light_no_ambient_no_emissive_is_a_black_frame(diags):
    line = only(diags(lights=False, ambient="0x00000000"), "black")
    assert line.startswith("draw[0]: ")
    assert "the frame will be black" in line
    assert "add an enabled [[light]]" in line and "set render_state.ambient = 0x000F0F0F" in line


def test_black_frame_names_the_disabled_lights(diags):
    text = scene_text(ambient="0x00000000").replace('type = "', 'enabled = false\ntype = "')
    line = only(diags(text), "the frame will be black")
    assert "enable light[0], light[1], light[5]" in line


def test_ambient_or_emissive_keeps_a_lightless_frame_from_black(diags):
    assert not [l for l in diags(lights=False) if "black" in l]
    text = scene_text(lights=False, ambient="0x00000000").replace(
        "power = 16.0", "power = 16.0\nemissive = [0.2, 0.0, 0.0, 1.0]")
    assert not [l for l in diags(text) if "black" in l]


def test_black_clear_colour_with_lighting_on(diags):
    line = only(diags(clear="0xFF000000"), "clear")
    assert line.startswith("[target] clear: ")
    assert "0xFF000000" in line and "set [target] clear" in line


def test_black_clear_is_fine_when_nothing_is_lit(diags):
    text = scene_text(clear="0xFF000000", extra="[draw.render_state]\nlighting = false")
    assert not [l for l in diags(text) if "clear" in l]


def test_normals_not_unit_length_without_normalizenormals(diags):
    long = "normals = [[0.0, 0.0, -2.0], [0.0, 0.0, -1.0], [0.0, 0.0, -0.5]]"
    line = only(diags(normals=long), "unit length")
    assert line.startswith("draw[0]: ")
    assert "2 of 3 normals" in line and "set render_state.normalizenormals = true" in line
    assert diags(normals=long, normalizenormals="true") == []


def test_world_matrix_that_scales_without_normalizenormals(diags):
    scale = "[transform]\nworld = [[2.0,0,0,0],[0,2.0,0,0],[0,0,2.0,0],[0,0,0,1]]\n"
    line = only(diags(transform=scale), "scales")
    assert line.startswith("draw[0]: ") and "transform.world" in line
    assert "0.5" in line and "set render_state.normalizenormals = true" in line
    assert not [l for l in diags(transform=scale, normalizenormals="true") if "normal" in l]


def test_draw_world_that_scales_names_the_draw(diags):
    world = "world = [[1.0,0,0,0],[0,3.0,0,0],[0,0,1.0,0],[0,0,0,1]]"
    line = only(diags(extra=world), "scales")
    assert line.startswith("draw[0]: ") and "from its own world" in line
    assert "set render_state.normalizenormals = true" in line


def test_rotation_and_translation_do_not_scale(diags):
    rot = "world = [[0.0,0,-1.0,0],[0,1.0,0,0],[1.0,0,0.0,0],[3.0,4.0,5.0,1]]"
    assert not [l for l in diags(extra=rot) if "scales" in l]


def test_material_specular_with_specularenable_off(diags):
    line = only(diags(specularenable="false", light_spec="0.0"), "specular")
    assert line.startswith("[material] specular: ")
    assert "draw[0]" in line and "set render_state.specularenable = true" in line


def test_light_specular_with_specularenable_off(diags):
    line = only(diags(specularenable="false", mat_spec="0.0"), "specular")
    assert line.startswith("light[0] specular: ")
    assert "set render_state.specularenable = true" in line


def test_spot_cone_that_misses_every_vertex(diags):
    # Aimed 45° up from (0, 0, -4): the nearest vertex (-1, 1, 0) is 33.6° off the axis, the cone's half
    # angle is 22.9°.
    line = only(diags(spot_direction="[0.0, 1.0, 1.0]"), "cone")
    assert line.startswith("light[5]: ")   # the slot's index, not its position in the file
    assert "phi = 0.8" in line and "aim light[5] direction" in line and "widen phi (phi > 1.17" in line


def test_spot_aimed_away_cannot_be_fixed_by_phi(diags):
    line = only(diags(spot_direction="[0.0, 0.0, -1.0]"), "cone")
    assert "aim light[5] direction at the geometry" in line and "widen" not in line


def test_spot_cone_that_reaches_a_vertex_is_silent(diags):
    # Aimed at the triangle's corner (1, -1, 0) from (0, 0, -4): only that corner sits inside the cone.
    assert diags(spot_direction="[1.0, -1.0, 4.0]") == []


@pytest.mark.parametrize("fov, fix", [("0.785398", "; for 0.785398 radians write fov_y = 45"), ("4.0", "")])
def test_fov_y_that_looks_like_radians(diags, fov, fix):
    """Bug caught: fov_y = 0.785 (pi/4, as D3DXMatrixPerspectiveFovLH takes it) drew a sliver of the scene
    without a word; fov_y is in degrees. (4 radians would be 229°: no fix to suggest.)"""
    text = scene_text().replace("near = 0.5", f"near = 0.5\nfov_y = {fov}")
    line = only(diags(text), "fov_y")
    assert line == (f"[camera] fov_y: fov_y = {float(fov):g} looks like radians; fov_y is in degrees (a "
                    f"{float(fov):g}° view is a telescope's, the frame shows a sliver of the scene){fix}")
    assert diags(scene_text().replace("near = 0.5", "near = 0.5\nfov_y = 5.0")) == []


def test_point_light_whose_range_reaches_no_vertex(diags):
    line = only(diags(point_range="1.5"), "range")
    assert line.startswith("light[1]: ")
    assert "point" in line and "set light[1] range >= 4" in line


def test_spot_light_whose_range_reaches_no_vertex(diags):
    text = scene_text().replace("range = 50.0", "range = 2.0")
    line = only(diags(text), "range 2 ")
    assert line.startswith("light[5]: ") and "spot" in line and "range >=" in line


# --- blocks: the table names, one line for blocks that share a problem ---------------------------------

BLOCKS = """
[target]
clear = 0xFF303848
[camera]
eye = [64.0, 300.0, -200.0]
at = [64.0, 0.0, 64.0]
[render_state]
ambient = 0x000F0F0F
[material]
diffuse = [1.0, 1.0, 1.0, 1.0]
ambient = [1.0, 1.0, 1.0, 1.0]
[[light]]
type = "directional"
diffuse = [1.0, 1.0, 1.0, 1.0]
direction = [0.0, -1.0, 0.5]
[heightfield]
kind = "waves"
amplitude = 10.0
[[block]]
cells = 4
{world}
[[block]]
cells = 4
origin = [128.0, 0.0, 0.0]
{world}
"""


def test_blocks_are_named_by_their_table(diags):
    assert diags(BLOCKS.format(world="")) == []
    world = "world = [[0.5,0,0,0],[0,0.5,0,0],[0,0,0.5,0],[0,0,0,1]]"
    line = only(diags(BLOCKS.format(world=world)), "scales")
    assert line.startswith("block[0], block[1]: ")
    assert "from its own world" in line and "set render_state.normalizenormals = true" in line


# --- explain -------------------------------------------------------------------------------------------

def run_explain(argv, capsys):
    """`explain` through app.cli.main: (exit code, stdout, stderr)."""
    rc = cli.main(["explain", *map(str, argv)])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_explain_terrain(capsys):
    rc, out, err = run_explain([TERRAIN], capsys)
    assert rc == 0 and err == ""
    assert "diagnostics: none" in out
    blocks = [l for l in out.splitlines() if l.strip().startswith("block[")]
    assert len(blocks) == 4
    for line in blocks:
        assert "xyz|normal|diffuse (28 bytes per vertex)" in line
        assert "1089 vertices" in line and "6144 indices" in line and "trianglelist" in line
    for kind in ("directional", "point", "spot"):
        assert f": {kind}, " in out
    assert "in view space" in out
    # The spot's view-space direction: View rotates (0, -1, 0) into the camera's frame.
    assert "light[2] -> slot 2: spot, position (476, 794.523, 1846.28), direction (0, -0.874665, 0.484728)" in out
    assert "xyz|normal|diffuse/gouraud/lit/lights=d+p+s/spec=halfway/bounded/alpha=1/src=c1,mat,mat,mat" in out
    assert "shader variants: 1" in out
    assert "#define LIGHT_COUNT 3" in out
    assert ("#define LIGHT_CALLS directional_light(LIGHT0, P, N, E, s); point_light(LIGHT1, P, N, E, s); "
            "spot_light(LIGHT2, P, N, E, s);") in out
    assert "diffuse  Cd·ΣLd·max(N·L,0)·Atten·Spot: live; Cd = vertex diffuse (color1)" in out
    assert "emissive Ce: dead" in out


def test_explain_prints_the_diagnostics(scene_file, capsys):
    path = scene_file(scene_text(fvf="xyz|diffuse", normals="", specularenable="false", mat_spec="0.0",
                                 light_spec="0.0"))
    rc, out, err = run_explain([path], capsys)
    assert rc == 0
    assert "diagnostics: 1" in out and "warning: draw[0]: " in out and "add normal to fvf" in out
    assert "diffuse  Cd·ΣLd·max(N·L,0)·Atten·Spot: dead (no normal in the format)" in out
    assert "specular: dead (specularenable off" in out
    assert "#define FVF_NORMAL 0" in out


def test_explain_unlit_and_lightless(scene_file, capsys):
    path = scene_file(scene_text(lights=False, extra="[draw.render_state]\nlighting = false"))
    rc, out, _ = run_explain([path], capsys)
    assert rc == 0
    assert "lights: 0 enabled" in out and "(none)" in out
    assert "unlit: colour0 = vertex diffuse" in out and "#define LIGHTING 0" in out


def test_explain_groups_draws_by_variant(capsys):
    rc, out, _ = run_explain([LAB / "blocks_gouraud.toml"], capsys)
    # The spot misses the two nearest blocks and the lamp's Range the farthest one: three light sets,
    # and the two blocks with the same one share their variant.
    assert rc == 0 and "shader variants: 3" in out
    assert "lights=d+p/spec=halfway/bounded/alpha=1/src=c1,mat,mat,mat  (block[0], block[1])" in out
    assert "2 of 3 lights reach it (light[2]: Range or cone misses it)" in out
    assert "81 vertices" in out and "4225 vertices" in out   # 8x8 and 64x64 blocks


def test_explain_bad_scene(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[material]\ncolour = [1.0, 1.0, 1.0, 1.0]\n")
    rc, _, err = run_explain([bad], capsys)
    assert rc == 2 and "[material] colour" in err


def test_explain_needs_no_gl(monkeypatch, capsys):
    """explain reads the scene and prints; it must work where no GL context can be made."""
    import moderngl

    import app.gl.contexts as contexts

    def refuse(*args, **kwargs):
        raise AssertionError("explain tried to create a GL context")
    for name in ("create_context", "create_egl_context", "create_osmesa_context", "create_window"):
        monkeypatch.setattr(contexts, name, refuse)
    for name in ("create_context", "create_standalone_context"):
        monkeypatch.setattr(moderngl, name, refuse)
    rc, out, err = run_explain([TERRAIN], capsys)
    assert (rc, err) == (0, "") and "#define LIGHT_COUNT 3" in out


# --- render prints the warnings, exit code stays 0 ------------------------------------------------------

def render_cli(capsys, *args):
    """`render` through app.cli.main: (exit code, stdout, stderr)."""
    rc = cli.main(["render", *map(str, args)])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_render_warns_on_stderr_and_quiet_silences(scene_file, tmp_path, capsys):
    path = scene_file(scene_text(fvf="xyz|diffuse", normals=""))
    out = tmp_path / "out.png"
    rc, stdout, stderr = render_cli(capsys, path, "-o", out, "--device", "software")
    assert rc == 0, stderr
    assert out.is_file()
    assert stderr.splitlines() == [l for l in stderr.splitlines() if l.startswith(f"warning: {path}: ")]
    assert f"warning: {path}: draw[0]: " in stderr and "add normal to fvf" in stderr
    out.unlink()
    rc, stdout, stderr = render_cli(capsys, path, "-o", out, "--device", "software", "--quiet")
    assert (rc, stderr) == (0, "")
    assert out.is_file()


def test_render_of_a_sound_scene_prints_no_warning(scene_file, tmp_path, capsys):
    rc, _, stderr = render_cli(capsys, scene_file(scene_text()), "-o", tmp_path / "ok.png", "--device", "software")
    assert (rc, stderr) == (0, "")
