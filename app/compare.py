"""Image comparison for CI: fuzzy matching, a heat-map diff picture and an HTML failure report.

Matching follows Skia Gold's / Mozilla reftest's fuzzy rule: a pixel differs when any channel (alpha
included) differs by more than `max_diff`; two images match when at most `max_pixels` pixels differ.
Everything is vectorised NumPy on (H, W, 4) uint8 arrays, first row = top, as app.images reads them.
"""
from __future__ import annotations

import argparse
import html
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .images import read_png, write_png, write_text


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


def _rgba(img) -> np.ndarray:
    a = np.asarray(img)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 4) uint8 image, got {a.dtype} {a.shape}")
    if a.shape[2] == 3:
        a = np.concatenate([a, np.full(a.shape[:2] + (1,), 255, np.uint8)], axis=2)
    return a


def compare(a, b, max_diff: int = 0) -> CompareResult:
    """Compare image `a` (actual) with `b` (expected); both (H, W, 3|4) uint8 of the same size."""
    a, b = _rgba(a), _rgba(b)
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
    a, b = _rgba(a), _rgba(b)
    d = compare(a, b).per_pixel
    luma = b[..., :3].astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    grey = np.rint(40.0 + 0.3 * luma).astype(np.uint8)
    out = np.empty(b.shape[:2] + (4,), np.uint8)
    out[..., :3] = grey[..., None]
    out[..., 3] = 255
    hit = d > 0
    out[hit, :3] = heat_colors(d[hit])
    return out


# --- HTML report -------------------------------------------------------------------------------------

_SAFE = re.compile(r"[^A-Za-z0-9._-]+")
_CSS = """body{font:14px sans-serif;background:#222;color:#ddd;margin:1em}
a{color:#8cf}table{border-collapse:collapse}td,th{padding:2px 10px;text-align:left}
.row{display:flex;gap:12px;flex-wrap:wrap}figure{margin:0}figcaption{margin:4px 0}
img{image-rendering:pixelated;border:1px solid #555;background:#000}
.legend span{display:inline-block;padding:0 6px;color:#000}"""


def report_stem(name: str) -> str:
    """A file-name-safe stem for a report name such as 'lighting/spot' -> 'lighting__spot'."""
    stem = _SAFE.sub("_", str(name).replace("/", "__").replace("\\", "__")).strip("._")
    return stem or "image"


def _legend() -> str:
    cells = []
    for d in (1, 2, 4, 8, 16, 32, 64, 128, 255):
        r, g, b = heat_colors(d)
        cells.append(f'<span style="background:rgb({r},{g},{b})">{d}</span>')
    return '<p class="legend">difference: ' + "".join(cells) + " (identical pixels: grey copy of expected)</p>"


def _worst_pixels(actual, expected, result: CompareResult, n: int = 10) -> str:
    """A table of the n largest differences: a lone off pixel is easy to miss in a 640x480 picture."""
    if actual.shape != expected.shape or result.max_difference == 0:
        return ""
    flat = result.per_pixel.ravel()
    k = min(n, int(np.count_nonzero(flat)))
    idx = np.argpartition(-flat.astype(np.int16), k - 1)[:k]
    idx = idx[np.lexsort((idx, -flat[idx].astype(np.int16)))]
    ys, xs = np.unravel_index(idx, result.per_pixel.shape)
    rows = "".join(f"<tr><td>{x}, {y}</td><td>{flat[i]}</td><td>{tuple(int(c) for c in actual[y, x])}</td>"
                   f"<td>{tuple(int(c) for c in expected[y, x])}</td></tr>" for i, y, x in zip(idx, ys, xs))
    return (f"<h2>largest differences</h2><table><tr><th>x, y</th><th>difference</th><th>actual RGBA</th>"
            f"<th>expected RGBA</th></tr>{rows}</table>")


