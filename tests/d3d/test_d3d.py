"""D3D9 types and D3DX helpers against values worked out by hand."""
import numpy as np

from app import d3d


def test_d3dcolor_bytes_are_bgra_in_memory():
    assert d3d.d3dcolor_bytes([0xFF102030]).tolist() == [[0x30, 0x20, 0x10, 0xFF]]
    np.testing.assert_allclose(d3d.d3dcolor_to_rgba([0x80102030]), [np.array([0x10, 0x20, 0x30, 0x80]) / 255])


def test_look_at_lh_puts_the_target_on_plus_z():
    v = d3d.look_at_lh((0, 0, -5), (0, 0, 0), (0, 1, 0))
    np.testing.assert_allclose(np.array([0, 0, 0, 1.0]) @ v, [0, 0, 5, 1])     # 5 units ahead
    np.testing.assert_allclose(np.array([1, 0, 0, 1.0]) @ v, [1, 0, 5, 1])     # +x stays right


def test_perspective_fov_lh_maps_near_far_to_0_1():
    p = d3d.perspective_fov_lh(np.pi / 2, 2.0, 1.0, 11.0)
    near, far = np.array([0, 0, 1, 1.0]) @ p, np.array([0, 0, 11, 1.0]) @ p
    assert near[2] / near[3] == 0.0 and abs(far[2] / far[3] - 1.0) < 1e-15
    assert abs(p[0, 0] - 0.5) < 1e-15 and abs(p[1, 1] - 1.0) < 1e-15            # xs = ys / aspect


def test_normal_matrix_is_the_inverse_transpose():
    wv = np.diag([2.0, 4.0, 8.0, 1.0])
    np.testing.assert_allclose(d3d.normal_matrix(wv), np.diag([0.5, 0.25, 0.125]))
    tiny = np.diag([1e-3, 1e-3, 1e-3, 1.0])                                     # scale, not singular
    np.testing.assert_allclose(d3d.normal_matrix(tiny), np.diag([1e3, 1e3, 1e3]))


def test_singular_world_view_falls_back_to_itself():
    """D3D9 uses World·View itself when it has no inverse, also when float64 rounding leaves a
    determinant of 1e-17 instead of 0 (a rank-2 matrix)."""
    rank2 = np.identity(4)
    rank2[:3, :3] = [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6], [0.7, 0.8, 0.9]]
    assert np.linalg.det(rank2[:3, :3]) != 0.0
    np.testing.assert_array_equal(d3d.normal_matrix(rank2), rank2[:3, :3])
    flat = np.diag([1.0, 0.0, 1.0, 1.0])
    np.testing.assert_array_equal(d3d.normal_matrix(flat), flat[:3, :3])


def test_material_source_falls_back_to_the_material():
    st = d3d.RenderState()                                   # diffuse COLOR1, specular COLOR2
    both = d3d.FVF(normal=True, diffuse=True, specular=True)
    assert d3d.material_source(st, "diffuse", both) == "color1"
    assert d3d.material_source(st, "specular", both) == "color2"
    assert d3d.material_source(st, "specular", d3d.FVF(diffuse=True)) == "material"   # no COLOR2
    assert d3d.material_source(st.updated(colorvertex=False), "diffuse", both) == "material"
