"""D3D9's fixed-function lighting, case by case, with the expected colours worked out by hand.

Each builder below sets up a small scene (identity transforms unless said: view space = the positions
as given) and writes down what docs/d3d9-lighting.md gives for it, with the arithmetic next
to the numbers. Nothing here calls the code under test.
"""
from __future__ import annotations

import math

import numpy as np

from cases import (FACE, H, QUAD, QUAD_INDICES, W, Z, Case, byte, d3dcolor, draw, expect, image, inside_mask,
                   on_screen, points, quad, rgba, scene, unit)

CASES: list = []


def case(name, sc, *vertices, **kw):
    CASES.append(Case(name, sc, tuple(vertices), **kw))


def rot_y(a):
    """D3DXMatrixRotationY (row vectors)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, -s, 0], [0, 1, 0, 0], [s, 0, c, 0], [0, 0, 0, 1.0]])


WHITE = {"diffuse": [1.0, 1.0, 1.0, 1.0]}


# --- light types -----------------------------------------------------------------------------------

def directional():
    # Direction (1, -2, 2) has length 3, so L = -Direction/3 = (-1, 2, -2)/3; N·L for each normal below.
    # colour0 = Ca·La + Cd·Ld·max(N·L, 0): the ambient term is not multiplied by N·L (the two normals
    # facing away keep it), alpha = Cd.a.
    normals = [FACE, [0, 1, 0], [-1, 0, 0], [1, 0, 0], [0, 0, 1], [0, -0.6, -0.8]]
    n_dot_l = [2 / 3, 2 / 3, 1 / 3, 0.0, 0.0, (-1.2 + 1.6) / 3]
    light = {"type": "directional", "diffuse": [0.9, 0.6, 0.3, 1.0], "ambient": [0.2, 0.1, 0.4, 1.0],
             "direction": [1.0, -2.0, 2.0]}
    mat = {"diffuse": [1.0, 0.5, 1.0, 0.6], "ambient": [0.5, 0.5, 0.5, 1.0]}
    ca_la = np.array([0.1, 0.05, 0.2])
    cd_ld = np.array([0.9, 0.3, 0.3])
    case("directional", scene(points([[0.1 * i, 0.2, Z] for i in range(6)], normals), [light], mat),
         expect(0, [rgba(ca_la + cd_ld * k, 0.6) for k in n_dot_l], [[0, 0, 0]] * 6, rows=range(6)))
    # the same light on a full-screen quad facing the eye: 0.1 + 0.9·2/3 = 0.7, 0.05 + 0.3·2/3 = 0.25, ...
    case("directional-pixels", scene(quad(FACE), [light], mat), pixels=[179, 64, 102, 153])


def lights_move_with_view():
    # View: a quarter turn about y plus a translation. In world space the directional light shines along
    # -x (L = +x) and the point light sits 2 units from the vertices along their normals; the view must
    # carry the lights along with the geometry (direction w = 0, position w = 1).
    view = rot_y(math.pi / 2)
    view[3, :3] = (5.0, -3.0, 2.0)
    lights = [{"type": "directional", "diffuse": [0.5, 0.0, 0.0, 1.0], "direction": [-1.0, 0.0, 0.0]},
              {"type": "point", "diffuse": [0.0, 1.0, 0.0, 1.0], "position": [0.0, 0.0, 0.0],
               "range": 100.0, "attenuation2": 1.0}]
    # vertex 0: N = -x: directional N·L = -1 -> 0; point L = -x, N·L = 1, d = 2, Atten = 1/(a2·d²) = 1/4
    # vertex 1: N = +x: directional N·L = 1 -> 0.5; point N·L = -1 -> 0
    # vertex 2: N = -z at (0, 0, 2): point L = -z, N·L = 1, Atten 1/4; directional N·L = 0
    sc = scene(points([[2.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]],
                      [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]), lights, WHITE,
               transform={"view": view.tolist()})
    case("lights-move-with-view", sc, expect(0, [[0.0, 0.25, 0, 1], [0.5, 0.0, 0, 1], [0.0, 0.25, 0, 1]]))


def default_light():
    # [[light]] with no fields = LightEnable on a never-set index: directional, diffuse (1,1,1,0),
    # direction (0,0,1) (L = (0,0,-1)), no specular, no ambient: colour0 = Cd·N·L, colour1 = 0.
    mat = {"diffuse": [0.2, 0.4, 0.6, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0], "specular": [1, 1, 1, 1]}
    cd = np.array([0.2, 0.4, 0.6])
    sc = scene(points([[0, 0, Z]] * 3, [FACE, [0, -0.6, -0.8], [0, 0, 1]]), [{}], mat, {"specularenable": True})
    case("default-light", sc, expect(0, [rgba(cd), rgba(cd * 0.8), [0, 0, 0, 1]], [[0, 0, 0]] * 3))
    case("default-light-pixels", scene(quad(FACE), [{}], mat), pixels=[51, 102, 153, 255])


def point_attenuation():
    # Light at Lpos; each vertex at Lpos + offset. Atten = 1/(a0 + a1·d + a2·d²), L = -offset/d.
    # colour0 = La·Atten + Cd·Ld·max(N·L, 0)·Atten (Ca = 1, Cd = 0.5).
    lpos = np.array([1.0, 2.0, -1.0])
    a0, a1, a2 = 1.0, 0.5, 0.25
    offsets = [[0, 0, 1], [0, 0, 2], [0, 0, 4], [3, 0, 4], [0, 0, 3], [0, -4, 3]]
    normals = [FACE, FACE, FACE, FACE, [0, 0, 1], FACE]
    light = {"type": "point", "diffuse": [1.0, 0.8, 0.6, 1.0], "ambient": [0.2, 0.1, 0.05, 1.0],
             "position": lpos.tolist(), "range": 100.0, "attenuation0": a0, "attenuation1": a1, "attenuation2": a2}
    mat = {"diffuse": [0.5, 0.5, 0.5, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]}
    want = []
    for o, n in zip(offsets, normals):
        d = float(np.linalg.norm(o))
        atten = 1.0 / (a0 + a1 * d + a2 * d * d)
        n_dot_l = max(float(np.dot(n, -np.asarray(o, float) / d)), 0.0)
        want.append(rgba((np.array([0.2, 0.1, 0.05]) + 0.5 * np.array([1.0, 0.8, 0.6]) * n_dot_l) * atten))
    # spot checks of the formula: d = 2 -> Atten 1/3; (3, 0, 4): d = 5, N·L = 0.8, Atten 1/9.75
    assert math.isclose(want[1][0], 0.2 / 3 + 0.5 / 3) and math.isclose(want[3][0], (0.2 + 0.5 * 0.8) / 9.75)
    case("point-attenuation", scene(points([lpos + o for o in offsets], normals), [light], mat),
         expect(0, want, rows=range(6)))


def specular_is_attenuated():
    # Lamp at the eye, vertex on the axis at z = 2: L = E = (0, 0, -1) = N, so N·H = 1 and
    # colour1 = Cs·Ls·1·Atten with Atten = 1/a0 = 1/2.
    light = {"type": "point", "specular": [1.0, 1.0, 1.0, 1.0], "position": [0.0, 0.0, 0.0], "range": 10.0,
             "attenuation0": 2.0}
    sc = scene(points([[0.0, 0.0, 2.0]], [FACE]), [light], {"specular": [1.0, 1.0, 1.0, 1.0], "power": 8.0},
               {"specularenable": True})
    case("specular-is-attenuated", sc, expect(0, colour1=[[0.5, 0.5, 0.5]] * 3))


def range_hard_cut():
    # Range 5: a vertex at d = 4.99 is lit with the full 1/a0 = 1 (no fade towards the edge), one at
    # d = 5.01 gets nothing at all, ambient included. Lit = La + Cd·Ld = 0.25 + 0.5; a vertex facing away
    # keeps the ambient 0.25. Range 1000 lights them all the same way.
    u = np.array([0.0, 0.6, 0.8])          # a ray 36.9 degrees off the light's axis
    positions = [u * 4.99, u * 5.01, [0, 0, 4.99], [0, 0, 5.01], u * 4.99, u * 0.5]
    normals = [-u, -u, FACE, FACE, u, -u]
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]}
    lit, amb, dark = [0.75, 0.75, 0.75, 1.0], [0.25, 0.25, 0.25, 1.0], [0, 0, 0, 1]
    for kind in ("point", "spot"):
        light = {"type": kind, "diffuse": [0.5, 0.5, 0.5, 1.0], "ambient": [0.25, 0.25, 0.25, 1.0],
                 "position": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0], "range": 5.0, "attenuation0": 1.0,
                 "theta": 2.0, "phi": 3.0}                # every vertex well inside the cone: Spot = 1
        if kind == "point":
            light = {k: v for k, v in light.items() if k not in ("direction", "theta", "phi")}
        d = points(positions, normals)
        case(f"range-cut-{kind}", scene(d, [light], mat), expect(0, [lit, dark, lit, dark, amb, lit]))
        case(f"range-large-{kind}", scene(d, [dict(light, range=1000.0)], mat),
             expect(0, [lit, lit, lit, lit, amb, lit]))


def spot_factor(rho, theta, phi, falloff):
    """D3D9's spot factor from the spec (full cone angles)."""
    ct, cp = math.cos(theta / 2), math.cos(phi / 2)
    if rho > ct:
        return 1.0
    if rho <= cp:
        return 0.0
    return ((rho - cp) / (ct - cp)) ** falloff


