"""The GL renderer's D3D9 fixed-function lighting, checked against numbers derived here from the spec.

Every expected value in this file is worked out in the test itself, by hand or with the D3D9 formula
written out next to it (../shared/spec/d3d9-lighting.md), never taken from app/ or from the NumPy
reference. Per-vertex results come back through transform feedback (Renderer.vertex_colors, float32);
per-pixel results from tiny render targets (8x8, 16x16). Lighting tests run twice, through the
specialised variant and through the uber shader, which must agree with each other and with D3D9.

Geometry uses identity World/View/Projection unless a test says otherwise, so view space is the
position as given: the eye at the origin looking along +z, a vertex at z = 0.5 is on screen, and a
normal (0, 0, -1) faces the eye.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from app import d3d
from app.gl.renderer import Renderer
from app.scene import SceneError, parse_scene

W = H = 16
Z = 0.5
ATOL = 2e-6          # float32 vertex pipeline against float64 numbers here
FACE = [0.0, 0.0, -1.0]  # a normal facing the eye
OPAQUE_BLACK = (0, 0, 0, 255)


# --- helpers -------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def rend(gl_context):
    """One renderer (and its program cache) on the session's GL context for this module."""
    r = Renderer(gl_context)
    yield r
    r.release()


class GL:
    """Vertex colours and frames through one kind of variant (specialised or uber)."""

    def __init__(self, renderer, uber):
        self.r, self.uber = renderer, uber

    def colors(self, scene, item=0):
        c0, c1 = self.r.vertex_colors(scene, scene.items[item], uber=self.uber)
        assert np.all(np.isfinite(c0)) and np.all(np.isfinite(c1)), "NaN/inf in the vertex colours"
        return c0.astype(np.float64), c1.astype(np.float64)

    def render(self, scene):
        return self.r.render(scene, uber=self.uber)


@pytest.fixture(params=[False, True], ids=["specialised", "uber"])
def gl(rend, request):
    return GL(rend, request.param)


def scene(draws, lights=(), material=None, state=None, size=(W, H), transform=None, clear=0xFF000000):
    data = {"target": {"width": size[0], "height": size[1], "clear": clear}}
    if transform:
        data["transform"] = transform
    if state:
        data["render_state"] = dict(state)
    if material is not None:
        data["material"] = dict(material)
    if lights:
        data["light"] = [dict(l) for l in lights]
    data["draw"] = [dict(d) for d in (draws if isinstance(draws, (list, tuple)) else [draws])]
    return parse_scene(data, "test_lighting_gl.toml")


def draw(positions, normals=None, diffuse=None, specular=None, **extra):
    """A draw dict whose FVF is exactly the parts given."""
    d = {"positions": [list(map(float, p)) for p in positions]}
    fvf = ["xyz"]
    if normals is not None:
        fvf.append("normal")
        d["normals"] = [list(map(float, n)) for n in normals]
    if diffuse is not None:
        fvf.append("diffuse")
        d["diffuse"] = list(diffuse)
    if specular is not None:
        fvf.append("specular")
        d["specular"] = list(specular)
    d["fvf"] = "|".join(fvf)
    d.update(extra)
    return d


def points(positions, normals=None, **kw):
    """Vertices for transform feedback only: padded to a multiple of 3 so they form a trianglelist."""
    positions = list(positions)
    normals = None if normals is None else list(normals)
    cols = {k: list(v) for k, v in kw.items() if k in ("diffuse", "specular") and v is not None}
    extra = {k: v for k, v in kw.items() if k not in ("diffuse", "specular")}
    while len(positions) % 3:
        positions.append(positions[-1])
        if normals is not None:
            normals.append(normals[-1])
        for v in cols.values():
            v.append(v[-1])
    return draw(positions, normals, cols.get("diffuse"), cols.get("specular"), **extra)


# Full-screen quad, NDC -1..1 at depth Z: bottom-left, top-left, top-right, bottom-right, as two
# triangles that turn clockwise on screen (D3D's default CULL_CCW keeps them).
QUAD = [[-1.0, -1.0, Z], [-1.0, 1.0, Z], [1.0, 1.0, Z], [1.0, -1.0, Z]]
QUAD_INDICES = [0, 1, 2, 0, 2, 3]


def quad(normal=None, diffuse=None, specular=None, z=Z, **extra):
    pos = [[x, y, z] for x, y, _ in QUAD]
    return draw(pos, None if normal is None else [normal] * 4,
                None if diffuse is None else [diffuse] * 4, None if specular is None else [specular] * 4,
                indices=QUAD_INDICES, **extra)


def byte(v) -> np.ndarray:
    """D3D9's float-to-UNORM8: saturate, then round to nearest (0.5 -> 128)."""
    return np.floor(np.clip(np.asarray(v, dtype=np.float64), 0.0, 1.0) * 255.0 + 0.5).astype(int)


def d3dcolor(dword) -> np.ndarray:
    """0xAARRGGBB as RGBA floats, spelled out byte by byte."""
    return np.array([(dword >> 16) & 255, (dword >> 8) & 255, dword & 255, (dword >> 24) & 255]) / 255.0


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def assert_pixels(img, expected_rgba, tol=1, mask=None):
    exp = np.broadcast_to(np.asarray(expected_rgba), img.shape) if np.ndim(expected_rgba) == 1 else expected_rgba
    diff = np.abs(img.astype(int) - np.asarray(exp, dtype=int))
    if mask is not None:
        diff = diff[mask]
    assert diff.max() <= tol, f"pixels off by up to {diff.max()}:\n{img[..., :3]}\nexpected\n{exp}"


def screen_to_ndc(x, y, w=W, h=H):
    """D3D screen space (pixel centres on integers, y down) to NDC."""
    return [2.0 * x / w - 1.0, 1.0 - 2.0 * y / h]


def ndc_of_pixel(row, col, w=W, h=H):
    """The NDC position D3D samples for pixel (row, col): its centre, on integer screen coordinates."""
    return 2.0 * col / w - 1.0, 1.0 - 2.0 * row / h


def inside_mask(tri_screen, w=W, h=H, margin=0.25):
    """Pixels whose D3D centre lies inside the screen-space triangle by at least `margin` pixels
    (either winding)."""
    (x0, y0), (x1, y1), (x2, y2) = tri_screen
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)

    def edge(ax, ay, bx, by):
        d = np.hypot(bx - ax, by - ay)
        return ((bx - ax) * (ys - ay) - (by - ay) * (xs - ax)) / d
    area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    e = np.stack([edge(x0, y0, x1, y1), edge(x1, y1, x2, y2), edge(x2, y2, x0, y0)]) * np.sign(area)
    return np.all(e > margin, axis=0)      # a negative margin dilates the triangle


# --- light types ---------------------------------------------------------------------------------------

def test_directional_light_shines_along_minus_direction(gl):
    # Direction (1, -2, 2) has length 3, so L = -Direction/3 = (-1, 2, -2)/3. N·L for each normal:
    normals = [FACE, [0, 1, 0], [-1, 0, 0], [1, 0, 0], [0, 0, 1], [0, -0.6, -0.8]]
    n_dot_l = [2 / 3, 2 / 3, 1 / 3, 0.0, 0.0, (-1.2 + 1.6) / 3]
    light = {"type": "directional", "diffuse": [0.9, 0.6, 0.3, 1.0], "direction": [1.0, -2.0, 2.0]}
    mat = {"diffuse": [1.0, 0.5, 1.0, 0.6]}
    s = scene(points([[0.1 * i, 0.2, Z] for i in range(6)], normals), [light], mat)
    c0, c1 = gl.colors(s)
    ld_cd = np.array([0.9 * 1.0, 0.6 * 0.5, 0.3 * 1.0])
    expected = np.array([[*(ld_cd * k), 0.6] for k in n_dot_l])
    np.testing.assert_allclose(c0, expected, atol=ATOL)
    np.testing.assert_allclose(c1, 0.0, atol=ATOL)
    # the same light on a full-screen quad facing the eye: (0.6, 0.2, 0.2), alpha = material diffuse alpha
    img = gl.render(scene(quad(FACE), [light], mat))
    assert_pixels(img, (153, 51, 51, 153))


