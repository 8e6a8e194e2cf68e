"""The lab's camera: eye, target and up in world space with orbit, zoom, pan and fly moves."""
from __future__ import annotations

import math

import numpy as np

from .. import d3d
from ..scene import Block, Scene

ORBIT_RADIANS_PER_PIXEL = 0.005
ZOOM_PER_WHEEL_STEP = 0.85
FLY_SPEED = 0.5                  # of the starting eye-target distance, per second
FAST = 4.0                       # Shift while flying


class CameraRig:
    """Eye, target and up in world space (float64), with orbit, zoom, pan and fly moves."""

    def __init__(self, eye, at, up):
        self.eye = np.array(eye, dtype=np.float64)
        self.at = np.array(at, dtype=np.float64)
        self.up = np.array(up, dtype=np.float64)
        self.start_distance = max(float(np.linalg.norm(self.at - self.eye)), 1e-6)

    @classmethod
    def from_scene(cls, scene: Scene) -> "CameraRig":
        if scene.camera is not None:
            c = scene.camera
            return cls(c.eye, c.at, c.up)
        # An explicit transform.view: the eye and axes from its inverse, the target in front of the eye
        # at the depth of the geometry's centre.
        try:
            inv = np.linalg.inv(scene.view)
        except np.linalg.LinAlgError:
            inv = np.identity(4)
        if not np.all(np.isfinite(inv)):
            inv = np.identity(4)
        eye = inv[3, :3] / inv[3, 3] if inv[3, 3] else inv[3, :3]
        forward = d3d.normalize(inv[2, :3])
        up = d3d.normalize(inv[1, :3])
        if not np.linalg.norm(forward) > 0:
            forward = np.array([0.0, 0.0, 1.0])
        if not np.linalg.norm(np.cross(up, forward)) > 1e-9:
            up = np.array([0.0, 1.0, 0.0]) if abs(forward[1]) < 0.99 else np.array([0.0, 0.0, 1.0])
        depth = float((_scene_center(scene) - eye) @ forward)
        if not depth > 1e-6:
            depth = float(np.linalg.norm(_scene_center(scene) - eye)) or 1.0
        return cls(eye, eye + forward * depth, up)

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(self.at - self.eye))

    def _axes(self):
        forward = d3d.normalize(self.at - self.eye)
        right = d3d.normalize(np.cross(self.up, forward))      # left-handed: x = up x z, as D3DXMatrixLookAtLH
        return forward, right, np.cross(forward, right)

    def orbit(self, yaw: float, pitch: float) -> None:
        """Turn the eye around the target: yaw about `up`, pitch toward/away from it (clamped)."""
        axis = d3d.normalize(self.up)
        offset = self.eye - self.at
        r = np.linalg.norm(offset)
        if not r > 0:
            return
        vertical = offset @ axis
        horizontal = offset - vertical * axis
        h = np.linalg.norm(horizontal)
        if h > 1e-12 * r:
            horizontal /= h
        else:
            horizontal = d3d.normalize(np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 0.0, 1.0]))
        theta = math.atan2(h, vertical)                     # angle between offset and up
        theta = min(max(theta - pitch, 0.02), math.pi - 0.02)
        horizontal = horizontal * math.cos(yaw) + np.cross(axis, horizontal) * math.sin(yaw)
        self.eye = self.at + r * (math.cos(theta) * axis + math.sin(theta) * horizontal)

    def zoom(self, steps: float) -> None:
        offset = self.eye - self.at
        r = np.linalg.norm(offset)
        if not r > 0:
            return
        new_r = min(max(r * ZOOM_PER_WHEEL_STEP ** steps, 1e-3 * self.start_distance), 1e3 * self.start_distance)
        self.eye = self.at + offset * (new_r / r)

    def move(self, forward: float, right: float, upward: float) -> None:
        """Fly: eye and target move together along the view's axes (world units)."""
        f, r, _ = self._axes()
        delta = f * forward + r * right + d3d.normalize(self.up) * upward
        self.eye = self.eye + delta
        self.at = self.at + delta

    def pan(self, dx_pixels: float, dy_pixels: float) -> None:
        _, r, u = self._axes()
        scale = self.distance * 0.0015
        delta = (-r * dx_pixels + u * dy_pixels) * scale
        self.eye = self.eye + delta
        self.at = self.at + delta


def _scene_center(scene: Scene) -> np.ndarray:
    """The centre of the scene's bounding box in world space (blocks and draws)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for it in scene.items:
        if isinstance(it, Block):
            span = it.cells * it.cell_width
            pts = np.array([it.origin, np.add(it.origin, (span, 0.0, span))])
            world = it.world
        else:
            pts = it.vertices["position"].astype(np.float64)
            world = it.world
        p = np.c_[pts, np.ones(len(pts))] @ world
        p = p[:, :3] / np.where(p[:, 3:] == 0, 1.0, p[:, 3:])
        lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
    if not np.all(np.isfinite(lo)):
        return np.zeros(3)
    return (lo + hi) / 2
