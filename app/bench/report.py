"""The bench's report: a Markdown table and a plot of frame time against error, and the files."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..files import write_png, write_text
from .configs import SHADES


def _fmt(v, spec: str, none: str = "–") -> str:
    return none if v is None else format(v, spec)


def _note(r: dict) -> str:
    if "ratio_to_specialised" in r and r["name"].startswith("uber"):
        return f"uber/specialised {r['ratio_to_specialised']:.2f}x, max diff {r['max_diff_vs_specialised']}"
    if "ratio_to_static" in r and r.get("upload") == "up":
        return f"up/static {r['ratio_to_static']:.2f}x, max diff {r['max_diff_vs_static']}"
    if r["group"] == "reference":
        return (f"reference/GL {r['ratio_to_gl']:.0f}x, max diff vs GL {r['max_diff_vs_gl']}, "
                f"{100 * r['within_1lsb_vs_gl']:.3f}% within 1 LSB")
    if r["group"] == "density":
        return f"{r['triangles']} triangles"
    if r["kind"] == "cpu":
        return "CPU/upload only, no image"
    return ""


def markdown(report: dict) -> str:
    lines = ["# Speed against error", "",
             f"Renderer: {report['renderer']}  ",
             f"Target {report['size'][0]}x{report['size'][1]}; each GL time is the median of "
             f"{report['frames']['timed']} frames ({report['frames']['rounds']} interleaved rounds, after "
             f"{report['frames']['warmup']} warm-up frames, glFinish inside the timing).  ",
             f"Floor (clear + one full-screen quad): **{report['floor_ms']:.3f} ms**; "
             "\"x floor\" is each time as a multiple of it; \"submit ms\" is the part spent before "
             "glFinish (Python, uniforms, draw calls, and llvmpipe's vertex shading and binning, which run on the "
             "calling thread).  ",
             "Errors: |GL - float64 per-pixel truth| per RGB channel in 8-bit levels over pixels covered in "
             "both (p99: 99th percentile of the per-pixel largest channel error; max err is set by a few "
             f"silhouette pixels where mesh and surface hide different things); PSNR capped at "
             f"{report['psnr_cap']:g} dB (identical).", "",
             "| group | configuration | ms | x floor | submit ms | mean err | p99 err | max err | PSNR dB | notes |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in report["results"]:
        xf = format(r["ratio_to_floor"], ".1f" if r["ratio_to_floor"] >= 1 else ".2f")
        lines.append(f"| {r['group']} | {r['name']} | {r['ms']:.3f} | {xf} | "
                     f"{_fmt(r.get('submit_ms'), '.3f')} | "
                     f"{_fmt(r['mean_err'], '.3f')} | {_fmt(r.get('p99_err'), '.0f')} | {_fmt(r['max_err'], '.0f')} | {_fmt(r['psnr'], '.1f')} | "
                     f"{_note(r)} |")
    conv = report.get("convergence") or {}
    if conv:
        lines += ["", "Mean error shrinks by these factors per doubling of cells per block (8->16, 16->32, "
                      "32->64; 4 would be second order, 2 first order): " +
                  "; ".join(f"{k} {' / '.join(_fmt(v, '.2f') for v in vs)}" for k, vs in conv.items()) + "."]
    gt = report["ground_truth"]
    lines += ["", f"Ground truth: {gt['pixels']} pixels hit the analytic height field "
                  f"({gt['unresolved']} unresolved grazing rays left out), computed in {gt['seconds']:.2f} s.",
              "Density and variant frames use static buffers; the upload group compares them with "
              "per-draw upload (DrawIndexedPrimitiveUP style).", ""]
    return "\n".join(lines)


SHADE_COLORS = {"flat": (214, 110, 30), "gouraud": (40, 100, 200), "perpixel": (40, 150, 70),
                "perpixel+normalize": (150, 60, 170)}


def _log_ticks(lo: float, hi: float) -> list:
    """1-2-5 ticks covering [lo, hi] (both powers of ten)."""
    out, dec = [], lo
    while dec <= hi * 1.0001:
        out += [dec * m for m in (1, 2, 5) if dec * m <= hi * 1.0001]
        dec *= 10
    return out


def plot(report: dict, width: int = 1100, height: int = 720) -> np.ndarray:
    """Frame time against mean error, both log scale: one labelled point per frame configuration.

    Returns an (H, W, 4) uint8 RGBA image (drawn with Pillow's ImageDraw)."""
    from PIL import Image, ImageDraw, ImageFont

    def font(sz):
        try:
            return ImageFont.load_default(size=sz)
        except TypeError:       # Pillow without FreeType: the fixed bitmap font
            return ImageFont.load_default()
    f_small, f_mid, f_big = font(11), font(13), font(16)
    im = Image.new("RGBA", (width, height), (255, 255, 255, 255))
    dr = ImageDraw.Draw(im)
    left, right, top, bottom = 80, width - 30, 60, height - 70
    seen, pts = set(), []
    for r in report["results"]:
        if r["kind"] != "frame" or r["group"] == "floor" or not r.get("mean_err"):
            continue
        if r["name"].startswith(("specialised", "static")) or r["name"] in seen:
            continue      # the same measurement as a density point
        seen.add(r["name"])
        pts.append(r)
    floor_ms = report["floor_ms"]
    xs = [r["ms"] for r in pts] + [floor_ms]
    ys = [r["mean_err"] for r in pts] or [1.0]
    x_lo, x_hi = (10.0 ** math.floor(math.log10(min(xs) * 0.9)), 10.0 ** math.ceil(math.log10(max(xs) * 1.1)))
    y_lo, y_hi = (10.0 ** math.floor(math.log10(min(ys) * 0.9)), 10.0 ** math.ceil(math.log10(max(ys) * 1.1)))

    def X(v):
        return left + math.log10(v / x_lo) / math.log10(x_hi / x_lo) * (right - left)

    def Y(v):
        return bottom - math.log10(v / y_lo) / math.log10(y_hi / y_lo) * (bottom - top)

    grey, dark = (225, 225, 225), (60, 60, 60)
    for v in _log_ticks(x_lo, x_hi):
        x = X(v)
        major = abs(math.log10(v) - round(math.log10(v))) < 1e-9
        dr.line([(x, top), (x, bottom)], fill=(195, 195, 195) if major else grey)
        label = f"{v:g}"
        dr.text((x - dr.textlength(label, font=f_small) / 2, bottom + 6), label, fill=dark, font=f_small)
    for v in _log_ticks(y_lo, y_hi):
        y = Y(v)
        major = abs(math.log10(v) - round(math.log10(v))) < 1e-9
        dr.line([(left, y), (right, y)], fill=(195, 195, 195) if major else grey)
        label = f"{v:g}"
        dr.text((left - 8 - dr.textlength(label, font=f_small), y - 6), label, fill=dark, font=f_small)
    dr.rectangle([left, top, right, bottom], outline=(80, 80, 80))
    xl = "median frame time, ms (log scale; glFinish inside the timing)"
    dr.text(((left + right) / 2 - dr.textlength(xl, font=f_mid) / 2, bottom + 26), xl, fill=(0, 0, 0), font=f_mid)
    ytext = "mean error, 8-bit levels (log scale; vs float64 per-pixel truth)"
    yl = Image.new("RGBA", (int(dr.textlength(ytext, font=f_mid)) + 4, 18), (255, 255, 255, 0))
    ImageDraw.Draw(yl).text((0, 0), ytext, fill=(0, 0, 0), font=f_mid)
    yl = yl.rotate(90, expand=True)
    im.alpha_composite(yl, (14, max(0, int((top + bottom) / 2 - yl.size[1] / 2))))
    title = f"Speed against error: {report['size'][0]}x{report['size'][1]}, {report.get('gl_renderer', '')}"
    dr.text((left, 14), title, fill=(0, 0, 0), font=f_big)
    sub = (f"{report['machine']['cpu']}, {report['machine']['nproc']} CPUs; floor (clear + full-screen quad) "
           f"{floor_ms:.3f} ms; {report['frames']['timed']} timed frames per point (median)")
    dr.text((left, 36), sub, fill=(90, 90, 90), font=f_small)

    fx = X(floor_ms)
    for y in range(top, bottom, 8):
        dr.line([(fx, y), (fx, min(y + 4, bottom))], fill=(150, 0, 0))
    flabel = f"floor {floor_ms:.2f} ms"
    dr.text((fx + 4, bottom - 16), flabel, fill=(150, 0, 0), font=f_small)
    boxes = [(fx, bottom - 16, fx + 4 + dr.textlength(flabel, font=f_small), bottom - 4)]

    # legend (top right), kept clear of labels
    lx, ly = right - 250, top + 10
    legend_h = 16 * len(SHADES) + 64
    dr.rectangle([lx - 8, ly - 6, right - 8, ly + legend_h], fill=(255, 255, 255), outline=(180, 180, 180))
    boxes.append((lx - 8, ly - 6, right - 8, ly + legend_h))
    for i, shade in enumerate(SHADES):
        yy = ly + i * 16
        dr.ellipse([lx, yy + 1, lx + 8, yy + 9], fill=SHADE_COLORS[shade])
        dr.text((lx + 14, yy - 1), f"{shade}: 8-64 cells per block", fill=(0, 0, 0), font=f_small)
    yy = ly + 16 * len(SHADES) + 2
    dr.rectangle([lx, yy, lx + 9, yy + 9], outline=(90, 90, 90), width=2)
    dr.text((lx + 14, yy - 1), "uber shader (32 cells)", fill=(0, 0, 0), font=f_small)
    yy += 16
    dr.polygon([(lx + 4, yy), (lx, yy + 9), (lx + 9, yy + 9)], outline=(90, 90, 90))
    dr.text((lx + 14, yy - 1), "per-draw upload (up)", fill=(0, 0, 0), font=f_small)
    yy += 16
    dr.polygon([(lx + 4, yy - 1), (lx + 9, yy + 4), (lx + 4, yy + 9), (lx - 1, yy + 4)], outline=(90, 90, 90))
    dr.text((lx + 14, yy - 1), "NumPy reference (32 cells)", fill=(0, 0, 0), font=f_small)

    for shade in SHADES:
        line = sorted((r for r in pts if r["group"] == "density" and r.get("shade") == shade),
                      key=lambda r: r["cells"])
        if len(line) > 1:
            dr.line([(X(r["ms"]), Y(r["mean_err"])) for r in line], fill=SHADE_COLORS[shade], width=2)
    for r in pts:
        x, y = X(r["ms"]), Y(r["mean_err"])
        col = SHADE_COLORS.get(r.get("shade"), (90, 90, 90))
        g = r["group"]
        if g == "density":
            dr.ellipse([x - 4, y - 4, x + 4, y + 4], fill=col)
        elif g == "variants":
            dr.rectangle([x - 5, y - 5, x + 5, y + 5], outline=col, width=2)
        elif g == "upload":
            dr.polygon([(x, y - 6), (x - 5, y + 4), (x + 5, y + 4)], outline=col)
        else:
            dr.polygon([(x, y - 6), (x + 6, y), (x, y + 6), (x - 6, y)], outline=col, fill=(235, 235, 235))
        boxes.append((x - 5, y - 5, x + 5, y + 5))

    def overlap(b):
        inside = b[0] >= left + 1 and b[2] <= right - 1 and b[1] >= top + 1 and b[3] <= bottom - 1
        area = sum(max(0.0, min(b[2], o[2]) - max(b[0], o[0])) * max(0.0, min(b[3], o[3]) - max(b[1], o[1]))
                   for o in boxes)
        return area + (0.0 if inside else 1e9)

    for r in pts:
        x, y = X(r["ms"]), Y(r["mean_err"])
        label = r["name"]
        w, h = dr.textlength(label, font=f_small), 12
        spots = [(7, -6), (7, -18), (7, 5), (-7 - w, -6), (-w / 2, -20), (-w / 2, 8), (-7 - w, -18),
                 (-7 - w, 5), (7, -30), (7, 17), (-7 - w, -30), (-7 - w, 17), (-w / 2, -32), (-w / 2, 20)]
        cands = [(x + dx, y + dy, x + dx + w, y + dy + h) for dx, dy in spots]
        b = min(cands, key=overlap)      # the first spot without overlap, else the least crowded one
        boxes.append(b)
        dr.text((b[0], b[1]), label, fill=(30, 30, 30), font=f_small)
    return np.asarray(im, dtype=np.uint8)


def write_outputs(report: dict, out_dir: Path) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"png": out_dir / "bench.png", "md": out_dir / "bench.md", "json": out_dir / "bench.json"}
    write_png(paths["png"], plot(report))
    write_text(paths["md"], markdown(report))
    report = {**report, "files": {k: str(v) for k, v in paths.items()}}
    write_text(paths["json"], json.dumps(report, indent=2, allow_nan=False) + "\n")
    return report