def _rot_y(a):
    """D3DXMatrixRotationY (row vectors)."""
    c, s_ = math.cos(a), math.sin(a)
    return np.array([[c, 0, -s_, 0], [0, 1, 0, 0], [s_, 0, c, 0], [0, 0, 0, 1]])


def test_lights_are_moved_into_view_space_by_view(gl):
    # View: a quarter turn about y plus a translation. In world space the directional light shines along
    # -x (L = +x) and the point light sits 2 units from the vertex along the normal, so N·L = 1 for the
    # first vertex; the view must carry the lights along with the geometry (direction w=0, position w=1).
    view = _rot_y(math.pi / 2)
    view[3, :3] = (5.0, -3.0, 2.0)
    transform = {"view": view.tolist()}
    lights = [{"type": "directional", "diffuse": [0.5, 0.0, 0.0, 1.0], "direction": [-1.0, 0.0, 0.0]},
              {"type": "point", "diffuse": [0.0, 1.0, 0.0, 1.0], "position": [0.0, 0.0, 0.0],
               "range": 100.0, "attenuation2": 1.0}]
    positions = [[2.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]]
    normals = [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]
    s = scene(points(positions, normals), lights, {"diffuse": [1.0, 1.0, 1.0, 1.0]}, transform=transform)
    c0, _ = gl.colors(s)
    # vertex 0: N=-x: directional N·L = -1 -> 0; point L = -x, N·L = 1, d = 2, Atten = 1/(a2 d^2) = 1/4
    # vertex 1: N=+x: directional N·L = 1 -> 0.5; point N·L = -1 -> 0
    # vertex 2: N=-z at (0,0,2): point L = -z, N·L = 1, Atten 1/4; directional N·L = 0
    np.testing.assert_allclose(c0[:3], [[0.0, 0.25, 0, 1], [0.5, 0.0, 0, 1], [0.0, 0.25, 0, 1]], atol=ATOL)


def test_default_light_is_directional_white_along_plus_z(gl):
    # [[light]] with no fields = LightEnable on a never-set index: directional, diffuse (1,1,1,0),
    # direction (0,0,1) (so L = (0,0,-1)), no specular, no ambient.
    mat = {"diffuse": [0.2, 0.4, 0.6, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0], "specular": [1, 1, 1, 1]}
    s = scene(points([[0, 0, Z]] * 3, [FACE, [0, -0.6, -0.8], [0, 0, 1]]), [{}], mat,
              {"specularenable": True})
    assert s.enabled_lights[0].light == d3d.Light(type="directional", diffuse=(1.0, 1.0, 1.0, 0.0),
                                                  direction=(0.0, 0.0, 1.0))
    c0, c1 = gl.colors(s)
    cd = np.array([0.2, 0.4, 0.6])
    np.testing.assert_allclose(c0, [[*cd, 1.0], [*(cd * 0.8), 1.0], [0, 0, 0, 1.0]], atol=ATOL)
    np.testing.assert_allclose(c1[:, :3], 0.0, atol=ATOL)
    assert_pixels(gl.render(scene(quad(FACE), [{}], mat)), (51, 102, 153, 255))


def test_point_light_attenuation(gl):
    # Light at Lpos; each vertex at Lpos + offset. Atten = 1/(a0 + a1 d + a2 d^2), L = (Lpos - P)/d.
    lpos = np.array([1.0, 2.0, -1.0])
    a0, a1, a2 = 1.0, 0.5, 0.25
    offsets = [[0, 0, 1], [0, 0, 2], [0, 0, 4], [3, 0, 4], [0, 0, 3], [0, -4, 3]]
    normals = [FACE, FACE, FACE, FACE, [0, 0, 1], FACE]
    light = {"type": "point", "diffuse": [1.0, 0.8, 0.6, 1.0], "ambient": [0.2, 0.1, 0.05, 1.0],
             "position": lpos.tolist(), "range": 100.0,
             "attenuation0": a0, "attenuation1": a1, "attenuation2": a2}
    mat = {"diffuse": [0.5, 0.5, 0.5, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]}
    s = scene(points([lpos + o for o in offsets], normals), [light], mat)
    c0, _ = gl.colors(s)
    expected = []
    for o, n in zip(offsets, normals):
        d = float(np.linalg.norm(o))
        atten = 1.0 / (a0 + a1 * d + a2 * d * d)
        n_dot_l = max(float(np.dot(n, -np.asarray(o, float) / d)), 0.0)
        rgb = np.array([0.2, 0.1, 0.05]) * atten + 0.5 * np.array([1.0, 0.8, 0.6]) * n_dot_l * atten
        expected.append([*rgb, 1.0])
    # spot checks of the formula: d=2 -> Atten 1/3; (3,0,4): d=5, N·L=0.8, Atten 1/9.75
    assert math.isclose(expected[1][0], 0.2 / 3 + 0.5 / 3)
    assert math.isclose(expected[3][0], (0.2 + 0.5 * 0.8) / 9.75)
    np.testing.assert_allclose(c0, expected, atol=ATOL)


@pytest.mark.parametrize("kind", ["point", "spot"])
def test_range_is_a_hard_cut(gl, kind):
    # Range 5: a vertex at d = 4.99 is lit with the full 1/(a0...) attenuation (no fade towards the
    # edge), one at d = 5.01 gets nothing at all, ambient included.
    light = {"type": kind, "diffuse": [0.5, 0.5, 0.5, 1.0], "ambient": [0.25, 0.25, 0.25, 1.0],
             "position": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0], "range": 5.0, "attenuation0": 1.0,
             "theta": 2.0, "phi": 3.0}                # every vertex well inside the cone: Spot = 1
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]}
    u = np.array([0.0, 0.6, 0.8])          # vertices along a ray 36.9 degrees off the light's axis
    positions = [u * 4.99, u * 5.01, [0, 0, 4.99], [0, 0, 5.01], u * 4.99, u * 0.5]
    normals = [-u, -u, FACE, FACE, u, -u]
    c0, _ = gl.colors(scene(points(positions, normals), [light], mat))
    lit, amb_only = [0.75, 0.75, 0.75, 1.0], [0.25, 0.25, 0.25, 1.0]
    np.testing.assert_allclose(c0, [lit, [0, 0, 0, 1], lit, [0, 0, 0, 1], amb_only, lit], atol=ATOL)
    # the same vertex with an enormous range: identical, there is no fade inside the range
    far = dict(light, range=1000.0)
    c0_far, _ = gl.colors(scene(points(positions, normals), [far], mat))
    np.testing.assert_allclose(c0_far[[0, 2, 4, 5]], c0[[0, 2, 4, 5]], atol=ATOL)


def spot_factor(rho, theta, phi, falloff):
    """D3D9's spot factor, written out from the spec (full cone angles)."""
    ct, cp = math.cos(theta / 2), math.cos(phi / 2)
    if rho > ct:
        return 1.0
    if rho <= cp:
        return 0.0
    return ((rho - cp) / (ct - cp)) ** falloff


@pytest.mark.parametrize("falloff", [1.0, 2.0, 0.5])
def test_spot_cone(gl, falloff):
    theta, phi = 0.4, 0.8                     # half angles 0.2 and 0.4 rad
    alphas = [0.0, 0.1, 0.25, 0.3, 0.35, 0.5]  # angle of each vertex off the spot's axis
    # vertices 2 units from the light, normals pointing back at it (N·L = 1), Atten = 1/a0 = 1
    dirs = [np.array([math.sin(a), 0.0, math.cos(a)]) for a in alphas]
    light = {"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.1, 0.1, 0.1, 1.0],
             "position": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 2.0],  # not unit: normalized by D3D
             "range": 10.0, "attenuation0": 1.0, "theta": theta, "phi": phi, "falloff": falloff}
    mat = {"diffuse": [0.5, 0.5, 0.5, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]}
    c0, _ = gl.colors(scene(points([2 * d for d in dirs], [-d for d in dirs]), [light], mat))
    spot = [spot_factor(math.cos(a), theta, phi, falloff) for a in alphas]
    assert spot[0] == spot[1] == 1.0 and spot[5] == 0.0 and 0.0 < spot[3] < 1.0
    expected = [[0.6 * f, 0.6 * f, 0.6 * f, 1.0] for f in spot]   # (La + Cd·Ld) · Spot
    np.testing.assert_allclose(c0, expected, atol=1e-5)


