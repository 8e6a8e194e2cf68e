"""What only the reference's rasterizer promises: its exact integer coverage against a brute-force
top-left rule in exact fractions, the 1/256 snap, and llvmpipe's rules for WIREFRAME and POINT fill.
The rules GL and the reference share (top-left, culling, depth, FLAT, interpolation, clipping) are
cases of tests/backends/raster_cases.py, run on both."""
from __future__ import annotations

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
