"""Reading a scene file: TOML text in, typed values out, every failure one SceneError line.

The Reader gives typed access to TOML values with messages that name the file, the table and the key;
the section parsers (sections.py) are written against it and never see raw TOML types.
"""
from __future__ import annotations

import math
import re
import sys
import tomllib
from pathlib import Path
from typing import Optional

import numpy as np

from .. import d3d
from ..files import PathError, read_bytes, shown


# A scene file is read whole into memory and parsed by tomllib (pure Python, about 5 MB/s): 64 MiB is
# ten draws of 65536 vertices written out in full (positions, normals, colours, 16-bit indices: about
# 6 MB each), and about 15 s to parse. Larger frames belong in [[block]] tables or the device API.
SCENE_SIZE_LIMIT = 64 * 1024 * 1024
_PLAIN_NAME = re.compile(r"[A-Za-z0-9_.\[\]\"-]+")


def shown_name(name: str) -> str:
    """A table or key name as it may be printed: quoted (repr-style) unless it is plain, so a key with
    a newline or an escape sequence cannot break the one-line message or reach the terminal raw."""
    return name if _PLAIN_NAME.fullmatch(name) else repr(name)


class SceneError(Exception):
    """Bad scene input: one line naming file, table and key, and what is allowed."""

    def __init__(self, file, table: str, key: Optional[str], message: str):
        self.file, self.table, self.key, self.message = str(file), table, key, message
        where = f"[{shown_name(table)}]" if table else "(top level)"
        if key:
            where += f" {shown_name(key)}"
        super().__init__(f"{shown(file)}: {where}: {message}")


