"""Issue 15: D3D9's vertex pipeline as Windows runs it, on every backend (GL specialised, GL uber, the
NumPy reference), with expected values derived by hand from docs/d3d9-lighting.md:
projective World·View (the whole 4-vector, the 4x4 normal matrix), the specular alpha, pre-transformed
XYZRHW vertices, `process` (ProcessVertices), the lighting edges a mutation review found untested,
and products that overflow float32."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import app.reference as reference
from app import cli, d3d
from app.cli.process import records
from app.reference.raster import clip_space, pretransformed_clip
from app.resources import shipped_scenes
from app.scene import SceneError, frame_draws, parse_scene
from app.plan.options import DrawOptions

BACKENDS = ("specialised", "uber", "reference")
I4 = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
WHITE = [1.0, 1.0, 1.0, 1.0]


def colours(renderer, scene_dict, backend, draw_index=0):
    """(colour0, colour1), (N, 4) each, of one draw's vertices as the backend's vertex pipeline gives them."""
    scene = parse_scene(scene_dict, "case.toml")
    draw = frame_draws(scene)[draw_index]
    if backend == "reference":
        return reference.vertex_colors(scene, draw)
    return renderer.vertex_colors(scene, draw, DrawOptions(uber=backend == "uber"))


def one_vertex(position, normal=(0.0, 0.0, -1.0), **draw):
    """A draw of one triangle whose first vertex is the one a case is about (the others far away)."""
    return {"primitive": "trianglelist", "fvf": "xyz|normal",
            "positions": [list(position), [50.0, 0.0, 60.0], [0.0, 50.0, 60.0]],
            "normals": [list(normal)] * 3, **draw}


# --- 1. projective World·View -----------------------------------------------------------------------------

W10 = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 10.0]]


def test_a_w_of_10_shrinks_the_quad_to_the_centre(renderer):
    # Identity View and Projection: clip = P4 = (x, y, z, 10) for World = diag(1, 1, 1, 10), so the quad
    # [-1, 1]^2 lands on NDC [-0.1, 0.1]^2: on 640x480, pixel centres x in [288, 352), y in [216, 264)
    # (the top-left rule keeps the left and top edges), 64 x 48 pixels. Dropping w would fill the frame.
    sc = {"target": {"clear": 0xFF000000}, "render_state": {"lighting": False, "cullmode": "none"},
          "transform": {"world": W10},
          "draw": [{"primitive": "trianglestrip", "fvf": "xyz",
                    "positions": [[-1.0, -1.0, 5.0], [-1.0, 1.0, 5.0], [1.0, -1.0, 5.0], [1.0, 1.0, 5.0]]}]}
    scene = parse_scene(sc, "w10.toml")
    expect = np.zeros((480, 640), bool)
    expect[216:264, 288:352] = True
    for img in (renderer.render(scene), renderer.render(scene, DrawOptions(uber=True)), reference.render(scene)[0]):
        assert np.array_equal(img[..., 0] == 255, expect)


@pytest.mark.parametrize("backend", BACKENDS)
def test_lighting_uses_p4_xyz_over_w(renderer, backend):
    # World = diag(1, 1, 1, 10): the vertex (0, 0, 50) is lit at P = (0, 0, 5). A point light at the eye
    # with Atten = 1/d: 1/5 (not 1/50), N·L = 1, Ld = Cd = 1: colour0.rgb = 0.2.
    sc = {"transform": {"world": W10}, "material": {"diffuse": WHITE},
          "light": [{"type": "point", "diffuse": WHITE, "range": 100.0, "attenuation1": 1.0}],
          "draw": [one_vertex((0.0, 0.0, 50.0))]}
    c0, _ = colours(renderer, sc, backend)
    np.testing.assert_allclose(c0[0], [0.2, 0.2, 0.2, 1.0], atol=1e-6)


# The 3x3 of this World·View is diag(1, 1, 0.25), invertible, but _34 = 1 and _44 = 0 make the upper-left
# 3x3 of the 4x4's inverse diag(1, 1, 0) (its Schur complement): the normal (0, 0, -1) goes to 0.
KILLS_Z = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.25, 1.0], [0.0, 0.0, 1.0, 0.0]]


def test_normal_matrix_is_the_4x4_inverse_transpose():
    np.testing.assert_allclose(d3d.normal_matrix(np.array(KILLS_Z)), np.diag([1.0, 1.0, 0.0]), atol=1e-12)
    # singular 4x4 (column 4 = column 1) with an invertible 3x3: World·View's own 3x3 is used
    singular = np.array([[2.0, 0, 0, 2.0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 0]])
    np.testing.assert_allclose(d3d.normal_matrix(singular), np.diag([2.0, 1.0, 1.0]))
    # affine: the same as the 3x3's inverse-transpose
    affine = np.array([[2.0, 0, 0, 0], [0, 4.0, 0, 0], [0, 0, 1.0, 0], [7.0, 8.0, 9.0, 1.0]])
    np.testing.assert_allclose(d3d.normal_matrix(affine), np.diag([0.5, 0.25, 1.0]), atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_normal_the_4x4_inverse_sends_to_zero_lights_black(renderer, backend):
    # N = 0: no diffuse, only Ce + Ca·Ga = 0 here. With the 3x3's inverse-transpose N would be
    # (0, 0, -4) and N·L = 4 would saturate it white.
    sc = {"transform": {"world": KILLS_Z}, "material": {"diffuse": WHITE, "ambient": WHITE},
          "light": [{"type": "directional", "diffuse": WHITE, "direction": [0.0, 0.0, 1.0]}],
          "draw": [one_vertex((0.5, 0.5, 2.0))]}
    c0, _ = colours(renderer, sc, backend)
    np.testing.assert_allclose(c0[0], [0.0, 0.0, 0.0, 1.0], atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_singular_4x4_lights_with_world_view_itself(renderer, backend):
    # World = the singular matrix above: N = (1, 0, 0)·diag(2, 1, 1) = (2, 0, 0) (not normalized), a
    # directional light along -x: N·L = 2, Ld = 0.25: colour0 = 0.5 (the 3x3's inverse would give 0.125).
    sc = {"transform": {"world": [[2.0, 0, 0, 2.0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 0]]},
          "material": {"diffuse": WHITE},
          "light": [{"type": "directional", "diffuse": [0.25, 0.25, 0.25, 1.0], "direction": [-1.0, 0.0, 0.0]}],
          "draw": [one_vertex((1.0, 0.0, 5.0), normal=(1.0, 0.0, 0.0))]}
    c0, _ = colours(renderer, sc, backend)
    np.testing.assert_allclose(c0[0], [0.5, 0.5, 0.5, 1.0], atol=1e-6)


# --- 2. the specular alpha -------------------------------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
def test_colour1_alpha_is_the_specular_source_alpha(renderer, backend):
    # colour1.rgb = Cs.rgb·S.rgb, colour1.a = Cs.a: the vertex specular's alpha 0x40/255 (Cs = color2),
    # whatever the light's Specular.a (0.8). Non-local viewer, L = -z, N·H = 1: S = Ls.
    sc = {"render_state": {"specularenable": True, "localviewer": False}, "material": {"power": 8.0},
          "light": [{"type": "directional", "specular": [1.0, 0.5, 0.25, 0.8], "direction": [0.0, 0.0, 1.0]}],
          "draw": [{**one_vertex((0.0, 0.0, 5.0)), "fvf": "xyz|normal|specular",
                    "specular": [0x40FFFFFF] * 3}]}
    _, c1 = colours(renderer, sc, backend)
    np.testing.assert_allclose(c1[0], [1.0, 0.5, 0.25, 0x40 / 255], atol=1e-6)


# --- 3. pre-transformed vertices ----------------------------------------------------------------------------

def rhw_scene(positions, diffuse=None, specular=None, **state):
    fvf = "xyzrhw" + ("|diffuse" if diffuse else "") + ("|specular" if specular else "")
    d = {"primitive": "trianglelist", "fvf": fvf, "positions": positions}
    if diffuse:
        d["diffuse"] = diffuse
    if specular:
        d["specular"] = specular
    return {"target": {"width": 8, "height": 8, "clear": 0xFF000000}, "render_state": state, "draw": [d]}


def frames(renderer, sc):
    scene = parse_scene(sc, "rhw.toml")
    return [renderer.render(scene), renderer.render(scene, DrawOptions(uber=True)), reference.render(scene)[0]]


def test_xyzrhw_positions_are_pixels_with_integer_centres(renderer):
    # (0, 0), (8, 0), (0, 8) in back-buffer pixels, pixel centres on integers, top-left rule: row r
    # covers x + r < 8, i.e. 8 - r pixels (the hypotenuse is a right edge, not drawn).
    sc = rhw_scene([[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, 1.0], [0.0, 8.0, 0.5, 1.0]], cullmode="none")
    expect = np.add.outer(np.arange(8), np.arange(8)) < 8
    for img in frames(renderer, sc):
        assert np.array_equal(img[..., 0] == 255, expect)


def test_xyzrhw_is_never_lit_and_adds_its_specular(renderer):
    # LIGHTING TRUE, a white light, a black material: ignored. colour0 = the vertex diffuse (0x40, 0x80,
    # 0xC0), + the vertex specular (0x10, 0x20, 0x30) under SPECULARENABLE; World scales by 2: ignored.
    sc = rhw_scene([[-1.0, -1.0, 0.5, 1.0], [20.0, -1.0, 0.5, 1.0], [-1.0, 20.0, 0.5, 1.0]],
                   diffuse=[0xFF4080C0] * 3, specular=[0xFF102030] * 3, specularenable=True, cullmode="none")
    sc["light"] = [{"type": "directional", "diffuse": WHITE, "direction": [0.0, 0.0, 1.0]}]
    sc["transform"] = {"world": [[2.0, 0, 0, 0], [0, 2.0, 0, 0], [0, 0, 2.0, 0], [0, 0, 0, 1.0]]}
    for img in frames(renderer, sc):
        assert np.all(img[3, 3] == [0x50, 0xA0, 0xF0, 0xFF])
    sc["render_state"]["specularenable"] = False
    for img in frames(renderer, sc):
        assert np.all(img[3, 3] == [0x40, 0x80, 0xC0, 0xFF])


def test_xyzrhw_rhw_drives_perspective_correct_interpolation(renderer):
    # A horizontal span from x = 0 (red, rhw 1) to x = 64 (blue, rhw 0.25). Perspective-correct: at screen
    # fraction s the red weight is (1-s)·1 / ((1-s)·1 + s·0.25); at pixel x = 32 (s = 0.5): 0.8, so red
    # is 204 (linear interpolation would give 128).
    sc = rhw_scene([[0.0, -8.0, 0.5, 1.0], [64.0, 0.0, 0.5, 0.25], [0.0, 8.0, 0.5, 1.0]],
                   diffuse=[0xFFFF0000, 0xFF0000FF, 0xFFFF0000], cullmode="none")
    sc["target"].update(width=64, height=1)
    for img in frames(renderer, sc):
        assert abs(int(img[0, 32, 0]) - 204) <= 1 and abs(int(img[0, 32, 2]) - 51) <= 1


def test_xyzrhw_culls_depth_tests_and_shades_flat(renderer):
    cw = [[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, 1.0], [0.0, 8.0, 0.5, 1.0]]        # clockwise on screen
    ccw = [cw[0], cw[2], cw[1]]
    for img in frames(renderer, rhw_scene(ccw, diffuse=[0xFFFFFFFF] * 3)):      # default CULL_CCW
        assert not img[..., 0].any()
    for img in frames(renderer, rhw_scene(cw, diffuse=[0xFFFFFFFF] * 3)):
        assert img[0, 0, 0] == 255
    # flat: the first vertex's colour everywhere
    for img in frames(renderer, rhw_scene(cw, diffuse=[0xFF00FF00, 0xFFFF0000, 0xFF0000FF], shademode="flat")):
        assert np.all(img[:3, :3] == [0, 255, 0, 255])
    # depth: a second triangle behind (z 0.9) is hidden by the first (z 0.25)
    sc = rhw_scene([[x, y, 0.25, 1.0] for x, y, _, _ in cw], diffuse=[0xFFFF0000] * 3)
    sc["draw"].append({"primitive": "trianglelist", "fvf": "xyzrhw|diffuse",
                       "positions": [[x, y, 0.9, 1.0] for x, y, _, _ in cw], "diffuse": [0xFF00FF00] * 3})
    for img in frames(renderer, sc):
        assert np.all(img[1, 1] == [255, 0, 0, 255])


@pytest.mark.parametrize("change, key, words", [
    ({"positions": [[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, 0.0], [0.0, 8.0, 0.5, 1.0]]}, "positions[1][3]",
     "rhw (1/w) must be > 0"),
    ({"positions": [[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, -2.0], [0.0, 8.0, 0.5, 1.0]]}, "positions[1][3]",
     "rhw (1/w) must be > 0"),
    ({"positions": [[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, 1e-40], [0.0, 8.0, 0.5, 1.0]]}, "positions[1][3]",
     "1/rhw a finite 32-bit float"),
    ({"positions": [[0.0, 0.0, 0.5], [8.0, 0.0, 0.5], [0.0, 8.0, 0.5]]}, "positions[0]", "array of 4 numbers"),
    ({"fvf": "xyzrhw|normal", "normals": [[0.0, 0.0, 1.0]] * 3}, "fvf", "never lit, so they take no normal"),
    ({"fvf": "xyz|xyzrhw"}, "fvf", "not both"),
])
def test_bad_xyzrhw_is_one_line_naming_file_table_key(tmp_path, capsys, change, key, words):
    d = {"primitive": "trianglelist", "fvf": "xyzrhw",
         "positions": [[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, 1.0], [0.0, 8.0, 0.5, 1.0]], **change}
    with pytest.raises(SceneError) as e:
        parse_scene({"draw": [d]}, "bad.toml")
    assert str(e.value).startswith(f"bad.toml: [draw[0]] {key}: ") and words in str(e.value)
    lines = [f"[[draw]]\nfvf = {json.dumps(d['fvf'])}\n",
             "positions = " + json.dumps(d["positions"]).replace("1e-40", "1.0e-40") + "\n"]
    if "normals" in d:
        lines.append(f"normals = {json.dumps(d['normals'])}\n")
    path = tmp_path / "bad.toml"
    path.write_text("".join(lines))
    assert cli.main(["explain", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}: [draw[0]] {key}: ") and words in err[0]


def test_a_nan_rhw_is_refused(tmp_path, capsys):
    path = tmp_path / "nan.toml"
    path.write_text('[[draw]]\nfvf = "xyzrhw"\npositions = [[0.0, 0.0, 0.5, 1.0], [8.0, 0.0, 0.5, nan], '
                    '[0.0, 8.0, 0.5, 1.0]]\n')
    assert cli.main(["render", str(path), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "[draw[0]] positions[1][3]: must be a finite 32-bit float" in err and not (tmp_path / "x.png").exists()


# --- 4. process (ProcessVertices) -----------------------------------------------------------------------------

def test_process_json_shape_and_values(tmp_path, capsys):
    # 640x480 with identity View and Projection: clip = (x, y, z, 1), screen x = (x + 1)·320,
    # y = (1 - y)·240. Unlit: the vertex colours; w <= 0 (the third vertex, World's w column): null.
    path = tmp_path / "p.toml"
    path.write_text('[render_state]\nlighting = false\n[[draw]]\nfvf = "xyz|diffuse|specular"\n'
                    'positions = [[0.0, 0.0, 0.5], [0.5, -0.5, 0.25], [1.0, 1.0, 0.5]]\n'
                    'diffuse = [0xFF804020, 0x10203040, 0xFFFFFFFF]\nspecular = [0x01020304, 0, 0]\n'
                    'world = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], '
                    '[0.0, 0.0, 0.0, 1.0]]\n'
                    '[[draw]]\nfvf = "xyz"\npositions = [[0.0, 0.0, 0.5], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]]\n'
                    'world = [[1.0, 0.0, 0.0, -1.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], '
                    '[0.0, 0.0, 0.0, 1.0]]\n')
    assert cli.main(["process", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scene"] == str(path) and [d["name"] for d in out["draws"]] == ["draw[0]", "draw[1]"]
    v = out["draws"][0]["vertices"]
    assert v[0] == {"position": [320.0, 240.0, 0.5, 1.0], "diffuse": "0xFF804020", "specular": "0x01020304"}
    assert v[1]["position"] == [480.0, 360.0, 0.25, 1.0] and v[1]["diffuse"] == "0x10203040"
    w = out["draws"][1]["vertices"]            # World's w column makes w = 1 - x: 1, 0.5, 1
    assert w[0]["position"] == [320.0, 240.0, 0.5, 1.0] and w[1]["position"] == [640.0, 240.0, 1.0, 2.0]
    assert w[0]["diffuse"] == "0xFFFFFFFF" and w[0]["specular"] == "0x00000000"    # no colours: defaults


def test_process_null_position_for_w_at_or_below_zero(tmp_path, capsys):
    path = tmp_path / "w.toml"
    path.write_text('[render_state]\nlighting = false\n[[draw]]\nfvf = "xyz"\n'
                    'positions = [[0.0, 0.0, 0.5], [1.0, 0.0, 0.5], [2.0, 0.0, 0.5]]\n'
                    'world = [[1.0, 0.0, 0.0, -1.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], '
                    '[0.0, 0.0, 0.0, 1.0]]\n')
    assert cli.main(["process", str(path), "--json"]) == 0
    pos = [v["position"] for v in json.loads(capsys.readouterr().out)["draws"][0]["vertices"]]
    assert pos[0] == [320.0, 240.0, 0.5, 1.0] and pos[1] is None and pos[2] is None   # w = 1 - x: 0, -1


def test_process_table_truncates_with_a_count(capsys):
    terrain = [p for p in shipped_scenes() if p.name == "terrain_gouraud.toml"][0]
    assert cli.main(["process", str(terrain)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert sum(line.startswith("block[") for line in out) == 4
    assert out.count("  ... 1069 more vertices (--json prints them all)") == 4      # 33^2 - 20
    assert len(out) == 1 + 4 * (2 + 20 + 1)


@pytest.mark.slow
@pytest.mark.parametrize("path", shipped_scenes(), ids=lambda p: p.relative_to(p.parents[1]).as_posix())
def test_process_agrees_with_the_reference_on_every_shipped_scene(renderer, path):
    """GL's transform-feedback vertices against the reference's: D3DCOLORs within 1 per channel, screen
    positions within float32 rounding, the same vertices off screen (w <= 0)."""
    from app.scene import load_scene
    scene = load_scene(path)
    w, h = scene.target.width, scene.target.height
    for draw in frame_draws(scene):
        gl = records(draw, *renderer.process_vertices(scene, draw), w, h)["vertices"]
        c0, c1 = reference.vertex_colors(scene, draw)
        pos = draw.vertices["position"].astype(np.float64)
        clip = pretransformed_clip(pos, w, h) if draw.fvf.rhw else clip_space(pos, draw.world, scene.view,
                                                                              scene.projection)
        ref = records(draw, clip, c0, c1, w, h)["vertices"]
        for g, r in zip(gl, ref):
            for k in ("diffuse", "specular"):
                a, b = int(g[k], 16), int(r[k], 16)
                assert max(abs(((a >> s) & 255) - ((b >> s) & 255)) for s in (0, 8, 16, 24)) <= 1, (draw.where, g, r)
            assert (g["position"] is None) == (r["position"] is None)
            if g["position"] is not None:
                np.testing.assert_allclose(g["position"], r["position"], rtol=2e-5, atol=2e-3 * max(w, h) / 640)


# --- 5. the lighting edges a mutation review found untested -----------------------------------------------------

def exact_half_angle(c: float) -> float:
    """A float64 phi whose cos(phi/2) is exactly c (so rho == cos(phi/2) can be hit exactly)."""
    phi = 2.0 * math.acos(c)
    for _ in range(64):
        if math.cos(phi / 2.0) == c:
            return phi
        phi = np.nextafter(phi, 0.0 if math.cos(phi / 2.0) < c else 4.0)
    raise AssertionError("no exact phi")


@pytest.mark.parametrize("backend", BACKENDS)
def test_spot_with_falloff_0_is_dark_exactly_on_the_outer_cone(renderer, backend):
    # The vertex sits 3 across and 4 along the spot's axis from the lamp: rho = 4/5 = 0.8 exactly (float32
    # and float64: delta = (-3, 0, -4), d = 5), and cos(phi/2) = 0.8 exactly. D3D9: Spot = 0 when
    # rho <= cos(phi/2), so nothing but Ce + Ca·Ga; with `<` the penumbra's 0^0 would light it fully.
    # A second vertex at rho = 1 (on the axis) is lit fully: Falloff 0 makes the penumbra a step.
    phi = exact_half_angle(0.8)
    sc = {"material": {"diffuse": WHITE},
          "light": [{"type": "spot", "diffuse": WHITE, "position": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0],
                     "range": 100.0, "attenuation0": 1.0, "theta": 0.2, "phi": phi, "falloff": 0.0}],
          "draw": [{"primitive": "trianglelist", "fvf": "xyz|normal",
                    "positions": [[3.0, 0.0, 4.0], [0.0, 0.0, 5.0], [0.0, 50.0, 5.0]],
                    "normals": [[-0.6, 0.0, -0.8], [0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]}]}
    c0, _ = colours(renderer, sc, backend)
    np.testing.assert_allclose(c0[0], [0.0, 0.0, 0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(c0[1], [1.0, 1.0, 1.0, 1.0], atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_negative_light_colours_subtract(renderer, backend):
    # Two directional lights along -z onto N = -z (N·L = 1). Diffuse: (0.75, 0.75, 0.5) + (-0.25, 0, -0.5)
    # = (0.5, 0.75, 0); ambient: the second light's (-0.125, 0, -0.25) is taken off Ga = 0x80/255.
    # colour0 = Ca·Ga + Ca·ΣLa + Cd·ΣLd = (Ga + 0.375, Ga + 0.75 -> saturated to 1, Ga - 0.25): the sums
    # keep their sign until the one saturation after all lights.
    sc = {"render_state": {"ambient": 0x00808080}, "material": {"diffuse": WHITE, "ambient": WHITE},
          "light": [{"type": "directional", "diffuse": [0.75, 0.75, 0.5, 1.0], "direction": [0.0, 0.0, 1.0]},
                    {"type": "directional", "diffuse": [-0.25, 0.0, -0.5, 1.0], "direction": [0.0, 0.0, 1.0],
                     "ambient": [-0.125, 0.0, -0.25, 0.0]}],
          "draw": [one_vertex((0.0, 0.0, 5.0))]}
    c0, _ = colours(renderer, sc, backend)
    ga = 0x80 / 255
    np.testing.assert_allclose(c0[0, :3], [ga + 0.375, 1.0, ga - 0.25], atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_no_specular_where_n_dot_l_is_not_positive(renderer, backend):
    # N = -z facing the eye at the origin (LOCALVIEWER: E = -z at P = (0, 0, 10)). The light comes from
    # slightly behind the surface: L = normalize(1, 0, 0.2), N·L = -0.196 < 0, while H = normalize(L + E)
    # has N·H = 0.62 > 0. D3D9 adds specular only when N·L > 0: colour1 = 0 (Cs.a = 1 aside).
    sc = {"render_state": {"specularenable": True}, "material": {"specular": WHITE, "power": 2.0},
          "light": [{"type": "directional", "specular": WHITE, "direction": [-1.0, 0.0, -0.2]}],
          "draw": [one_vertex((0.0, 0.0, 10.0))]}
    _, c1 = colours(renderer, sc, backend)
    np.testing.assert_allclose(c1[0], [0.0, 0.0, 0.0, 1.0], atol=1e-7)
    # the same light from in front (L = normalize(1, 0, -0.2)... mirrored): lit, so the case can fail
    sc["light"][0]["direction"] = [-1.0, 0.0, 0.2]
    _, c1 = colours(renderer, sc, backend)
    assert np.all(c1[0, :3] > 0.1)


# --- 6. products that overflow float32 --------------------------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
def test_overflowing_products_never_make_nan(renderer, backend):
    # assets/scenes/hard/overflow_products.toml: |N| = 10, Atten = 1/2e-38 = 5e37, so max(N·L, 0)·Atten is
    # 5e38 > FLT_MAX; the light's green channel is 0. D3D9: 0·inf = 0, so green is Ce + Ca·Ga = 0x20/255,
    # red and blue saturate; colour1.rgb = (1, 0, 1) from Ls = (0.5, 0, 0.25), colour1.a = Cs.a = 0.5.
    path = [p for p in shipped_scenes() if p.name == "overflow_products.toml"][0]
    from app.scene import load_scene
    scene = load_scene(path)
    draw = frame_draws(scene)[0]
    if backend == "reference":
        c0, c1 = reference.vertex_colors(scene, draw)
    else:
        c0, c1 = renderer.vertex_colors(scene, draw, DrawOptions(uber=backend == "uber"))
    np.testing.assert_allclose(c0, [[1.0, 0x20 / 255, 1.0, 1.0]] * 9, atol=1e-6)
    np.testing.assert_allclose(c1, [[1.0, 0.0, 1.0, 0.5]] * 9, atol=1e-6)
    img = renderer.render(scene, DrawOptions(uber=backend == "uber")) if backend != "reference" else reference.render(scene)[0]
    lit = img[6:42, 6:42].reshape(-1, 4)       # the quad covers pixel centres 5..43
    assert np.all(lit == [255, 0x20, 255, 255])
