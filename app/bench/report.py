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
    if r["group"] == "lights":
        return _lights_note(r)
    if r["group"] == "submit":
        return r["note"]
    if "ratio_to_specialised" in r and r["name"].startswith("uber"):
        return f"uber/specialised {r['ratio_to_specialised']:.2f}x, max diff {r['max_diff_vs_specialised']}"
    if "ratio_to_static" in r and r.get("upload") == "up":
        return f"up/static {r['ratio_to_static']:.2f}x, max diff {r['max_diff_vs_static']}"
    if r["group"] == "reference":
        return (f"reference/GL {r['ratio_to_gl']:.0f}x, max diff vs GL {r['max_diff_vs_gl']}, "
                f"{100 * r['within_1lsb_vs_gl']:.3f}% within 1 LSB")
    if r["group"] == "legacy":
        return (f"legacy/GLSL {r['ratio_to_glsl']:.2f}x (per-draw upload against static), max diff vs GLSL "
                f"{r['max_diff_vs_glsl']}, {100 * r['within_1lsb_vs_glsl']:.1f}% within 1 LSB")
    if r["group"] == "density":
        return f"{r['triangles']} triangles"
    if r["group"] == "materials":
        if r["ratio_to_vertex_colours"] == 1.0:
            return "the same draws coloured by their vertex colours (one material for the frame)"
        return (f"a material per block (COLORVERTEX off) / vertex colours {r['ratio_to_vertex_colours']:.2f}x; "
                "error against the NumPy reference of this frame")
    if r["kind"] == "cpu":
        return "CPU/upload only, no image"
    return ""


def _lights_note(r: dict) -> str:
    where = f"{r['size'][0]}x{r['size'][1]}"
    if r.get("path") == "peer":
        return f"{where}; moderngl, one draw, per-vertex diffuse and attenuation only (app/bench/peer.py)"
    if r.get("uber"):
        return f"{where}; uber/specialised {r['ratio_to_specialised']:.2f}x, max diff {r['max_diff_vs_specialised']}"
    if "ratio_to_peer" in r:
        return f"{where}; {r['triangles']} triangles; this/peer {r['ratio_to_peer']:.2f}x"
    if "triangles" in r:
        return f"{where}; {r['triangles']} triangles"
    return f"{where}; x floor of this group is against this row"


