"""Output files. Every file is written atomically (temporary file in the same folder, then rename), so
a crash or a bad input never leaves a half-written image, table or report where a good one is expected."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image


def _atomic(path, write) -> Path:
    """Call write(binary file) on a temporary file beside `path`, then rename it into place."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)   # mkstemp makes 0600; give the file the usual permissions
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def write_png(path, rgba: np.ndarray) -> Path:
    """Write an (H, W, 4) uint8 RGBA array, first row = top of the image."""
    rgba = np.ascontiguousarray(rgba, dtype=np.uint8)
    if rgba.ndim != 3 or rgba.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 4) image, got shape {rgba.shape}")
    mode = "RGBA" if rgba.shape[2] == 4 else "RGB"
    return _atomic(path, lambda f: Image.fromarray(rgba, mode).save(f, format="PNG"))


# The image formats write_image knows, by file suffix (lower case): suffix -> Pillow format.
IMAGE_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG"}


def write_image(path, rgba: np.ndarray) -> Path:
    """Write an (H, W, 4) uint8 RGBA array in the format the suffix names (IMAGE_FORMATS), atomically.
    PNG keeps every byte (write_png); JPEG (lossy, Pillow's default quality) has no alpha and gets the
    RGB channels."""
    fmt = IMAGE_FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise ValueError(f"{path}: cannot write this image format; use {', '.join(IMAGE_FORMATS)}")
    if fmt == "PNG":
        return write_png(path, rgba)
    rgba = np.asarray(rgba, dtype=np.uint8)
    if rgba.ndim != 3 or rgba.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 4) image, got shape {rgba.shape}")
    rgb = np.ascontiguousarray(rgba[:, :, :3])
    return _atomic(path, lambda f: Image.fromarray(rgb, "RGB").save(f, format=fmt))


def write_text(path, text: str) -> Path:
    """Write UTF-8 text (Markdown, JSON, HTML) atomically."""
    return _atomic(path, lambda f: f.write(text.encode("utf-8")))


def read_png(path) -> np.ndarray:
    """Read any image Pillow knows as (H, W, 4) uint8 RGBA."""
    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA"), dtype=np.uint8).copy()
