"""The D3DX matrix helpers the lecture uses, and the normal matrix, in float64 (row vectors, left-handed)."""
from __future__ import annotations

import numpy as np

from .lights import normalize
from .types import FLT_EPSILON, FLT_MAX


def look_at_lh(eye, at, up) -> np.ndarray:
    """D3DXMatrixLookAtLH."""
    eye, at, up = (np.asarray(v, dtype=np.float64) for v in (eye, at, up))
    z = normalize(at - eye)
    x = normalize(np.cross(up, z))
    y = np.cross(z, x)
    m = np.identity(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    m[3, :3] = [-x @ eye, -y @ eye, -z @ eye]
    return m


def perspective_fov_lh(fov_y_radians: float, aspect: float, zn: float, zf: float) -> np.ndarray:
    """D3DXMatrixPerspectiveFovLH: clip z runs 0..1 from near to far."""
    ys = 1.0 / np.tan(fov_y_radians / 2.0)
    xs = ys / aspect
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = xs, ys
    m[2, 2] = zf / (zf - zn)
    m[2, 3] = 1.0
    m[3, 2] = -zn * zf / (zf - zn)
    return m


def translation(x: float, y: float, z: float) -> np.ndarray:
    """D3DXMatrixTranslation."""
    m = np.identity(4)
    m[3, :3] = (x, y, z)
    return m


def scaling(x: float, y: float, z: float) -> np.ndarray:
    """D3DXMatrixScaling."""
    return np.diag([float(x), float(y), float(z), 1.0])


def rotation_x(angle: float) -> np.ndarray:
    """D3DXMatrixRotationX: row vectors, so (0, 1, 0) turns toward +z for a positive angle."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0, 0.0], [0.0, c, s, 0.0], [0.0, -s, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


def rotation_y(angle: float) -> np.ndarray:
    """D3DXMatrixRotationY: (0, 0, 1) turns toward +x for a positive angle."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, -s, 0.0], [0.0, 1.0, 0.0, 0.0], [s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


def rotation_z(angle: float) -> np.ndarray:
    """D3DXMatrixRotationZ: (1, 0, 0) turns toward +y for a positive angle."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, s, 0.0, 0.0], [-s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def normal_matrix(world_view: np.ndarray) -> np.ndarray:
    """The 3x3 that carries row-vector normals into view space: the upper-left 3x3 of the inverse-transpose
    of the FULL 4x4 World·View (Windows inverts the 4x4; for an affine matrix that is the inverse of the
    3x3, for a projective one it is not).

    When the 4x4 is singular D3D9 falls back to World·View's own 3x3. "Singular" is judged at float32
    precision and independent of scale: |det| against the product of the row lengths (Hadamard's bound,
    which |det| reaches for orthogonal rows), so a rank-3 matrix whose float64 determinant is a rounding
    residue (1e-17) counts as singular instead of giving an "inverse" of 1e16.
    """
    m = np.asarray(world_view, dtype=np.float64)
    bound = float(np.prod(np.linalg.norm(m, axis=1)))
    if not abs(float(np.linalg.det(m))) > FLT_EPSILON * bound:
        return m[:3, :3].copy()
    return np.linalg.inv(m).T[:3, :3]


def transform_points(points, matrix) -> np.ndarray:
    """(N, 3) points through a 4x4 D3DMATRIX as D3D9 transforms a position: the whole 4-vector, then
    P4.xyz / P4.w (exactly P4.xyz for an affine matrix). A w of 0 gives ±FLT_MAX, kept finite."""
    m = np.asarray(matrix, np.float64)
    p4 = np.asarray(points, np.float64).reshape(-1, 3) @ m[:3] + m[3]
    w = p4[:, 3:]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        p = np.where(w != 0, p4[:, :3] / np.where(w != 0, w, 1.0), np.sign(p4[:, :3]) * FLT_MAX)
    return np.clip(p, -FLT_MAX, FLT_MAX)


def viewport_transform(clip, width: int, height: int) -> np.ndarray:
    """D3D9's viewport transform of clip positions (N, 4): [x, y, z, rhw] in back-buffer pixels (pixel
    centres on integers, y down), z = z/w in 0..1, rhw = 1/w, as ProcessVertices writes them into a
    D3DFVF_XYZRHW buffer. A vertex with w <= 0 has no screen position: its row is NaN."""
    clip = np.asarray(clip, np.float64).reshape(-1, 4)
    w = clip[:, 3]
    ok = w > 0
    rhw = np.divide(1.0, w, out=np.full(len(w), np.nan), where=ok)
    return np.stack([(clip[:, 0] * rhw + 1.0) * (width / 2.0), (1.0 - clip[:, 1] * rhw) * (height / 2.0),
                     clip[:, 2] * rhw, rhw], axis=1)
