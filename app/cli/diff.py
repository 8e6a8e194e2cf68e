"""`diff A.png B.png`: fuzzy image comparison from the command line (exit 0 match, 1 mismatch, 2 bad
input), with an optional heat-map picture."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..compare.diff import compare, diff_image, same_depth
from ..files import PathError, check_image_name, check_output, check_output_folder, read_image, shown, write_image
from .common import int_arg


class _InputError(Exception):
    pass


def _load(path: str) -> np.ndarray:
    try:
        return read_image(path)
    except PathError as ex:
        raise _InputError(str(ex)) from None
    except Exception as ex:  # Pillow raises many types (UnidentifiedImageError, OSError, SyntaxError...)
        reason = (str(ex).strip().splitlines() or [type(ex).__name__])[0]
        if type(ex).__name__ == "UnidentifiedImageError":
            reason = "not a readable image"
        raise _InputError(f"{shown(path)}: cannot read image ({reason})") from None


def run_diff(args) -> int:
    """The `diff` subcommand: 0 = match, 1 = mismatch, 2 = unreadable input or different sizes."""
    try:
        target = None
        if args.output:
            try:
                if not Path(args.output).is_dir():
                    check_output_folder(Path(args.output).parent, args.output)
                target = check_output(args.output, (args.a, args.b))
                check_image_name(args.output)
            except PathError as ex:
                raise _InputError(str(ex)) from None
        a, b = _load(args.a), _load(args.b)
        if a.shape[:2] != b.shape[:2]:
            raise _InputError(f"{shown(args.a)} is {a.shape[1]}x{a.shape[0]} but {shown(args.b)} is "
                              f"{b.shape[1]}x{b.shape[0]}: sizes differ")
        a, b, note = same_depth(a, b)
        result = compare(a, b, args.max_diff)
        if target is not None:
            try:
                write_image(target, diff_image(a, b))
            except OSError as ex:
                raise _InputError(f"{shown(args.output)}: cannot write diff image ({ex.strerror or ex})") from None
    except _InputError as ex:
        print(f"error: {ex}", file=sys.stderr)
        return 2
    print(result.summary() + (f" ({note})" if note else ""))
    if target is not None:
        print(f"heat map -> {shown(args.output)} ({a.shape[1]}x{a.shape[0]})")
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
                   help="per-channel difference a pixel may have and still count as equal, in the "
                        "images' levels (0..255; 0..65535 when both are 16-bit; default 0)")
    p.add_argument("--max-pixels", type=int_arg(0), default=0, metavar="M",
                   help="how many pixels may differ by more than N (default 0)")
    p.add_argument("-o", "--output", metavar="DIFF.png",
                   help="write a heat-map diff image here (.png, or .jpg/.jpeg as RGB JPEG)")
    p.set_defaults(func=run_diff)
    return p
