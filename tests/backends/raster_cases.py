"""D3D9's rasterization rules, case by case: coverage (top-left rule, half-pixel centres), culling,
the depth test, FLAT's first vertex, interpolation, clipping. Every expected frame is written down here
from the rules (docs/d3d9-lighting.md, "Conventions" and "Per pixel"), never rendered.

Draws are unlit (LIGHTING FALSE), so a pixel's colour is its vertices' D3DCOLOR.
"""
from __future__ import annotations

import math

import numpy as np

from app import d3d
from cases import QUAD, QUAD_INDICES, Z, Case, byte, d3dcolor, draw, inside_mask, on_screen, quad, scene

CASES: list = []
UNLIT = {"lighting": False}
RED, GREEN, BLUE, WHITE = 0xFFFF0000, 0xFF00FF00, 0xFF0000FF, 0xFFFFFFFF
BLACK_PX = (0, 0, 0, 255)


def px(dword) -> tuple:
    return tuple(int(v) for v in byte(d3dcolor(dword)))


def frame(h, w, background=BLACK_PX):
    img = np.empty((h, w, 4), int)
    img[...] = background
    return img


def case(name, sc, pixels, mask=None, **kw):
    CASES.append(Case(name, sc, pixels=pixels, mask=mask, pixel_tol=kw.pop("pixel_tol", 0), **kw))


def tri(pts, color=WHITE, z=Z, w=16, h=16, **extra):
    return draw(on_screen(pts, z, w, h), diffuse=[color] * len(pts), **extra)


# --- coverage ---------------------------------------------------------------------------------------

def top_left_rule():
    # A rectangle whose edges run exactly through pixel centres, screen x 2..5, y 1..4 (y down): the top
    # and left edges are in, the right and bottom edges out -> columns 2-4, rows 1-3.
    rect = [(2, 4), (2, 1), (5, 1), (5, 4)]
    want = frame(8, 8)
    want[1:4, 2:5] = px(WHITE)
    case("top-left-rectangle", scene(tri(rect, w=8, h=8, indices=QUAD_INDICES), state=dict(UNLIT, cullmode="none"),
                                     size=(8, 8)), want)
    # A right triangle with its vertices on pixel centres: the top edge (y = 0) and the left edge (x = 0)
    # are in, the hypotenuse x + y = 4 is a right edge and out: x + y <= 3.
    ys, xs = np.mgrid[0:16, 0:16]
    want = frame(16, 16)
    want[xs + ys <= 3] = px(WHITE)
    case("top-left-triangle", scene(tri([(0, 0), (4, 0), (0, 4)]), state=dict(UNLIT, cullmode="none")), want)
    # Quarter-pixel offsets: D3D's centres on integers give columns 3-5, rows 2-4 (GL's own centres at
    # +0.5 would give columns 2-4, rows 1-3).
    rect = [(2.25, 4.25), (2.25, 1.25), (5.25, 1.25), (5.25, 4.25)]
    want = frame(8, 8)
    want[2:5, 3:6] = px(WHITE)
    case("half-pixel-centres", scene(tri(rect, w=8, h=8, indices=QUAD_INDICES), state=dict(UNLIT, cullmode="none"),
                                     size=(8, 8)), want)


def shared_edges():
    # Upper-left and lower-right halves of an 8x8 screen share the anti-diagonal x + y = 8 through pixel
    # centres: a right/bottom edge of the upper-left triangle and a left/top edge of the lower-right one,
    # so those pixels belong to the lower-right triangle. It is drawn first: were the diagonal drawn by
    # both, the upper-left (red, equal depth, LESSEQUAL) would overwrite it.
    ul, lr = [(0, 8), (0, 0), (8, 0)], [(0, 8), (8, 0), (8, 8)]
    ys, xs = np.mgrid[0:8, 0:8]
    want = frame(8, 8)
    want[xs + ys < 8] = px(RED)
    want[xs + ys >= 8] = px(GREEN)
    case("shared-diagonal-once", scene([tri(lr, GREEN, w=8, h=8), tri(ul, RED, w=8, h=8)], state=UNLIT, size=(8, 8)),
         want)
    # Two triangles of one draw sharing the diagonal of the square [1, 5) x [1, 5): each pixel once; the
    # diagonal x = y is a left edge of the upper-right (red) triangle.
    ys, xs = np.mgrid[0:16, 0:16]
    sq = (xs >= 1) & (xs < 5) & (ys >= 1) & (ys < 5)
    want = frame(16, 16)
    want[sq & (xs >= ys)] = px(RED)
    want[sq & (xs < ys)] = px(BLUE)
    d = draw(on_screen([(1, 1), (5, 1), (5, 5), (1, 1), (5, 5), (1, 5)]), diffuse=[RED] * 3 + [BLUE] * 3)
    case("adjacent-triangles-once", scene(d, state=dict(UNLIT, cullmode="none")), want)