def spot_cone():
    # Half angles 0.2 and 0.4 rad. Vertices 2 units from the light at these angles off its axis, normals
    # pointing back at it (N·L = 1), Atten = 1/a0 = 1: colour0 = (La + Cd·Ld)·Spot = 0.6·Spot.
    theta, phi = 0.4, 0.8
    alphas = [0.0, 0.1, 0.25, 0.3, 0.35, 0.5]
    dirs = [np.array([math.sin(a), 0.0, math.cos(a)]) for a in alphas]
    mat = {"diffuse": [0.5, 0.5, 0.5, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0]}
    for falloff in (1.0, 2.0, 0.5):
        light = {"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.1, 0.1, 0.1, 1.0],
                 "position": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 2.0],  # not unit: D3D normalises it
                 "range": 10.0, "attenuation0": 1.0, "theta": theta, "phi": phi, "falloff": falloff}
        spot = [spot_factor(math.cos(a), theta, phi, falloff) for a in alphas]
        assert spot[0] == spot[1] == 1.0 and spot[5] == 0.0 and 0.0 < spot[3] < 1.0
        case(f"spot-cone-falloff-{falloff:g}", scene(points([2 * d for d in dirs], [-d for d in dirs]), [light], mat),
             expect(0, [[0.6 * f, 0.6 * f, 0.6 * f, 1.0] for f in spot], rows=range(6)), atol=1e-5)


def spot_theta_equal_phi():
    # Theta = Phi = 0.6: Spot = 1 inside the half angle 0.3, 0 outside, no penumbra and no 0/0.
    light = {"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "position": [0.0, 0.0, 0.0],
             "direction": [0.0, 0.0, 1.0], "range": 10.0, "attenuation0": 1.0, "theta": 0.6, "phi": 0.6,
             "falloff": 1.0}
    dirs = [np.array([0.0, math.sin(a), math.cos(a)]) for a in (0.0, 0.29, 0.31)]
    case("spot-theta-equal-phi", scene(points(dirs, [-d for d in dirs]), [light], WHITE),
         expect(0, [[1, 1, 1, 1], [1, 1, 1, 1], [0, 0, 0, 1]]))


def eight_lights():
    # Light k adds 2^k/512 to red, so a light lost or counted twice changes the sum (255/512).
    # Sparse indices, and a disabled light among them that must not count.
    types = ["directional", "point", "spot"] * 3
    lights = [{"index": index, "type": t, "diffuse": [2.0 ** k / 512, 0.0, 0.0, 1.0], "position": [0.0, 0.0, 0.0],
               "direction": [0.0, 0.0, 1.0], "range": 10.0, "attenuation0": 1.0, "theta": 0.5, "phi": 1.0,
               "falloff": 1.0}
              for k, (index, t) in enumerate(zip([0, 2, 3, 5, 8, 13, 21, 34], types))]
    lights.append({"index": 1, "enabled": False, "type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0],
                   "direction": [0.0, 0.0, 1.0]})
    case("eight-lights-summed", scene(points([[0, 0, 1.0]], [FACE]), lights, WHITE),
         expect(0, [[255 / 512, 0.0, 0.0, 1.0]] * 3))


# --- the material equation ----------------------------------------------------------------------

