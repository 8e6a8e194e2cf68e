"""`python -m app bench`: speed against error, measured on the machine at hand in one run.

Every GL configuration is timed as the median of many frames (after warm-up, `ctx.finish()` inside the
timing), with the configurations interleaved round by round so that a change in machine load hits them
all alike and ratios stay meaningful on a busy machine. Every frame configuration's output is compared
with a float64 ground truth computed here in NumPy, independently of GL and of app.reference:

* ground truth: for every pixel the ray through its centre (D3D9 pixel centres sit on integer window
  coordinates) is cast through the inverse view-projection and intersected with the analytic height
  field by conservative sphere tracing (steps of f/L, L a per-ray Lipschitz bound of f(t) = ray_y(t) -
  h(x(t), z(t)), so the first intersection is never stepped over); the D3D9 lighting equation
  (../shared/spec/d3d9-lighting.md) is then evaluated there in float64 with the analytic normal and the
  vertex-colour gradient taken at that height (unquantised), saturated and rounded to 8 bits.
* errors: over pixels covered in both images (the clear colour's alpha is set to 0 so coverage is
  alpha == 255), per RGB channel in 8-bit levels: mean, 99th percentile (of each pixel's largest channel
  error) and max |difference|, and PSNR. PSNR is capped at PSNR_CAP (99 dB) so identical images give a
  finite number. The max is set by a few silhouette pixels where mesh and surface hide different
  things; mean, p99 and PSNR show the trend.

Groups: floor (clear + one full-screen quad with a trivial shader: what the rasterizer cannot go below;
its error is defined as 0), density (8..64 cells per block, cell_width = 1024/cells so the 2x2 footprint
stays 2048x2048, under flat, gouraud, perpixel and perpixel with NORMALIZENORMALS), variants (uber
shader against the specialised ones), upload (DrawIndexedPrimitiveUP-style per-draw upload against
static buffers; block generation and one block's upload alone, kind "cpu", no image and null errors),
reference (app.reference's NumPy renderer against GL at 32 cells; its time includes its own block
generation), legacy (GL's own fixed-function lighting, app.gl.legacy_renderer: the naive glLight port,
flat and gouraud at 8..64 cells, on a compatibility-profile context of its own, timed interleaved with
the GLSL frames and compared with the GLSL density frame at the same cells and shade; it uploads per
draw, its only path; left out, with a note, where no such context can be made). Density, variant and
reference-comparison frames use static buffers and pre-built draws, so their times are the frame alone.

The run, step by step (run_bench): open the legacy renderer if it can be (open_legacy), build the
configurations (configs.frame_configs, block_work), the ground truth (truth_of), time everything
(time_everything), render every frame configuration once untimed (render_images), turn times and images
into rows group by group (floor_row, density_rows, paired_rows for variants and upload, block_rows,
reference_rows, legacy_rows), then add the summary (convergence).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from functools import partial

from .. import reference
from ..gl.contexts import ContextError, create_compat_context, make_current, renderer_name
from ..gl.renderer import Renderer
from .configs import (COMPARE_CELLS, DENSITIES, LEGACY_PERPIXEL_NOTE, SHADES, Settings, base_scene, block_work,
                      density_key, frame_configs, lab_scene)
from .metrics import PSNR_CAP, agreement, error_stats
from .timing import Floor, Timed, cpu_run, frame_run, machine_description, measure, time_calls, upload_run
from .truth import ground_truth


def run_bench(ctx, settings: Settings, log=lambda msg: None, backend: str = "auto", device: str = "auto") -> dict:
    """Measure everything; returns the report (the JSON object without file paths). `backend` and
    `device` are the command line's: where the legacy group's compatibility-profile context is made."""
    t_start = time.perf_counter()
    legacy, legacy_note = open_legacy(backend, device)
    if legacy is None:
        log(legacy_note)
    legacy_gl = None if legacy is None else renderer_name(legacy.ctx)
    make_current(ctx)        # before Renderer(ctx): it sets the provoking vertex on the current context
    size = (settings.width, settings.height)
    base = base_scene(*size)
    frames, blocks = frame_configs(base, legacy=legacy is not None), block_work(base)
    truth = truth_of(base, log)
    renderer, floor = Renderer(ctx), Floor(ctx, size)
    paths = {"glsl": (ctx, renderer)}
    if legacy is not None:
        paths["legacy"] = (legacy.ctx, legacy)
    try:
        timed = time_everything(ctx, paths, floor, frames, blocks, settings, log)
        m = Measured(frames, timed, render_images(paths, frames), truth, timed["floor"].ms)
        results = [floor_row(m, floor.image()), *density_rows(m), *paired_rows(m, "variants", "specialised"),
                   *paired_rows(m, "upload", "static"), *block_rows(m, blocks), *reference_rows(m, settings, log),
                   *legacy_rows(m)]
    finally:
        renderer.release()
        floor.release()
        if legacy is not None:
            legacy.release()
            legacy.ctx.release()
            make_current(ctx)
    gl, machine = renderer_name(ctx), machine_description()
    return {
        "renderer": f"{gl} on {machine['cpu']}, {machine['nproc']} CPUs",
        "gl_renderer": gl,
        "machine": machine,
        "quick": settings.quick,
        "size": list(size),
        "frames": {"warmup": settings.warmup, "timed": settings.timed_frames, "rounds": settings.rounds},
        "floor_ms": m.floor_ms,
        "psnr_cap": PSNR_CAP,
        "ground_truth": {"pixels": int(truth["covered"].sum()), "unresolved": truth["unresolved"],
                         "seconds": truth["seconds"]},
        "convergence": convergence(results),
        "legacy": {"included": legacy is not None, "gl_renderer": legacy_gl,
                   "note": legacy_note},
        "seconds": time.perf_counter() - t_start,
        "results": results,
    }


def open_legacy(backend: str, device: str) -> tuple:
    """(LegacyRenderer on its own compatibility-profile context, note) or (None, why the legacy group is
    left out). Never raises: a machine without such a context still gets every other group."""
    left_out = "legacy GL fixed function group left out: "
    if backend == "osmesa":
        return None, left_out + "--backend osmesa (the legacy path draws through EGL only)"
    try:
        lctx = create_compat_context(device=device)
    except ContextError as e:
        return None, left_out + str(e)
    try:
        from ..gl.legacy_renderer import LegacyRenderer
        return LegacyRenderer(lctx), LEGACY_PERPIXEL_NOTE
    except Exception as e:   # no PyOpenGL (ContextError), or a GL error from PyOpenGL's first calls
        lctx.release()
        return None, left_out + (str(e).strip().splitlines() or [type(e).__name__])[0]


def truth_of(base, log) -> dict:
    """The float64 ground truth every frame's error is measured against: the analytic surface does not
    depend on cells or shade mode, so one truth (traced for the densest gouraud scene) serves all."""
    size = (base.target.width, base.target.height)
    log(f"ground truth at {size[0]}x{size[1]} (float64 ray casting)")
    truth = ground_truth(lab_scene(base, DENSITIES[-1], "gouraud"))
    log(f"ground truth: {truth['covered'].sum()} pixels covered, {truth['unresolved']} unresolved, "
        f"{truth['seconds']:.2f} s")
    return truth


def time_everything(ctx, paths: dict, floor, frames: dict, blocks: list, settings: Settings, log) -> dict:
    """Timed results by key ("floor", every frame key, "gen/<cells>", "upload/<cells>"). All frames, of
    both paths (`paths`: "glsl" and, if it could be opened, "legacy", each (context, renderer)), are
    measured in one interleaved pass so machine load hits them alike; the CPU block work in another,
    since it has no frame to finish and would only blur the frames' rounds."""
    timed = {"floor": Timed("floor", floor.run)}
    timed.update({key: Timed(cfg.name, frame_run(*paths[cfg.path], cfg)) for key, cfg in frames.items()})
    cpu = {}
    for b in blocks:
        cpu[f"gen/{b.cells}"] = Timed(f"block_draw {b.cells}x{b.cells}", cpu_run(b.generate))
        cpu[f"upload/{b.cells}"] = Timed(f"upload {b.cells}x{b.cells} block", upload_run(ctx, b.generate()))
    log(f"timing {len(timed)} frame configurations: {settings.warmup} warm-up + "
        f"{settings.rounds} rounds x {settings.frames} frames each")
    measure(list(timed.values()), settings.warmup, settings.rounds, settings.frames)
    measure(list(cpu.values()), 2, settings.rounds, max(1, settings.cpu_repeats // settings.rounds))
    return {**timed, **cpu}


def render_images(paths: dict, frames: dict) -> dict:
    """Every frame configuration's image by key, rendered after (and apart from) the timing, so that
    reading pixels back never lands inside a timed frame."""
    images = {}
    for key, cfg in frames.items():
        ctx, renderer = paths[cfg.path]
        make_current(ctx)
        images[key] = renderer.render(cfg.scene, **cfg.how)
    return images


@dataclass
class Measured:
    """What every row is computed from: the configurations, their times and images, and the truth."""
    frames: dict
    timed: dict
    images: dict
    truth: dict
    floor_ms: float

    def errors(self, img, covered=None) -> dict:
        """Error against the truth over the pixels both cover (a GL image covers where alpha is 255)."""
        covered = img[..., 3] == 255 if covered is None else covered
        return error_stats(img, covered, self.truth["image"], self.truth["covered"])

    def row(self, group: str, t: Timed, name: str = None, kind: str = "frame", **extra) -> dict:
        """One result: the time of `t` (and as a multiple of the floor), null errors unless `extra`
        gives them (CPU-only work has no image)."""
        r = {"group": group, "name": name or t.key, "kind": kind, "ms": t.ms, "ms_iqr": t.iqr_ms,
             "submit_ms": t.submit_ms, "samples": len(t.samples), "ratio_to_floor": t.ms / self.floor_ms,
             "mean_err": None, "max_err": None, "p99_err": None, "psnr": None}
        r.update(extra)
        return r


def floor_row(m: Measured, image) -> dict:
    """The floor: the frame every ratio_to_floor divides by; it draws no terrain, so its error is 0."""
    return m.row("floor", m.timed["floor"], "clear + full-screen quad", mean_err=0.0, max_err=0.0,
                 p99_err=0.0, psnr=PSNR_CAP,
                 note="reference point for every ratio_to_floor; its error is defined as 0",
                 pixels=int(image.shape[0] * image.shape[1]))


def density_rows(m: Measured) -> list:
    """Each shade mode at 8..64 cells per block: what more vertices buy in error and cost in time."""
    return [m.row("density", m.timed[k], shade=cfg.shade, cells=cfg.cells, triangles=cfg.triangles,
                  upload="static", **m.errors(m.images[k]))
            for k, cfg in m.frames.items() if cfg.group == "density"]


def paired_rows(m: Measured, group: str, against: str) -> list:
    """Each frame of `group` beside the specialised static-buffer frame (`against` names it: "specialised"
    for the uber shader, "static" for per-draw upload) that it must match pixel for pixel: the same
    image, so the ratio of their times is the whole story."""
    rows = []
    for k, cfg in m.frames.items():
        if cfg.group != group:
            continue
        base = density_key(cfg.shade, cfg.cells)
        img, base_img = m.images[k], m.images[base]
        diff = agreement(img, base_img, img[..., 3] == 255)["max_diff"]
        common = {"shade": cfg.shade, "cells": cfg.cells}
        rows.append(m.row(group, m.timed[k], **common, upload=cfg.upload,
                          **{f"ratio_to_{against}": m.timed[k].ms / m.timed[base].ms, f"max_diff_vs_{against}": diff},
                          **m.errors(img)))
        rows.append(m.row(group, m.timed[base], f"{against} {cfg.shade} {cfg.cells}", **common, upload="static",
                          **{f"ratio_to_{against}": 1.0, f"max_diff_vs_{against}": 0}, **m.errors(base_img)))
    return rows


def block_rows(m: Measured, blocks: list) -> list:
    """The CPU work behind a per-draw upload, without drawing: generating one block, uploading its buffers."""
    rows = []
    for b in blocks:
        rows.append(m.row("upload", m.timed[f"gen/{b.cells}"], kind="cpu", cells=b.cells, vertices=b.vertex_count,
                          note="geometry.block_draw: heights, normals, gradient colours, indices "
                               "(float64 -> float32)"))
        rows.append(m.row("upload", m.timed[f"upload/{b.cells}"], kind="cpu", cells=b.cells,
                          bytes=b.upload_bytes,
                          note="ctx.buffer for vertices and 16-bit indices, ctx.finish, release"))
    return rows


def reference_rows(m: Measured, settings: Settings, log) -> list:
    """app.reference's NumPy renderer on the specialised frames' scenes: how far it agrees with GL, how
    close it is to the truth, and how many times slower it is."""
    rows = []
    for shade in settings.reference_shades:
        gl_key = density_key(shade, COMPARE_CELLS)
        log(f"reference: {shade} {COMPARE_CELLS} ({settings.reference_runs} run(s))")
        render = partial(reference.render, m.frames[gl_key].scene)
        t, (rimg, rcov) = time_calls(f"reference {shade} {COMPARE_CELLS}", render, settings.reference_runs)
        gl_img, gl_ms = m.images[gl_key], m.timed[gl_key].ms
        agree = agreement(rimg, gl_img, (gl_img[..., 3] == 255) | rcov)
        rows.append(m.row("reference", t, shade=shade, cells=COMPARE_CELLS, ratio_to_gl=t.ms / gl_ms,
                          gl_ms=gl_ms, max_diff_vs_gl=agree["max_diff"], within_1lsb_vs_gl=agree["within_1lsb"],
                          **m.errors(rimg, rcov)))
    return rows


def legacy_rows(m: Measured) -> list:
    """GL's fixed function (the naive glLight port) at each shade and density, beside the GLSL density
    frame at the same cells and shade: its time as a ratio of that frame's, its largest difference from
    it, and its own error against the truth, so the plot shows where the port sits."""
    rows = []
    for k, cfg in m.frames.items():
        if cfg.group != "legacy":
            continue
        glsl = density_key(cfg.shade, cfg.cells)
        img, glsl_img = m.images[k], m.images[glsl]
        agree = agreement(img, glsl_img, (img[..., 3] == 255) | (glsl_img[..., 3] == 255))
        rows.append(m.row("legacy", m.timed[k], shade=cfg.shade, cells=cfg.cells, triangles=cfg.triangles,
                          upload=cfg.upload, ratio_to_glsl=m.timed[k].ms / m.timed[glsl].ms,
                          glsl_ms=m.timed[glsl].ms, max_diff_vs_glsl=agree["max_diff"],
                          within_1lsb_vs_glsl=agree["within_1lsb"], **m.errors(img)))
    return rows


def convergence(results: list) -> dict:
    """Per shade: how much the mean error shrinks each time the cells per block double (8->16->32->64).
    A ratio of 4 is second order (error ~ cell width squared), 2 first order."""
    out = {}
    for shade in SHADES:
        rows = sorted((r for r in results if r["group"] == "density" and r.get("shade") == shade),
                      key=lambda r: r["cells"])
        out[shade] = [a["mean_err"] / b["mean_err"] if b["mean_err"] else None for a, b in zip(rows, rows[1:])]
    return out
