"""The D3DX matrix helpers the lecture uses, and the normal matrix, in float64 (row vectors, left-handed)."""
from __future__ import annotations

import numpy as np

from .lights import normalize
from .types import FLT_EPSILON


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
    """The 3x3 that carries row-vector normals into view space: inverse-transpose of World·View.

    When World·View is singular D3D9 falls back to the matrix itself. "Singular" is judged at float32
    precision and independent of scale: |det| against the product of the row lengths (Hadamard's bound,
    which |det| reaches for orthogonal rows), so a rank-2 matrix whose float64 determinant is a rounding
    residue (1e-17) counts as singular instead of giving an "inverse" of 1e16.
    """
    m3 = np.asarray(world_view, dtype=np.float64)[:3, :3]
    bound = float(np.prod(np.linalg.norm(m3, axis=1)))
    if not abs(float(np.linalg.det(m3))) > FLT_EPSILON * bound:
        return m3.copy()
    return np.linalg.inv(m3).T

