"""The reference rasterizer on hand-placed geometry: coverage (top-left rule, snapping), culling,
the depth test, flat shading's first vertex, clipping at the near and far planes, interpolation and
8-bit output. Expected pixels come from the rules themselves (worked out here by hand or with an
independent brute-force test in exact fractions), never from the rasterizer."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from app.reference import render
from app.scene import parse_scene

W = H = 16


def to_clip(px, py, width=W, height=H):
    """Pixel coordinates (D3D: pixel centres on integers, y down) to clip x, y with w = 1."""
    return 2.0 * px / width - 1.0, 1.0 - 2.0 * py / height


def tri_draw(points, colors=None, z=0.5, primitive="trianglelist", width=W, height=H, **state):
    pos = []
    for p in points:
        x, y = to_clip(p[0], p[1], width, height)
        pos.append([x, y, p[2] if len(p) > 2 else z])
    d = {"primitive": primitive, "fvf": "xyz|diffuse", "positions": pos,
         "diffuse": colors or [0xFFFFFFFF] * len(points)}
    if state:
        d["render_state"] = state
    return d


def scene(*draws, width=W, height=H, clear=0xFF000000, clear_z=1.0, cull="none", **state):
    data = {"target": {"width": width, "height": height, "clear": clear, "clear_z": clear_z},
            "render_state": {"lighting": False, "cullmode": cull, **state}, "draw": list(draws)}
    return parse_scene(data, "test.toml")


def covered(sc):
    return render(sc)[1]


def pixels(mask):
    return {(int(c), int(r)) for r, c in zip(*np.nonzero(mask))}


# --- coverage -----------------------------------------------------------------------------------------

def test_top_left_rule_on_pixel_centres():
    # Vertices on pixel centres: the top edge (y=0) and left edge (x=0) are in, the hypotenuse is out.
    cov = covered(scene(tri_draw([(0, 0), (4, 0), (0, 4)])))
    assert pixels(cov) == {(x, y) for x in range(4) for y in range(4) if x + y <= 3}


def test_adjacent_triangles_cover_a_square_exactly_once():
    # Two triangles sharing a diagonal: pixels [1, 5) x [1, 5), none on the right or bottom edge.
    sc = scene(tri_draw([(1, 1), (5, 1), (5, 5), (1, 1), (5, 5), (1, 5)],
                        colors=[0xFFFF0000] * 3 + [0xFF0000FF] * 3))
    img, cov = render(sc)
    assert pixels(cov) == {(x, y) for x in range(1, 5) for y in range(1, 5)}
    red = np.all(img[..., :3] == [255, 0, 0], axis=2)
    blue = np.all(img[..., :3] == [0, 0, 255], axis=2)
    assert not np.any(red & blue) and red.sum() + blue.sum() == 16
    # The diagonal is a left edge of the upper-right (red) triangle, a right edge of the blue one.
    assert pixels(red) == {(x, y) for x in range(1, 5) for y in range(1, 5) if x >= y}


def _brute_force(verts, width, height):
    """Pixel centres inside the triangle by the top-left rule, in exact fractions: strictly inside all
    three edges, or on an edge that is a top edge (horizontal, triangle below) or a left edge
    (triangle to its right)."""
    out = set()
    v = [(Fraction(x), Fraction(y)) for x, y in verts]
    for i in range(3):
        a, b, c = v[i], v[(i + 1) % 3], v[(i + 2) % 3]
        if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) == 0:
            return out   # degenerate
    for py in range(height):
        for px in range(width):
            inside = True
            for i in range(3):
                a, b, c = v[i], v[(i + 1) % 3], v[(i + 2) % 3]
                side_c = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
                side_p = (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])
                if side_p == 0:
                    if a[1] == b[1]:
                        ok = c[1] > a[1]                      # top edge
                    else:
                        x_edge = a[0] + (c[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
                        ok = c[0] > x_edge                    # left edge
                elif (side_p > 0) != (side_c > 0):
                    ok = False
                else:
                    ok = True
                if not ok:
                    inside = False
                    break
            if inside:
                out.add((px, py))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_coverage_matches_a_brute_force_top_left_rule(seed):
    # Vertices stay inside the clip volume (x, y in [-1/2, size - 1/2]): clipping would add vertices
    # that are on the edges only up to the 1/256 snap.
    rng = np.random.default_rng(seed)
    for k in range(25):
        if k % 2:   # integer and half-integer vertices put many pixel centres exactly on edges
            verts = [(int(rng.integers(-1, 2 * W)) / 2, int(rng.integers(-1, 2 * H)) / 2) for _ in range(3)]
        else:       # any point of the 1/256 sub-pixel grid (snapping changes nothing)
            verts = [(int(rng.integers(-128, 256 * W - 127)) / 256, int(rng.integers(-128, 256 * H - 127)) / 256)
                     for _ in range(3)]
        got = pixels(covered(scene(tri_draw(verts))))
        assert got == _brute_force(verts, W, H), verts


def test_vertices_snap_to_a_256th_of_a_pixel():
    # x = 2 + 1/1024 snaps to 2 (a 256th grid), so the left edge passes through the pixel centres at
    # x = 2 and includes them, as the unsnapped edge would not.
    e = 1.0 / 1024
    cov = covered(scene(tri_draw([(2 + e, 0), (2 + e, 8), (10, 0)])))
    assert (2, 1) in pixels(cov)


# --- culling ------------------------------------------------------------------------------------------

CW = [(2, 2), (12, 2), (2, 12)]     # clockwise as seen on screen (y down): right, then down-left
CCW = [(2, 2), (2, 12), (12, 2)]


@pytest.mark.parametrize("cull, cw_drawn, ccw_drawn",
                         [("none", True, True), ("ccw", True, False), ("cw", False, True)])
def test_cull_modes(cull, cw_drawn, ccw_drawn):
    assert covered(scene(tri_draw(CW), cull=cull)).any() == cw_drawn
    assert covered(scene(tri_draw(CCW), cull=cull)).any() == ccw_drawn


def test_default_cull_keeps_the_lab_grid_seen_from_above():
    # D3D's default CULL_CCW keeps triangles that are clockwise on screen.
    data = {"target": {"width": W, "height": H}, "render_state": {"lighting": False},
            "draw": [tri_draw(CW)]}
    assert covered(parse_scene(data, "t.toml")).any()


# --- depth --------------------------------------------------------------------------------------------

RED, GREEN = 0xFFFF0000, 0xFF00FF00
FULL = [(-1, -1), (17, -1), (-1, 17), (17, -1), (17, 17), (-1, 17)]


def quad(z, color, **state):
    return tri_draw([(x, y, z) for x, y in FULL], colors=[color] * 6, **state)


def centre_colour(sc):
    return tuple(render(sc)[0][8, 8, :3])


@pytest.mark.parametrize("first_z, second_z, state, expect", [
    (0.6, 0.3, {}, (0, 255, 0)),                                         # nearer second wins
    (0.3, 0.6, {}, (255, 0, 0)),                                         # farther second loses
    (0.5, 0.5, {}, (0, 255, 0)),                                         # LESSEQUAL: tie to the later
    (0.5, 0.5, {"zfunc": "less"}, (255, 0, 0)),                          # LESS: tie stays
    (0.5, 0.5, {"zfunc": "equal"}, (0, 255, 0)),
    (0.3, 0.6, {"zfunc": "greater"}, (0, 255, 0)),
    (0.3, 0.6, {"zfunc": "never"}, (255, 0, 0)),
    (0.3, 0.6, {"zfunc": "always"}, (0, 255, 0)),
    (0.3, 0.6, {"zfunc": "notequal"}, (0, 255, 0)),
    (0.5, 0.5, {"zfunc": "notequal"}, (255, 0, 0)),
    (0.3, 0.6, {"zenable": False}, (0, 255, 0)),                         # no test: last wins
])
def test_depth_functions(first_z, second_z, state, expect):
    assert centre_colour(scene(quad(first_z, RED), quad(second_z, GREEN, **state))) == expect


def test_zwriteenable_false_tests_but_does_not_write():
    # The first quad (no write) passes against the clear, the second is then tested against 1.0 too.
    sc = scene(quad(0.3, RED, zwriteenable=False), quad(0.6, GREEN))
    assert centre_colour(sc) == (0, 255, 0)
    sc = scene(quad(0.3, RED), quad(0.6, GREEN, zwriteenable=False))
    assert centre_colour(sc) == (255, 0, 0)


def test_clear_z_limits_what_is_drawn():
    assert not covered(scene(quad(0.6, RED), clear_z=0.5)).any()
    assert covered(scene(quad(0.4, RED), clear_z=0.5)).all()


def test_depth_within_one_draw_follows_primitive_order():
    # One trianglelist: near red quad first, far green quad second (LESSEQUAL): red stays.
    d = tri_draw([(x, y, 0.2) for x, y in FULL] + [(x, y, 0.8) for x, y in FULL],
                 colors=[RED] * 6 + [GREEN] * 6)
    assert centre_colour(scene(d)) == (255, 0, 0)


# --- flat shading -------------------------------------------------------------------------------------

COLS = [0xFFFF0000, 0xFF00FF00, 0xFF0000FF, 0xFFFFFF00]


def test_flat_list_uses_vertex_3i():
    img, _ = render(scene(tri_draw([(0, 0), (16, 0), (0, 16)], colors=COLS[:3]), shademode="flat"))
    assert tuple(img[2, 2, :3]) == (255, 0, 0)


def test_flat_strip_uses_vertex_i():
    # Strip v0 (0,0), v1 (16,0), v2 (0,16), v3 (16,16): triangle 0 = (0,1,2), triangle 1 = (1,3,2).
    pts = [(0, 0), (16, 0), (0, 16), (16, 16)]
    img, _ = render(scene(tri_draw(pts, colors=COLS, primitive="trianglestrip"), shademode="flat"))
    assert tuple(img[2, 2, :3]) == (255, 0, 0)        # above the diagonal: triangle 0, v0
    assert tuple(img[13, 13, :3]) == (0, 255, 0)      # below it: triangle 1, v1


def test_flat_fan_uses_vertex_i_plus_1():
    # Fan centre v0 (0,0): triangle 0 = (0,1,2) -> v1, triangle 1 = (0,2,3) -> v2.
    pts = [(0, 0), (16, 0), (16, 16), (0, 16)]
    img, _ = render(scene(tri_draw(pts, colors=COLS, primitive="trianglefan"), shademode="flat"))
    assert tuple(img[2, 12, :3]) == (0, 255, 0)
    assert tuple(img[12, 2, :3]) == (0, 0, 255)


# --- interpolation and output -------------------------------------------------------------------------

def test_gouraud_interpolates_linearly_with_w_one_and_rounds_to_nearest():
    # Left edge (x_s = 0) black, right edge (x_s = 16) white: pixel column c gets c/16.
    pts = [(0, -1), (16, -1), (0, 17), (16, -1), (16, 17), (0, 17)]
    cols = [0xFF000000, 0xFFFFFFFF, 0xFF000000, 0xFFFFFFFF, 0xFFFFFFFF, 0xFF000000]
    img, _ = render(scene(tri_draw(pts, colors=cols)))
    expect = [math.floor(c / 16 * 255 + 0.5) for c in range(16)]
    assert img[5, :, 0].tolist() == expect
    assert img[5, 8, 0] == 128      # exactly 0.5 rounds up


def test_perspective_correct_interpolation():
    # Projection maps view (x, y, z) to clip (x, y, z/2, z): w = z. Left side at z = 1, right at z = 3,
    # spanning x_s 0..16: colour is linear in view space, so at screen fraction s the weight of the
    # right vertex is (s/3) / ((1-s)/1 + s/3).
    proj = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0.5, 1], [0, 0, 0, 0]]
    z1, z3 = 1.0, 3.0
    pos = [[-1 * z1, 2 * z1, z1], [1 * z3, 2 * z3, z3], [-1 * z1, -2 * z1, z1],
           [1 * z3, 2 * z3, z3], [1 * z3, -2 * z3, z3], [-1 * z1, -2 * z1, z1]]
    cols = [0xFF000000, 0xFFFFFFFF, 0xFF000000, 0xFFFFFFFF, 0xFFFFFFFF, 0xFF000000]
    data = {"target": {"width": W, "height": H}, "transform": {"projection": proj},
            "render_state": {"lighting": False, "cullmode": "none"},
            "draw": [{"fvf": "xyz|diffuse", "positions": pos, "diffuse": cols}]}
    img, _ = render(parse_scene(data, "t.toml"))
    for c in (2, 8, 13):
        s = c / 16
        t = (s / z3) / ((1 - s) / z1 + s / z3)
        assert abs(int(img[8, c, 0]) - math.floor(t * 255 + 0.5)) <= 0, c


def test_specular_is_added_and_saturated_only_when_enabled():
    d = {"fvf": "xyz|diffuse|specular", "positions": [[-1, 1, 0.5], [3, 1, 0.5], [-1, -3, 0.5]],
         "diffuse": [0x80A06040] * 3, "specular": [0xFF80F010] * 3}
    img, _ = render(scene(d, specularenable=True))
    assert tuple(img[2, 2]) == (255, 255, 0x50, 0x80)    # alpha is colour0's
    img, _ = render(scene(d, specularenable=False))
    assert tuple(img[2, 2]) == (0xA0, 0x60, 0x40, 0x80)


def test_clear_colour_is_a_d3dcolor():
    img, cov = render(scene(clear=0x80102030))
    assert not cov.any()
    assert np.all(img == np.array([0x10, 0x20, 0x30, 0x80], np.uint8))


def test_lit_half_grey_rounds_to_128():
    data = {"target": {"width": 4, "height": 4}, "material": {"diffuse": [0.5, 0.5, 0.5, 1.0]},
            "render_state": {"cullmode": "none"},
            "light": [{"type": "directional", "direction": [0.0, 0.0, 1.0], "diffuse": [1.0, 1.0, 1.0, 1.0]}],
            "draw": [{"fvf": "xyz|normal", "positions": [[-1, 1, 0.5], [3, 1, 0.5], [-1, -3, 0.5]],
                      "normals": [[0, 0, -1]] * 3}]}
    img, _ = render(parse_scene(data, "t.toml"))
    assert tuple(img[1, 1]) == (128, 128, 128, 255)


# --- clipping -----------------------------------------------------------------------------------------

def _perspective(zn, zf, fov_y, aspect):
    ys = 1.0 / math.tan(fov_y / 2)
    return [[ys / aspect, 0, 0, 0], [0, ys, 0, 0], [0, 0, zf / (zf - zn), 1], [0, 0, -zn * zf / (zf - zn), 0]]


def test_near_plane_clipping_keeps_the_visible_part():
    # A floor triangle at y = -1 reaching from behind the eye (z = -4) to z = 20; near plane z = 2.
    # Expected: the part with z >= 2, projected (x_s = (x/z * ys/aspect + 1) W/2, ...), tested here
    # by clipping in view space and a point-in-polygon test away from the edges.
    zn, zf, fov, size = 2.0, 100.0, math.radians(90), 32
    proj = _perspective(zn, zf, fov, 1.0)
    tri = [(-6.0, -1.0, -4.0), (6.0, -1.0, -4.0), (0.0, -1.0, 20.0)]
    data = {"target": {"width": size, "height": size}, "transform": {"projection": proj},
            "render_state": {"lighting": False, "cullmode": "none"},
            "draw": [{"fvf": "xyz", "positions": [list(p) for p in tri]}]}
    cov = render(parse_scene(data, "t.toml"))[1]

    def inter(a, b):   # where segment a-b crosses z = zn
        t = (zn - a[2]) / (b[2] - a[2])
        return tuple(a[i] + t * (b[i] - a[i]) for i in range(3))
    far = tri[2]
    poly = [inter(tri[0], far), inter(tri[1], far), far]            # the part in front of the near plane
    ys = 1.0 / math.tan(fov / 2)
    scr = [((p[0] / p[2] * ys + 1) * size / 2, (1 - p[1] / p[2] * ys) * size / 2) for p in poly]

    def signed_dist(px, py):
        d = []
        for i in range(3):
            (ax, ay), (bx, by) = scr[i], scr[(i + 1) % 3]
            n = math.hypot(bx - ax, by - ay)
            d.append(((bx - ax) * (py - ay) - (by - ay) * (px - ax)) / n)
        return d

    orient = 1 if signed_dist(*np.mean(scr, axis=0))[0] > 0 else -1
    inside = outside = 0
    for r in range(size):
        for c in range(size):
            d = [orient * v for v in signed_dist(c, r)]
            if min(d) > 0.05:
                assert cov[r, c], (c, r)
                inside += 1
            elif min(d) < -0.05:
                assert not cov[r, c], (c, r)
                outside += 1
    assert inside > 50 and outside > 50


def test_geometry_behind_the_near_plane_or_beyond_far_is_not_drawn():
    proj = _perspective(2.0, 10.0, math.radians(90), 1.0)
    for z in (1.0, 11.0):
        data = {"target": {"width": 16, "height": 16}, "transform": {"projection": proj},
                "render_state": {"lighting": False, "cullmode": "none"},
                "draw": [{"fvf": "xyz", "positions": [[-z, -z, z], [z, -z, z], [0.0, z, z]]}]}
        assert not render(parse_scene(data, "t.toml"))[1].any()


def test_draws_with_their_own_world_are_placed_by_it():
    # The same triangle drawn twice, the second moved right by half the screen (clip x + 1).
    t = tri_draw([(0, 0), (4, 0), (0, 4)])
    moved = dict(t, world=[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]])
    got = pixels(covered(scene(t, moved)))
    first = {(x, y) for x in range(4) for y in range(4) if x + y <= 3}
    assert got == first | {(x + 8, y) for x, y in first}


# --- wireframe and point (approximate fill modes) -----------------------------------------------------

def test_wireframe_draws_edges_not_the_interior():
    cov = covered(scene(tri_draw([(1, 1), (13, 1), (1, 13)]), fillmode="wireframe"))
    assert cov[1, 5] and cov[6, 1]          # top and left edges
    assert not cov[4, 4]                   # interior
    assert not cov[14, 14]


def test_point_fill_draws_the_vertices():
    cov = covered(scene(tri_draw([(2, 3), (12, 3), (2, 11)]), fillmode="point"))
    assert pixels(cov) == {(2, 3), (12, 3), (2, 11)}


def test_wireframe_lines_follow_the_diamond_exit_rule():
    # Triangle (2,5), (8,5), (2,11), vertices on pixel centres; llvmpipe draws each edge as a 1-pixel
    # parallelogram whose ends move half a pixel where the diamond-exit rule says so, filled top-left:
    #   (2,5)->(8,5): starts in its diamond (drawn), ends in one (not drawn): columns 2..7 of row 5;
    #   (8,5)->(2,11): x-major diagonal, both ends pulled in half a pixel: x in (2.5, 8.5], one pixel
    #   per column from (8,5) to (3,10);
    #   (2,11)->(2,5): y-major, the end at (2,5) pulled down to 5.5, the start edge y = 11 is a bottom
    #   edge and excluded: rows 6..10 of column 2. The pixel (2,11) is left out.
    cov = covered(scene(tri_draw([(2, 5), (8, 5), (2, 11)]), fillmode="wireframe"))
    expect = ({(c, 5) for c in range(2, 8)} | {(8 - k, 5 + k) for k in range(6)}
              | {(2, r) for r in range(6, 11)})
    assert pixels(cov) == expect