def test_spot_with_theta_equal_phi_is_a_hard_edge(gl):
    light = {"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "position": [0.0, 0.0, 0.0],
             "direction": [0.0, 0.0, 1.0], "range": 10.0, "attenuation0": 1.0, "theta": 0.6, "phi": 0.6,
             "falloff": 1.0}
    alphas = [0.0, 0.29, 0.31]   # half angle 0.3
    dirs = [np.array([0.0, math.sin(a), math.cos(a)]) for a in alphas]
    c0, _ = gl.colors(scene(points([d for d in dirs], [-d for d in dirs]), [light],
                            {"diffuse": [1.0, 1.0, 1.0, 1.0]}))
    np.testing.assert_allclose(c0, [[1, 1, 1, 1], [1, 1, 1, 1], [0, 0, 0, 1]], atol=ATOL)


def test_eight_lights_of_every_type_are_summed(gl):
    # Light k adds 2^k/512 to red, so any light lost or counted twice changes the sum (255/512).
    # Indices are sparse and a disabled light sits among them: it must not count.
    types = ["directional", "point", "spot"] * 3
    lights = []
    for k, (index, t) in enumerate(zip([0, 2, 3, 5, 8, 13, 21, 34], types)):
        lights.append({"index": index, "type": t, "diffuse": [2.0 ** k / 512, 0.0, 0.0, 1.0],
                       "position": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0], "range": 10.0,
                       "attenuation0": 1.0, "theta": 0.5, "phi": 1.0, "falloff": 1.0})
    lights.append({"index": 1, "enabled": False, "type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0],
                   "direction": [0.0, 0.0, 1.0]})
    s = scene(points([[0, 0, 1.0]], [FACE]), lights, {"diffuse": [1.0, 1.0, 1.0, 1.0]})
    assert len(s.enabled_lights) == 8
    c0, _ = gl.colors(s)
    np.testing.assert_allclose(c0[0], [255 / 512, 0.0, 0.0, 1.0], atol=ATOL)


def test_more_than_eight_enabled_lights_are_refused():
    nine = [{}] * 9
    with pytest.raises(SceneError, match="9 lights enabled"):
        scene(quad(FACE), nine)
    # nine lights of which only eight are enabled are fine
    s = scene(quad(FACE), [{}] * 8 + [{"enabled": False}])
    assert len(s.enabled_lights) == 8


# --- material, ambient, emissive -----------------------------------------------------------------------

def test_material_ambient_emissive_and_specular_equation(gl):
    # L = (0,0,-1); N = (0,-0.6,-0.8): N·L = 0.8. LOCALVIEWER FALSE: H = normalize(L + (0,0,-1)) =
    # (0,0,-1), N·H = 0.8, Power 2 -> 0.64.
    # colour0 = Ce + Ca·Ga + Ca·La + Cd·Ld·(N·L); colour1 = Cs·Ls·(N·H)^P; alpha = Cd.a
    Ld, Ls, La = np.array([0.5, 0.25, 0.125]), np.array([0.5, 1.0, 0.25]), np.array([0.1, 0.2, 0.3])
    Cd, Ca, Cs, Ce = (np.array([0.4, 0.6, 0.8]), np.array([0.5, 0.25, 1.0]), np.array([1.0, 0.5, 0.25]),
                      np.array([0.05, 0.1, 0.0]))
    Ga = np.array([0x40, 0x20, 0x10]) / 255.0          # D3DRS_AMBIENT 0x00402010
    light = {"type": "directional", "diffuse": [*Ld, 1.0], "specular": [*Ls, 1.0], "ambient": [*La, 1.0],
             "direction": [0.0, 0.0, 1.0]}
    mat = {"diffuse": [*Cd, 0.5], "ambient": [*Ca, 1.0], "specular": [*Cs, 1.0], "emissive": [*Ce, 1.0],
           "power": 2.0}
    state = {"ambient": 0x00402010, "specularenable": True, "localviewer": False}
    n = [0.0, -0.6, -0.8]
    c0, c1 = gl.colors(scene(points([[0.3, -0.2, Z]], [n]), [light], mat, state))
    col0 = Ce + Ca * Ga + Ca * La + Cd * Ld * 0.8
    col1 = Cs * Ls * 0.64
    np.testing.assert_allclose(c0[0], [*col0, 0.5], atol=ATOL)
    np.testing.assert_allclose(c1[0, :3], col1, atol=ATOL)
    img = gl.render(scene(quad(n), [light], mat, state))
    assert_pixels(img, [*byte(col0 + col1), 128])
    # SPECULARENABLE off: the specular term is gone from the pixels
    img = gl.render(scene(quad(n), [light], mat, dict(state, specularenable=False)))
    assert_pixels(img, [*byte(col0), 128])


def test_no_lights_gives_emissive_plus_global_ambient(gl):
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.5, 1.0, 0.25, 1.0], "emissive": [0.1, 0.2, 0.3, 0.0]}
    state = {"ambient": 0x00FF8040}
    expected = np.array([0.1, 0.2, 0.3]) + np.array([0.5, 1.0, 0.25]) * np.array([255, 128, 64]) / 255
    c0, c1 = gl.colors(scene(points([[0, 0, Z]], [FACE]), [], mat, state))
    np.testing.assert_allclose(c0[0], [*expected, 1.0], atol=ATOL)
    assert_pixels(gl.render(scene(quad(FACE), [], mat, state)), [*byte(expected), 255])


def test_default_material_is_black(gl):
    # No [material]: all zeros, so lit geometry is black, alpha 0 included (Cd.a = 0)
    c0, _ = gl.colors(scene(points([[0, 0, Z]], [FACE]), [{}]))
    np.testing.assert_allclose(c0[0], 0.0, atol=ATOL)


# Colour sources. One light straight on (N·L = 1, N·H = 1 with LOCALVIEWER FALSE, Power 0 -> 1):
# colour0 = Ce + Ca·(Ga + La) + Cd·Ld, colour1 = Cs·Ls; each source picks material, COLOR1 or COLOR2.
SRC_MAT = {"diffuse": (0.1, 0.2, 0.3, 0.4), "ambient": (0.3, 0.1, 0.2, 0.6),
           "specular": (0.2, 0.3, 0.1, 0.7), "emissive": (0.05, 0.1, 0.15, 0.8)}
