"""D3DCOLOR: a DWORD 0xAARRGGBB whose bytes lie in memory as B, G, R, A (little-endian).

The GPU reads those four bytes as they are; only the NumPy reference and the diagnostics turn them into
RGBA floats, here.
"""
from __future__ import annotations

import numpy as np


def d3dcolor_bytes(dwords) -> np.ndarray:
    """The bytes of D3DCOLOR DWORDs as they lie in memory: B, G, R, A (little-endian 0xAARRGGBB)."""
    return np.asarray(dwords, dtype="<u4").reshape(-1, 1).view(np.uint8).reshape(-1, 4)


def d3dcolor_to_rgba(dwords) -> np.ndarray:
    """D3DCOLOR DWORDs as float64 RGBA in 0..1, the colour a D3D9 device sees (for the reference)."""
    bgra = d3dcolor_bytes(dwords).astype(np.float64) / 255.0
    return bgra[:, [2, 1, 0, 3]]


def rgba_to_d3dcolor(rgba) -> np.ndarray:
    """Float RGBA (N, 4) as D3DCOLOR DWORDs 0xAARRGGBB: each channel saturated, then round(c·255) with
    0.5 rounding up, as the colour buffer and ProcessVertices store it."""
    c = np.floor(np.clip(np.asarray(rgba, np.float64).reshape(-1, 4), 0.0, 1.0) * 255.0 + 0.5).astype(np.uint32)
    return (c[:, 3] << 24) | (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]
