"""The height field every [[block]] samples: y = f(x, z) and its normal, in float64 on arrays.

Blocks share one field, normals included, so neighbouring blocks agree on every edge vertex and the
lighting shows no seam.
"""
from __future__ import annotations

import numpy as np

from .. import d3d
from .model import HeightFieldSpec


class HeightField:
    """y = f(x, z) in world units, with its gradient, evaluated in float64 on arrays."""

    def __init__(self, spec: HeightFieldSpec):
        self.spec = spec
        self._img = None
        if spec.kind == "heightmap":
            from PIL import Image
            with Image.open(spec.image) as im:
                # 16-bit grayscale keeps its precision (white = 65535); anything else is read as 8-bit L.
                if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                    raw, white = np.asarray(im, dtype=np.float64), 65535.0
                else:
                    raw, white = np.asarray(im.convert("L"), dtype=np.float64), 255.0
                self._img = np.clip(raw, 0.0, white) / white * spec.scale

    @property
    def range(self) -> tuple:
        return self.spec.range

    def height(self, x, z) -> np.ndarray:
        s = self.spec
        x, z = np.asarray(x, np.float64), np.asarray(z, np.float64)
        if s.kind == "waves":
            # y = height + amplitude * sin(2πx/λx + φx) * cos(2πz/λz + φz)
            kx, kz = 2 * np.pi / s.wavelength[0], 2 * np.pi / s.wavelength[1]
            return s.height + s.amplitude * np.sin(kx * x + s.phase[0]) * np.cos(kz * z + s.phase[1])
        if s.kind == "heightmap":
            return s.height + self._bilinear((x - s.origin[0]) / s.spacing, (z - s.origin[1]) / s.spacing)
        return np.full(np.broadcast(x, z).shape, s.height)

    def normal(self, x, z) -> np.ndarray:
        """Unit surface normals (N, 3) from the field's gradient: N ∝ (-∂y/∂x, 1, -∂y/∂z)."""
        s = self.spec
        x, z = np.asarray(x, np.float64), np.asarray(z, np.float64)
        if s.kind == "waves":
            kx, kz = 2 * np.pi / s.wavelength[0], 2 * np.pi / s.wavelength[1]
            dx = s.amplitude * kx * np.cos(kx * x + s.phase[0]) * np.cos(kz * z + s.phase[1])
            dz = -s.amplitude * kz * np.sin(kx * x + s.phase[0]) * np.sin(kz * z + s.phase[1])
        elif s.kind == "heightmap":
            h = s.spacing
            dx = (self.height(x + h, z) - self.height(x - h, z)) / (2 * h)
            dz = (self.height(x, z + h) - self.height(x, z - h)) / (2 * h)
        else:
            dx = dz = np.zeros(np.broadcast(x, z).shape)
        n = np.stack([-dx, np.ones_like(dx), -dz], axis=-1)
        return d3d.normalize(n)

    def _bilinear(self, u, v):
        img = self._img
        rows, cols = img.shape
        u = np.clip(u, 0.0, cols - 1.0)
        v = np.clip(v, 0.0, rows - 1.0)
        u0 = np.minimum(np.floor(u).astype(np.int64), max(cols - 2, 0))
        v0 = np.minimum(np.floor(v).astype(np.int64), max(rows - 2, 0))
        u1, v1 = np.minimum(u0 + 1, cols - 1), np.minimum(v0 + 1, rows - 1)
        fu, fv = u - u0, v - v0
        top = img[v0, u0] * (1 - fu) + img[v0, u1] * fu
        bot = img[v1, u0] * (1 - fu) + img[v1, u1] * fu
        return top * (1 - fv) + bot * fv