def material_equation():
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
    col0 = Ce + Ca * Ga + Ca * La + Cd * Ld * 0.8
    col1 = Cs * Ls * 0.64
    case("material-equation", scene(points([[0.3, -0.2, Z]], [n]), [light], mat, state),
         expect(0, [rgba(col0, 0.5)] * 3, [col1] * 3))
    case("material-equation-pixels", scene(quad(n), [light], mat, state), pixels=[*byte(col0 + col1), 128])
    # SPECULARENABLE off: the specular term is gone from the pixels
    case("material-equation-no-specular", scene(quad(n), [light], mat, dict(state, specularenable=False)),
         pixels=[*byte(col0), 128])


def no_lights():
    # colour0 = Ce + Ca·Ga, with Ga = 0x00FF8040 = (1, 128/255, 64/255)
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.5, 1.0, 0.25, 1.0], "emissive": [0.1, 0.2, 0.3, 0.0]}
    state = {"ambient": 0x00FF8040}
    want = np.array([0.1, 0.2, 0.3]) + np.array([0.5, 1.0, 0.25]) * np.array([255, 128, 64]) / 255
    case("no-lights", scene(points([[0, 0, Z]], [FACE]), [], mat, state), expect(0, [rgba(want)] * 3))
    case("no-lights-pixels", scene(quad(FACE), [], mat, state), pixels=[*byte(want), 255])


def default_material():
    # No [material]: all zeros, so lit geometry is black, alpha 0 included (Cd.a = 0)
    case("default-material-black", scene(points([[0, 0, Z]], [FACE]), [{}]), expect(0, [[0, 0, 0, 0]] * 3))


def half_grey_rounds_up():
    # Cd·Ld = 0.5 exactly: 0.5·255 = 127.5 rounds to nearest, 128
    sc = scene(draw([[-1, 1, Z], [3, 1, Z], [-1, -3, Z]], [FACE] * 3), [{"type": "directional",
               "direction": [0.0, 0.0, 1.0], "diffuse": [1.0, 1.0, 1.0, 1.0]}], {"diffuse": [0.5, 0.5, 0.5, 1.0]},
               {"cullmode": "none"}, size=(4, 4))
    mask = np.zeros((4, 4), bool)
    mask[1, 1] = True
    case("half-grey-rounds-to-128", sc, pixels=[128, 128, 128, 255], mask=mask, pixel_tol=0)


def lights_sum_before_saturating():
    # +1.0 and -0.6 diffuse: the sum 0.4 is saturated once (clamping each light would give 1.0);
    # emissive 0.6 plus a diffuse 0.6 saturates to 1.
    suns = [{"type": "directional", "direction": [0.0, 0.0, 1.0], "diffuse": [k, k, k, 1.0]} for k in (1.0, -0.6)]
    case("lights-sum-then-saturate", scene(points([[0, 0, Z]], [FACE]), suns, WHITE),
         expect(0, [[0.4, 0.4, 0.4, 1.0]] * 3))
    sun = {"type": "directional", "direction": [0.0, 0.0, 1.0], "diffuse": [0.6, 0.6, 0.6, 1.0]}
    case("emissive-plus-diffuse-saturates", scene(points([[0, 0, Z]], [FACE]), [sun],
                                                  {"diffuse": [1.0, 1.0, 1.0, 1.0], "emissive": [0.6, 0.6, 0.6, 0.0]}),
         expect(0, [[1.0, 1.0, 1.0, 1.0]] * 3))


# --- colour sources ---------------------------------------------------------------------------------
# One light straight on (N·L = 1, N·H = 1 with LOCALVIEWER FALSE, Power 0 -> 1):
# colour0 = Ce + Ca·(Ga + La) + Cd·Ld, colour1 = Cs·Ls; each source picks the material, COLOR1 or COLOR2,
# and a vertex colour the format lacks (or COLORVERTEX FALSE) falls back to the material.
SRC_MAT = {"diffuse": (0.1, 0.2, 0.3, 0.4), "ambient": (0.3, 0.1, 0.2, 0.6),
           "specular": (0.2, 0.3, 0.1, 0.7), "emissive": (0.05, 0.1, 0.15, 0.8)}
