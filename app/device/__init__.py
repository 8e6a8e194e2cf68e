"""The device API: the lecture's D3D9 calls in Python (contract: docs/device-api.md).

    from app.device import *          # or: import app.device as d3d9

Device (device.py) records each draw with the state in force into the scene model and renders it with
the same Renderer as `render`; the structs, D3DError, D3D9Warning and vertex_array are in structs.py, the constants
and what each render state value means in constants.py, the D3DX helpers in d3dx.py (their one home is
app/d3d/d3dx.py), and the scene-file writer behind save_scene in scenefile.py.
"""
from .constants import *  # noqa: F401,F403  (D3DRS_*, D3DSHADE_*, D3DFVF_*, ... with their d3d9types.h values)
from .constants import __all__ as _constant_names
from .d3dx import (D3DXMatrixIdentity, D3DXMatrixLookAtLH, D3DXMatrixPerspectiveFovLH, D3DXMatrixRotationX,
                   D3DXMatrixRotationY, D3DXMatrixRotationZ, D3DXMatrixScaling, D3DXMatrixTranslation)
from .device import Device
from .structs import D3D9Warning, D3DLIGHT9, D3DMATERIAL9, D3DError, vertex_array

__all__ = ["Device", "D3DLIGHT9", "D3DMATERIAL9", "D3DError", "D3D9Warning", "vertex_array", "D3DXMatrixIdentity",
           "D3DXMatrixTranslation", "D3DXMatrixScaling", "D3DXMatrixRotationX", "D3DXMatrixRotationY",
           "D3DXMatrixRotationZ", "D3DXMatrixLookAtLH", "D3DXMatrixPerspectiveFovLH", *_constant_names]