def write_report(folder, name: str, actual, expected, result: CompareResult, max_pixels: int = 0) -> Path:
    """Write <stem>-actual/-expected/-diff.png and <stem>.html into folder and refresh index.html.

    Returns the report page. The page uses only inline CSS and the PNGs beside it, so the folder can be
    uploaded as a CI artifact and opened anywhere. index.html lists every report in the folder.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = report_stem(name)
    actual, expected = _rgba(actual), _rgba(expected)
    files = {k: f"{stem}-{k}.png" for k in ("actual", "expected", "diff")}
    write_png(folder / files["actual"], actual)
    write_png(folder / files["expected"], expected)
    if actual.shape == expected.shape:
        diff = diff_image(actual, expected)
    else:  # a size change: nothing lines up, so every pixel of the actual image is a full difference
        diff = np.full(actual.shape[:2] + (4,), 255, np.uint8)
    write_png(folder / files["diff"], diff)
    h, w = actual.shape[:2]
    info = {"name": str(name), "page": f"{stem}.html", "width": w, "height": h,
            "max_difference": result.max_difference, "differing_pixels": result.differing_pixels,
            "max_diff": result.max_diff, "max_pixels": int(max_pixels)}
    e = html.escape
    sizes = {"actual": actual.shape, "expected": expected.shape, "diff": diff.shape}
    figs = "".join(f'<figure><figcaption>{k}</figcaption><a href="{e(f)}"><img src="{e(f)}" '
                   f'width="{sizes[k][1]}" height="{sizes[k][0]}" alt="{k}"></a></figure>'
                   for k, f in files.items())
    page = (f"<!doctype html><html><head><meta charset=utf-8><title>{e(str(name))}: image mismatch</title>"
            f"<style>{_CSS}</style></head><body><p><a href=\"index.html\">all failures</a></p>"
            f"<h1>{e(str(name))}</h1><table>"
            f"<tr><th>max difference</th><td>{result.max_difference}</td></tr>"
            f"<tr><th>differing pixels</th><td>{result.differing_pixels} of {result.total_pixels} "
            f"(difference &gt; {result.max_diff})</td></tr>"
            f"<tr><th>allowed</th><td>max_diff = {result.max_diff}, max_pixels = {int(max_pixels)}</td></tr>"
            f"<tr><th>size</th><td>actual {w}x{h}, expected {expected.shape[1]}x{expected.shape[0]}</td></tr>"
            f"</table>"
            f"<div class=row>{figs}</div>{_legend()}{_worst_pixels(actual, expected, result)}</body></html>\n")
    write_text(folder / f"{stem}.html", page)
    write_text(folder / f"{stem}.json", json.dumps(info) + "\n")
    write_index(folder)
    return folder / f"{stem}.html"


def remove_report(folder, name: str) -> None:
    """Delete an earlier report for `name` (it passes now) and refresh the index if one was there."""
    folder = Path(folder)
    stem = report_stem(name)
    found = False
    for suffix in ("-actual.png", "-expected.png", "-diff.png", ".html", ".json"):
        p = folder / f"{stem}{suffix}"
        if p.exists():
            found = True
            p.unlink(missing_ok=True)
    if found:
        write_index(folder)


def write_index(folder) -> Path:
    """Rebuild folder/index.html from the reports' .json sidecars (one row per failure)."""
    folder = Path(folder)
    rows = []
    for p in sorted(folder.glob("*.json")):
        try:
            info = json.loads(p.read_text(encoding="utf-8"))
            rows.append((str(info["name"]), str(info["page"]), int(info["max_difference"]),
                         int(info["differing_pixels"]), int(info["max_diff"]), int(info["max_pixels"])))
        except (OSError, ValueError, KeyError, TypeError):
            continue
    e = html.escape
    body = "".join(f'<tr><td><a href="{e(page)}">{e(n)}</a></td><td>{md}</td><td>{dp}</td>'
                   f"<td>{tol_d} / {tol_p}</td></tr>" for n, page, md, dp, tol_d, tol_p in sorted(rows))
    page = (f"<!doctype html><html><head><meta charset=utf-8><title>image mismatches ({len(rows)})</title>"
            f"<style>{_CSS}</style></head><body><h1>{len(rows)} image mismatch{'es' if len(rows) != 1 else ''}"
            f"</h1><table><tr><th>name</th><th>max difference</th><th>differing pixels</th>"
            f"<th>allowed max_diff / max_pixels</th></tr>{body}</table></body></html>\n")
    write_text(folder / "index.html", page)
    return folder / "index.html"


# --- command line ------------------------------------------------------------------------------------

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
    from .cli import int_arg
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