def full_screen():
    # The NDC square covers exactly every pixel; the quad over screen x 0..W-1 misses the last column
    # (its right edge runs through those centres).
    for w, h in ((8, 8), (5, 3), (17, 9)):
        case(f"full-screen-{w}x{h}", scene(draw(QUAD, diffuse=[WHITE] * 4, indices=QUAD_INDICES), state=UNLIT,
                                           size=(w, h)), px(WHITE))
        want = frame(h, w)
        want[:, : w - 1] = px(WHITE)
        pts = [(0, h), (0, 0), (w - 1, 0), (w - 1, h)]
        case(f"left-of-last-column-{w}x{h}", scene(tri(pts, w=w, h=h, indices=QUAD_INDICES), state=UNLIT, size=(w, h)),
             want)


def clear_colour():
    # Clear(0x80102030): the pixels nothing draws are (0x10, 0x20, 0x30, 0x80) as RGBA bytes
    mask = np.ones((16, 16), bool)
    mask[:2, :2] = False                                  # a tiny triangle sits in the top-left corner
    case("clear-is-a-d3dcolor", scene(tri([(0, 1), (0, 0), (1, 0)]), state=UNLIT, clear=0x80102030),
         (0x10, 0x20, 0x30, 0x80), mask)


# --- culling ----------------------------------------------------------------------------------------

CW_LEFT = [(1, 14), (1, 2), (7, 8)]      # clockwise on screen (y down), left half
CCW_RIGHT = [(9, 8), (15, 14), (15, 2)]  # counter-clockwise on screen, right half


def culling():
    left, right = inside_mask(CW_LEFT), inside_mask(CCW_RIGHT)
    outside = ~inside_mask(CW_LEFT, margin=-1.0) & ~inside_mask(CCW_RIGHT, margin=-1.0)
    assert left.sum() > 4 and right.sum() > 4 and outside.sum() > 50
    for cullmode, cw_drawn, ccw_drawn in (("ccw", True, False), ("cw", False, True), ("none", True, True)):
        want = frame(16, 16)
        if cw_drawn:
            want[left] = px(RED)
        if ccw_drawn:
            want[right] = px(GREEN)
        case(f"cull-{cullmode}", scene([tri(CW_LEFT, RED), tri(CCW_RIGHT, GREEN)], state=dict(UNLIT, cullmode=cullmode)),
             want, left | right | outside)
    # D3DCULL_CCW by default: the clockwise full-screen quad stays, the same quad wound the other way goes
    case("default-cull-keeps-clockwise", scene(draw(QUAD, diffuse=[WHITE] * 4, indices=QUAD_INDICES), state=UNLIT),
         px(WHITE))
    case("default-cull-drops-counter-clockwise",
         scene(draw(QUAD, diffuse=[WHITE] * 4, indices=[0, 2, 1, 0, 3, 2]), state=UNLIT), BLACK_PX)


# --- depth ------------------------------------------------------------------------------------------
# A red full-screen quad at depth 0.5, then green strips at 0.3 (left), 0.5 (middle), 0.7 (right) of a
# 12x4 target; the columns on the strips' shared edges are not compared.
STRIP_Z = (0.3, 0.5, 0.7)
STRIP_MASK = np.ones((4, 12), bool)
STRIP_MASK[:, [4, 8]] = False


def strips(render_state=None):
    xs = [-1.0, -1.0 / 3.0, 1.0 / 3.0, 1.0]
    pos, idx = [], []
    for k, z in enumerate(STRIP_Z):
        base = len(pos)
        pos += [[xs[k], -1.0, z], [xs[k], 1.0, z], [xs[k + 1], 1.0, z], [xs[k + 1], -1.0, z]]
        idx += [base + i for i in QUAD_INDICES]
    d = draw(pos, diffuse=[GREEN] * len(pos), indices=idx)
    if render_state:
        d["render_state"] = render_state
    return d


ZFUNC_PASSES = {"never": (False, False, False), "less": (True, False, False), "equal": (False, True, False),
                "lessequal": (True, True, False), "greater": (False, False, True), "notequal": (True, False, True),
                "greaterequal": (False, True, True), "always": (True, True, True)}


