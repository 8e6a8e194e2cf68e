"""The hard cases of assets/scenes/hard/: no NaN or Inf anywhere, and D3D9's value where it is known.

For every scene: the lit colours of every vertex (read back with transform feedback, for the specialised
and the uber shader) are finite and equal what D3D9 computes, worked out here in float64 straight from
the formulas of ../shared/spec/d3d9-lighting.md with D3D9's own arithmetic at the edges: 1/0 is +inf,
0·anything is 0 (its legacy multiply, which DXVK's d3d9.floatEmulation reproduces), saturate(+inf) is 1.
Where a draw's colour is the same at all its vertices (directional lights, flat normals), every pixel
inside it must have exactly that colour; several scenes also get explicit numbers from their comments.
The terrain far from the origin must render like the same terrain at the origin.
"""
from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
import pytest

from app import d3d
from app.scene import HeightField, block_draw, frame_draws
from app.scene import Block, load_scene, parse_scene

from app.resources import ROOT
HARD = ROOT / "assets" / "scenes" / "hard"
SCENES = sorted(HARD.glob("*.toml"))
IDS = [p.stem for p in SCENES]
# Per-vertex agreement of float32 GL and this float64 evaluation (a fraction of one 8-bit step), per scene.
VERTEX_ATOL = {"power_huge": 2e-3}      # (N·H)^10000: float32's relative error times 10^4
DEFAULT_ATOL = 5e-5


def test_hard_scenes_exist():
    names = set(IDS)
    for required in ("normals_zero", "normals_unnormalized", "grazing", "light_at_vertex", "halfway_zero",
                     "power_zero", "power_tiny", "power_huge", "spot_theta_eq_phi", "spot_theta_zero",
                     "spot_phi_pi", "spot_cone_edge", "range_edge", "attenuation_huge", "attenuation_tiny",
                     "terrain_far", "degenerate_triangles", "saturation"):
        assert required in names


@pytest.mark.parametrize("path", SCENES, ids=IDS)
def test_scene_is_documented_and_small(path):
    text = path.read_text()
    assert text.startswith("#"), "each hard scene starts with a comment: what it stresses, what D3D9 does"
    assert "D3D9" in text.split("[target]")[0]
    s = load_scene(path)
    assert s.target.width * s.target.height <= 96 * 96


# --- D3D9's per-vertex lighting, float64, with its edge arithmetic --------------------------------

def lmul(a, b):
    """D3D9's legacy multiply: 0 times anything (inf included) is 0."""
    a, b = np.broadcast_arrays(np.asarray(a, np.float64), np.asarray(b, np.float64))
    with np.errstate(invalid="ignore", over="ignore"):
        out = a * b
    return np.where((a == 0) | (b == 0), 0.0, out)


def sat(x):
    return np.clip(x, 0.0, 1.0)


def unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.zeros(3)