VDIFFUSE, VSPECULAR = 0x80336699, 0x40CC8844       # (0.2, 0.4, 0.6, 0.5), (0.8, 0.533, 0.267, 0.25)
SRC_LIGHT = {"type": "directional", "diffuse": [0.25, 0.25, 0.25, 1.0], "ambient": [0.125, 0.125, 0.125, 1.0],
             "specular": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
WHICH = ("diffuse", "specular", "ambient", "emissive")


def source_colours(sources, has_diffuse, has_specular, colorvertex):
    def pick(which):
        src = sources[which]
        if colorvertex and src == "color1" and has_diffuse:
            return d3dcolor(VDIFFUSE)
        if colorvertex and src == "color2" and has_specular:
            return d3dcolor(VSPECULAR)
        return np.array(SRC_MAT[which])
    Cd, Cs, Ca, Ce = (pick(w) for w in WHICH)
    rgb0 = Ce[:3] + Ca[:3] * (0x10 / 255 + 0.125) + Cd[:3] * 0.25
    return np.clip([*rgb0, Cd[3]], 0, 1), np.clip(Cs[:3], 0, 1)


def material_sources():
    combos = [{**{w: "material" for w in WHICH}, which: src} for which in WHICH for src in ("material", "color1", "color2")]
    combos.append({"diffuse": "color2", "specular": "color1", "ambient": "color1", "emissive": "color2"})   # crossed
    for fvf in ("diffuse|specular", "diffuse", "specular", "none"):
        has_d, has_s = "diffuse" in fvf, "specular" in fvf
        for colorvertex in (True, False):
            draws, want = [], []
            for k, sources in enumerate(combos):
                d = points([[0.01 * k, 0, Z]], [FACE], diffuse=[VDIFFUSE] if has_d else None,
                           specular=[VSPECULAR] if has_s else None)
                d["render_state"] = {f"{w}materialsource": v for w, v in sources.items()}
                draws.append(d)
                e0, e1 = source_colours(sources, has_d, has_s, colorvertex)
                want.append(expect(k, [e0] * 3, [e1] * 3))
            state = {"colorvertex": colorvertex, "specularenable": True, "localviewer": False, "ambient": 0x00101010}
            mat = {k: list(v) for k, v in SRC_MAT.items()}
            case(f"sources-{fvf.replace('|', '+')}-{'colorvertex' if colorvertex else 'nocolorvertex'}",
                 scene(draws, [SRC_LIGHT], mat, state), *want)
    # the defaults: DIFFUSEMATERIALSOURCE COLOR1, SPECULARMATERIALSOURCE COLOR2, the others MATERIAL
    d = points([[0, 0, Z]], [FACE], diffuse=[VDIFFUSE], specular=[VSPECULAR])
    e0, e1 = source_colours({"diffuse": "color1", "specular": "color2", "ambient": "material",
                             "emissive": "material"}, True, True, True)
    case("sources-default", scene(d, [SRC_LIGHT], {k: list(v) for k, v in SRC_MAT.items()},
                                  {"specularenable": True, "localviewer": False, "ambient": 0x00101010}),
         expect(0, [e0] * 3, [e1] * 3))


# --- LIGHTING, SPECULARENABLE -------------------------------------------------------------------------

def lighting_off():
    # LIGHTING FALSE: colour0 = the vertex diffuse (white when the format has none), colour1 = the vertex
    # specular (or 0); the light and material are ignored. 0xC0102030 = (0x10, 0x20, 0x30, 0xC0).
    vd, vs = 0xC0102030, 0x00203040
    mat = {"diffuse": [0.0, 1.0, 0.0, 1.0], "emissive": [1.0, 0.0, 0.0, 1.0]}
    for fvf in ("xyz|diffuse|specular", "xyz|normal|diffuse", "xyz|normal", "xyz|specular",
                "xyz|normal|diffuse|specular"):
        has_n, has_d, has_s = "normal" in fvf, "diffuse" in fvf, "specular" in fvf
        q = quad(FACE if has_n else None, vd if has_d else None, vs if has_s else None)
        c0 = d3dcolor(vd) if has_d else np.ones(4)
        c1 = d3dcolor(vs) if has_s else np.zeros(4)
        for spec in (False, True):
            rgb = c0[:3] + (c1[:3] if spec else 0.0)
            case(f"lighting-off-{fvf.replace('|', '+')}-{'spec' if spec else 'nospec'}",
                 scene(q, [{}], mat, {"lighting": False, "specularenable": spec}),
                 expect(0, [c0] * 4, [c1] * 4), pixels=[*byte(rgb), byte(c0[3])], pixel_tol=0)


def specularenable():
    # colour0 = Cd(vertex)·Ld = (0.8, 0.4, 0.2), alpha 0x80; colour1 = Cs·Ls = 0.5 (SPECULARMATERIALSOURCE
    # material, so the vertex specular is no source). SPECULARENABLE FALSE: colour1 is the vertex's own
    # specular, unlit, and is not added; TRUE: it is added to rgb after colour0 (red saturates), alpha
    # stays colour0's.
    light = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "specular": [0.5, 0.5, 0.5, 1.0],
             "direction": [0.0, 0.0, 1.0]}
    mat = {"specular": [1.0, 1.0, 1.0, 1.0], "power": 10.0}
    vd, vs = 0x80CC6633, 0xFF204080
    q = quad(FACE, vd, vs)
    base = {"localviewer": False, "specularmaterialsource": "material"}
    c0 = [0.8, 0.4, 0.2, 0x80 / 255]
    case("specularenable-off", scene(q, [light], mat, base), expect(0, [c0] * 4, [d3dcolor(vs)] * 4),
         pixels=[204, 102, 51, 128])
    case("specularenable-on", scene(q, [light], mat, dict(base, specularenable=True)),
         expect(0, [c0] * 4, [[0.5, 0.5, 0.5]] * 4), pixels=[255, byte(0.9), byte(0.7), 128])


# --- specular models, LOCALVIEWER, Power ----------------------------------------------------------

def halfway_factor(N, L, P, power, localviewer):
    """(N·H)^Power with D3D9's halfway vector; 0 unless N·L > 0 and N·H > 0; Power 0 gives 1."""
    N, L, P = (np.asarray(v, dtype=np.float64) for v in (N, L, P))
    if not np.dot(N, L) > 0:
        return 0.0
    E = -unit(P) if localviewer else np.array([0.0, 0.0, -1.0])
    nh = float(np.dot(N, unit(L + E)))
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
    er = float(np.dot(E, 2 * nl * N - L))
    if not er > 0:
        return 0.0
    return 1.0 if power == 0 else er ** power


SPEC_POSITIONS = [[1.0, 0.0, 1.0], [0.0, 0.0, 2.0], [-2.0, 1.0, 1.5], [0.5, -0.5, 0.3]]
SPEC_L = np.array([0.6, 0.0, -0.8])       # a directional light's L; its Direction is -L


def specular_models():
    light = {"type": "directional", "specular": [1.0, 1.0, 1.0, 1.0], "direction": (-SPEC_L).tolist()}
    mat = {"specular": [1.0, 0.5, 0.25, 1.0], "power": 3.0}
    for model, f in (("halfway", halfway_factor), ("reflect", reflect_factor)):
        for localviewer in (True, False):
            factors = np.array([f(FACE, SPEC_L, P, 3.0, localviewer) for P in SPEC_POSITIONS])
            # by hand: non-local halfway (N·H)^3 = (1.8/sqrt(3.6))^3 = 0.8538, reflect (E·R)^3 = 0.8^3
            if not localviewer:
                assert math.isclose(factors[0], (1.8 / math.sqrt(3.6)) ** 3 if model == "halfway" else 0.512)
            state = {"specularenable": True, "specular_model": model, "localviewer": localviewer}
            case(f"specular-{model}-{'local' if localviewer else 'nonlocal'}",
                 scene(points(SPEC_POSITIONS, [FACE] * 4), [light], mat, state),
                 expect(0, colour1=factors[:, None] * [1.0, 0.5, 0.25], rows=range(4)), atol=1e-5)


