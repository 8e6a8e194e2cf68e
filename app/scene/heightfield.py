"""The height field every [[block]] samples: y = f(x, z) and its normal, in float64 on arrays.

Blocks share one field, normals included, so neighbouring blocks agree on every edge vertex and the
lighting shows no seam.
"""
from __future__ import annotations

import warnings

import numpy as np

from .. import d3d
from ..files import PathError, check_regular_input
from .model import HeightFieldSpec

# A grid never needs more samples than its blocks have vertices: the lab's largest terrain is 8x8
# blocks of at most 255 cells, 2041^2 (4.2 million) vertices, so 4096^2 leaves a margin of 4. Checked
# from the image header before anything is decoded (a 28 KB PNG can claim 13370x13370 pixels).
HEIGHTMAP_MAX_PIXELS = 4096 * 4096
# Grayscale modes Pillow gives, and the value of white: 8-bit L, 16-bit I;16 (Pillow < 10: I).
GRAYSCALE_WHITE = {"L": 255.0, "I;16": 65535.0, "I;16L": 65535.0, "I;16B": 65535.0, "I": 65535.0}


# Pillow's mode letters in words, for the refusal of an image that is not greyscale.
MODE_WORDS = {"RGB": "an RGB colour", "RGBA": "an RGBA colour", "P": "a paletted colour", "PA": "a paletted "
              "colour (with alpha)", "LA": "a grayscale-with-alpha", "La": "a grayscale-with-alpha", "CMYK": "a CMYK "
              "colour", "YCbCr": "a YCbCr colour", "LAB": "a Lab colour", "HSV": "an HSV colour",
              "F": "a 32-bit floating-point", "RGBX": "an RGB colour", "RGBa": "an RGBA colour"}


def _grey_palette(im) -> bool:
    """True when every palette entry the image uses is a grey (r = g = b) and none is transparent."""
    if "transparency" in im.info:
        return False
    palette = np.asarray(im.getpalette() or [], dtype=np.int64).reshape(-1, 3)
    used = np.unique(np.asarray(im))
    return bool(used.max(initial=0) < len(palette)) and bool(np.all(palette[used] == palette[used][:, :1]))


def read_heightmap(path) -> np.ndarray:
    """A grayscale height map as float64 heights 0..1 (rows run along z), or ValueError with one line.

    Only grayscale is accepted, as the scene format says: a colour image would have to be reduced to one
    channel by some rule the user did not choose, and Pillow reads 16-bit colour PNGs at 8 bits. A 1-bit
    image (0 or 1) and a paletted one whose entries are all grey are the grayscale they show, and read
    as such.
    """
    try:
        check_regular_input(path, "height map image")
    except PathError as e:
        raise ValueError(str(e)) from None
    from PIL import Image
    with warnings.catch_warnings():
        warnings.simplefilter("error")        # Pillow's DecompressionBombWarning is refused here, not printed
        try:
            with Image.open(path) as im:
                w, h = im.size
                if w * h > HEIGHTMAP_MAX_PIXELS:
                    raise ValueError(f"{w}x{h} pixels; a height map may have at most {HEIGHTMAP_MAX_PIXELS} "
                                     "(4096x4096) samples")
                im.load()
                if im.mode == "1" or (im.mode == "P" and _grey_palette(im)):
                    im = im.convert("L")     # 1-bit and grey-palette images are the grayscale they show
                if im.mode not in GRAYSCALE_WHITE:
                    raise ValueError(f"is {MODE_WORDS.get(im.mode, f'a {im.mode}')} image; a height map must be "
                                     "grayscale (8- or 16-bit, 1-bit, or paletted with grey entries only); "
                                     "convert it, e.g. Image.open(p).convert('L')")
                raw, white = np.asarray(im, dtype=np.float64), GRAYSCALE_WHITE[im.mode]
        except ValueError:
            raise
        except (Image.DecompressionBombWarning, Image.DecompressionBombError) as e:   # raised by open()
            size = str(e).split(")")[0].split("(")[-1]       # "178756900 pixels"
            raise ValueError(f"{size}; a height map may have at most {HEIGHTMAP_MAX_PIXELS} (4096x4096) "
                             "samples") from None
        except (Exception, Warning) as e:     # Pillow reports bad images with many exception types
            first = (str(e).strip().splitlines() or [type(e).__name__])[0]
            raise ValueError(f"not a readable image ({first})") from None
    return np.clip(raw, 0.0, white) / white


class HeightField:
    """y = f(x, z) in world units, with its gradient, evaluated in float64 on arrays."""

    def __init__(self, spec: HeightFieldSpec):
        self.spec = spec
        self._img = None
        if spec.kind == "heightmap":
            self._img = read_heightmap(spec.image) * spec.scale

    @property
    def range(self) -> tuple:
        return self.spec.range

    @property
    def samples(self) -> "np.ndarray | None":
        """A height map's heights (rows z, columns x) in world units, before `height` is added; None for
        the flat and waves kinds (formulas). For a program that evaluates the field itself (the page)."""
        return self._img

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
