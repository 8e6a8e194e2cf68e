"""The HTML failure report of image comparisons: actual, expected and diff side by side, and an index.

The pages use only inline CSS and the PNGs beside them, so the folder can be uploaded as a CI artifact
and opened anywhere.
"""
from __future__ import annotations

import html
import json
import re
from pathlib import Path

import numpy as np

from ..files import write_png, write_text
from .diff import CompareResult, as_rgba, diff_image, heat_colors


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
    actual, expected = as_rgba(actual), as_rgba(expected)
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
