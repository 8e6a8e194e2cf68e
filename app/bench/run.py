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
reference (app.reference's NumPy renderer against GL, when that module exists; its time includes its
own block generation). Density, variant and reference-comparison frames use static buffers and
pre-built draws, so their times are the frame alone.
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..gl.contexts import make_current, renderer_name
from ..gl.renderer import Renderer
from ..scene import Block, HeightField, block_draw, frame_draws
from .configs import BLOCK_SIZE, DENSITIES, SHADES, VARIANT_SHADES, Settings, base_scene, lab_scene
from .metrics import PSNR_CAP, agreement, error_stats
from .timing import Floor, Timed, finish, machine_description, measure
from .truth import ground_truth


def run_bench(ctx, settings: Settings, log=lambda msg: None) -> dict:
    """Measure everything; returns the report (the JSON object without file paths)."""
    t_start = time.perf_counter()
    make_current(ctx)        # before Renderer(ctx): it sets the provoking vertex on the current context
    gl = renderer_name(ctx)
    size = (settings.width, settings.height)
    base = base_scene(*size)
    renderer = Renderer(ctx)
    floor = Floor(ctx, size)

    log(f"ground truth at {size[0]}x{size[1]} (float64 ray casting)")
    truth = ground_truth(lab_scene(base, DENSITIES[-1], "gouraud"))
    log(f"ground truth: {truth['covered'].sum()} pixels covered, {truth['unresolved']} unresolved, "
        f"{truth['seconds']:.2f} s")

    # Frame configurations: (scene, draws, upload, uber) behind one closure each.
    scenes, draws = {}, {}
    for cells in DENSITIES:
        for shade in SHADES:
            scenes[cells, shade] = s = lab_scene(base, cells, shade)
            draws[cells, shade] = frame_draws(s)

    def frame(cells, shade, upload="static", uber=False):
        s, d = scenes[cells, shade], draws[cells, shade]

        def run():
            make_current(ctx)
            renderer.draw_frame(s, upload=upload, uber=uber, draws=d)
            t = time.perf_counter()
            finish(ctx)
            return t
        return run

    timed = {"floor": Timed("floor", floor.run)}
    for cells in DENSITIES:
        for shade in SHADES:
            timed[f"density/{shade}/{cells}"] = Timed(f"{shade} {cells}", frame(cells, shade))
    for shade in VARIANT_SHADES:
        timed[f"uber/{shade}/32"] = Timed(f"uber {shade} 32", frame(32, shade, uber=True))
    for cells in (32, 64):
        timed[f"up/gouraud/{cells}"] = Timed(f"up gouraud {cells}", frame(cells, "gouraud", upload="up"))

    # CPU-side work: block generation and the upload of one block.
    field_ = HeightField(base.heightfield)
    block0 = next(it for it in base.items if isinstance(it, Block))
    anchor = block0.origin
    for cells in (32, 64):
        b = replace(block0, cells=cells, cell_width=BLOCK_SIZE / cells)
        def generate(b=b):
            block_draw(b, field_, anchor)
        timed[f"gen/{cells}"] = Timed(f"block_draw {cells}x{cells}", generate)
        dr = block_draw(b, field_, anchor)
        vbytes, ibytes = dr.vertices.tobytes(), dr.indices.astype("<u2").tobytes()

        def upload(vbytes=vbytes, ibytes=ibytes):
            make_current(ctx)
            vbo, ibo = ctx.buffer(vbytes), ctx.buffer(ibytes)
            ctx.finish()
            vbo.release()
            ibo.release()
        timed[f"upload/{cells}"] = Timed(f"upload {cells}x{cells} block", upload)

    frames_cfg = [t for k, t in timed.items() if not k.startswith(("gen/", "upload/"))]
    cpu_cfg = [t for k, t in timed.items() if k.startswith(("gen/", "upload/"))]
    log(f"timing {len(frames_cfg)} frame configurations: {settings.warmup} warm-up + "
        f"{settings.rounds} rounds x {settings.frames} frames each")
    measure(frames_cfg, settings.warmup, settings.rounds, settings.frames)
    measure(cpu_cfg, 2, settings.rounds, max(1, settings.cpu_repeats // settings.rounds))
    floor_ms = timed["floor"].ms

    # Images (not timed) and their errors.
    images = {}

    def image_of(cells, shade, upload="static", uber=False):
        k = (cells, shade, upload, uber)
        if k not in images:
            make_current(ctx)
            images[k] = renderer.render(scenes[cells, shade], upload=upload, uber=uber, draws=draws[cells, shade])
        return images[k]

    def errors(img):
        return error_stats(img, img[..., 3] == 255, truth["image"], truth["covered"])

    results = []

    def add(group, key, name=None, **extra):
        t = timed[key]
        r = {"group": group, "name": name or t.key, "kind": extra.pop("kind", "frame"), "ms": t.ms,
             "ms_iqr": t.iqr_ms, "submit_ms": t.submit_ms, "samples": len(t.samples),
             "ratio_to_floor": t.ms / floor_ms}
        r.update({"mean_err": None, "max_err": None, "p99_err": None, "psnr": None})
        r.update(extra)
        results.append(r)
        return r

    fimg = floor.image()
    add("floor", "floor", "clear + full-screen quad", mean_err=0.0, max_err=0.0, p99_err=0.0, psnr=PSNR_CAP,
        note="reference point for every ratio_to_floor; its error is defined as 0",
        pixels=int(fimg.shape[0] * fimg.shape[1]))
    for shade in SHADES:
        for cells in DENSITIES:
            img = image_of(cells, shade)
            tris = sum(d.triangle_count for d in draws[cells, shade])
            add("density", f"density/{shade}/{cells}", shade=shade, cells=cells, triangles=tris,
                upload="static", **errors(img))
    for shade in VARIANT_SHADES:
        spec_img, uber_img = image_of(32, shade), image_of(32, shade, uber=True)
        spec_ms = timed[f"density/{shade}/32"].ms
        add("variants", f"uber/{shade}/32", shade=shade, cells=32, upload="static",
            ratio_to_specialised=timed[f"uber/{shade}/32"].ms / spec_ms,
            max_diff_vs_specialised=agreement(uber_img, spec_img, uber_img[..., 3] == 255)["max_diff"],
            **errors(uber_img))
        add("variants", f"density/{shade}/32", f"specialised {shade} 32", shade=shade, cells=32,
            upload="static", ratio_to_specialised=1.0, max_diff_vs_specialised=0, **errors(spec_img))
    for cells in (32, 64):
        up_img, st_img = image_of(cells, "gouraud", upload="up"), image_of(cells, "gouraud")
        st_ms = timed[f"density/gouraud/{cells}"].ms
        add("upload", f"up/gouraud/{cells}", shade="gouraud", cells=cells, upload="up",
            ratio_to_static=timed[f"up/gouraud/{cells}"].ms / st_ms,
            max_diff_vs_static=agreement(up_img, st_img, up_img[..., 3] == 255)["max_diff"], **errors(up_img))
        add("upload", f"density/gouraud/{cells}", f"static gouraud {cells}", shade="gouraud", cells=cells,
            upload="static", ratio_to_static=1.0, max_diff_vs_static=0, **errors(st_img))
    for cells in (32, 64):
        add("upload", f"gen/{cells}", kind="cpu", cells=cells, vertices=(cells + 1) ** 2,
            note="geometry.block_draw: heights, normals, gradient colours, indices (float64 -> float32)")
        add("upload", f"upload/{cells}", kind="cpu", cells=cells, bytes=(cells + 1) ** 2 * 28 + cells * cells * 12,
            note="ctx.buffer for vertices and 16-bit indices, ctx.finish, release")

    # GL against the NumPy reference.
    from .. import reference
    for shade in settings.reference_shades:
        s = scenes[32, shade]
        log(f"reference: {shade} 32 ({settings.reference_runs} run(s))")
        secs = []
        for _ in range(max(1, settings.reference_runs)):
            t0 = time.perf_counter()
            out = reference.render(s)
            secs.append(time.perf_counter() - t0)
        rimg, rcov = out
        gl_img = image_of(32, shade)
        gl_cov = gl_img[..., 3] == 255
        agree = agreement(rimg, gl_img, gl_cov | rcov)
        ms = float(np.median(secs)) * 1e3
        gl_ms = timed[f"density/{shade}/32"].ms
        results.append({"group": "reference", "name": f"reference {shade} 32", "kind": "frame", "ms": ms,
                        "ms_iqr": [float(np.percentile(secs, q)) * 1e3 for q in (25, 75)],
                        "submit_ms": None, "samples": len(secs), "ratio_to_floor": ms / floor_ms,
                        "shade": shade,
                        "cells": 32, "ratio_to_gl": ms / gl_ms, "gl_ms": gl_ms,
                        "max_diff_vs_gl": agree["max_diff"], "within_1lsb_vs_gl": agree["within_1lsb"],
                        **error_stats(rimg, rcov, truth["image"], truth["covered"])})

    renderer.release()
    floor.release()
    m = machine_description()
    return {
        "renderer": f"{gl} on {m['cpu']}, {m['nproc']} CPUs",
        "gl_renderer": gl,
        "machine": m,
        "quick": settings.quick,
        "size": list(size),
        "frames": {"warmup": settings.warmup, "timed": settings.timed_frames, "rounds": settings.rounds},
        "floor_ms": floor_ms,
        "psnr_cap": PSNR_CAP,
        "ground_truth": {"pixels": int(truth["covered"].sum()), "unresolved": truth["unresolved"],
                         "seconds": truth["seconds"]},
        "convergence": convergence(results),
        "seconds": time.perf_counter() - t_start,
        "results": results,
    }


def convergence(results: list) -> dict:
    """Per shade: how much the mean error shrinks each time the cells per block double (8->16->32->64).
    A ratio of 4 is second order (error ~ cell width squared), 2 first order."""
    out = {}
    for shade in SHADES:
        rows = sorted((r for r in results if r["group"] == "density" and r.get("shade") == shade),
                      key=lambda r: r["cells"])
        out[shade] = [a["mean_err"] / b["mean_err"] if b["mean_err"] else None for a, b in zip(rows, rows[1:])]
    return out