def d3d9_vertex(scene, draw, i):
    """(colour0, colour1) of vertex i of `draw` as D3D9 computes them (RGBA, saturated)."""
    st, fvf, m = draw.render_state, draw.fvf, scene.material
    v = draw.vertices[i]
    c1 = d3d.d3dcolor_to_rgba([v["diffuse"]])[0] if fvf.diffuse else None
    c2 = d3d.d3dcolor_to_rgba([v["specular"]])[0] if fvf.specular else None
    if not st.lighting:
        return (c1 if c1 is not None else np.ones(4)), (c2 if c2 is not None else np.zeros(4))
    assert st.specular_model == "halfway"
    wv = draw.world @ scene.view
    P = (np.append(v["position"].astype(np.float64), 1.0) @ wv)[:3]
    N = (v["normal"].astype(np.float64) @ d3d.normal_matrix(wv)) if fvf.normal else np.zeros(3)
    if st.normalizenormals:
        N = unit(N)
    A, D, S = np.zeros(3), np.zeros(3), np.zeros(4)       # S keeps Ls.a: colour1 = Cs·S
    for slot in scene.enabled_lights:
        lt = slot.light
        if lt.type == "directional":
            L = unit(-(np.append(lt.direction, 0.0) @ scene.view)[:3])
            atten = 1.0
        else:
            delta = (np.append(lt.position, 1.0) @ scene.view)[:3] - P
            d = np.linalg.norm(delta)
            L = delta / d if d > 0 else np.zeros(3)            # rsq(0) = inf, 0·inf = 0
            if d > lt.range:
                atten = 0.0
            else:
                den = lt.attenuation0 + lt.attenuation1 * d + lt.attenuation2 * d * d
                atten = math.inf if den == 0 else 1.0 / den
        spot = 1.0
        if lt.type == "spot":
            rho = float(np.dot(-L, unit((np.append(lt.direction, 0.0) @ scene.view)[:3])))
            ct, cp = math.cos(lt.theta / 2), math.cos(lt.phi / 2)
            spot = 1.0 if rho > ct else 0.0 if rho <= cp else ((rho - cp) / (ct - cp)) ** lt.falloff
        scale = float(lmul(atten, spot))
        A = A + lmul(lt.ambient[:3], scale)
        ndl = float(np.dot(N, L))
        D = D + lmul(lt.diffuse[:3], lmul(max(ndl, 0.0), scale))
        if st.specularenable and ndl > 0:
            E = unit(-P) if st.localviewer else np.array([0.0, 0.0, -1.0])
            H = L + E
            if np.linalg.norm(H) > 0:
                ndh = float(np.dot(N, unit(H)))
                if ndh > 0:
                    f = 1.0 if m.power == 0 else ndh ** m.power
                    S = S + lmul(np.asarray(lt.specular, np.float64), lmul(f, scale))

    def color(which):
        src = d3d.material_source(st, which, fvf)
        return c1 if src == "color1" else c2 if src == "color2" else np.asarray(getattr(m, which), np.float64)

    Cd, Cs, Ca, Ce = (color(w) for w in ("diffuse", "specular", "ambient", "emissive"))
    Ga = d3d.d3dcolor_to_rgba([st.ambient])[0][:3]
    rgb = Ce[:3] + lmul(Ca[:3], Ga) + lmul(Ca[:3], A) + lmul(Cd[:3], D)
    col0 = np.append(sat(rgb), sat(Cd[3]))
    if st.specularenable:       # colour1.a is Cs.a: the lights' Specular.a plays no part
        col1 = np.append(sat(lmul(Cs[:3], S[:3])), sat(Cs[3]))
    else:
        col1 = c2 if c2 is not None else np.zeros(4)
    return col0, col1


def expected_colors(scene, draw):
    c = [d3d9_vertex(scene, draw, i) for i in range(draw.vertex_count)]
    return np.array([a for a, _ in c]), np.array([b for _, b in c])


def pixel_of(c0, c1, specularenable):
    rgb = sat(c0[:3] + (c1[:3] if specularenable else 0.0))
    return np.floor(np.append(rgb, c0[3]) * 255.0 + 0.5).astype(int)


def inside_pixels(scene, draw, margin: float = 1.0):
    """(rows, cols) of pixels whose centres lie at least `margin` pixels inside some non-degenerate
    triangle of the draw (D3D9 pixel centres sit on integer window coordinates)."""
    p = np.c_[draw.vertices["position"].astype(np.float64), np.ones(draw.vertex_count)]
    clip = p @ draw.world @ scene.view @ scene.projection
    ndc = clip[:, :2] / clip[:, 3:4]
    W, H = scene.target.width, scene.target.height
    X = (ndc[:, 0] + 1.0) * W / 2.0
    Y = (1.0 - ndc[:, 1]) * H / 2.0
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    mask = np.zeros((H, W), bool)
    for tri in draw.triangles():
        x, y = X[tri], Y[tri]
        area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
        if abs(area) < 1e-9:
            continue
        ok = np.ones((H, W), bool)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            ex, ey = x[b] - x[a], y[b] - y[a]
            dist = ((xx - x[a]) * ey - (yy - y[a]) * ex) / math.hypot(ex, ey) * np.sign(area)
            ok &= dist <= -margin
        mask |= ok
    return np.nonzero(mask)


@pytest.fixture(scope="module")
def loaded():
    return {p.stem: load_scene(p) for p in SCENES}


# --- per-vertex colours: finite and D3D9's ---------------------------------------------------------------

@pytest.mark.parametrize("uber", [False, True], ids=["specialised", "uber"])
@pytest.mark.parametrize("name", IDS)
def test_vertex_colors_finite_and_d3d9(renderer, loaded, name, uber):
    scene = loaded[name]
    atol = VERTEX_ATOL.get(name, DEFAULT_ATOL)
    for draw in frame_draws(scene):
        c0, c1 = renderer.vertex_colors(scene, draw, uber=uber)
        assert np.all(np.isfinite(c0)) and np.all(np.isfinite(c1)), f"{name} {draw.where}: NaN/Inf from the GL"
        e0, e1 = expected_colors(scene, draw)
        assert np.all(np.isfinite(e0)) and np.all(np.isfinite(e1))
        bad0 = np.abs(c0 - e0).max(axis=1) > atol
        bad1 = np.abs(c1 - e1).max(axis=1) > atol
        if bad0.any() or bad1.any():
            i = int(np.argmax(bad0 | bad1))
            pytest.fail(f"{name} {draw.where} vertex {i} at {draw.vertices['position'][i]}: GL colour0 "
                        f"{c0[i]} colour1 {c1[i]}, D3D9 {e0[i]} {e1[i]}", pytrace=False)