def markdown(report: dict) -> str:
    lines = ["# Speed against error", "",
             f"Renderer: {report['renderer']}  ",
             f"Target {report['size'][0]}x{report['size'][1]}; each GL time is the median of "
             f"{report['frames']['timed']} frames ({report['frames']['rounds']} interleaved rounds, after "
             f"{report['frames']['warmup']} warm-up frames, glFinish inside the timing).  ",
             f"Floor (clear + one full-screen quad): **{report['floor_ms']:.3f} ms**; "
             "\"x floor\" is each time as a multiple of it (in the lights group, of that group's own floor row); "
             "\"submit ms\" is the part spent before glFinish (the renderer's work and its draw calls, which "
             "include llvmpipe's vertex shading and binning: they run on the calling thread).  ",
             "Errors: |GL - float64 per-pixel truth| per RGB channel in 8-bit levels over pixels covered in "
             "both (p99: 99th percentile of the per-pixel largest channel error; max err is set by a few "
             f"silhouette pixels where mesh and surface hide different things); PSNR capped at "
             f"{report['psnr_cap']:g} dB (identical).", "",
             "| group | configuration | ms | x floor | submit ms | mean err | p99 err | max err | PSNR dB | notes |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in report["results"]:
        xf = format(r["ratio_to_floor"], ".1f" if r["ratio_to_floor"] >= 1 else ".2f")
        lines.append(f"| {r['group']} | {r['name']} | {r['ms']:.3f} | {xf} | {_fmt(r.get('submit_ms'), '.3f')} | "
                     f"{_fmt(r['mean_err'], '.3f')} | {_fmt(r.get('p99_err'), '.0f')} | "
                     f"{_fmt(r['max_err'], '.0f')} | {_fmt(r['psnr'], '.1f')} | {_note(r)} |")
    conv = report.get("convergence") or {}
    if conv:
        lines += ["", "Mean error shrinks by these factors per doubling of cells per block (8->16, 16->32, "
                      "32->64; 4 would be second order, 2 first order): " +
                  "; ".join(f"{k} {' / '.join(_fmt(v, '.2f') for v in vs)}" for k, vs in conv.items()) + "."]
    gt = report.get("ground_truth")
    if gt:
        lines += ["", f"Ground truth: {gt['pixels']} pixels hit the analytic height field "
                      f"({gt['unresolved']} unresolved grazing rays left out), computed in {gt['seconds']:.2f} s.",
                  "Density and variant frames use static buffers; the upload group compares them with "
                  "per-draw upload (DrawIndexedPrimitiveUP style)."]
    if report.get("lights_size"):
        w, h = report["lights_size"]
        lines.append(f"Lights group: the lab terrain (2x2 blocks of 32x32 cells) at {w}x{h} under eight point "
                     "lights that each reach all of it (8 points) and under eight local lamps of Range 250 "
                     "(8 lamps, two over each block: per-draw culling leaves each block its two), as multiples "
                     "of a floor "
                     f"at {w}x{h}; the peer is the straightforward moderngl program (app/bench/peer.py).")
        if report.get("small_size"):
            sw, sh = report["small_size"]
            lines.append(f"At {sw}x{sh} (rows named so, against a floor of that size) gouraud under the eight "
                         "points and the peer are timed again: there vertex work dominates the frame, at "
                         f"{w}x{h} pixels do.")
    if report.get("only"):
        lines.append(f"Groups run: {', '.join(report['only'])} (--only).")
    legacy = report.get("legacy")
    if legacy:
        if legacy["included"]:
            lines.append(f"Legacy: GL's own fixed-function lighting (the naive glLight port) on "
                         f"{legacy['gl_renderer']}, a compatibility-profile context of its own, timed interleaved "
                         "with the GLSL frames; it uploads per draw (its only path) and is compared with the GLSL "
                         f"density frame at the same cells and shade; {legacy['note']}.")
        else:
            lines.append(legacy["note"] + ".")
    lines.append("")
    return "\n".join(lines)


SHADE_COLORS = {"flat": "#d66e1e", "gouraud": "#2864c8", "perpixel": "#289646", "perpixel+normalize": "#963caa"}
OTHER_COLOR = "#5a5a5a"
FLOOR_COLOR = "#960000"
# Marker and label placement per group, as small offsets from the point (no layout search). Uber and
# per-draw upload frames render their density frame's image, so they sit level with it and usually a
# little slower: density labels go left, uber labels above, upload labels below. The reference points
# are the slowest of all, so theirs go right (the x axis leaves room for them, LABEL_ROOM). Perpixel's
# line is the slowest of the density lines: its labels go right too, clear of the others.
GROUP_STYLE = {
    "density": {"marker": "o", "filled": True, "offset": (-6, 0), "ha": "right", "va": "center"},
    "variants": {"marker": "s", "filled": False, "offset": (0, 6), "ha": "center", "va": "bottom"},
    "upload": {"marker": "^", "filled": False, "offset": (0, -6), "ha": "center", "va": "top"},
    "reference": {"marker": "D", "filled": False, "offset": (6, 0), "ha": "left", "va": "center"},
    "legacy": {"marker": "X", "filled": True, "offset": (7, 0), "ha": "left", "va": "center"},
}
# The legacy group (GL's fixed function) is one colour whatever the shade, its own dotted line per shade
# through its densities: it is a different renderer, not another point on a GLSL shade's line.
LEGACY_COLOR = "#1a1a1a"
LEGACY_LABEL = "legacy GL fixed function (glLight port): flat, gouraud 8-64 cells"
RIGHT_LABELS = {"offset": (6, 0), "ha": "left"}
LABEL_ROOM = 3.0                  # the x axis reaches at least this factor past the slowest point
LABEL_RIGHT_SHADES = ("perpixel",)
# A faint white box under each label (above the lines, below the markers) keeps text readable where a
# line or another label passes behind it.
LABEL_BOX = {"boxstyle": "square,pad=0.1", "facecolor": "white", "edgecolor": "none", "alpha": 0.75}
LEGEND = {"variants": "uber shader (32 cells)", "upload": "per-draw upload (up)",
          "reference": "NumPy reference (32 cells)"}


def plotted(report: dict) -> list:
    """The rows drawn as points: every frame configuration with an error, once each (the "specialised"
    and "static" rows of the variant and upload groups repeat a density measurement). The lights group
    is left out (another size, another floor), and so is the materials group (another frame, another
    truth: its point would not compare with the others)."""
    seen, pts = set(), []
    for r in report["results"]:
        if r["kind"] != "frame" or r["group"] in ("floor", "lights", "materials") or not r.get("mean_err"):
            continue
        if r["name"].startswith(("specialised", "static")) or r["name"] in seen:
            continue
        seen.add(r["name"])
        pts.append(r)
    return pts


def _decades(values) -> tuple:
    """The powers of ten just around `values`, so the log axes start and end on a labelled decade."""
    return 10.0 ** math.floor(math.log10(min(values) * 0.9)), 10.0 ** math.ceil(math.log10(max(values) * 1.1))


def plot(report: dict, width: int = 1100, height: int = 720):
    """Frame time against mean error, both log scale: one labelled point per frame configuration, a line
    per shade mode through its densities, and the floor as a dashed vertical line.

    Returns a matplotlib Figure on the Agg canvas (not pyplot's: nothing global to close, no display)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    dpi = 100
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    fig.subplots_adjust(left=0.075, right=0.975, top=0.9, bottom=0.1)
    pts, floor_ms = plotted(report), report["floor_ms"]

    ax.set_xscale("log")
    ax.set_yscale("log")
    times = [r["ms"] for r in pts] + [floor_ms]
    ax.set_xlim(*_decades(times + [max(times) * LABEL_ROOM]))
    ax.set_ylim(*_decades([r["mean_err"] for r in pts] or [1.0]))
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="major", color="0.88")
    ax.set_axisbelow(True)
    ax.set_xlabel("median frame time, ms (log scale; glFinish inside the timing)")
    ax.set_ylabel("mean error, 8-bit levels (log scale; vs float64 per-pixel truth)")
    fig.suptitle(f"Speed against error: {report['size'][0]}x{report['size'][1]}, {report.get('gl_renderer', '')}",
                 x=0.075, y=0.965, ha="left", fontsize=13)
    ax.set_title(f"{report['machine']['cpu']}, {report['machine']['nproc']} CPUs; floor (clear + full-screen quad) "
                 f"{floor_ms:.3f} ms; {report['frames']['timed']} timed frames per point (median)",
                 loc="left", fontsize=9, color="0.35")

    ax.axvline(floor_ms, linestyle="--", linewidth=1, color=FLOOR_COLOR, gid="floor")
    ax.annotate(f"floor {floor_ms:.2f} ms", (floor_ms, 0), xycoords=("data", "axes fraction"), xytext=(4, 4),
                textcoords="offset points", fontsize=8, color=FLOOR_COLOR)

    handles = []
    for shade in SHADES:
        line = sorted((r for r in pts if r["group"] == "density" and r.get("shade") == shade),
                      key=lambda r: r["cells"])
        if line:
            handles += ax.plot([r["ms"] for r in line], [r["mean_err"] for r in line], color=SHADE_COLORS[shade],
                               linewidth=1.5, zorder=2, label=f"{shade}: 8-64 cells per block")
    for group, label in LEGEND.items():
        st = GROUP_STYLE[group]
        handles.append(Line2D([], [], linestyle="none", marker=st["marker"], markerfacecolor="none",
                              markeredgecolor=OTHER_COLOR, label=label))
    legacy = [r for r in pts if r["group"] == "legacy"]
    for shade in sorted({r["shade"] for r in legacy}, key=SHADES.index):
        line = sorted((r for r in legacy if r["shade"] == shade), key=lambda r: r["cells"])
        ax.plot([r["ms"] for r in line], [r["mean_err"] for r in line], color=LEGACY_COLOR, linestyle=":",
                linewidth=1.2, zorder=2, label=f"legacy {shade}: 8-64 cells per block")
    if legacy:
        handles.append(Line2D([], [], color=LEGACY_COLOR, linestyle=":", marker=GROUP_STYLE["legacy"]["marker"],
                              label=LEGACY_LABEL))
    for r in pts:
        st = GROUP_STYLE.get(r["group"], GROUP_STYLE["reference"])
        color = LEGACY_COLOR if r["group"] == "legacy" else SHADE_COLORS.get(r.get("shade"), OTHER_COLOR)
        ax.plot([r["ms"]], [r["mean_err"]], linestyle="none", marker=st["marker"], markersize=6, zorder=3,
                color=color, markerfacecolor=color if st["filled"] else "white", markeredgewidth=1.5,
                gid=r["name"])
        if r["group"] == "density" and r.get("shade") in LABEL_RIGHT_SHADES:
            st = {**st, **RIGHT_LABELS}
        ax.annotate(r["name"], (r["ms"], r["mean_err"]), xytext=st["offset"], textcoords="offset points",
                    ha=st["ha"], va=st["va"], fontsize=8, color="0.12", zorder=2.5, bbox=LABEL_BOX)
    ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=1)
    return fig


def figure_rgba(fig) -> np.ndarray:
    """Draw `fig` on its Agg canvas and return the pixels as (H, W, 4) uint8 RGBA, top row first."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba(), dtype=np.uint8).copy()


def write_outputs(report: dict, out_dir: Path) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"png": out_dir / "bench.png", "md": out_dir / "bench.md", "json": out_dir / "bench.json"}
    write_png(paths["png"], figure_rgba(plot(report)))
    write_text(paths["md"], markdown(report))
    report = {**report, "files": {k: str(v) for k, v in paths.items()}}
    write_text(paths["json"], json.dumps(report, indent=2, allow_nan=False) + "\n")
    return report
