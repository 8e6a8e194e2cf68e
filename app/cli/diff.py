"""`diff A.png B.png`: fuzzy image comparison from the command line (exit 0 match, 1 mismatch, 2 bad
input), with an optional heat-map picture."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..compare.diff import compare, diff_image
from ..files import read_png, write_png
from .common import int_arg

class _InputError(Exception):
    pass


def _load(path: str) -> np.ndarray:
    p = Path(path)
    if not p.exists():
        raise _InputError(f"{path}: no such file")
    if p.is_dir():
        raise _InputError(f"{path}: is a directory, not an image")
    try:
        return read_png(p)
    except Exception as ex:  # Pillow raises many types (UnidentifiedImageError, OSError, SyntaxError...)
        reason = str(ex).strip() or type(ex).__name__
        if type(ex).__name__ == "UnidentifiedImageError":
            reason = "not a readable image"
        raise _InputError(f"{path}: cannot read image ({reason})") from None


def run_diff(args) -> int:
    """The `diff` subcommand: 0 = match, 1 = mismatch, 2 = unreadable input or different sizes."""
    try:
        a, b = _load(args.a), _load(args.b)
        if a.shape != b.shape:
            raise _InputError(f"{args.a} is {a.shape[1]}x{a.shape[0]} but {args.b} is "
                              f"{b.shape[1]}x{b.shape[0]}: sizes differ")
        result = compare(a, b, args.max_diff)
        if args.output:
            try:
                write_png(args.output, diff_image(a, b))
            except OSError as ex:
                raise _InputError(f"{args.output}: cannot write diff image ({ex.strerror or ex})") from None
    except _InputError as ex:
        print(f"error: {ex}", file=sys.stderr)
        return 2
    print(result.summary())
    return 0 if result.matches(args.max_pixels) else 1


def register(subparsers) -> argparse.ArgumentParser:
    """Add `diff A.png B.png [--max-diff N] [--max-pixels M] [-o DIFF.png]` to an argparse CLI."""
    p = subparsers.add_parser(
        "diff", help="compare two images (fuzzy: per-channel tolerance and a count of differing pixels)",
        description="Compare A (actual) with B (expected). A pixel differs when any channel differs by "
                    "more than --max-diff; the images match when at most --max-pixels pixels differ. "
                    "Exit 0 = match, 1 = mismatch, 2 = missing/unreadable file or different sizes.")
    p.add_argument("a", metavar="A.png", help="actual image")
    p.add_argument("b", metavar="B.png", help="expected image")
    p.add_argument("--max-diff", type=int_arg(0), default=0, metavar="N",
                   help="per-channel difference a pixel may have and still count as equal (default 0)")
    p.add_argument("--max-pixels", type=int_arg(0), default=0, metavar="M",
                   help="how many pixels may differ by more than N (default 0)")
    p.add_argument("-o", "--output", metavar="DIFF.png", help="write a heat-map diff image here")
    p.set_defaults(func=run_diff)
    return p