# --- pixels -----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("uber", [False, True], ids=["specialised", "uber"])
@pytest.mark.parametrize("name", IDS)
def test_uniform_draws_have_exact_pixels(renderer, loaded, name, uber):
    """A draw whose vertices all have one colour paints exactly that colour (GOURAUD, FLAT or PERPIXEL)."""
    scene = loaded[name]
    img = renderer.render(scene, uber=uber)
    assert img.shape == (scene.target.height, scene.target.width, 4) and img.dtype == np.uint8
    checked = 0
    for draw in frame_draws(scene):
        e0, e1 = expected_colors(scene, draw)
        if not (np.ptp(e0, axis=0).max() < 1e-12 and np.ptp(e1, axis=0).max() < 1e-12):
            continue
        if draw.render_state.shademode == "perpixel" and not _perpixel_uniform(scene, draw):
            continue
        rows, cols = inside_pixels(scene, draw)
        want = pixel_of(e0[0], e1[0], draw.render_state.specularenable)
        got = img[rows, cols].astype(int)
        assert len(got), f"{name} {draw.where}: no pixel inside"
        worst = np.abs(got - want).max()
        assert worst <= 1, f"{name} {draw.where}: expected {want}, got e.g. {got[np.argmax(np.abs(got - want).max(1))]}"
        checked += 1
    if name in UNIFORM_SCENES:
        assert checked == UNIFORM_SCENES[name], f"{name}: {checked} uniform draws checked"


def _perpixel_uniform(scene, draw) -> bool:
    """Per-pixel lighting is uniform over a draw only with directional lights and one normal."""
    n = draw.vertices["normal"] if draw.fvf.normal else np.zeros((1, 3))
    return all(s.light.type == "directional" for s in scene.enabled_lights) and np.ptp(n, axis=0).max() == 0


UNIFORM_SCENES = {"normals_zero": 3, "normals_unnormalized": 4, "grazing": 3, "power_zero": 5, "power_tiny": 5,
                  "power_huge": 5, "attenuation_tiny": 2, "saturation": 2, "attenuation_huge": 1,
                  "degenerate_triangles": 2}


def test_documented_values(renderer, loaded):
    """The numbers the scene comments promise, from D3D9's formulas by hand."""
    def px(name, x, y):
        s = loaded[name]
        img = renderer.render(s)
        W, H = s.target.width, s.target.height
        return img[int(round((1 - y / 10) * H / 2)), int(round((x / 10 + 1) * W / 2))].astype(int)

    def rgb(*c):
        return np.floor(np.array(c) * 255 + 0.5).astype(int)

    # zero normals: Ce + Ca·(Ga + La), both NORMALIZENORMALS settings and per pixel
    z = np.array([0.1, 0.0, 0.2]) + 0.5 * (32 / 255 + np.array([0.2, 0.4, 0.1]))
    for x, y in ((-5, 0), (5, 4), (5, -4)):
        assert np.abs(px("normals_zero", x, y)[:3] - rgb(*z)).max() <= 1
    # unnormalised normals: sat(Ld·s + Ls·s²) off, sat(Ld + Ls) on
    for (x, y), v in (((-5, 5), 0.25 * 0.5 + 0.1 * 0.25), ((-5, -5), 1.0), ((5, 5), 0.35),
                      ((5, -5), 0.25 * 0.8 + 0.1 * 0.8 ** 2)):          # tilted: N·L = N·H = 0.8
        assert np.abs(px("normals_unnormalized", x, y)[:3] - rgb(v, v, v)).max() <= 1
    # grazing: (N·H)^8 = (cos 45°)^8 = 1/16 only where N·L = +1e-6
    s16 = (math.sqrt(0.5) * (1 + 1e-6)) ** 8
    assert np.abs(px("grazing", -6.5, 0)[:3] - rgb(s16, s16, 0.2 + s16)).max() <= 1
    assert np.abs(px("grazing", 0, 0)[:3] - rgb(0, 0, 0.2)).max() <= 1
    assert np.abs(px("grazing", 6.5, 0)[:3] - rgb(0, 0, 0.2)).max() <= 1
    # power: Ld·c + Ls·c^P
    for name, P in (("power_zero", 0.0), ("power_tiny", 1e-3), ("power_huge", 1e4)):
        for (x, y), c in (((-5, 5), 1.0), ((5, 5), 0.9999), ((-5, -5), 0.99), ((2.5, -5), 0.5), ((7, -5), 0.0)):
            spec = 0.0 if c == 0 else 0.6 * (1.0 if P == 0 else c ** P)
            v = min(0.2 * c + spec, 1.0)
            assert np.abs(px(name, x, y)[:3] - rgb(v, v, v)).max() <= 1, (name, c)
    # tiny attenuation: saturated where a factor is non-zero, untouched where it is 0 (never NaN -> black)
    assert np.abs(px("attenuation_tiny", -5, 0)[:3] - rgb(1, 0, 0.3)).max() <= 1
    assert np.abs(px("attenuation_tiny", 5, 0)[:3] - rgb(1, 1, 0.3)).max() <= 1
    # huge attenuation: Ce + Ca·Ga only
    assert np.abs(px("attenuation_huge", 3, 3)[:3] - rgb(0.1 + 0x30 / 255, 0x40 / 255, 0x50 / 255)).max() <= 1


