"""Image comparison for CI: fuzzy matching and a heat-map diff picture.

Matching follows Skia Gold's / Mozilla reftest's fuzzy rule: a pixel differs when any channel (alpha
included) differs by more than `max_diff`; two images match when at most `max_pixels` pixels differ.
Everything is vectorised NumPy on (H, W, 4) uint8 arrays, first row = top, as app.images reads them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np



@dataclass(frozen=True)
class CompareResult:
    """What compare() found. `per_pixel` is the (H, W) max channel difference, 0..255."""
    per_pixel: np.ndarray
    max_diff: int               # the threshold used: a pixel differs when its difference exceeds it
    max_difference: int         # the largest per-pixel difference anywhere
    differing_pixels: int       # pixels whose difference exceeds max_diff

    @property
    def shape(self) -> tuple:
        return self.per_pixel.shape

    @property
    def total_pixels(self) -> int:
        return int(self.per_pixel.size)

    def matches(self, max_pixels: int = 0) -> bool:
        return self.differing_pixels <= max_pixels

    def summary(self) -> str:
        return f"max difference: {self.max_difference}, differing pixels: {self.differing_pixels}"


def as_rgba(img) -> np.ndarray:
    """An (H, W, 3|4) uint8 image as (H, W, 4): RGB gets an opaque alpha."""
    a = np.asarray(img)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 4) uint8 image, got {a.dtype} {a.shape}")
    if a.shape[2] == 3:
        a = np.concatenate([a, np.full(a.shape[:2] + (1,), 255, np.uint8)], axis=2)
    return a


def compare(a, b, max_diff: int = 0) -> CompareResult:
    """Compare image `a` (actual) with `b` (expected); both (H, W, 3|4) uint8 of the same size."""
    a, b = as_rgba(a), as_rgba(b)
    if a.shape != b.shape:
        raise ValueError(f"image sizes differ: {a.shape[1]}x{a.shape[0]} vs {b.shape[1]}x{b.shape[0]}")
    if max_diff < 0:
        raise ValueError(f"max_diff must be >= 0, got {max_diff}")
    per_pixel = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2).astype(np.uint8)
    return CompareResult(per_pixel=per_pixel, max_diff=int(max_diff),
                         max_difference=int(per_pixel.max(initial=0)),
                         differing_pixels=int(np.count_nonzero(per_pixel > max_diff)))


# Heat-map stops on a log2 scale of the difference: 1 LSB is already pure red against the dark grey
# background (the "black" end of black -> red -> yellow -> white), 16 is yellow, 255 is white.
_STOPS_D = np.log2(np.array([1.0, 16.0, 255.0]))
_STOPS_RGB = np.array([[255, 0, 0], [255, 255, 0], [255, 255, 255]], dtype=np.float64)


def heat_colors(d) -> np.ndarray:
    """RGB uint8 heat-map colours for differences d (>= 1); same shape as d plus a channel axis."""
    t = np.log2(np.clip(np.asarray(d, dtype=np.float64), 1.0, 255.0))
    rgb = np.stack([np.interp(t, _STOPS_D, _STOPS_RGB[:, c]) for c in range(3)], axis=-1)
    return np.rint(rgb).astype(np.uint8)


def diff_image(a, b) -> np.ndarray:
    """(H, W, 4) uint8 picture of where `a` differs from the expected `b`.

    Identical pixels show a faded grey copy of `b` (40..116, so white never looks like a difference);
    differing pixels show the heat-map colour of their max channel difference.
    """
    a, b = as_rgba(a), as_rgba(b)
    d = compare(a, b).per_pixel
    luma = b[..., :3].astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    grey = np.rint(40.0 + 0.3 * luma).astype(np.uint8)
    out = np.empty(b.shape[:2] + (4,), np.uint8)
    out[..., :3] = grey[..., None]
    out[..., 3] = 255
    hit = d > 0
    out[hit, :3] = heat_colors(d[hit])
    return out
