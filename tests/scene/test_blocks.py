"""The lab's grid blocks and terrain: layout, winding, the 16-bit limit and seamless joins."""

import numpy as np
import pytest

from app.scene import BLOCK_FVF, HeightField, Terrain, block_draw, block_indices, block_vertices, frame_draws
from app.d3d import RenderState
from app.scene import Block, HeightFieldSpec, SceneError, parse_scene

WAVES = HeightFieldSpec(kind="waves", amplitude=50.0, wavelength=(300.0, 200.0), phase=(0.3, 0.0))


@pytest.mark.parametrize("cells", [8, 16, 32, 64])
def test_block_counts(cells):
    idx = block_indices(cells)
    v = block_vertices(HeightField(WAVES), cells, 32.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert len(v) == (cells + 1) ** 2
    assert len(idx) == cells * cells * 6
    assert idx.dtype == np.uint16 and int(idx.max()) == (cells + 1) ** 2 - 1
    # every vertex is used; the block spans cells * cell_width
    assert len(np.unique(idx)) == (cells + 1) ** 2
    assert v["position"][:, 0].max() == cells * 32.0 and v["position"][:, 2].max() == cells * 32.0


def test_block_vertex_layout_is_d3d_fvf():
    assert BLOCK_FVF.dtype.itemsize == 28                       # XYZ|NORMAL|DIFFUSE
    assert [BLOCK_FVF.dtype.fields[n][1] for n in ("position", "normal", "diffuse")] == [0, 12, 24]


def test_winding_is_clockwise_seen_from_above():
    """Looking down -y with z up the screen (x right), every triangle turns clockwise, so D3D's default
    CULL_CCW keeps the upper side."""
    v = block_vertices(HeightField(HeightFieldSpec()), 4, 32.0, (0, 0, 0), (0, 0, 0))["position"]
    tris = v[block_indices(4).astype(int).reshape(-1, 3)]
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    # 2D cross product in the (x, z) plane: negative = clockwise for x right, z up
    cross = (b[:, 0] - a[:, 0]) * (c[:, 2] - a[:, 2]) - (b[:, 2] - a[:, 2]) * (c[:, 0] - a[:, 0])
    assert np.all(cross < 0)


def test_16bit_limit():
    assert len(block_indices(255)) == 255 * 255 * 6             # 65536 vertices: the last that fits
    with pytest.raises(ValueError, match="65536"):
        block_indices(256)
    with pytest.raises(SceneError, match=r"\[block\[0\]\] cells: 256 cells give 66049 vertices"):
        parse_scene({"heightfield": {"kind": "flat"}, "block": [{"cells": 256}]}, "x.toml")


def test_shared_edges_are_identical():
    """Neighbouring blocks agree exactly on the vertices they share: position, normal and colour."""
    field = HeightField(WAVES)
    grad = (0xFF204010, 0xFFE0D0C0)
    left = block_vertices(field, 32, 32.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), gradient=grad)
    right = block_vertices(field, 32, 32.0, (1024.0, 0.0, 0.0), (0.0, 0.0, 0.0), gradient=grad)
    up = block_vertices(field, 32, 32.0, (0.0, 0.0, 1024.0), (0.0, 0.0, 0.0), gradient=grad)
    n = 33
    grid = lambda v: v.reshape(n, n)                              # [iz, ix]
    assert np.array_equal(grid(left)[:, -1], grid(right)[:, 0])   # x = 1024 edge, all fields
    assert np.array_equal(grid(left)[-1, :], grid(up)[0, :])      # z = 1024 edge
    # the normals come from the field, not the block: a wave crest is not flattened at the edge
    assert not np.allclose(grid(left)["normal"][:, -1], [0.0, 1.0, 0.0])


def test_waves_normals_match_the_analytic_gradient():
    field = HeightField(WAVES)
    x, z = np.array([10.0, 123.0]), np.array([-40.0, 77.0])
    h = 1e-4
    dx = (field.height(x + h, z) - field.height(x - h, z)) / (2 * h)
    dz = (field.height(x, z + h) - field.height(x, z - h)) / (2 * h)
    expect = np.stack([-dx, np.ones(2), -dz], 1)
    expect /= np.linalg.norm(expect, axis=1, keepdims=True)
    np.testing.assert_allclose(field.normal(x, z), expect, atol=1e-7)