def test_special_vertices(renderer, loaded):
    """The single vertices each scene is about, read back from the GL."""
    def vertex(name, position, draw_index=0):
        s = loaded[name]
        d = frame_draws(s)[draw_index]
        i = int(np.flatnonzero(np.all(d.vertices["position"] == np.float32(position), axis=1))[0])
        c0, c1 = renderer.vertex_colors(s, d)
        return c0[i], c1[i]

    # light exactly at the vertex: ambient saturates where Ca·La > 0, the rest keeps Ce + Ca·Ga; no diffuse
    c0, c1 = vertex("light_at_vertex", (0.0, 0.0, 10.0))
    assert np.allclose(c0, [1.0, 0.1 + 0x18 / 255, 1.0, 1.0], atol=1e-6) and np.all(c1[:3] == 0)
    # H = 0 on the view axis (LOCALVIEWER TRUE) and everywhere with LOCALVIEWER FALSE: no specular
    c0, c1 = vertex("halfway_zero", (0.0, 0.0, 10.0), 1)
    assert np.all(c1[:3] == 0) and np.allclose(c0[:3], 0x10 / 255 + 0.5 * 0.6 * 0.8, atol=1e-6)
    s = loaded["halfway_zero"]
    assert np.all(renderer.vertex_colors(s, frame_draws(s)[0])[1][:, :3] == 0)
    assert np.any(renderer.vertex_colors(s, frame_draws(s)[1])[1][:, :3] > 0)       # off the axis: defined
    # exactly at Range: lit with the full attenuation; just past it: nothing
    at = 1.0 / (0.5 + 0.1 * 5.0)
    c0, _ = vertex("range_edge", (3.0, 0.0, 11.0))
    ndl = 4.0 / 5.0
    assert np.allclose(c0[:3], 0x10 / 255 + at * 0.1 + np.array([0.9, 0.7, 0.3]) * ndl * at, atol=1e-5)
    c0, _ = vertex("range_edge", (3.0, 3.0, 11.0))
    assert np.allclose(c0[:3], 0x10 / 255, atol=1e-6)
    # on the cone edges
    ga = 0x10 / 255
    assert np.allclose(vertex("spot_cone_edge", (0.0, 7.5, 10.0))[0][:3], ga, atol=1e-3)    # rho = cos(phi/2)
    assert np.allclose(vertex("spot_cone_edge", (0.0, 0.0, 10.0))[0][:3], np.minimum(ga + np.array([0.9, 0.9, 1.0]), 1.0),
                       atol=1e-6)
    for y in (-8.0, 0.0, 8.0):                                                               # rho = 0 exactly
        assert np.allclose(vertex("spot_phi_pi", (0.0, y, 10.0))[0][:3], 0x10 / 255, atol=1e-6)
    assert vertex("spot_phi_pi", (4.0, 0.0, 10.0))[0][0] > 0.5                               # Theta = Phi = pi
    c0, _ = vertex("spot_theta_zero", (0.0, 0.0, 10.0))                                      # rho = 1: Spot = 1
    assert np.allclose(c0[:3], 0x10 / 255 + 0.8, atol=1e-6)                                 # N·L = 1, Atten = 1
    assert np.allclose(vertex("spot_theta_zero", (8.0, 0.0, 10.0))[0][:3], 0x10 / 255, atol=1e-6)
    c0, _ = vertex("spot_theta_eq_phi", (4.0, 0.0, 10.0))                                    # inside the hard cone
    ndl = 10.0 / math.sqrt(116.0)
    assert np.allclose(c0[:3], 0x10 / 255 + np.array([0.0, 0.1, 0.2]) + np.array([1.0, 0.9, 0.6]) * ndl, atol=1e-5)
    assert np.allclose(vertex("spot_theta_eq_phi", (4.0, 2.0, 10.0))[0][:3], 0x10 / 255, atol=1e-6)