VDIFFUSE, VSPECULAR = 0x80336699, 0x40CC8844
SRC_LIGHT = {"type": "directional", "diffuse": [0.25, 0.25, 0.25, 1.0], "ambient": [0.125, 0.125, 0.125, 1.0],
             "specular": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
SRC_GA = 0x00101010


def expected_sources(sources, has_diffuse, has_specular, colorvertex):
    def pick(which):
        src = sources[which]
        if colorvertex and src == "color1" and has_diffuse:
            return d3dcolor(VDIFFUSE)
        if colorvertex and src == "color2" and has_specular:
            return d3dcolor(VSPECULAR)
        return np.array(SRC_MAT[which])         # the fall-back: the material
    Cd, Cs, Ca, Ce = (pick(w) for w in ("diffuse", "specular", "ambient", "emissive"))
    ga = 0x10 / 255
    rgb0 = Ce[:3] + Ca[:3] * (ga + 0.125) + Cd[:3] * 0.25
    return np.clip([*rgb0, Cd[3]], 0, 1), np.clip(Cs[:3] * 1.0, 0, 1)


SOURCE_CASES = [(w, s) for w in ("diffuse", "specular", "ambient", "emissive")
                for s in ("material", "color1", "color2")]


@pytest.mark.parametrize("colorvertex", [True, False], ids=["colorvertex", "nocolorvertex"])
@pytest.mark.parametrize("fvf", ["diffuse|specular", "diffuse", "specular", "none"])
def test_material_sources_and_fallback(gl, fvf, colorvertex):
    has_d, has_s = "diffuse" in fvf, "specular" in fvf
    d = points([[0, 0, Z]], [FACE], diffuse=[VDIFFUSE] if has_d else None,
               specular=[VSPECULAR] if has_s else None)
    cases = SOURCE_CASES + [("all", None)]
    for which, src in cases:
        if which == "all":     # every source moved off the material at once, crossed over
            sources = {"diffuse": "color2", "specular": "color1", "ambient": "color1", "emissive": "color2"}
        else:
            sources = {w: "material" for w in ("diffuse", "specular", "ambient", "emissive")}
            sources[which] = src
        state = {f"{w}materialsource": v for w, v in sources.items()}
        state.update(colorvertex=colorvertex, specularenable=True, localviewer=False, ambient=SRC_GA)
        mat = {k: list(v) for k, v in SRC_MAT.items()}
        c0, c1 = gl.colors(scene(d, [SRC_LIGHT], mat, state))
        e0, e1 = expected_sources(sources, has_d, has_s, colorvertex)
        np.testing.assert_allclose(c0[0], e0, atol=ATOL, err_msg=f"{sources} colour0")
        np.testing.assert_allclose(c1[0, :3], e1, atol=ATOL, err_msg=f"{sources} colour1")


def test_default_sources_take_vertex_diffuse_and_specular(gl):
    # Defaults: DIFFUSEMATERIALSOURCE COLOR1, SPECULARMATERIALSOURCE COLOR2, the others MATERIAL
    d = points([[0, 0, Z]], [FACE], diffuse=[VDIFFUSE], specular=[VSPECULAR])
    mat = {k: list(v) for k, v in SRC_MAT.items()}
    c0, c1 = gl.colors(scene(d, [SRC_LIGHT], mat, {"specularenable": True, "localviewer": False,
                                                  "ambient": SRC_GA}))
    e0, e1 = expected_sources({"diffuse": "color1", "specular": "color2", "ambient": "material",
                               "emissive": "material"}, True, True, True)
    np.testing.assert_allclose(c0[0], e0, atol=ATOL)
    np.testing.assert_allclose(c1[0, :3], e1, atol=ATOL)


# --- LIGHTING, SPECULARENABLE, LOCALVIEWER, specular models --------------------------------------------

@pytest.mark.parametrize("fvf", ["xyz|diffuse|specular", "xyz|normal|diffuse", "xyz|normal", "xyz|specular"])
def test_lighting_off_passes_vertex_colours(gl, fvf):
    has_n, has_d, has_s = "normal" in fvf, "diffuse" in fvf, "specular" in fvf
    vd, vs = 0xC0102030, 0x00203040
    lights = [{}]
    mat = {"diffuse": [0.0, 1.0, 0.0, 1.0], "emissive": [1.0, 0.0, 0.0, 1.0]}   # all ignored
    q = quad(FACE if has_n else None, vd if has_d else None, vs if has_s else None)
    c0_exp = d3dcolor(vd) if has_d else np.ones(4)                 # white when the format has none
    c1_exp = d3dcolor(vs) if has_s else np.zeros(4)
    for spec in (False, True):
        s = scene(q, lights, mat, {"lighting": False, "specularenable": spec})
        c0, c1 = gl.colors(s)
        np.testing.assert_allclose(c0, [c0_exp] * 4, atol=ATOL)
        np.testing.assert_allclose(c1, [c1_exp] * 4, atol=ATOL)
        rgb = c0_exp[:3] + (c1_exp[:3] if spec else 0.0)
        assert_pixels(gl.render(s), [*byte(rgb), byte(c0_exp[3])], tol=0)


def test_specularenable_adds_specular_after_diffuse_rgb_only(gl):
    # colour0 = Cd(vertex)·Ld = (0.8, 0.4, 0.2) alpha 0x80; colour1 = Cs·Ls = (0.5, 0.5, 0.5), whose
    # red overshoots 1 and saturates after the add. Alpha stays colour0's.
    light = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "specular": [0.5, 0.5, 0.5, 1.0],
             "direction": [0.0, 0.0, 1.0]}
    mat = {"specular": [1.0, 1.0, 1.0, 1.0], "power": 10.0}
    vd, vs = 0x80CC6633, 0xFF204080   # the vertex specular is not a source here (SPECULARMATERIALSOURCE=material)
    q = quad(FACE, vd, vs)
    base = {"localviewer": False, "specularmaterialsource": "material"}
    s_off = scene(q, [light], mat, base)
    s_on = scene(q, [light], mat, dict(base, specularenable=True))
    c0_off, c1_off = gl.colors(s_off)
    c0_on, c1_on = gl.colors(s_on)
    np.testing.assert_allclose(c0_on, [[0.8, 0.4, 0.2, 0x80 / 255]] * 4, atol=ATOL)
    np.testing.assert_allclose(c0_off, c0_on, atol=ATOL)
    np.testing.assert_allclose(c1_on[:, :3], [[0.5, 0.5, 0.5]] * 4, atol=ATOL)
    # SPECULARENABLE FALSE: colour1 is the vertex's own specular, unlit, and is not added
    np.testing.assert_allclose(c1_off, [d3dcolor(vs)] * 4, atol=ATOL)
    assert_pixels(gl.render(s_off), (204, 102, 51, 128))
    assert_pixels(gl.render(s_on), (255, byte(0.4 + 0.5), byte(0.2 + 0.5), 128))


def halfway_factor(N, L, P, power, localviewer):
    """(N·H)^Power with D3D9's halfway vector; 0 unless N·L > 0 and N·H > 0; Power 0 gives 1."""
    N, L, P = (np.asarray(v, dtype=np.float64) for v in (N, L, P))
    if not np.dot(N, L) > 0:
        return 0.0
    E = -unit(P) if localviewer else np.array([0.0, 0.0, -1.0])
    Hv = unit(L + E)
    nh = float(np.dot(N, Hv))
    if not nh > 0:
        return 0.0
    return 1.0 if power == 0 else nh ** power


def reflect_factor(N, L, P, power, localviewer):
    """The lecture's (E·R)^Power with R = 2(N·L)N - L; 0 unless N·L > 0 and E·R > 0."""
    N, L, P = (np.asarray(v, dtype=np.float64) for v in (N, L, P))
    nl = float(np.dot(N, L))
    if not nl > 0:
        return 0.0
    E = -unit(P) if localviewer else np.array([0.0, 0.0, -1.0])
    R = 2 * nl * N - L
    er = float(np.dot(E, R))
    if not er > 0:
        return 0.0
    return 1.0 if power == 0 else er ** power


SPEC_POSITIONS = [[1.0, 0.0, 1.0], [0.0, 0.0, 2.0], [-2.0, 1.0, 1.5], [0.5, -0.5, 0.3]]


@pytest.mark.parametrize("localviewer", [True, False], ids=["localviewer", "nonlocal"])
@pytest.mark.parametrize("model", ["halfway", "reflect"])
def test_specular_models_and_localviewer(gl, model, localviewer):
    L = np.array([0.6, 0.0, -0.8])                       # directional light, Direction = -L
    light = {"type": "directional", "specular": [1.0, 1.0, 1.0, 1.0], "direction": (-L).tolist()}
    power = 3.0
    mat = {"specular": [1.0, 0.5, 0.25, 1.0], "power": power}
    state = {"specularenable": True, "specular_model": model, "localviewer": localviewer}
    N = [0.0, 0.0, -1.0]
    _, c1 = gl.colors(scene(points(SPEC_POSITIONS, [N] * 4), [light], mat, state))
    f = halfway_factor if model == "halfway" else reflect_factor
    factors = np.array([f(N, L, P, power, localviewer) for P in SPEC_POSITIONS])
    # hand-checked values: nonlocal halfway (N·H)^3 = (1.8/sqrt(3.6))^3 = 0.8538, reflect (E·R)^3 = 0.8^3
    if not localviewer:
        assert math.isclose(factors[0], (1.8 / math.sqrt(3.6)) ** 3 if model == "halfway" else 0.512)
    np.testing.assert_allclose(c1[:4, :3], factors[:, None] * [1.0, 0.5, 0.25], atol=1e-5)