def test_heightmap_bilinear(tmp_path):
    from PIL import Image
    Image.fromarray(np.array([[0, 255], [255, 0]], dtype=np.uint8), "L").save(tmp_path / "h.png")
    spec = HeightFieldSpec(kind="heightmap", image=tmp_path / "h.png", spacing=10.0, scale=100.0,
                           origin=(5.0, 0.0))
    f = HeightField(spec)
    # sample (0,0) sits at world (5, 0); image row 0 holds z = 0
    np.testing.assert_allclose(f.height([5.0, 15.0, 5.0, 10.0], [0.0, 0.0, 10.0, 5.0]), [0, 100, 100, 50])
    np.testing.assert_allclose(f.height([-100.0], [0.0]), [0.0])   # clamped to the edge sample


def test_gradient_colours_are_d3dcolors():
    flat = HeightField(HeightFieldSpec(kind="waves", amplitude=10.0))
    v = block_vertices(flat, 4, 32.0, (0, 0, 0), (0, 0, 0), gradient=(0xFF000000, 0xFFFF8040))
    lo, hi = flat.range
    t = (v["position"][:, 1] - lo) / (hi - lo)
    r = (v["diffuse"] >> 16) & 0xFF
    np.testing.assert_array_equal(r, np.floor(255 * t + 0.5).astype(int))
    assert np.all(v["diffuse"] >> 24 == 0xFF)


def test_far_from_origin_positions_stay_small():
    """Vertices are stored relative to the anchor; the anchor lives in the float64 world matrix."""
    b = Block(cells=4, cell_width=32.0, origin=(1e5, 0.0, 1e5), diffuse=0xFFFFFFFF, gradient=None,
              render_state=RenderState(), world=np.identity(4))
    d = block_draw(b, HeightField(HeightFieldSpec()), anchor=b.origin)
    assert np.abs(d.vertices["position"]).max() == 128.0
    np.testing.assert_array_equal(d.world[3, :3], [1e5, 0.0, 1e5])


def test_terrain_grows_block_by_block_into_2x2():
    template = Block(cells=32, cell_width=32.0, origin=(0.0, 0.0, 0.0), diffuse=0xFFFFFFFF, gradient=None,
                     render_state=RenderState(), world=np.identity(4))
    t = Terrain(HeightField(WAVES), template)
    for _ in range(4):
        t.add_next()
    assert sorted(t.blocks) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    corners = {tuple((d.vertices["position"][0] + d.world[3, :3])[[0, 2]]) for d in t.draws()}
    assert corners == {(0.0, 0.0), (1024.0, 0.0), (0.0, 1024.0), (1024.0, 1024.0)}
    t.add_next()
    assert len(t.blocks) == 5 and max(max(k) for k in t.blocks) == 2   # the next ring starts
    # ensure_around creates what a camera near (1500, 1500) needs, and reuses existing blocks
    draws = t.ensure_around(1500.0, 1500.0, 100.0)
    assert len(draws) == 1 and draws[0] is t.blocks[(1, 1)]


def test_blocks_and_draws_keep_file_order(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("""
[heightfield]
kind = "flat"
[[block]]
cells = 2
[[draw]]
positions = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
[[block]]
cells = 3
""")
    from app.scene import load_scene
    draws = frame_draws(load_scene(p))
    assert [d.vertex_count for d in draws] == [9, 3, 16]


def test_file_order_with_quoted_headers(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("""
[heightfield]
kind = "flat"
[["block"]]
cells = 2
[[draw]]
positions = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
[[ 'block' ]]   # quoted keys are the same table arrays in TOML
cells = 3
""")
    from app.scene import load_scene
    assert [d.vertex_count for d in frame_draws(load_scene(p))] == [9, 3, 16]


def test_unknowable_file_order_is_refused(tmp_path):
    """Inline draw arrays leave no header to order them by against [[block]] tables."""
    p = tmp_path / "s.toml"
    p.write_text('draw = [{positions = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]}]\n'
                 '[heightfield]\nkind = "flat"\n[[block]]\ncells = 2\n')
    from app.scene import load_scene
    with pytest.raises(SceneError, match=r"\[draw\]: cannot tell the file order"):
        load_scene(p)


def test_heightmap_16bit_keeps_its_range(tmp_path):
    from PIL import Image
    Image.fromarray(np.array([[0, 65535], [32768, 0]], dtype=np.uint16)).save(tmp_path / "h16.png")
    with Image.open(tmp_path / "h16.png") as im:
        assert im.mode.startswith("I")
    f = HeightField(HeightFieldSpec(kind="heightmap", image=tmp_path / "h16.png", spacing=1.0, scale=100.0))
    np.testing.assert_allclose(f.height([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]), [0.0, 100.0, 100.0 * 32768 / 65535])