def test_degenerate_triangles_draw_nothing(renderer, loaded):
    s = loaded["degenerate_triangles"]
    img = renderer.render(s)
    clear = tuple(d3d.d3dcolor_bytes([s.target.clear])[0][[2, 1, 0, 3]])
    W, H = s.target.width, s.target.height
    background = np.all(img == clear, axis=2)
    # The degenerate triangles lie in y in [-6, -2] (the first draw) and x in [-3, 3] between the strips.
    rows = slice(int((1 + 2.2 / 10) * H / 2), int((1 + 4.8 / 10) * H / 2))           # y from -2.2 to -4.8
    assert background[rows].all()
    rows = slice(int((1 + 5.2 / 10) * H / 2), int((1 + 8.8 / 10) * H / 2))           # the strips' rows
    cols = slice(int((1 - 2.8 / 10) * W / 2), int((1 + 2.8 / 10) * W / 2))
    assert background[rows, cols].all()
    # and the real quads are there
    assert not background[int(0.25 * H), W // 2]
    assert not background[int(0.85 * H), int(0.3 * W)] and not background[int(0.85 * H), int(0.7 * W)]


# --- far from the origin ------------------------------------------------------------------------------

def _shifted(offset: float) -> dict:
    """terrain_far moved by `offset` along x and z: blocks, camera and lights."""
    data = tomllib.loads((HARD / "terrain_far.toml").read_text())
    data = copy.deepcopy(data)
    for b in data["block"]:
        b["origin"] = [b["origin"][0] + offset, b["origin"][1], b["origin"][2] + offset]
    for k in ("eye", "at"):
        v = data["camera"][k]
        data["camera"][k] = [v[0] + offset, v[1], v[2] + offset]
    for lt in data["light"]:
        if "position" in lt:
            p = lt["position"]
            lt["position"] = [p[0] + offset, p[1], p[2] + offset]
    return data


def test_terrain_far_from_origin_keeps_float32_precision(renderer):
    """1e5 (and 1e7) units out, the terrain renders like the same terrain at the origin.

    The vertex data is relative to the block anchor and World·View is formed in float64, so the GPU never
    sees large coordinates. Blocks stored in world coordinates would show here: at 1e7 a float32 step is 1.
    """
    path = HARD / "terrain_far.toml"
    near = renderer.render(parse_scene(_shifted(-1e5), path))
    assert np.count_nonzero(np.any(near != near[0, 0], axis=2)) > near.shape[0] * near.shape[1] // 5
    for offset in (0.0, 1e7 - 1e5):
        scene = parse_scene(_shifted(offset), path)
        diff = np.abs(renderer.render(scene).astype(int) - near.astype(int)).max(axis=2)
        # float64 rounding of World·View moves a few pixels by one step, never more
        assert diff.max() <= 1 and np.count_nonzero(diff) <= 0.005 * diff.size, (offset, diff.max(),
                                                                                 np.count_nonzero(diff))
    # The comparison has teeth: the same blocks in world coordinates (anchor at the origin) break up at 1e7.
    blocks = [it for it in scene.items if isinstance(it, Block)]
    field = HeightField(scene.heightfield)
    naive = renderer.render(scene, draws=[block_draw(b, field, (0.0, 0.0, 0.0)) for b in blocks])
    assert np.abs(naive.astype(int) - near.astype(int)).max() > 8


def test_terrain_far_vertex_data_is_small(loaded):
    s = loaded["terrain_far"]
    for d in frame_draws(s):
        assert np.abs(d.vertices["position"]).max() < 1000.0       # relative to the anchor, not 1e5
        wv = (d.world @ s.view).astype(np.float32)
        assert np.abs(wv[3, :3]).max() < 2000.0                     # camera-relative translation


def test_near_far_ratio(loaded):
    cam = loaded["terrain_far"].camera
    assert cam.far / cam.near == pytest.approx(1e6)