def test_halfway_and_reflect_differ_at_the_test_positions():
    """The specular-model test above can tell the two models (and local/non-local) apart."""
    L, N = np.array([0.6, 0.0, -0.8]), np.array([0.0, 0.0, -1.0])
    f = {(m, lv): np.array([fn(N, L, P, 3, lv) for P in SPEC_POSITIONS])
         for m, fn in (("halfway", halfway_factor), ("reflect", reflect_factor)) for lv in (True, False)}
    keys = list(f)
    for i, a in enumerate(keys):
        for b in keys[i + 1:]:
            assert np.abs(f[a] - f[b]).max() > 0.1, (a, b)


def test_localviewer_changes_the_highlight(gl):
    # P = (1,0,1), N = L = view axis: non-local H = (0,0,-1) -> factor 1; local E = -P/|P|, H at
    # 22.5 degrees from N -> cos(22.5°)^4 = 0.7286
    light = {"type": "directional", "specular": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
    mat = {"specular": [1.0, 1.0, 1.0, 1.0], "power": 4.0}
    d = points([[1.0, 0.0, 1.0]], [FACE])
    _, local = gl.colors(scene(d, [light], mat, {"specularenable": True}))
    _, nonlocal_ = gl.colors(scene(d, [light], mat, {"specularenable": True, "localviewer": False}))
    np.testing.assert_allclose(local[0, :3], math.cos(math.pi / 8) ** 4, atol=1e-5)
    np.testing.assert_allclose(nonlocal_[0, :3], 1.0, atol=1e-5)


def test_power_zero_gives_factor_one_only_where_lit(gl):
    light = {"type": "directional", "specular": [0.5, 0.25, 1.0, 1.0], "direction": [-0.6, 0.0, 0.8]}
    mat = {"specular": [1.0, 1.0, 1.0, 1.0], "power": 0.0}
    # vertex 0: N·L = 0.8, N·H > 0 -> 1; vertex 1: facing away, N·L < 0 -> 0;
    # vertex 2: behind the eye (P = (0,0,-1), E = +z) so that N·L > 0 but N·H < 0 -> 0, not 0^0 = 1
    positions = [[0.2, 0.1, 1.0], [0.2, 0.1, 1.0], [0.0, 0.0, -1.0]]
    normals = [FACE, [0.0, 0.0, 1.0], FACE]
    L = unit([0.6, 0.0, -0.8])
    assert halfway_factor(FACE, L, positions[2], 0, True) == 0.0
    _, c1 = gl.colors(scene(points(positions, normals), [light], mat, {"specularenable": True}))
    np.testing.assert_allclose(c1[:3, :3], [[0.5, 0.25, 1.0], [0, 0, 0], [0, 0, 0]], atol=ATOL)


# --- normals -------------------------------------------------------------------------------------------

def test_normalizenormals(gl):
    light = {"type": "directional", "diffuse": [0.3, 0.3, 0.3, 1.0], "ambient": [0.1, 0.2, 0.3, 1.0],
             "specular": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0], "specular": [1, 1, 1, 1],
           "power": 2.0}
    normals = [[0, 0, -2.0], [0, 0, -0.5], [0, 0, 0], [0, 0, 0], [0, 0, -1.0], [0, 0, -1.0]]
    d = points([[0.0, 0.0, Z]] * 6, normals)
    amb = np.array([0.1, 0.2, 0.3])
    for on, scale in ((False, [2.0, 0.5, 0.0]), (True, [1.0, 1.0, 0.0])):
        c0, c1 = gl.colors(scene(d, [light], mat, {"normalizenormals": on, "specularenable": True,
                                                   "localviewer": False}))
        # unnormalised N·L scales the diffuse; a zero normal stays zero (ambient only, no NaN)
        for i, k in enumerate(scale):
            np.testing.assert_allclose(c0[i], [*np.clip(amb + 0.3 * k, 0, 1), 1.0], atol=ATOL)
        # specular: N·H = |N| for these normals, (N·H)^2 saturated; zero normal: none
        np.testing.assert_allclose(c1[:3, :3], np.clip(np.array(scale) ** 2, 0, 1)[:, None] * [1, 1, 1],
                                   atol=ATOL)


def test_no_normal_in_fvf_lights_ambient_and_emissive_only(gl):
    light = {"type": "point", "diffuse": [1.0, 1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0, 1.0],
             "ambient": [0.2, 0.3, 0.4, 1.0], "position": [0.0, 0.0, 0.0], "range": 10.0,
             "attenuation0": 0.5}                      # Atten = 2: ambient = La·2
    mat = {"diffuse": [1.0, 1.0, 1.0, 0.75], "ambient": [1.0, 0.5, 0.25, 1.0], "specular": [1, 1, 1, 1],
           "emissive": [0.1, 0.1, 0.1, 0.0], "power": 0.0}
    for normalize in (False, True):
        s = scene(points([[0.0, 0.0, 1.0]]), [light], mat, {"specularenable": True,
                                                           "normalizenormals": normalize})
        c0, c1 = gl.colors(s)
        rgb = 0.1 + np.array([1.0, 0.5, 0.25]) * np.array([0.2, 0.3, 0.4]) * 2.0
        np.testing.assert_allclose(c0[0], [*rgb, 0.75], atol=ATOL)
        np.testing.assert_allclose(c1[0, :3], 0.0, atol=ATOL)


def test_normals_use_the_inverse_transpose_of_world_view(gl):
    # World scales x by 2. A normal (1,1,0)/√2 of a surface in object space belongs, after the scale,
    # to a surface whose normal is n·(M^-1)^T = (0.5, 1, 0)/√2, not n·M = (2, 1, 0)/√2.
    # Light from +y (L = (0,1,0)):
    #   NORMALIZENORMALS TRUE:  N·L = 1/sqrt(1.25) = 0.8944  (n·M would give 0.4472)
    #   NORMALIZENORMALS FALSE: N·L = 1/√2 = 0.7071           (n·M would give 0.7071 too, so also check x)
    world = np.diag([2.0, 1.0, 1.0, 1.0])
    world[3, :3] = (0.0, 0.0, 0.5)
    light = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, -1.0, 0.0]}
    light_x = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": [-1.0, 0.0, 0.0]}
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0]}
    n = (np.array([1.0, 1.0, 0.0]) / math.sqrt(2)).tolist()
    d = points([[0.0, 0.0, 0.0]], [n])
    for normalize, want_y, want_x in ((True, 1 / math.sqrt(1.25), 0.5 / math.sqrt(1.25)),
                                      (False, 1 / math.sqrt(2), 0.5 / math.sqrt(2))):
        st = {"normalizenormals": normalize}
        c0, _ = gl.colors(scene(d, [light], mat, st, transform={"world": world.tolist()}))
        np.testing.assert_allclose(c0[0, :3], want_y, atol=ATOL)
        c0, _ = gl.colors(scene(d, [light_x], mat, st, transform={"world": world.tolist()}))
        np.testing.assert_allclose(c0[0, :3], want_x, atol=ATOL)


