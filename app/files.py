"""Every file this tool reads or writes, safely.

Outputs are written atomically (a temporary file in the same folder, then a rename), so a crash, a
signal or a bad input never leaves a half-written image, table or report where a good one is expected,
and every temporary file is removed on every exit path. Before any work, an output is refused when
writing it would destroy something: one of the command's own inputs, a folder, a device or a FIFO.
Inputs are read only from regular files, with a size limit, so a FIFO never hangs a command and
/dev/zero never fills the memory.
"""
from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image


class PathError(Exception):
    """A path this tool refuses to read or write: the message is one line naming the path."""


def shown(path) -> str:
    """A path as it may be printed on one line: control characters and bytes that are not UTF-8 are
    escaped (a file name may hold a newline, an escape sequence or invalid UTF-8)."""
    text = os.fsdecode(path) if isinstance(path, (bytes, os.PathLike)) else str(path)
    text = text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    return text if text.isprintable() else repr(text)[1:-1]


def count(n: int, noun: str, plural: str = None) -> str:
    """'1 block', '4 blocks', '1 vertex', '3 vertices': a number with its noun, as printed."""
    return f"{n} {noun if n == 1 else plural or noun + 's'}"


# --- inputs -----------------------------------------------------------------------------------------

def read_bytes(path, limit: int, what: str = "file") -> bytes:
    """The whole content of a regular file of at most `limit` bytes (else PathError)."""
    try:
        # O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer, forever.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except IsADirectoryError:
        raise PathError(f"{shown(path)}: is a directory, not {_a(what)}") from None
    try:
        st = os.fstat(fd)
        _refuse_irregular(path, st.st_mode, what)
        if st.st_size > limit:
            raise PathError(f"{shown(path)}: {st.st_size} bytes; {_a(what)} may have at most {limit} bytes")
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(limit + 1)
        if len(data) > limit:   # it grew while we read it
            raise PathError(f"{shown(path)}: more than {limit} bytes; {_a(what)} may have at most {limit} bytes")
        return data
    finally:
        os.close(fd)


def check_regular_input(path, what: str = "file") -> None:
    """Refuse an input that exists but is not a regular file (a FIFO would hang a reader)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise PathError(f"{shown(path)}: no such file") from None
    except OSError as e:
        raise PathError(f"{shown(path)}: cannot read ({e.strerror})") from None
    _refuse_irregular(path, st.st_mode, what)


def _refuse_irregular(path, mode: int, what: str) -> None:
    """PathError unless `mode` is a regular file's: a directory or a FIFO, device or socket is named."""
    if stat.S_ISDIR(mode):
        raise PathError(f"{shown(path)}: is a directory, not {_a(what)}")
    if not stat.S_ISREG(mode):
        raise PathError(f"{shown(path)}: is not a regular file ({_kind(mode)}); give {_a(what)}")


def _a(what: str) -> str:
    """'a scene file', 'an image'."""
    return f"{'an' if what[:1] in 'aeiou' else 'a'} {what}"


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a plain file"


# --- outputs ----------------------------------------------------------------------------------------

def check_output(path, inputs=()) -> Path:
    """Refuse, before any work, an output path whose writing would destroy something.

    Refused: a folder, an existing file that is not a regular file (the rename would replace a device
    node or a FIFO by a plain file), and any of the command's `inputs` (the same file after symlinks,
    `..` and hard links). Returns the path to write: symlinks followed, so a link keeps pointing at its
    target and the target is what is replaced.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise PathError(f"{shown(path)}: cannot use as output ({e.strerror})") from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise PathError(f"{shown(path)}: is a folder; give a file name for the output")
        if not stat.S_ISREG(st.st_mode):
            raise PathError(f"{shown(path)}: is {_kind(st.st_mode)}, not a regular file; refusing to "
                            "replace it with the output")
        inp = matching_input(path, inputs)
        if inp is not None:
            raise PathError(f"{shown(path)}: is the input {shown(inp)}; writing the output there would "
                            "destroy it (give another output path)")
    return Path(os.path.realpath(path))


def check_output_folder(path, for_file=None) -> None:
    """Refuse, before any work, an output folder that does not exist, is not a folder or cannot be
    written, naming the output (`for_file`) rather than a temporary file that would fail in it."""
    path = Path(path)
    who = shown(for_file if for_file is not None else path)
    if not path.exists():
        raise PathError(f"{who}: output folder {shown(path)} does not exist")
    if not path.is_dir():
        raise PathError(f"{who}: {shown(path)} is not a folder")
    if not os.access(path, os.W_OK | os.X_OK):
        raise PathError(f"{who}: output folder {shown(path)} is not writable")


def matching_input(path, inputs):
    """The first of `inputs` that is the same file as `path` (after symlinks, `..` and hard links)."""
    for inp in inputs:
        try:
            if os.path.samefile(path, inp):
                return inp
        except OSError:
            continue
    return None


# Temporary files that exist right now: removed on every exit path, signals included (remove_temporaries).
_live_temporaries: set = set()


def remove_temporaries() -> None:
    """Delete every temporary file a write left behind (called when a signal ends the command)."""
    for tmp in list(_live_temporaries):
        try:
            os.unlink(tmp)
        except OSError:
            pass
        _live_temporaries.discard(tmp)


def _atomic(path, write) -> Path:
    """Call write(binary file) on a temporary file beside `path`, then rename it into place."""
    path = Path(os.path.realpath(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    _live_temporaries.add(tmp)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)   # mkstemp makes 0600; give the file the usual permissions
        with os.fdopen(fd, "wb") as f:
            write(f)
        try:
            st = os.stat(path)
        except FileNotFoundError:
            st = None
        if st is not None and not stat.S_ISREG(st.st_mode):   # appeared since check_output
            raise PathError(f"{shown(path)}: is {_kind(st.st_mode)}, not a regular file; not replaced")
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    finally:
        _live_temporaries.discard(tmp)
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


def check_image_name(path, option: str = "-o") -> None:
    """Refuse, before any work, an image output whose name promises a format we do not write (a .jpg
    must hold JPEG bytes, never PNG ones): one line naming the option, the name and what is allowed."""
    suffix = Path(path).suffix
    if suffix.lower() not in IMAGE_FORMATS:
        raise PathError(f"{option} {shown(path)}: cannot write a {suffix or 'suffix-less'} image; the name must "
                        f"end in {', '.join(IMAGE_FORMATS)} (PNG as `render` writes it, or RGB JPEG)")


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


GRAY16_MODES = ("I;16", "I;16L", "I;16B", "I")   # Pillow's 16-bit grayscale (older Pillow: I)


def read_image(path) -> np.ndarray:
    """Any image Pillow knows as (H, W, 4) RGBA at its own depth: uint16 for 16-bit grayscale (converting
    it through Pillow's RGBA would clip 65535 to 255), uint8 for everything else (Pillow itself reads
    16-bit colour PNGs at 8 bits)."""
    check_regular_input(path, "image")
    with Image.open(path) as im:
        if im.mode in GRAY16_MODES:
            g = np.clip(np.asarray(im, dtype=np.int64), 0, 65535).astype(np.uint16)
            return np.dstack([g, g, g, np.full_like(g, 65535)])
        return np.asarray(im.convert("RGBA"), dtype=np.uint8).copy()
