"""Lights as D3D9's vertex pipeline uses them: moved into view space by View only.

This is the one place that transforms lights (position with w = 1, direction with w = 0) and the one
guarded normalize. The GL renderer's uniforms, the diagnostics and the scene validation use it; the
NumPy reference and the bench's ground truth keep their own on purpose (they check the code that uses
this one).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .types import Light


def normalize(v) -> np.ndarray:
    """v / |v| along the last axis, in float64; a zero vector stays zero (GLSL's normalize(vec3(0)) is
    NaN, and D3D9 never lets a zero normal or direction turn into one)."""
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


@dataclass(frozen=True)
class ViewLight:
    """One D3DLIGHT9 in view space, float64. `direction` is unit length (zero stays zero)."""
    index: int                 # its SetLight index
    light: Light               # the light as set, in world space
    position: np.ndarray       # (3,) Position·View (w = 1)
    direction: np.ndarray      # (3,) normalize(Direction·View) (w = 0)

    @property
    def type(self) -> str:
        return self.light.type

    @property
    def cos_half_theta(self) -> float:
        return math.cos(self.light.theta / 2.0)

    @property
    def cos_half_phi(self) -> float:
        return math.cos(self.light.phi / 2.0)


def to_view(light: Light, view, index: int = 0) -> ViewLight:
    """The light moved into view space by `view` (a D3DMATRIX, row vectors)."""
    view = np.asarray(view, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        position = (np.append(np.asarray(light.position, np.float64), 1.0) @ view)[:3]
        direction = normalize((np.append(np.asarray(light.direction, np.float64), 0.0) @ view)[:3])
    return ViewLight(index=index, light=light, position=position, direction=direction)


def view_lights(slots, view) -> list:
    """The enabled lights of a scene (LightSlots, in index order) in view space: the GPU's slot order."""
    return [to_view(s.light, view, s.index) for s in slots if s.enabled]
