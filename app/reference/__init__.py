"""The independent NumPy reference renderer: D3D9 fixed-function lighting from the spec, rasterised
the way the GL renderer's llvmpipe does it, so the two can be compared pixel for pixel (cli check).

Independent by design: it keeps its own light transform, normalize and lighting equation instead of
app.d3d.lights and the shaders, because it exists to check them.
"""
from __future__ import annotations

from .lighting import Surface, shade, vertex_colors, view_lights, view_space
from .render import estimate_bytes, render

__all__ = ["render", "estimate_bytes", "vertex_colors", "shade", "Surface", "view_lights", "view_space"]
