"""Lights as D3D9's vertex pipeline uses them: moved into view space by View only.

This is the one place that transforms lights (position with w = 1, direction with w = 0) and the one
guarded normalize. It is also the one place that says what a View which SetLight could not foresee does
to a light (`lost`): a direction that becomes zero or overflows 32-bit floats is L = 0 (a directional
light then adds only its ambient term, a spot nothing: rho = 0 is outside its cone), a position that
overflows is beyond any Range (the light adds nothing). Such a light never reaches a shader. The GL renderer's uniforms, the diagnostics and the scene validation use it; the
NumPy reference and the bench's ground truth keep their own on purpose (they check the code that uses
this one).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .types import FLT_MAX, Light


def f32(v):
    """A value as D3D9 holds it: rounded to float32 (returned as float64, or a tuple of them).

    Every D3DLIGHT9 and D3DMATERIAL9 field, every matrix and vertex value is a 32-bit float in D3D9; the
    front ends round what they are given here, so everything derived on the CPU (cone cosines,
    view-space lights, folded constants, bounds) starts from the value the GPU gets."""
    if isinstance(v, np.ndarray):
        with np.errstate(over="ignore"):
            return v.astype(np.float32).astype(np.float64)
    if isinstance(v, (tuple, list)):
        return tuple(float(np.float32(x)) for x in v)
    return float(np.float32(v))


def fits_float32(v) -> bool:
    """Every entry finite and within float32's range, as the GPU and D3D9's float32 pipeline hold it."""
    return bool(np.all(np.abs(np.asarray(v, np.float64)) <= FLT_MAX))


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
    direction: np.ndarray      # (3,) normalize(Direction·View) (w = 0); zero when lost
    lost: str = ""             # "", "direction" or "position": what View took out of float32 range

    @property
    def adds_nothing(self) -> bool:
        """True for a light that adds exactly zero everywhere: a point or spot light whose position
        overflowed, a spot whose direction is gone. (A directional one without direction keeps its
        ambient term.)"""
        return self.lost == "position" or (self.lost == "direction" and self.light.type == "spot")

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
    """The light moved into view space by `view` (a D3DMATRIX, row vectors), with what it lost there."""
    view = np.asarray(view, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        position = (np.append(np.asarray(light.position, np.float64), 1.0) @ view)[:3]
        raw = (np.append(np.asarray(light.direction, np.float64), 0.0) @ view)[:3]
        direction = normalize(raw) if fits_float32(raw) else np.zeros(3)
    lost = ""
    if light.type in ("point", "spot") and not fits_float32(position):
        lost = "position"
    elif light.type in ("directional", "spot") and not np.any(direction):
        lost = "direction"
    return ViewLight(index=index, light=light, position=position, direction=direction, lost=lost)


def view_lights(slots, view) -> list:
    """The enabled lights of a scene (LightSlots, in index order) in view space: the GPU's slot order."""
    return [to_view(s.light, view, s.index) for s in slots if s.enabled]