def localviewer():
    # P = (1,0,1), N = L = the view axis: non-local H = (0,0,-1) -> factor 1; local E = -P/|P|, H at
    # 22.5 degrees from N -> cos(22.5°)^4 = 0.7286
    light = {"type": "directional", "specular": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
    mat = {"specular": [1.0, 1.0, 1.0, 1.0], "power": 4.0}
    d = points([[1.0, 0.0, 1.0]], [FACE])
    case("localviewer-on", scene(d, [light], mat, {"specularenable": True}),
         expect(0, colour1=[[math.cos(math.pi / 8) ** 4] * 3] * 3), atol=1e-5)
    case("localviewer-off", scene(d, [light], mat, {"specularenable": True, "localviewer": False}),
         expect(0, colour1=[[1.0] * 3] * 3), atol=1e-5)


def power_zero():
    # Power 0: factor 1, but only where lit. Vertex 0: N·L = 0.8, N·H > 0 -> 1 (colour1 = Ls);
    # vertex 1 faces away (N·L < 0) -> 0; vertex 2 sits behind the eye (P = (0,0,-1), E = +z), so
    # N·L > 0 but N·H < 0 -> 0, not 0^0 = 1.
    light = {"type": "directional", "specular": [0.5, 0.25, 1.0, 1.0], "direction": [-0.6, 0.0, 0.8]}
    positions = [[0.2, 0.1, 1.0], [0.2, 0.1, 1.0], [0.0, 0.0, -1.0]]
    assert halfway_factor(FACE, unit([0.6, 0.0, -0.8]), positions[2], 0, True) == 0.0
    sc = scene(points(positions, [FACE, [0.0, 0.0, 1.0], FACE]), [light], {"specular": [1.0, 1.0, 1.0, 1.0],
               "power": 0.0}, {"specularenable": True})
    case("power-zero-only-where-lit", sc, expect(0, colour1=[[0.5, 0.25, 1.0], [0, 0, 0], [0, 0, 0]]))


# --- normals ----------------------------------------------------------------------------------------

def normalizenormals():
    # L = H = (0,0,-1) (LOCALVIEWER FALSE); normals along -z of length 2, 0.5, 0, 0 and 1.
    # Off: N·L = N·H = |N|, so diffuse 0.3·|N| and specular (N·H)^2 = |N|², saturated; on: |N| = 1.
    # A zero normal stays zero either way (ambient only, no NaN).
    light = {"type": "directional", "diffuse": [0.3, 0.3, 0.3, 1.0], "ambient": [0.1, 0.2, 0.3, 1.0],
             "specular": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0], "specular": [1, 1, 1, 1], "power": 2.0}
    normals = [[0, 0, -2.0], [0, 0, -0.5], [0, 0, 0], [0, 0, 0], [0, 0, -1.0], [0, 0, -1.0]]
    d = points([[0.0, 0.0, Z]] * 6, normals)
    amb = np.array([0.1, 0.2, 0.3])
    for on, lengths in ((False, [2.0, 0.5, 0.0, 0.0, 1.0, 1.0]), (True, [1.0, 1.0, 0.0, 0.0, 1.0, 1.0])):
        s = np.array(lengths)
        case(f"normalizenormals-{'on' if on else 'off'}",
             scene(d, [light], mat, {"normalizenormals": on, "specularenable": True, "localviewer": False}),
             expect(0, [rgba(np.clip(amb + 0.3 * k, 0, 1)) for k in s], np.clip(s ** 2, 0, 1)[:, None] * [1, 1, 1]))


def no_normal():
    # No normal in the format: N = 0, no diffuse, no specular, ambient still applies.
    # Atten = 1/a0 = 2: colour0 = Ce + Ca·La·2, alpha Cd.a = 0.75.
    light = {"type": "point", "diffuse": [1.0, 1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0, 1.0],
             "ambient": [0.2, 0.3, 0.4, 1.0], "position": [0.0, 0.0, 0.0], "range": 10.0, "attenuation0": 0.5}
    mat = {"diffuse": [1.0, 1.0, 1.0, 0.75], "ambient": [1.0, 0.5, 0.25, 1.0], "specular": [1, 1, 1, 1],
           "emissive": [0.1, 0.1, 0.1, 0.0], "power": 0.0}
    rgb = 0.1 + np.array([1.0, 0.5, 0.25]) * np.array([0.2, 0.3, 0.4]) * 2.0
    for normalize in (False, True):
        case(f"no-normal-{'normalize' if normalize else 'plain'}",
             scene(points([[0.0, 0.0, 1.0]]), [light], mat, {"specularenable": True, "normalizenormals": normalize}),
             expect(0, [rgba(rgb, 0.75)] * 3, [[0, 0, 0]] * 3))


def normal_matrix_scale():
    # World scales x by 2. A normal (1,1,0)/√2 of a surface in object space belongs, after the scale, to
    # n·(M^-1)^T = (0.5, 1, 0)/√2, not n·M = (2, 1, 0)/√2. Light from +y (L = (0,1,0)) and from +x:
    #   NORMALIZENORMALS TRUE:  N = (0.5, 1, 0)/sqrt(1.25): N·L_y = 0.8944, N·L_x = 0.4472
    #   NORMALIZENORMALS FALSE: N = (0.5, 1, 0)/√2:         N·L_y = 0.7071, N·L_x = 0.3536
    world = np.diag([2.0, 1.0, 1.0, 1.0])
    world[3, :3] = (0.0, 0.0, 0.5)
    n = (np.array([1.0, 1.0, 0.0]) / math.sqrt(2)).tolist()
    d = points([[0.0, 0.0, 0.0]], [n])
    for normalize, want_y, want_x in ((True, 1 / math.sqrt(1.25), 0.5 / math.sqrt(1.25)),
                                      (False, 1 / math.sqrt(2), 0.5 / math.sqrt(2))):
        for axis, direction, want in (("y", [0.0, -1.0, 0.0], want_y), ("x", [-1.0, 0.0, 0.0], want_x)):
            light = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": direction}
            case(f"normal-matrix-scale-{'normalize' if normalize else 'plain'}-{axis}",
                 scene(d, [light], WHITE, {"normalizenormals": normalize}, transform={"world": world.tolist()}),
                 expect(0, [[want, want, want, 1.0]] * 3))


