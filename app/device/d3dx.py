"""The D3DX matrix helpers under their D3DX names. Their one home is app/d3d/d3dx.py (the scene files'
[camera] uses the same functions): each returns a 4x4 float64 D3DMATRIX, row vectors, angles in
radians."""
from __future__ import annotations

import numpy as np

from ..d3d import d3dx


def D3DXMatrixIdentity() -> np.ndarray:
    return np.identity(4)


D3DXMatrixTranslation = d3dx.translation
D3DXMatrixScaling = d3dx.scaling
D3DXMatrixRotationX = d3dx.rotation_x
D3DXMatrixRotationY = d3dx.rotation_y
D3DXMatrixRotationZ = d3dx.rotation_z
D3DXMatrixLookAtLH = d3dx.look_at_lh
D3DXMatrixPerspectiveFovLH = d3dx.perspective_fov_lh
