"""The lab's camera: eye, target and up in world space with orbit, zoom, pan and fly moves, and the two
limits the scene sets them: zooming out stops before the far plane clips the scene, and orbiting stops
above the terrain."""
from __future__ import annotations

import itertools
import math
from typing import Callable, Optional

import numpy as np

from .. import d3d
from ..scene import Block, HeightField, Scene

ORBIT_RADIANS_PER_PIXEL = 0.005
ZOOM_PER_WHEEL_STEP = 0.85
PAN_PER_PIXEL = 0.0015           # of the eye-target distance
FLY_SPEED = 0.5                  # of the starting eye-target distance, per second
FAST = 4.0                       # Shift while flying
GROUND_MARGIN = 0.02             # of the starting eye-target distance: how close the eye may come to the terrain
FAR_MARGIN = 1e-3                # zoom-out keeps the scene this fraction of the far distance nearer than far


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

    def orbit(self, yaw: float, pitch: float, clearance: Optional[Callable] = None) -> None:
        """Turn the eye around the target: yaw about `up`, pitch toward/away from it (clamped).

        `clearance(eye)`, if given, is how far an eye position is above the ground (< 0: below). A pitch
        that would take the eye below stops at the ground; a turn that would even without pitch is not
        made; an eye already below may always move up.
        """
        new = self._orbited(yaw, pitch)
        if new is None:
            return
        if clearance is None or clearance(new) >= min(0.0, clearance(self.eye)):
            self.eye = new
            return
        if clearance(self._orbited(yaw, 0.0)) < 0:
            return
        lo, hi = 0.0, 1.0               # the largest share of the pitch that keeps the eye clear
        for _ in range(40):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if clearance(self._orbited(yaw, mid * pitch)) >= 0 else (lo, mid)
        self.eye = self._orbited(yaw, lo * pitch)

    def _orbited(self, yaw: float, pitch: float) -> Optional[np.ndarray]:
        """Where orbit(yaw, pitch) puts the eye (None: the eye is on the target)."""
        axis = d3d.normalize(self.up)
        offset = self.eye - self.at
        r = np.linalg.norm(offset)
        if not r > 0:
            return None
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
        return self.at + r * (math.cos(theta) * axis + math.sin(theta) * horizontal)

    def zoom(self, steps: float, limit: float = math.inf) -> None:
        """Eye toward (steps > 0) or away from the target; zooming out stops at distance `limit` (an eye
        already farther stays where it is)."""
        offset = self.eye - self.at
        r = np.linalg.norm(offset)
        if not r > 0:
            return
        new_r = min(max(r * ZOOM_PER_WHEEL_STEP ** steps, 1e-3 * self.start_distance), 1e3 * self.start_distance)
        if new_r > r:
            new_r = min(new_r, max(limit, r))
        self.eye = self.at + offset * (new_r / r)

    def zoom_limit(self, corners: np.ndarray, far: float) -> float:
        """The farthest eye-target distance, along the current view direction, at which every point in
        `corners` (N, 3) lies nearer than the far plane: a point's view depth is (p - at).forward + r."""
        forward = d3d.normalize(self.at - self.eye)
        return far * (1 - FAR_MARGIN) - float(np.max((corners - self.at) @ forward))

    def move(self, forward: float, right: float, upward: float) -> None:
        """Fly: eye and target move together along the view's axes (world units)."""
        f, r, _ = self._axes()
        delta = f * forward + r * right + d3d.normalize(self.up) * upward
        self.eye = self.eye + delta
        self.at = self.at + delta

    def pan(self, dx_pixels: float, dy_pixels: float) -> None:
        _, r, u = self._axes()
        scale = self.distance * PAN_PER_PIXEL
        delta = (-r * dx_pixels + u * dy_pixels) * scale
        self.eye = self.eye + delta
        self.at = self.at + delta


def far_plane(projection: np.ndarray) -> float:
    """The view-space depth of a D3D projection's far plane (row vectors: clip = v @ P): on the view
    axis, where z_clip = w_clip. D3DXMatrixPerspectiveFovLH and OrthoLH both give their zf; a matrix
    without one (an infinite far plane) gives inf."""
    p = np.asarray(projection, dtype=np.float64)
    den = p[2, 2] - p[2, 3]
    far = (p[3, 3] - p[3, 2]) / den if den else math.inf
    return float(far) if far > 0 and math.isfinite(far) else math.inf


def scene_corners(scene: Scene) -> Optional[np.ndarray]:
    """The 8 corners (8, 3) of the scene's world-space bounding box: draws' vertices, blocks' footprints
    with the height field's range (None: nothing to draw)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    heights = scene.heightfield.range if scene.heightfield is not None else (0.0, 0.0)
    for it in scene.items:
        if isinstance(it, Block):
            o, span = np.asarray(it.origin, np.float64), it.cells * it.cell_width
            pts = _corners(o + (0.0, heights[0], 0.0), o + (span, heights[1], span))
        elif it.fvf.rhw:
            continue                        # pre-transformed: screen space, not in the world
        else:
            pts = it.vertices["position"]
        p = d3d.transform_points(pts, it.world)
        lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
    if not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
        return None
    return _corners(lo, hi)


def _corners(lo, hi) -> np.ndarray:
    """The 8 corners of the box lo..hi."""
    pick = np.array(list(itertools.product((0, 1), repeat=3)))
    return np.stack([np.asarray(lo, np.float64), np.asarray(hi, np.float64)])[pick, np.arange(3)]


def _scene_center(scene: Scene) -> np.ndarray:
    corners = scene_corners(scene)
    return np.zeros(3) if corners is None else (corners[0] + corners[-1]) / 2


def ground(scene: Scene) -> Optional[tuple]:
    """(world -> block space matrix, the block's origin y, its HeightField): the ground the orbit keeps
    the eye above, the first block's terrain in its own space; None when the scene has no blocks (or
    the block's World has no inverse). The web page's orbit takes the same (app/web)."""
    block = next((it for it in scene.items if isinstance(it, Block)), None)
    if block is None or scene.heightfield is None:
        return None
    try:
        to_block = np.linalg.inv(block.world)
    except np.linalg.LinAlgError:
        return None
    return to_block, block.origin[1], HeightField(scene.heightfield)


def ground_clearance(scene: Scene, margin: float) -> Optional[Callable]:
    """clearance(eye): how far a world point is above the terrain plus `margin`, in the first block's
    own space (where the height field is y = f(x, z) + origin y); None when the scene has no blocks."""
    if (found := ground(scene)) is None:
        return None
    to_block, base, field = found

    def clearance(eye) -> float:
        x, y, z, w = np.append(np.asarray(eye, np.float64), 1.0) @ to_block
        x, y, z = (x / w, y / w, z / w) if w else (x, y, z)
        return float(y - (base + field.height(x, z)) - margin)
    return clearance