def test_normal_matrix_general_world_and_view(gl):
    # A rotated, non-uniformly scaled, translated World and a rotating View: N = n·inverse-transpose
    # of (World·View)'s 3x3, normalised; compared through a directional light in view space.
    a = 0.5
    rz = np.array([[math.cos(a), math.sin(a), 0, 0], [-math.sin(a), math.cos(a), 0, 0], [0, 0, 1, 0],
                   [0, 0, 0, 1]])
    world = np.diag([3.0, 0.5, 1.5, 1.0]) @ rz
    world[3, :3] = (1.0, 2.0, 3.0)
    view = _rot_y(0.3)
    normals = [unit(v) for v in ([1, 1, 0], [0, 1, 1], [1, -2, 0.5], [-1, 0.2, -1], [0.3, 0.3, -1],
                                 [0, 0, 1])]
    Ldir_world = np.array([-0.2, -1.0, 0.3])
    light = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": Ldir_world.tolist()}
    s = scene(points([[0, 0, 0]] * 6, normals), [light], {"diffuse": [1.0, 1.0, 1.0, 1.0]},
              {"normalizenormals": True}, transform={"world": world.tolist(), "view": view.tolist()})
    c0, _ = gl.colors(s)
    wv = world @ view
    nmat = np.linalg.inv(wv[:3, :3]).T
    L = -unit(Ldir_world @ view[:3, :3])
    want = [max(float(unit(n @ nmat) @ L), 0.0) for n in normals]
    assert max(want) > 0.3 and min(want) == 0.0
    np.testing.assert_allclose(c0[:, 0], want, atol=1e-5)


def test_singular_world_falls_back_to_the_matrix_itself(gl):
    # World flattens z (singular): N = n·(World·View) = (0.6, 0, -0.8)·diag(2,1,0) = (1.2, 0, 0)
    world = np.diag([2.0, 1.0, 0.0, 1.0])
    world[3, 2] = 0.5
    light = {"type": "directional", "diffuse": [0.5, 0.25, 0.125, 1.0], "direction": [-1.0, 0.0, 0.0]}
    s = scene(points([[0.1, 0.1, 0.7]], [[0.6, 0.0, -0.8]]), [light], {"diffuse": [1.0, 1.0, 1.0, 1.0]},
              transform={"world": world.tolist()})
    c0, _ = gl.colors(s)
    np.testing.assert_allclose(c0[0], [0.6, 0.3, 0.15, 1.0], atol=ATOL)


# --- saturation before interpolation -------------------------------------------------------------------

@pytest.mark.parametrize("diffuses", [[2.0], [0.8, 0.8]], ids=["one-light-2.0", "two-lights-1.6"])
def test_vertex_colours_saturate_before_interpolation(gl, diffuses):
    # Left vertices face the lights (sum 2.0 or 1.6 -> saturated 1.0), right vertices face away (0).
    # Gouraud interpolates the saturated values: pixel column j samples D3D x = j, so red = 1 - j/W,
    # not min(1, sum·(1 - j/W)).
    lights = [{"type": "directional", "diffuse": [k, k, k, 1.0], "direction": [0.0, 0.0, 1.0]}
              for k in diffuses]
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0]}
    normals = [FACE, FACE, [0, 0, 1], [0, 0, 1]]
    d = draw(QUAD, normals, indices=QUAD_INDICES)
    s = scene(d, lights, mat, size=(16, 4))
    c0, _ = gl.colors(s)
    np.testing.assert_allclose(c0, [[1, 1, 1, 1], [1, 1, 1, 1], [0, 0, 0, 1], [0, 0, 0, 1]], atol=ATOL)
    img = gl.render(s)
    want = byte(1.0 - np.arange(16) / 16.0)
    unsaturated = byte(sum(diffuses) * (1.0 - np.arange(16) / 16.0))
    for row in range(4):
        assert np.all(np.abs(img[row, :, 0].astype(int) - want) <= 1), (img[row, :, 0], want)
    assert np.abs(want - unsaturated).max() > 40         # the test tells the two apart
    assert img[0, 0, 0] == 255 and abs(int(img[0, 8, 0]) - 128) <= 1 and abs(int(img[0, 4, 0]) - 191) <= 1


# --- shade modes ---------------------------------------------------------------------------------------

COLORS = [0xFFFF0000, 0xFF00FF00, 0xFF0000FF, 0xFFFFFF00, 0xFF00FFFF, 0xFFFF00FF]


def rgb_of(dword):
    return tuple(int(b) for b in byte(d3dcolor(dword)[:3]))


def check_flat(img, tris_screen, provoking):
    for tri, dword in zip(tris_screen, provoking):
        m = inside_mask(tri)
        assert m.sum() >= 4, "test triangle too small"
        got = {tuple(int(c) for c in px[:3]) for px in img[m]}
        assert got == {rgb_of(dword)}, f"triangle {tri}: got {got}, want {rgb_of(dword)}"


def test_flat_trianglelist_takes_the_first_vertex(gl):
    # two triangles: upper-left and lower-right halves of the screen, six distinct colours
    scr = [[(0, 16), (0, 0), (16, 0)], [(0, 16), (16, 0), (16, 16)]]
    pos = [[*screen_to_ndc(*p), Z] for tri in scr for p in tri]
    s = scene(draw(pos, diffuse=COLORS), state={"lighting": False, "shademode": "flat", "cullmode": "none"})
    check_flat(gl.render(s), scr, [COLORS[0], COLORS[3]])


def test_flat_trianglestrip_takes_vertex_i(gl):
    # strip v0..v3: triangle 0 = (v0, v1, v2) -> colour of v0, triangle 1 = (v1, v2, v3) -> v1
    scr = [(0, 16), (0, 0), (16, 16), (16, 0)]
    pos = [[*screen_to_ndc(*p), Z] for p in scr]
    s = scene(draw(pos, diffuse=COLORS[:4], primitive="trianglestrip"),
              state={"lighting": False, "shademode": "flat", "cullmode": "none"})
    check_flat(gl.render(s), [scr[0:3], scr[1:4]], [COLORS[0], COLORS[1]])


def test_flat_trianglefan_takes_vertex_i_plus_1(gl):
    # fan around the centre: triangle i = (v0, v(i+1), v(i+2)) -> colour of v(i+1)
    scr = [(8, 8), (0, 16), (0, 0), (16, 0), (16, 16)]
    pos = [[*screen_to_ndc(*p), Z] for p in scr]
    s = scene(draw(pos, diffuse=COLORS[:5], primitive="trianglefan"),
              state={"lighting": False, "shademode": "flat", "cullmode": "none"})
    tris = [[scr[0], scr[i + 1], scr[i + 2]] for i in range(3)]
    check_flat(gl.render(s), tris, [COLORS[1], COLORS[2], COLORS[3]])


def test_flat_indexed_list_uses_the_first_index(gl):
    scr = [(0, 16), (0, 0), (16, 0), (16, 16)]
    pos = [[*screen_to_ndc(*p), Z] for p in scr]
    s = scene(draw(pos, diffuse=COLORS[:4], indices=[2, 0, 1, 3, 0, 2]),
              state={"lighting": False, "shademode": "flat", "cullmode": "none"})
    check_flat(gl.render(s), [[scr[2], scr[0], scr[1]], [scr[3], scr[0], scr[2]]], [COLORS[2], COLORS[3]])


def test_flat_lit_uses_the_first_vertex_lighting(gl):
    # each vertex of the triangle gets a different lit colour; the whole triangle shows vertex 0's
    scr = [(0, 16), (0, 0), (16, 0)]
    pos = [[*screen_to_ndc(*p), Z] for p in scr]
    normals = [[0, -0.6, -0.8], FACE, [0, 0, 1]]
    light = {"type": "directional", "diffuse": [1.0, 0.5, 0.25, 1.0], "direction": [0.0, 0.0, 1.0]}
    s = scene(draw(pos, normals), [light], {"diffuse": [1.0, 1.0, 1.0, 1.0]}, {"shademode": "flat"})
    img = gl.render(s)
    m = inside_mask(scr)
    assert_pixels(img, (byte(0.8), byte(0.4), byte(0.2), 255), tol=0, mask=m)


def test_gouraud_interpolates_linearly_on_screen(gl):
    # red 1 at the left edge, 0 at the right; green 1 at the top, 0 at the bottom (identity projection)
    d = draw(QUAD, diffuse=[0xFFFF0000, 0xFFFFFF00, 0xFF00FF00, 0xFF000000], indices=QUAD_INDICES)
    img = gl.render(scene(d, state={"lighting": False}))
    j = np.arange(W)
    i = np.arange(H)[:, None]
    want_r = np.broadcast_to(byte(1.0 - j / W), (H, W))
    want_g = np.broadcast_to(byte(1.0 - i / H), (H, W))   # row i samples D3D y = i: green 1 - i/H
    assert np.abs(img[..., 0].astype(int) - want_r).max() <= 1
    assert np.abs(img[..., 1].astype(int) - want_g).max() <= 1
    assert img[0, 0, 0] == 255          # pixel (0,0) samples the corner vertex exactly (half-pixel)


