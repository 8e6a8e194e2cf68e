"""What every command line of the project shares (`python -m app` and the exercises): argparse with
one-line errors (exit 2), and integer arguments whose errors say what is allowed."""
from __future__ import annotations

import argparse


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2), like every other error of this tool."""

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def int_arg(lo: int, hi: int = None):
    """An argparse type: an integer in lo..hi, with a message that says so."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi}, got {v}" if hi is not None
                                             else f"must be >= {lo}, got {v}")
        return v
    return parse


positive_int = int_arg(1, 16384)   # image sizes


def device_arg(text: str) -> str:
    """--device: auto, software or a non-negative EGL device index."""
    if text in ("auto", "software") or (text.isdigit() and len(text) < 6):
        return text
    raise argparse.ArgumentTypeError(f"must be auto, software or a device index, got {text!r}")
