"""Reading a scene file: TOML text in, typed values out, every failure one SceneError line.

The Reader gives typed access to TOML values with messages that name the file, the table and the key;
the section parsers (sections.py) are written against it and never see raw TOML types.
"""
from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path
from typing import Optional

import numpy as np

from .. import d3d
from ..d3d import rules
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

    def check(self, table, problem: Optional[rules.Problem]) -> None:
        """A rule's Problem (d3d.rules) as this file's SceneError: the model's field is the file's key."""
        if problem is not None:
            raise self.err(table, problem.at(problem.field), problem.message)

    def raw_number(self, t, key, table, default=None, *, required=False):
        """A number as a float, only its type checked (d3d.rules checks the value)."""
        if key not in t:
            if required:
                raise self.err(table, key, "required")
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.err(table, key, f"must be a number, got {tname(v)}")
        return rules.as_float(v)

    def number(self, t, key, table, default=None, bounds: rules.Bounds = rules.ANY, *, required=False):
        """A finite float32 number within `bounds` (whose unit, "radians", is said with them)."""
        v = self.raw_number(t, key, table, default, required=required)
        if key in t and (msg := rules.number_problem(v, bounds)) is not None:
            raise self.err(table, key, msg)
        return v

    def integer(self, t, key, table, default=None, *, lo=None, hi=None):
        if key not in t:
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(table, key, f"must be an integer, got {tname(v)}")
        if (msg := rules.integer_problem(v, lo, hi)) is not None:
            raise self.err(table, key, msg)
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
        if (msg := rules.d3dcolor_problem(v)) is not None:
            raise self.err(table, key, msg)
        return v

    def raw_vector(self, t, key, table, n, default=None, required=False) -> Optional[tuple]:
        """An array of n numbers as floats, only their types checked (d3d.rules checks the values)."""
        if key not in t:
            if required:
                raise self.err(table, key, "required")
            return default
        v = t[key]
        if not isinstance(v, list) or len(v) != n:
            raise self.err(table, key, f"must be an array of {n} numbers, got {rules.short(v)}")
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise self.err(table, f"{key}[{i}]", f"must be a number, got {tname(x)}")
        return tuple(rules.as_float(x) for x in v)

    def vector(self, t, key, table, n, default=None, required=False) -> Optional[tuple]:
        """An array of n finite 32-bit floats."""
        v = self.raw_vector(t, key, table, n, default, required)
        if key in t:
            for i, x in enumerate(v):
                if (msg := rules.component_problem(x)) is not None:
                    raise self.err(table, f"{key}[{i}]", msg)
        return v

    def matrix(self, t, key, table) -> np.ndarray:
        """A D3DMATRIX: 16 float32s (rounded as D3D9 holds them), rows as written."""
        if key not in t:
            return np.identity(4)
        v = t[key]
        if not (isinstance(v, list) and len(v) == 4 and all(isinstance(r, list) and len(r) == 4 for r in v)):
            raise self.err(table, key, rules.MATRIX_SHAPE)
        m = np.array([self.raw_vector({f"{key}[{i}]": row}, f"{key}[{i}]", table, 4) for i, row in enumerate(v)])
        self.check(table, rules.matrix_problem(m, key))
        return d3d.f32(m)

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
                    raise self.err(table, f"{key}[{i}]", f"must be an array of {n_per} numbers, got {rules.short(row)}")
                for j, x in enumerate(row):
                    if isinstance(x, bool) or not isinstance(x, number):
                        raise self.err(table, f"{key}[{i}][{j}]", f"must be a number, got {tname(x)}")
        try:
            a = np.array(v, dtype=np.float64)
        except OverflowError:   # a Python int beyond float64 (not from TOML, whose integers are 64-bit)
            a = np.array([[rules.as_float(x) for x in row] for row in v])
        self.check(table, rules.rows_problem(a, key))
        return a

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