def test_gouraud_is_perspective_correct(gl):
    # A plane from z = 1 (left edge) to z = 3 (right edge) under a 90° projection: x_ndc = x/z.
    # Along it t runs 0..1 with x = -1 + 4t, z = 1 + 2t, so at screen s = x/z, t = (s + 1)/(4 - 2s);
    # red = 1 - t (perspective-correct), not 1 - (s + 1)/2 (screen-linear).
    proj = d3d.perspective_fov_lh(math.pi / 2, 1.0, 0.5, 10.0)
    pos = [[-1, -1, 1], [-1, 1, 1], [3, 3, 3], [3, -3, 3]]
    d = draw(pos, diffuse=[0xFFFF0000, 0xFFFF0000, 0xFF000000, 0xFF000000], indices=QUAD_INDICES)
    img = gl.render(scene(d, state={"lighting": False}, transform={"projection": proj.tolist()}))
    s_ = 2 * np.arange(W) / W - 1
    t = (s_ + 1) / (4 - 2 * s_)
    want = byte(1 - t)
    assert np.abs(img[H // 2, :, 0].astype(int) - want).max() <= 1, (img[H // 2, :, 0], want)
    assert np.abs(want - byte(1 - (s_ + 1) / 2)).max() > 40


def _lit_scene(shademode, size=(W, H)):
    light = {"type": "point", "diffuse": [1.0, 0.8, 0.6, 1.0], "specular": [1.0, 1.0, 1.0, 1.0],
             "ambient": [0.05, 0.05, 0.05, 1.0], "position": [0.3, -0.2, 0.1], "range": 10.0,
             "attenuation0": 0.5, "attenuation1": 0.5}
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0], "specular": [0.8, 0.8, 0.8, 1.0],
           "power": 8.0}
    normals = [unit([-0.3, -0.2, -1]).tolist(), unit([0.2, 0.4, -1]).tolist(), FACE, unit([0.5, 0, -1]).tolist()]
    d = draw(QUAD, normals, diffuse=[0xFFFF8040, 0xFF40FF80, 0xFF8040FF, 0xFFFFFFFF], indices=QUAD_INDICES)
    return scene(d, [light], mat, {"shademode": shademode, "specularenable": True}, size=size)


def test_phong_renders_exactly_like_gouraud(gl):
    gouraud = gl.render(_lit_scene("gouraud"))
    phong = gl.render(_lit_scene("phong"))
    assert np.array_equal(gouraud, phong)
    assert len({tuple(p) for p in gouraud.reshape(-1, 4)}) > 20   # a real gradient, not a flat colour