def normal_matrix_general():
    # A rotated, non-uniformly scaled, translated World and a rotating View: N = n·inverse-transpose of
    # (World·View)'s 3x3 (the spec's formula, written out here), normalised; L = -Direction·View.
    a = 0.5
    rz = np.array([[math.cos(a), math.sin(a), 0, 0], [-math.sin(a), math.cos(a), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    world = np.diag([3.0, 0.5, 1.5, 1.0]) @ rz
    world[3, :3] = (1.0, 2.0, 3.0)
    view = rot_y(0.3)
    normals = [unit(v) for v in ([1, 1, 0], [0, 1, 1], [1, -2, 0.5], [-1, 0.2, -1], [0.3, 0.3, -1], [0, 0, 1])]
    direction = np.array([-0.2, -1.0, 0.3])
    light = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": direction.tolist()}
    nmat = np.linalg.inv((world @ view)[:3, :3]).T
    L = -unit(direction @ view[:3, :3])
    want = [max(float(unit(n @ nmat) @ L), 0.0) for n in normals]
    assert max(want) > 0.3 and min(want) == 0.0
    case("normal-matrix-general", scene(points([[0, 0, 0]] * 6, normals), [light], WHITE, {"normalizenormals": True},
                                        transform={"world": world.tolist(), "view": view.tolist()}),
         expect(0, [[k, k, k, 1.0] for k in want], rows=range(6)), atol=1e-5)


def normal_matrix_singular():
    # World flattens z (singular): N = n·(World·View)'s 3x3 = (0.6, 0, -0.8)·diag(2, 1, 0) = (1.2, 0, 0);
    # L = (1, 0, 0): N·L = 1.2, colour0 = sat(1.2·Ld) = (0.6, 0.3, 0.15).
    world = np.diag([2.0, 1.0, 0.0, 1.0])
    world[3, 2] = 0.5
    light = {"type": "directional", "diffuse": [0.5, 0.25, 0.125, 1.0], "direction": [-1.0, 0.0, 0.0]}
    case("normal-matrix-singular", scene(points([[0.1, 0.1, 0.7]], [[0.6, 0.0, -0.8]]), [light], WHITE,
                                         transform={"world": world.tolist()}),
         expect(0, [[0.6, 0.3, 0.15, 1.0]] * 3))


# --- per vertex, then interpolated ---------------------------------------------------------------------

def saturation_before_interpolation():
    # Left vertices face the lights (sum 2.0, or 1.6 from two lights -> saturated 1), right vertices face
    # away (0). Gouraud interpolates the saturated values: pixel column j samples D3D x = j, so
    # red = 1 - j/16, not min(1, sum·(1 - j/16)).
    normals = [FACE, FACE, [0, 0, 1], [0, 0, 1]]
    want = byte(1.0 - np.arange(16) / 16.0)
    for diffuses in ([2.0], [0.8, 0.8]):
        lights = [{"type": "directional", "diffuse": [k, k, k, 1.0], "direction": [0.0, 0.0, 1.0]} for k in diffuses]
        unsaturated = byte(sum(diffuses) * (1.0 - np.arange(16) / 16.0))
        assert np.abs(want - unsaturated).max() > 40         # the case tells the two apart
        assert want[0] == 255 and want[8] == 128 and want[4] == 191
        case(f"saturate-before-interpolation-{sum(diffuses):g}",
             scene(draw(QUAD, normals, indices=QUAD_INDICES), lights, WHITE, size=(16, 4)),
             expect(0, [[1, 1, 1, 1], [1, 1, 1, 1], [0, 0, 0, 1], [0, 0, 0, 1]]),
             pixels=image(4, 16, lambda r, c: (want[c], want[c], want[c], 255)))


def flat_lit_takes_the_first_vertex():
    # Each vertex of the triangle gets a different lit colour (N·L = 0.8, 1, 0); FLAT paints all of it
    # with vertex 0's: Ld·0.8 = (0.8, 0.4, 0.2).
    scr = [(0, 16), (0, 0), (16, 0)]
    light = {"type": "directional", "diffuse": [1.0, 0.5, 0.25, 1.0], "direction": [0.0, 0.0, 1.0]}
    sc = scene(draw(on_screen(scr), [[0, -0.6, -0.8], FACE, [0, 0, 1]]), [light], WHITE, {"shademode": "flat"})
    case("flat-lit-first-vertex", sc, pixels=[byte(0.8), byte(0.4), byte(0.2), 255], mask=inside_mask(scr), pixel_tol=0)


# --- per pixel ------------------------------------------------------------------------------------------

def ndc_of_pixel(row, col, w=W, h=H):
    """The NDC position D3D samples for pixel (row, col): its centre, on integer screen coordinates."""
    return 2.0 * col / w - 1.0, 1.0 - 2.0 * row / h


def perpixel_highlight():
    # A point light just in front of the middle of a full-screen quad at z = 0.5 facing the eye. The
    # highlight (Power 30) sits in the middle, where no vertex is: per-pixel lighting has it, Gouraud
    # misses it. Per pixel, from the pixel's view position P = (x_ndc, y_ndc, 0.5) and N = (0,0,-1):
    #   red = blue = Cs·Ls·(N·H)^30·Atten, green = Cd·Ld·(N·L)·Atten, Atten = 1/(1 + d²)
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

    want = np.zeros((H, W, 4), dtype=int)
    want[..., 3] = 255
    for i in range(H):
        for j in range(W):
            want[i, j, :3] = byte(lit(np.array([*ndc_of_pixel(i, j), Z])))
    # the middle pixel samples P = (0, 0, 0.5) exactly: N·H = 1, Atten = 1/1.09; no vertex sees it
    assert want[H // 2, W // 2, 0] == byte(1 / 1.09) and lit(np.array([1.0, 1.0, Z]))[0] < 1e-6
    state = {"specularenable": True}
    case("perpixel-highlight", scene(quad(FACE), [light], mat, dict(state, shademode="perpixel")),
         pixels=want, pixel_tol=2)
    middle = np.zeros((H, W), bool)
    middle[H // 2, W // 2] = True
    case("gouraud-misses-the-highlight", scene(quad(FACE), [light], mat, dict(state, shademode="gouraud")),
         pixels=[0, 0, 0, 255], mask=middle, channels=(0, 2, 3), pixel_tol=2)


def barycentric(tri, x, y):
    (x0, y0), (x1, y1), (x2, y2) = tri
    return np.linalg.solve(np.array([[x0, x1, x2], [y0, y1, y2], [1.0, 1.0, 1.0]]), [x, y, 1.0])


def perpixel_normal_interpolation():
    # Vertex normals 106° apart, NORMALIZENORMALS TRUE, light straight on (L = (0,0,-1)). Per pixel:
    # N = normalize(Σ λi·Ni) with λ the pixel centre's barycentrics (affine: identity transforms), so
    # between the vertices N·L climbs towards 1; Gouraud interpolates the vertices' N·L = 0.6.
    scr = [(0, 16), (0, 0), (16, 0)]
    normals = np.array([[-0.8, 0.0, -0.6], [0.0, 0.8, -0.6], [0.8, 0.0, -0.6]])
    light = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
    d = draw(on_screen(scr), normals.tolist())
    inside = inside_mask(scr)
    want = np.zeros((H, W, 4), dtype=int)
    for i, j in zip(*np.nonzero(inside)):
        want[i, j, 0] = byte(max(float(unit(barycentric(scr, j, i) @ normals) @ [0.0, 0.0, -1.0]), 0.0))
    # pixel (7, 7), just inside the long edge halfway between vertices 0 and 2: N ~ (0, 0.1, -0.6)
    # renormalised, so per-pixel N·L is close to 1 while Gouraud stays at 0.6
    assert inside[7, 7] and want[7, 7, 0] > 240
    case("perpixel-renormalises-the-normal",
         scene(d, [light], WHITE, {"shademode": "perpixel", "normalizenormals": True}),
         pixels=want, mask=inside, channels=(0,))
    case("gouraud-interpolates-n-dot-l", scene(d, [light], WHITE, {"normalizenormals": True}),
         pixels=[byte(0.6), 0, 0, 255], mask=inside, channels=(0,))


def lights_lost_in_view():
    # Lights that SetLight accepts but that View takes out of float range (the scene format's "Lights
    # that leave float range in view space"): lit as D3D9 computes them, never an error, never a NaN.
    # SWAP_ZW is a View that sends z to w and w to z: invertible as a 4x4 (so normals are carried: M is
    # its own inverse-transpose, upper-left 3x3 diag(1, 1, 0)), but a direction along z, (0, 0, 1, 0),
    # becomes (0, 0, 0, 1): nothing left of it in view space. A vertex at (x, y, 2) lands at
    # P = (x, y, 1)/2. The control light shines along -x (L = +x in view space too).
    swap_zw = [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0], [0, 0, 1.0, 0]]
    control = {"type": "directional", "diffuse": [0.5, 0.5, 0.5, 1.0], "direction": [-1.0, 0.0, 0.0]}
    pts = points([[0.1, 0.2, 2.0], [-0.1, 0.3, 2.0], [0.2, -0.2, 2.0]],
                 [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    # Directional without direction: L = 0, so N·L = 0 (no diffuse) and no specular (it needs N·L > 0),
    # but Atten = 1 and its ambient adds: colour0 = Ca·La + Cd·(control's Ld·N·L) = 0.2 + 0.5·(1, 0, 1).
    lost = {"type": "directional", "diffuse": [0.9, 0.9, 0.9, 1.0], "specular": [1.0, 1.0, 1.0, 1.0],
            "ambient": [0.2, 0.2, 0.2, 1.0], "direction": [0.0, 0.0, 1.0]}
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0, 1.0]}
    case("directional-direction-lost-in-view",
         scene(pts, [lost, control], mat, {"specularenable": True}, transform={"view": swap_zw}),
         expect(0, [[0.7, 0.7, 0.7, 1], [0.2, 0.2, 0.2, 1], [0.7, 0.7, 0.7, 1]], [[0, 0, 0]] * 3))
    # Overflow rather than zero: View scales by 1e30 (World by 1e-30 so that World·View is the identity
    # for the geometry, normals included), and a Direction of (0, 0, 1e10) becomes (0, 0, 1e40), beyond
    # float32: L = 0 as above. (Normalised in float64 it would be a fine (0, 0, 1): N·L = 1 for the
    # normal facing the eye, 0.9 more diffuse.)
    huge = dict(lost, direction=[0.0, 0.0, 1e10])
    pts_face = points([[0.1, 0.2, Z], [0.1, 0.2, Z], [0.1, 0.2, Z]], [FACE, [1.0, 0.0, 0.0], FACE])
    case("directional-direction-overflows-in-view",
         scene(pts_face, [huge, control], mat, {"specularenable": True},
               transform={"world": (np.identity(4) * 1e-30 + np.diag([0, 0, 0, 1 - 1e-30])).tolist(),
                          "view": (np.identity(4) * 1e30 + np.diag([0, 0, 0, 1 - 1e30])).tolist()}),
         expect(0, [[0.2, 0.2, 0.2, 1], [0.7, 0.7, 0.7, 1], [0.2, 0.2, 0.2, 1]], [[0, 0, 0]] * 3))
    # A spot without direction: rho = dot(-L, 0) = 0 <= cos(phi/2) (phi <= pi), so Spot = 0 and it adds
    # nothing, not even its ambient (which would be 0.3·Atten here: the spot sits at (0, 0, 1) in view
    # space, well inside its Range). Only the control's diffuse is left.
    spot = {"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.3, 0.3, 0.3, 1.0],
            "position": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0], "range": 100.0, "attenuation0": 1.0,
            "theta": 1.0, "phi": 2.0}
    case("spot-direction-lost-in-view", scene(pts, [spot, control], mat, transform={"view": swap_zw}),
         expect(0, [[0.5, 0.5, 0.5, 1], [0, 0, 0, 1], [0.5, 0.5, 0.5, 1]]))
    # View scales by 2: a light at x = 3e38 lands at 6e38, beyond float32 (FLT_MAX 3.4e38), so beyond
    # any Range: it adds nothing, ambient included. Only Ca·Ga is left: 0x40/255 per channel, 64 as a byte.
    scale2 = [[2.0, 0, 0, 0], [0, 2.0, 0, 0], [0, 0, 2.0, 0], [0, 0, 0, 1.0]]
    far = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [0.5, 0.5, 0.5, 1.0], "position": [3e38, 0.0, 0.0],
           "range": 1000.0, "attenuation0": 1.0}
    lights = [dict(far, type="point"), dict(far, type="spot", direction=[-1.0, 0.0, 0.0], theta=1.0, phi=2.0)]
    ga = 0x40 / 255
    for i, light in enumerate(lights):
        case(f"{light['type']}-position-overflows-in-view",
             scene(quad(FACE, z=0.25), [light], mat, {"ambient": 0xFF404040}, transform={"view": scale2}),
             expect(0, [[ga, ga, ga, 1.0]] * 4), pixels=[64, 64, 64, 255])


# --- state that changes between draws -----------------------------------------------------------

SUN = {"type": "directional", "diffuse": [1.0, 1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}
HALF = {"diffuse": [0.5, 0.5, 0.5, 1.0]}
LEFT_QUAD = [[-1.0, -1.0, Z], [-1.0, 1.0, Z], [0.0, 1.0, Z], [0.0, -1.0, Z]]
RIGHT_QUAD = [[0.0, -1.0, Z], [0.0, 1.0, Z], [1.0, 1.0, Z], [1.0, -1.0, Z]]


def halves(left: dict, right: dict):
    """Two quads, the left and the right half of the frame, N facing the eye."""
    return [draw(q, [FACE] * 4, indices=QUAD_INDICES, **extra) for q, extra in ((LEFT_QUAD, left), (RIGHT_QUAD, right))]


def left_right_pixels(left, right):
    return image(H, W, lambda r, c: [np.where(c < W // 2, left[k], right[k]) for k in range(4)])


def per_draw_material():
    # The sun on N = -z: N·L = 1, colour0 = Ce + Cd·Ld. Left: the frame's material, Cd = 0.5 grey.
    # Right: its own [draw.material], Cd = (1, 0, 0), Ce = (0, 0, 0.25): (1, 0, 0.25); alpha = Cd.a.
    mat = {"diffuse": [1.0, 0.0, 0.0, 1.0], "emissive": [0.0, 0.0, 0.25, 0.0]}
    sc = scene(halves({}, {"material": mat}), [SUN], HALF)
    case("per-draw-material", sc, expect(0, [[0.5, 0.5, 0.5, 1.0]] * 4), expect(1, [[1.0, 0.0, 0.25, 1.0]] * 4),
         pixels=left_right_pixels([128, 128, 128, 255], [255, 0, 64, 255]))


def per_draw_light_off():
    # Light 0 is off for the right quad only (LightEnable for that draw): it keeps nothing but the
    # material's alpha; the left quad is lit as the frame says (0.5 grey).
    sc = scene(halves({}, {"light": [{"index": 0, "enabled": False}]}), [SUN], HALF)
    case("per-draw-light-off", sc, expect(0, [[0.5, 0.5, 0.5, 1.0]] * 4), expect(1, [[0.0, 0.0, 0.0, 1.0]] * 4),
         pixels=left_right_pixels([128, 128, 128, 255], [0, 0, 0, 255]))


def per_draw_set_light():
    # A SetLight for the right draw only: slot 0 becomes a green sun there (enabled by default).
    green = {"index": 0, **SUN, "diffuse": [0.0, 1.0, 0.0, 1.0]}
    sc = scene(halves({}, {"light": [green]}), [SUN], WHITE)
    case("per-draw-set-light", sc, expect(0, [[1.0, 1.0, 1.0, 1.0]] * 4), expect(1, [[0.0, 1.0, 0.0, 1.0]] * 4))


def per_draw_view_moves_its_lights():
    # Both draws are the left quad; the second has its own View, a half turn about y then 1 along z:
    # x -> -x (the right half), z = 0.5 -> 0.5. Its normals turn to +z, and so must the sun (Direction
    # (0, 0, 1) -> (0, 0, -1), L = +z): N·L = 1, lit like the first. Lights moved by the frame's View
    # instead would leave L = -z against N = +z: black.
    view = rot_y(math.pi)
    view[3, :3] = (0.0, 0.0, 1.0)
    quads = [draw(LEFT_QUAD, [FACE] * 4, indices=QUAD_INDICES, **extra) for extra in ({}, {"view": view.tolist()})]
    sc = scene(quads, [SUN], HALF, {"cullmode": "none"})
    case("per-draw-view-moves-its-lights", sc, expect(0, [[0.5, 0.5, 0.5, 1.0]] * 4),
         expect(1, [[0.5, 0.5, 0.5, 1.0]] * 4), pixels=left_right_pixels([128, 128, 128, 255], [128, 128, 128, 255]))


def spot_phi_pi_is_float32():
    # D3D9 holds Phi as a float32: float32(pi) = 3.14159274 > pi, cos(Phi/2) = -4.371139e-8. A vertex at
    # rho = 0 (beside the light, N facing it) is inside the cone (rho > cos(Phi/2)): with Theta = Phi a hard
    # edge, Spot = 1. The double pi would put it outside (cos = +6.1e-17 > 0 = rho): black.
    light = {"type": "spot", "diffuse": [1.0, 1.0, 1.0, 1.0], "position": [0.0, 0.0, 0.0],
             "direction": [0.0, 0.0, 1.0], "range": 10.0, "attenuation0": 1.0, "theta": math.pi, "phi": math.pi,
             "falloff": 1.0}
    # vertex at (1, 0, 0), N = (-1, 0, 0) toward the light: L = (-1, 0, 0), rho = dot(-L, +z) = 0, N·L = 1
    case("spot-phi-pi-is-float32", scene(points([[1.0, 0.0, 0.0]], [[-1.0, 0.0, 0.0]]), [light], WHITE),
         expect(0, [[1.0, 1.0, 1.0, 1.0]] * 3))


for build in (lights_lost_in_view, per_draw_material, per_draw_light_off, per_draw_set_light, per_draw_view_moves_its_lights,
              spot_phi_pi_is_float32, directional, lights_move_with_view, default_light, point_attenuation, specular_is_attenuated,
              range_hard_cut, spot_cone, spot_theta_equal_phi, eight_lights, material_equation, no_lights,
              default_material, half_grey_rounds_up, lights_sum_before_saturating, material_sources, lighting_off,
              specularenable, specular_models, localviewer, power_zero, normalizenormals, no_normal,
              normal_matrix_scale, normal_matrix_general, normal_matrix_singular, saturation_before_interpolation,
              flat_lit_takes_the_first_vertex, perpixel_highlight, perpixel_normal_interpolation):
    build()

# A scene whose PHONG frame must equal its GOURAUD frame (D3D9 renders PHONG as GOURAUD), kept apart
# from the table because the expectation is the other frame, not a number.
PHONG_LIGHT = {"type": "point", "diffuse": [1.0, 0.8, 0.6, 1.0], "specular": [1.0, 1.0, 1.0, 1.0],
               "ambient": [0.05, 0.05, 0.05, 1.0], "position": [0.3, -0.2, 0.1], "range": 10.0,
               "attenuation0": 0.5, "attenuation1": 0.5}


def phong_scene(shademode):
    mat = {"diffuse": [1.0, 1.0, 1.0, 1.0], "ambient": [1.0, 1.0, 1.0, 1.0], "specular": [0.8, 0.8, 0.8, 1.0],
           "power": 8.0}
    normals = [unit([-0.3, -0.2, -1]).tolist(), unit([0.2, 0.4, -1]).tolist(), FACE, unit([0.5, 0, -1]).tolist()]
    d = draw(QUAD, normals, diffuse=[0xFFFF8040, 0xFF40FF80, 0xFF8040FF, 0xFFFFFFFF], indices=QUAD_INDICES)
    return scene(d, [PHONG_LIGHT], mat, {"shademode": shademode, "specularenable": True})