def depth_test():
    for zfunc, passes in [*ZFUNC_PASSES.items(), ("default", ZFUNC_PASSES["lessequal"])]:
        want = frame(4, 12, px(RED))
        for k, ok in enumerate(passes):
            if ok:
                want[:, 4 * k:4 * k + 4] = px(GREEN)
        second = strips(None if zfunc == "default" else {"zfunc": zfunc})
        case(f"zfunc-{zfunc}", scene([quad(diffuse=RED, z=0.5), second], state=UNLIT, size=(12, 4)), want, STRIP_MASK)
    # ZWRITEENABLE FALSE: the first quad passes against the clear 1.0 but leaves it, so a farther second
    # quad passes too; with writes it is hidden.
    for zwrite, winner in ((False, GREEN), (True, RED)):
        first = quad(diffuse=RED, z=0.5, render_state={"zwriteenable": zwrite})
        case(f"zwriteenable-{str(zwrite).lower()}", scene([first, quad(diffuse=GREEN, z=0.7)], state=UNLIT), px(winner))
    # ZENABLE FALSE: no test at all, the last draw wins
    case("zenable-false", scene([quad(diffuse=RED, z=0.2), quad(diffuse=GREEN, z=0.9, render_state={"zenable": False})],
                                state=UNLIT), px(GREEN))
    # Clear(Z = 0.5): a quad at 0.6 fails LESSEQUAL everywhere, one at 0.4 passes everywhere
    case("clear-z-hides-farther", scene(quad(diffuse=RED, z=0.6), state=UNLIT, clear_z=0.5), BLACK_PX)
    case("clear-z-keeps-nearer", scene(quad(diffuse=RED, z=0.4), state=UNLIT, clear_z=0.5), px(RED))
    # Within one draw the primitives are tested in order: a near red quad, then a far green one
    pos = [[x, y, 0.2] for x, y, _ in QUAD] + [[x, y, 0.8] for x, y, _ in QUAD]
    d = draw(pos, diffuse=[RED] * 4 + [GREEN] * 4, indices=QUAD_INDICES + [i + 4 for i in QUAD_INDICES])
    case("depth-in-primitive-order", scene(d, state=UNLIT), px(RED))


# --- FLAT: the first vertex ----------------------------------------------------------------------------

COLORS = [0xFFFF0000, 0xFF00FF00, 0xFF0000FF, 0xFFFFFF00, 0xFF00FFFF, 0xFFFF00FF]
FLAT = dict(UNLIT, shademode="flat", cullmode="none")


def flat_case(name, d, tris, provoking):
    want = frame(16, 16)
    mask = np.zeros((16, 16), bool)
    for t, dword in zip(tris, provoking):
        m = inside_mask(t)
        assert m.sum() >= 4, "test triangle too small"
        want[m] = px(dword)
        mask |= m
    case(name, scene(d, state=FLAT), want, mask)


def flat_first_vertex():
    # list: triangle i takes vertex 3i
    scr = [[(0, 16), (0, 0), (16, 0)], [(0, 16), (16, 0), (16, 16)]]
    flat_case("flat-list-vertex-3i", draw(on_screen([p for t in scr for p in t]), diffuse=COLORS), scr,
              [COLORS[0], COLORS[3]])
    # strip v0..v3: triangle 0 = (v0, v1, v2) takes v0, triangle 1 = (v1, v2, v3) takes v1
    scr = [(0, 16), (0, 0), (16, 16), (16, 0)]
    flat_case("flat-strip-vertex-i", draw(on_screen(scr), diffuse=COLORS[:4], primitive="trianglestrip"),
              [scr[0:3], scr[1:4]], [COLORS[0], COLORS[1]])
    # fan around the centre: triangle i = (v0, v(i+1), v(i+2)) takes v(i+1)
    scr = [(8, 8), (0, 16), (0, 0), (16, 0), (16, 16)]
    flat_case("flat-fan-vertex-i-plus-1", draw(on_screen(scr), diffuse=COLORS[:5], primitive="trianglefan"),
              [[scr[0], scr[i + 1], scr[i + 2]] for i in range(3)], COLORS[1:4])
    # an indexed list takes the vertex its first index names
    scr = [(0, 16), (0, 0), (16, 0), (16, 16)]
    flat_case("flat-indexed-first-index", draw(on_screen(scr), diffuse=COLORS[:4], indices=[2, 0, 1, 3, 0, 2]),
              [[scr[2], scr[0], scr[1]], [scr[3], scr[0], scr[2]]], [COLORS[2], COLORS[3]])


# --- interpolation ------------------------------------------------------------------------------------

def gouraud_linear():
    # Red 1 at the left edge, 0 at the right; green 1 at the top, 0 at the bottom (identity projection):
    # pixel (row i, column j) samples D3D (x, y) = (j, i), so red = 1 - j/16, green = 1 - i/16.
    d = draw(QUAD, diffuse=[0xFFFF0000, 0xFFFFFF00, 0xFF00FF00, 0xFF000000], indices=QUAD_INDICES)
    rows, cols = np.mgrid[0:16, 0:16]
    want = np.stack([byte(1 - cols / 16), byte(1 - rows / 16), 0 * rows, 0 * rows + 255], axis=-1)
    assert want[0, 0, 0] == 255 and want[0, 8, 0] == 128
    case("gouraud-linear-on-screen", scene(d, state=UNLIT), want, pixel_tol=1)