def read_toml(path) -> tuple:
    """(parsed table, text) of a scene file; any problem reading it is a SceneError."""
    path = Path(path)
    try:
        data = read_bytes(path, SCENE_SIZE_LIMIT, "scene file")
        text = data.decode("utf-8")
    except PathError as e:
        raise SceneError(path, "", None, str(e).removeprefix(f"{shown(path)}: ")) from None
    except FileNotFoundError:
        raise SceneError(path, "", None, "file not found") from None
    except PermissionError:
        raise SceneError(path, "", None, "permission denied") from None
    except UnicodeDecodeError as e:
        raise SceneError(path, "", None, f"not UTF-8 text ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise SceneError(path, "", None, f"cannot read: {e.strerror}") from None
    text = text.removeprefix("\ufeff")      # a UTF-8 byte-order mark, as some editors write
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        raise SceneError(path, "", None, f"malformed TOML: {e}") from None
    except ValueError:     # an integer beyond Python's int-string limit (sys.get_int_max_str_digits)
        raise SceneError(path, "", None, "malformed TOML: an integer literal has more than "
                                         f"{sys.get_int_max_str_digits()} digits") from None
    except RecursionError:
        raise SceneError(path, "", None, "malformed TOML: arrays or inline tables nested too deeply") from None


_SENTENCE = re.compile(r"(.+?[.!?])(?=\s|$)", re.S)


def description(path) -> str:
    """The first sentence of the comment a scene file opens with (every shipped scene says there what it
    shows), on one line; '' when the file opens with something else or cannot be read. The gallery's
    caption: tomllib drops comments, so this reads the file's first lines itself."""
    try:
        with open(path, "rb") as f:
            head = f.read(1 << 16).decode("utf-8", errors="replace").removeprefix("\ufeff")
    except OSError:
        return ""
    lines = []
    for line in head.splitlines():
        line = line.strip()
        if not line.startswith("#"):
            if line or lines:
                break
            continue
        lines.append(line.lstrip("#").strip())
    text = " ".join(x for x in lines if x)
    m = _SENTENCE.match(text)
    return (m.group(1) if m else text).replace("\x00", "")


class Reader:
    """Typed access to TOML values with messages that name file, table and key."""

    def __init__(self, path: Path):
        self.path = path

    def err(self, table, key, msg):
        return SceneError(self.path, table, key, msg)

    def no_unknown(self, t: dict, allowed, table):
        for k in t:
            if k not in allowed:
                raise self.err(table, k, f"unknown key; allowed: {', '.join(sorted(allowed))}")

    def table(self, t, key, table) -> dict:
        v = t.get(key, {})
        if not isinstance(v, dict):
            raise self.err(table, key, f"must be a table, got {tname(v)}")
        return v

    def array_of_tables(self, t, key, table) -> list:
        v = t.get(key, [])
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            raise self.err(table, key, f"must be an array of tables ([[{key}]]), got {tname(v)}")
        return v

    def number(self, t, key, table, default=None, *, lo=None, hi=None, lo_open=False, required=False,
               unit: str = ""):
        """A finite float32 number in [lo, hi]; `unit` ("radians") is said with the bounds it breaks."""
        if key not in t:
            if required:
                raise self.err(table, key, "required")
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.err(table, key, f"must be a number, got {tname(v)}")
        v = as_float(v)
        if not math.isfinite(v):
            raise self.err(table, key, f"must be a finite number, got {v}")
        if abs(v) > d3d.FLT_MAX:
            raise self.err(table, key, f"must fit a 32-bit float (|x| <= {d3d.FLT_MAX:.6g}), got {v:g}")
        u = f" {unit}" if unit else ""
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise self.err(table, key, f"must be {'>' if lo_open else '>='} {lo:g}{u}, got {v:g}{u}")
        if hi is not None and v > hi:
            raise self.err(table, key, f"must be <= {hi:g}{u}, got {v:g}{u}{degrees_hint(v, unit)}")
        return v

    def integer(self, t, key, table, default=None, *, lo=None, hi=None):
        if key not in t:
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(table, key, f"must be an integer, got {tname(v)}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            allowed = f"in {lo}..{hi}" if lo is not None and hi is not None else (
                f">= {lo}" if lo is not None else f"<= {hi}")
            raise self.err(table, key, f"must be an integer {allowed}, got {v}")
        return v

    def boolean(self, t, key, table, default):
        if key not in t:
            return default
        v = t[key]
        if not isinstance(v, bool):
            raise self.err(table, key, f"must be true or false, got {tname(v)}")
        return v

    def choice(self, t, key, table, choices, default):
        if key not in t:
            return default
        v = t[key]
        if not isinstance(v, str) or v.lower() not in choices:
            raise self.err(table, key, f"must be one of {', '.join(repr(c) for c in choices)}, got {v!r}")
        return v.lower()

    def color(self, t, key, table, default=None, required=False):
        """A D3DCOLOR: an integer 0..0xFFFFFFFF, written as hex."""
        if key not in t:
            if required:
                raise self.err(table, key, "required")
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 0xFFFFFFFF:
            raise self.err(table, key, f"must be a D3DCOLOR integer 0x00000000..0xFFFFFFFF, got {v!r}")
        return v

    def vector(self, t, key, table, n, default=None, required=False) -> Optional[tuple]:
        if key not in t:
            if required:
                raise self.err(table, key, "required")
            return default
        v = t[key]
        if not isinstance(v, list) or len(v) != n:
            raise self.err(table, key, f"must be an array of {n} numbers, got {short(v)}")
        out = []
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise self.err(table, f"{key}[{i}]", f"must be a number, got {tname(x)}")
            x = as_float(x)
            if not math.isfinite(x) or abs(x) > d3d.FLT_MAX:
                raise self.err(table, f"{key}[{i}]", f"must be a finite 32-bit float, got {x:g}")
            out.append(x)
        return tuple(out)

    def matrix(self, t, key, table) -> np.ndarray:
        if key not in t:
            return np.identity(4)
        v = t[key]
        if not (isinstance(v, list) and len(v) == 4 and all(isinstance(r, list) and len(r) == 4 for r in v)):
            raise self.err(table, key, "must be 4 rows of 4 numbers (D3DMATRIX order, translation in row 4)")
        rows = [self.vector({f"{key}[{i}]": row}, f"{key}[{i}]", table, 4) for i, row in enumerate(v)]
        return np.array(rows, dtype=np.float32).astype(np.float64)   # a D3DMATRIX is 16 float32s

    def array(self, t, key, table, n_per, required=False):
        """An array of n_per-vectors as float64 (N, n_per)."""
        if key not in t:
            if required:
                raise self.err(table, key, "required")
            return None
        v = t[key]
        if not isinstance(v, list):
            raise self.err(table, key, f"must be an array of [{', '.join(['x'] * n_per)}] arrays")
        if len(v) == 0:
            raise self.err(table, key, "must not be empty")
        number = (int, float)
        if not all(type(row) is list and len(row) == n_per and all(type(x) in number for x in row) for row in v):
            # Find the first offender for the message (strings and booleans are not numbers, even where
            # NumPy would convert them).
            for i, row in enumerate(v):
                if not isinstance(row, list) or len(row) != n_per:
                    raise self.err(table, f"{key}[{i}]", f"must be an array of {n_per} numbers, got {short(row)}")
                for j, x in enumerate(row):
                    if isinstance(x, bool) or not isinstance(x, number):
                        raise self.err(table, f"{key}[{i}][{j}]", f"must be a number, got {tname(x)}")
        try:
            a = np.array(v, dtype=np.float64)
        except OverflowError:   # a Python int beyond float64 (not from TOML, whose integers are 64-bit)
            a = np.array([[as_float(x) for x in row] for row in v])
        self.finite_rows(a, table, key)
        return a

    def finite_rows(self, a: np.ndarray, table, key, start: int = 0) -> None:
        """Every entry of the (N, k) array `a` a finite 32-bit float; the first one that is not is named
        as key[row][column], rows counted from `start` (the device API checks its vertex streams here)."""
        bad = ~np.isfinite(a) | (np.abs(a) > d3d.FLT_MAX)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise self.err(table, f"{key}[{start + i}][{j}]", f"must be a finite 32-bit float, got {a[i, j]:g}")

    def int_array(self, t, key, table, lo, hi, what):
        v = t[key]
        if not isinstance(v, list) or not all(isinstance(x, int) and not isinstance(x, bool) for x in v):
            raise self.err(table, key, f"must be an array of integers ({what})")
        if v and not (lo <= min(v) and max(v) <= hi):
            i = next(i for i, x in enumerate(v) if not lo <= x <= hi)
            raise self.err(table, f"{key}[{i}]", f"must be in {lo}..{hi} ({what}), got {v[i]}")
        return np.array(v, dtype=np.int64)


def tname(v) -> str:
    return {bool: "a boolean", int: "an integer", float: "a float", str: "a string", list: "an array",
            dict: "a table"}.get(type(v), type(v).__name__)


def as_float(x) -> float:
    """float(x), with integers beyond float64 as infinity (refused later as not a 32-bit float)."""
    try:
        return float(x)
    except OverflowError:
        return math.copysign(math.inf, x)


def degrees_hint(v: float, unit: str) -> str:
    """'; that looks like degrees (...)' for an angle in radians that only makes sense as degrees."""
    if unit == "radians" and v > 2.0 * math.pi:
        return f"; that looks like degrees: D3DLIGHT9's angles are radians ({v:g}° = {math.radians(v):.6g} radians)"
    return ""


def fits_f32(m) -> bool:
    """Every entry finite and representable as a 32-bit float (what the GPU receives)."""
    return d3d.fits_float32(m)


def short(v) -> str:
    s = repr(v)
    return s if len(s) <= 40 else s[:37] + "..."