def test_perpixel_evaluates_the_equation_per_fragment(gl):
    # A point light just in front of the middle of a full-screen quad at z = 0.5 facing the eye. The
    # highlight (Power 30) sits in the middle, where no vertex is: Gouraud misses it, per-pixel lighting
    # has it. Expected per pixel from the pixel's interpolated view position P = (x_ndc, y_ndc, 0.5)
    # (identity transforms, so affine) and N = (0,0,-1):
    #   red = blue = Cs·Ls·(N·H)^30·Atten, green = Cd·Ld·(N·L)·Atten, Atten = 1/(1 + d^2)
    lpos = np.array([0.0, 0.0, 0.2])
    light = {"type": "point", "diffuse": [1.0, 1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0, 1.0],
             "position": lpos.tolist(), "range": 10.0, "attenuation0": 1.0, "attenuation2": 1.0}
    mat = {"diffuse": [0.0, 1.0, 0.0, 1.0], "specular": [1.0, 0.0, 1.0, 1.0], "power": 30.0}
    N = np.array(FACE)

    def lit(P):
        delta = lpos - P
        d = np.linalg.norm(delta)
        L = delta / d
        atten = 1.0 / (1.0 + d * d)
        spec = halfway_factor(N, L, P, 30.0, True) * atten
        return np.clip([spec, max(N @ L, 0.0) * atten, spec], 0, 1)

    img_pp = gl.render(scene(quad(FACE), [light], mat, {"shademode": "perpixel", "specularenable": True}))
    img_g = gl.render(scene(quad(FACE), [light], mat, {"shademode": "gouraud", "specularenable": True}))
    want = np.zeros((H, W, 3), dtype=int)
    for i in range(H):
        for j in range(W):
            want[i, j] = byte(lit(np.array([*ndc_of_pixel(i, j), Z])))
    assert np.abs(img_pp[..., :3].astype(int) - want).max() <= 2
    assert np.all(img_pp[..., 3] == 255)
    # the middle pixel samples P = (0, 0, 0.5) exactly: N·H = 1, Atten = 1/1.09
    assert abs(int(img_pp[H // 2, W // 2, 0]) - byte(1 / 1.09)) <= 1
    # no vertex sees the highlight: the corners' specular is ~0, and so is Gouraud's middle
    corner = lit(np.array([1.0, 1.0, Z]))
    assert corner[0] < 1e-6
    assert img_g[H // 2, W // 2, 0] <= 2 and img_pp[H // 2, W // 2, 0] - img_g[H // 2, W // 2, 0] > 200


def barycentric(tri_screen, x, y):
    (x0, y0), (x1, y1), (x2, y2) = tri_screen
    m = np.array([[x0, x1, x2], [y0, y1, y2], [1.0, 1.0, 1.0]])
    return np.linalg.solve(m, [x, y, 1.0])


def test_perpixel_interpolates_the_normal_and_renormalises_it(gl):
    # Vertex normals 106° apart, NORMALIZENORMALS TRUE, light straight on (L = (0,0,-1)). Per pixel:
    # N = normalize(Σ λi·Ni) with λ the pixel centre's barycentrics (affine: identity transforms), so
    # between the vertices N·L climbs towards 1; Gouraud interpolates the vertices' N·L = 0.6.
    scr = [(0, 16), (0, 0), (16, 0)]
    normals = np.array([[-0.8, 0.0, -0.6], [0.0, 0.8, -0.6], [0.8, 0.0, -0.6]])
    light = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0]}
    d = draw([[*screen_to_ndc(*p), Z] for p in scr], normals.tolist())
    img_pp = gl.render(scene(d, [light], mat, {"shademode": "perpixel", "normalizenormals": True}))
    img_g = gl.render(scene(d, [light], mat, {"normalizenormals": True}))
    m = inside_mask(scr)
    for i, j in zip(*np.nonzero(m)):
        lam = barycentric(scr, j, i)
        n = unit(lam @ normals)
        want = byte(max(float(n @ [0.0, 0.0, -1.0]), 0.0))
        assert abs(int(img_pp[i, j, 0]) - want) <= 1, (i, j, img_pp[i, j, 0], want)
        assert abs(int(img_g[i, j, 0]) - byte(0.6)) <= 1
    # pixel (7, 7), just inside the long edge halfway between vertices 0 and 2: N ~ (0, 0.1, -0.6)
    # renormalised, so per-pixel N·L is close to 1 while Gouraud stays at 0.6
    assert img_pp[7, 7, 0] > 240 and abs(int(img_g[7, 7, 0]) - 153) <= 1


# --- rasterization conventions -------------------------------------------------------------------------

def _tri_screen(pts, color=0xFFFFFFFF, z=Z, **extra):
    return draw([[*screen_to_ndc(*p), z] for p in pts], diffuse=[color] * len(pts), **extra)


CW_LEFT = [(1, 14), (1, 2), (7, 8)]      # clockwise on screen (y down), left half
CCW_RIGHT = [(9, 8), (15, 14), (15, 2)]  # counter-clockwise on screen, right half


@pytest.mark.parametrize("cullmode, cw_drawn, ccw_drawn", [("ccw", True, False), ("cw", False, True),
                                                            ("none", True, True)])
def test_cull_modes_follow_d3d_screen_winding(gl, cullmode, cw_drawn, ccw_drawn):
    s = scene([_tri_screen(CW_LEFT, 0xFFFF0000), _tri_screen(CCW_RIGHT, 0xFF00FF00)],
              state={"lighting": False, "cullmode": cullmode})
    img = gl.render(s)
    left, right = inside_mask(CW_LEFT), inside_mask(CCW_RIGHT)
    assert left.sum() > 4 and right.sum() > 4
    assert np.all(img[left][:, 0] == (255 if cw_drawn else 0))
    assert np.all(img[right][:, 1] == (255 if ccw_drawn else 0))
    # nothing well outside the two triangles
    outside = ~inside_mask(CW_LEFT, margin=-1.0) & ~inside_mask(CCW_RIGHT, margin=-1.0)
    assert outside.sum() > 50 and np.all(img[outside][:, :3] == 0)


def test_default_cull_keeps_clockwise_quad(gl):
    # The full-screen quad here is clockwise; the same quad wound the other way is culled by default
    s_cw = scene(draw(QUAD, diffuse=[0xFFFFFFFF] * 4, indices=QUAD_INDICES), state={"lighting": False})
    s_ccw = scene(draw(QUAD, diffuse=[0xFFFFFFFF] * 4, indices=[0, 2, 1, 0, 3, 2]), state={"lighting": False})
    assert np.all(gl.render(s_cw) == 255)
    assert_pixels(gl.render(s_ccw), OPAQUE_BLACK, tol=0)


ZFUNC_PASSES = {  # second draw at depth 0.3 / 0.5 / 0.7 over a first one at 0.5
    "never": (False, False, False), "less": (True, False, False), "equal": (False, True, False),
    "lessequal": (True, True, False), "greater": (False, False, True), "notequal": (True, False, True),
    "greaterequal": (False, True, True), "always": (True, True, True)}


@pytest.mark.parametrize("zfunc", list(ZFUNC_PASSES))
def test_zfunc(gl, zfunc):
    for z, passes in zip((0.3, 0.5, 0.7), ZFUNC_PASSES[zfunc]):
        first = quad(diffuse=0xFFFF0000, z=0.5)
        second = quad(diffuse=0xFF00FF00, z=z, render_state={"zfunc": zfunc})
        img = gl.render(scene([first, second], state={"lighting": False}))
        assert_pixels(img, (0, 255, 0, 255) if passes else (255, 0, 0, 255), tol=0)


def test_default_depth_test_is_lessequal_equal_depth_second_draw_wins(gl):
    first = quad(diffuse=0xFFFF0000)
    second = quad(diffuse=0xFF0000FF)
    assert_pixels(gl.render(scene([first, second], state={"lighting": False})), (0, 0, 255, 255), tol=0)
    behind = quad(diffuse=0xFF0000FF, z=0.6)
    assert_pixels(gl.render(scene([first, behind], state={"lighting": False})), (255, 0, 0, 255), tol=0)


def test_zwriteenable_false_leaves_the_depth_buffer(gl):
    # First draw at 0.5 without depth writes; a second draw at 0.7 (LESSEQUAL against the cleared 1.0)
    # still passes. With depth writes it is hidden.
    for zwrite, want in ((False, (0, 255, 0, 255)), (True, (255, 0, 0, 255))):
        first = quad(diffuse=0xFFFF0000, render_state={"zwriteenable": zwrite})
        second = quad(diffuse=0xFF00FF00, z=0.7)
        assert_pixels(gl.render(scene([first, second], state={"lighting": False})), want, tol=0)


def test_zenable_false_draws_over_everything(gl):
    first = quad(diffuse=0xFFFF0000, z=0.2)
    second = quad(diffuse=0xFF00FF00, z=0.9, render_state={"zenable": False})
    assert_pixels(gl.render(scene([first, second], state={"lighting": False})), (0, 255, 0, 255), tol=0)


def _coverage(gl, pts_list, size=(8, 8), colors=None):
    w, h = size
    draws = []
    for k, pts in enumerate(pts_list):
        pos = [[*screen_to_ndc(x, y, w, h), Z] for x, y in pts]
        c = (colors or [0xFFFFFFFF] * len(pts_list))[k]
        draws.append(draw(pos, diffuse=[c] * len(pos), indices=[0, 1, 2, 0, 2, 3] if len(pos) == 4 else None))
    img = gl.render(scene(draws, state={"lighting": False, "cullmode": "none"}, size=size))
    return img


def test_top_left_fill_rule_in_d3d_screen_space(gl):
    # A rectangle whose edges run exactly through pixel centres, screen x 2..5, y 1..4 (y down):
    # the top and left edges are in, the right and bottom edges out -> columns 2-4, rows 1-3.
    img = _coverage(gl, [[(2, 4), (2, 1), (5, 1), (5, 4)]])
    want = np.zeros((8, 8), dtype=bool)
    want[1:4, 2:5] = True
    assert np.array_equal(img[..., 0] > 0, want), img[..., 0]


def test_shared_diagonal_pixels_go_to_exactly_one_triangle(gl):
    # Upper-left and lower-right halves of the screen share the anti-diagonal x + y = 8, which runs
    # through pixel centres. It is a right/bottom edge of the upper-left triangle and a left/top edge of
    # the lower-right one, so those pixels belong to the lower-right triangle.
    ul = [(0, 8), (0, 0), (8, 0)]
    lr = [(0, 8), (8, 0), (8, 8)]
    w = h = 8
    # lower-right first: were the diagonal drawn by both, the upper-left (red, equal depth, LESSEQUAL)
    # would overwrite it
    draws = [draw([[*screen_to_ndc(x, y, w, h), Z] for x, y in tri], diffuse=[c] * 3)
             for tri, c in ((lr, 0xFF00FF00), (ul, 0xFFFF0000))]
    img = gl.render(scene(draws, state={"lighting": False}, size=(w, h)))
    ys, xs = np.mgrid[0:8, 0:8]
    assert np.array_equal(img[..., 0] == 255, xs + ys < 8)
    assert np.array_equal(img[..., 1] == 255, xs + ys >= 8)
    assert np.all((img[..., 0] == 255) ^ (img[..., 1] == 255))


def test_half_pixel_offset_moves_coverage(gl):
    # Edges a quarter pixel past the centres: D3D (centres on integers) covers columns 3-5, rows 2-4;
    # GL's own convention (centres at +0.5) would cover columns 2-4, rows 1-3.
    img = _coverage(gl, [[(2.25, 4.25), (2.25, 1.25), (5.25, 1.25), (5.25, 4.25)]])
    want = np.zeros((8, 8), dtype=bool)
    want[2:5, 3:6] = True
    assert np.array_equal(img[..., 0] > 0, want), img[..., 0]


@pytest.mark.parametrize("size", [(8, 8), (5, 3), (17, 9)])
def test_full_screen_quad_covers_exactly_every_pixel(gl, size):
    d = draw(QUAD, diffuse=[0xFFFFFFFF] * 4, indices=QUAD_INDICES)
    img = gl.render(scene(d, state={"lighting": False}, size=size))
    assert img.shape == (size[1], size[0], 4)
    assert np.all(img == 255)
    # and the quad over screen x 0..W-1 misses exactly the last column (its right edge is on centres)
    w, h = size
    pos = [[*screen_to_ndc(x, y, w, h), Z] for x, y in [(0, h), (0, 0), (w - 1, 0), (w - 1, h)]]
    img = gl.render(scene(draw(pos, diffuse=[0xFFFFFFFF] * 4, indices=QUAD_INDICES),
                          state={"lighting": False}, size=size))
    assert np.all(img[:, : w - 1, 0] == 255) and np.all(img[:, w - 1, 0] == 0)


def test_clear_colour_is_a_d3dcolor(gl):
    d = _tri_screen([(0, 1), (0, 0), (1, 0)])     # a tiny triangle in the top-left corner
    img = gl.render(scene(d, state={"lighting": False}, clear=0x80102030))
    assert tuple(img[8, 8]) == (0x10, 0x20, 0x30, 0x80)