def perspective_correct():
    # A plane from z = 1 (left edge) to z = 3 (right edge) under a 90° projection: x_ndc = x/z. Along it
    # t runs 0..1 with x = -1 + 4t, z = 1 + 2t, so at screen s = x/z, t = (s + 1)/(4 - 2s);
    # red = 1 - t (perspective-correct), not 1 - (s + 1)/2 (screen-linear).
    proj = d3d.perspective_fov_lh(math.pi / 2, 1.0, 0.5, 10.0)
    d = draw([[-1, -1, 1], [-1, 1, 1], [3, 3, 3], [3, -3, 3]], diffuse=[RED, RED, 0xFF000000, 0xFF000000],
             indices=QUAD_INDICES)
    s = 2 * np.arange(16) / 16 - 1
    red = byte(1 - (s + 1) / (4 - 2 * s))
    assert np.abs(red - byte(1 - (s + 1) / 2)).max() > 40
    want = np.zeros((16, 16, 4), int)
    want[..., 0], want[..., 3] = red, 255
    mask = np.zeros((16, 16), bool)
    mask[8] = True
    case("perspective-correct", scene(d, state=UNLIT, transform={"projection": proj.tolist()}), want, mask,
         channels=(0, 1, 2, 3), pixel_tol=1)


# --- clipping and placement ------------------------------------------------------------------------------

def perspective(zn, zf, fov_y):
    """D3DXMatrixPerspectiveFovLH at aspect 1, written out."""
    ys = 1.0 / math.tan(fov_y / 2)
    return [[ys, 0, 0, 0], [0, ys, 0, 0], [0, 0, zf / (zf - zn), 1], [0, 0, -zn * zf / (zf - zn), 0]]


def near_plane_clipping():
    # A floor triangle at y = -1 reaching from behind the eye (z = -4) to z = 20; near plane z = 2.
    # Drawn: the part with z >= 2, projected (x_s = (x/z·ys + 1)·W/2, ...). Expected by clipping it in view
    # space here and testing pixel centres away from its edges.
    zn, fov, size = 2.0, math.radians(90), 32
    tri3 = [(-6.0, -1.0, -4.0), (6.0, -1.0, -4.0), (0.0, -1.0, 20.0)]

    def at_near(a, b):
        t = (zn - a[2]) / (b[2] - a[2])
        return tuple(a[i] + t * (b[i] - a[i]) for i in range(3))
    far = tri3[2]
    poly = [at_near(tri3[0], far), at_near(tri3[1], far), far]
    scr = [((p[0] / p[2] + 1) * size / 2, (1 - p[1] / p[2]) * size / 2) for p in poly]
    inside, outside = inside_mask(scr, size, size, 0.05), ~inside_mask(scr, size, size, -0.05)
    assert inside.sum() > 50 and outside.sum() > 50
    want = frame(size, size)
    want[inside] = (255, 255, 255, 255)
    sc = scene(draw([list(p) for p in tri3]), state=dict(UNLIT, cullmode="none"), size=(size, size),
               transform={"projection": perspective(zn, 100.0, fov)})
    case("near-plane-clips", sc, want, inside | outside)


def outside_near_and_far():
    # Entirely in front of the near plane (z = 1 < 2) or beyond the far plane (z = 11 > 10): nothing drawn
    for z in (1.0, 11.0):
        sc = scene(draw([[-z, -z, z], [z, -z, z], [0.0, z, z]]), state=dict(UNLIT, cullmode="none"),
                   transform={"projection": perspective(2.0, 10.0, math.radians(90))})
        case(f"clipped-away-at-z-{z:g}", sc, BLACK_PX)


def per_draw_world():
    # The same triangle twice, the second with its own World moving it right by half the screen (clip x + 1)
    t = tri([(0, 0), (4, 0), (0, 4)])
    moved = dict(t, world=[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]])
    ys, xs = np.mgrid[0:16, 0:16]
    first = xs + ys <= 3
    want = frame(16, 16)
    want[first | np.roll(first, 8, axis=1)] = px(WHITE)
    case("draw-world-places-it", scene([t, moved], state=dict(UNLIT, cullmode="none")), want)


for build in (top_left_rule, shared_edges, full_screen, clear_colour, culling, depth_test, flat_first_vertex,
              gouraud_linear, perspective_correct, near_plane_clipping, outside_near_and_far, per_draw_world):
    build()
