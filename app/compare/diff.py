"""Image comparison for CI: fuzzy matching and a heat-map diff picture.

Matching follows Skia Gold's / Mozilla reftest's fuzzy rule: a pixel differs when any channel (alpha
included) differs by more than `max_diff`; two images match when at most `max_pixels` pixels differ.
Everything is vectorised NumPy on (H, W, 4) arrays, first row = top, as app.files reads them: uint8,
or uint16 for 16-bit images, which are compared at their own depth (same_depth says how).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEPTHS = {np.dtype(np.uint8): 8, np.dtype(np.uint16): 16}


@dataclass(frozen=True)
class CompareResult:
    """What compare() found. `per_pixel` is the (H, W) max channel difference, in the images' levels
    (0..255, or 0..65535 for 16-bit images)."""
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
    """An (H, W, 3|4) uint8 or uint16 image as (H, W, 4): RGB gets an opaque alpha."""
    a = np.asarray(img)
    if a.dtype not in DEPTHS or a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 4) uint8 or uint16 image, got {a.dtype} {a.shape}")
    if a.shape[2] == 3:
        a = np.concatenate([a, np.full(a.shape[:2] + (1,), np.iinfo(a.dtype).max, a.dtype)], axis=2)
    return a


def to_8bit(img) -> np.ndarray:
    """A uint16 image scaled to 8 bits, round to nearest (65535 -> 255, 32896 -> 128); uint8 unchanged."""
    a = np.asarray(img)
    if a.dtype == np.uint8:
        return a
    return np.floor(a.astype(np.float64) * (255.0 / 65535.0) + 0.5).astype(np.uint8)


def same_depth(a, b) -> tuple:
    """(a, b, note): two images at one depth. Two 16-bit images stay 16-bit; with one 8-bit image the
    16-bit one is scaled to 8 bits. `note` says which, for the output (None for two 8-bit images)."""
    a, b = np.asarray(a), np.asarray(b)
    da, db = DEPTHS.get(a.dtype), DEPTHS.get(b.dtype)
    if da == db == 16:
        return a, b, "compared at 16 bits per channel"
    if da == db:
        return a, b, None
    which = "A" if da == 16 else "B"
    return to_8bit(a), to_8bit(b), f"compared at 8 bits per channel ({which} scaled from 16 bits)"


def compare(a, b, max_diff: int = 0) -> CompareResult:
    """Compare image `a` (actual) with `b` (expected); both (H, W, 3|4) of the same size and depth."""
    a, b = as_rgba(a), as_rgba(b)
    if a.shape != b.shape:
        raise ValueError(f"image sizes differ: {a.shape[1]}x{a.shape[0]} vs {b.shape[1]}x{b.shape[0]}")
    if a.dtype != b.dtype:
        raise ValueError(f"image depths differ ({a.dtype} vs {b.dtype}): bring them to one (same_depth)")
    if max_diff < 0:
        raise ValueError(f"max_diff must be >= 0, got {max_diff}")
    per_pixel = np.abs(a.astype(np.int32) - b.astype(np.int32)).max(axis=2).astype(a.dtype)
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
    if d.dtype == np.uint16:    # the picture is 8-bit: any 16-bit difference shows as at least 1
        d = np.ceil(d / 257.0).astype(np.uint8)
        b = to_8bit(b)
    luma = b[..., :3].astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    grey = np.rint(40.0 + 0.3 * luma).astype(np.uint8)
    out = np.empty(b.shape[:2] + (4,), np.uint8)
    out[..., :3] = grey[..., None]
    out[..., 3] = 255
    hit = d > 0
    out[hit, :3] = heat_colors(d[hit])
    return out
