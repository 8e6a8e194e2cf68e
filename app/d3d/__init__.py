"""Direct3D 9 as data: its types, D3DCOLOR, the D3DX helpers, and lights in view space.

No GL and no TOML: the scene model, both renderers and the diagnostics share these definitions.
"""
from .color import d3dcolor_bytes, d3dcolor_to_rgba, rgba_to_d3dcolor
from .d3dx import (look_at_lh, normal_matrix, perspective_fov_lh, rotation_x, rotation_y, rotation_z,
                   scaling, transform_points, translation, viewport_transform)
from .lights import ViewLight, f32, fits_float32, normalize, to_view, view_lights
from .types import *  # noqa: F401,F403  (the constants and types, named as in d3d9types.h)
from .types import __all__ as _types_all

__all__ = ["d3dcolor_bytes", "d3dcolor_to_rgba", "rgba_to_d3dcolor", "look_at_lh", "normal_matrix",
           "perspective_fov_lh", "rotation_x", "rotation_y", "rotation_z", "scaling", "transform_points",
           "translation", "viewport_transform", "ViewLight", "f32", "fits_float32", "normalize", "to_view", "view_lights", *_types_all]
