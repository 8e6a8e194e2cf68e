"""`python -m app bench`: speed against error, measured on the machine at hand in one run.

Every GL configuration is timed as the median of many frames (after warm-up, `ctx.finish()` inside the
timing), with the configurations interleaved round by round so that a change in machine load hits them
all alike and ratios stay meaningful on a busy machine. Every frame configuration's output is compared
with a float64 ground truth computed here in NumPy, independently of GL and of app.reference:

* ground truth: for every pixel the ray through its centre (D3D9 pixel centres sit on integer window
  coordinates) is cast through the inverse view-projection and intersected with the analytic height
  field by conservative sphere tracing (steps of f/L, L a per-ray Lipschitz bound of f(t) = ray_y(t) -
  h(x(t), z(t)), so the first intersection is never stepped over); the D3D9 lighting equation
  (docs/d3d9-lighting.md) is then evaluated there in float64 with the analytic normal and the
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
draw, its only path; left out, with a note, where no such context can be made), lights (the terrain at
1280x720 under eight point lights and under eight local lamps, specialised and uber, beside the peer:
the straightforward moderngl program of app/bench/peer.py; rows as multiples of a floor at that size,
errors against each light set's own truth; and gouraud beside the peer again at 320x180, where vertex
work dominates as pixels do at 1280x720), submit (the CPU submission of an unchanged frame, in parts:
timing.SubmitParts). Density, variant and reference-comparison frames use static buffers and pre-built
draws, so their times are the frame alone. Settings.only (--only) runs some groups; the floor always.

The run, step by step (run_bench): open the legacy renderer if it can be (open_legacy), build the
configurations (configs.frame_configs, block_work), the ground truth (truth_of), time everything
(time_everything), render every frame configuration once untimed (render_images), turn times and images
into rows group by group (floor_row, density_rows, paired_rows for variants and upload, block_rows,
reference_rows, legacy_rows, lights_rows, submit_rows), then add the summary (convergence).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from functools import partial

from .. import reference
from ..gl.contexts import ContextError, create_compat_context, make_current, renderer_name
from ..gl.renderer import Renderer
from .configs import (COMPARE_CELLS, DENSITIES, FLOOR, LEGACY_PERPIXEL_NOTE, LIGHT_SETS, LIGHTS_CELLS,
                      LIGHTS_FLOOR, SHADES, SMALL_FLOOR, SUBMIT, Key, Settings, base_scene, block_work, density_key,
                      frame_configs, lab_scene, lights_key, lights_scene)
from .metrics import PSNR_CAP, agreement, error_stats
from .peer import Peer
from .timing import (Floor, SubmitParts, Timed, cpu_run, frame_run, machine_description, measure, time_calls,
                     upload_run)
from .truth import ground_truth, surface


def run_bench(ctx, settings: Settings, log=lambda msg: None, backend: str = "auto", device: str = "auto") -> dict:
    """Measure everything (the groups settings.only names, or all); returns the report (the JSON object
    without file paths). `backend` and `device` are the command line's: where the legacy group's
    compatibility-profile context is made."""
    t_start = time.perf_counter()
    legacy, legacy_note = open_legacy(backend, device) if settings.runs("legacy") else (None, "")
    if legacy is None and legacy_note:
        log(legacy_note)
    legacy_gl = None if legacy is None else renderer_name(legacy.ctx)
    make_current(ctx)        # before Renderer(ctx): it sets the provoking vertex on the current context
    size = (settings.width, settings.height)
    lights_size = (settings.lights_width, settings.lights_height)
    small_size = (settings.small_width, settings.small_height)
    base = base_scene(*size)
    lights_base = base_scene(*lights_size) if settings.runs("lights") else None
    small_base = base_scene(*small_size) if settings.runs("lights") else None
    frames = frame_configs(base, legacy=legacy is not None, lights_base=lights_base, settings=settings,
                           small_base=small_base)
    blocks = block_work(base) if settings.runs("upload") else []
    truth = truth_of(base, log) if any(c.group != "lights" for c in frames.values()) else None
    lights_truth = lights_truth_of(lights_base, log) if lights_base is not None else {}
    small_truth = ground_truth(lights_scene(small_base, "points8", "gouraud")) if small_base is not None else None
    renderer, floor = Renderer(ctx), Floor(ctx, size)
    floors = {FLOOR: floor}
    if lights_base is not None:
        floors[LIGHTS_FLOOR] = Floor(ctx, lights_size)
        floors[SMALL_FLOOR] = Floor(ctx, small_size)
    paths = {"glsl": (ctx, renderer)}
    if legacy is not None:
        paths["legacy"] = (legacy.ctx, legacy)
    if lights_base is not None:
        paths["peer"] = (ctx, Peer(ctx))
    submit = SubmitParts(ctx, renderer, frames[density_key("gouraud", COMPARE_CELLS)]) \
        if settings.runs("submit") else None
    try:
        timed = time_everything(ctx, paths, floors, frames, blocks, submit, settings, log)
        m = Measured(frames, timed, render_images(paths, frames), truth, lights_truth, timed[FLOOR].ms,
                     timed[LIGHTS_FLOOR].ms if LIGHTS_FLOOR in timed else None, small_truth,
                     timed[SMALL_FLOOR].ms if SMALL_FLOOR in timed else None)
        results = [floor_row(m, floor.image())]
        if truth is not None:
            results += [*(density_rows(m) if settings.runs("density") else []),
                        *paired_rows(m, "variants", "specialised"),
                        *paired_rows(m, "upload", "static"), *block_rows(m, blocks)]
            if settings.runs("reference"):
                results += reference_rows(m, settings, log)
            results += legacy_rows(m)
            results += materials_rows(m)
        if lights_base is not None:
            results += lights_rows(m, floors[LIGHTS_FLOOR].image(), floors[SMALL_FLOOR].image())
        if submit is not None:
            results += submit_rows(m, submit)
    finally:
        renderer.release()
        for f in floors.values():
            f.release()
        if "peer" in paths:
            paths["peer"][1].release()
        if legacy is not None:
            legacy.release()
            legacy.ctx.release()
            make_current(ctx)
    gl, machine = renderer_name(ctx), machine_description()
    report = {
        "renderer": f"{gl} on {machine['cpu']}, {machine['nproc']} CPUs",
        "gl_renderer": gl,
        "machine": machine,
        "quick": settings.quick,
        "only": list(settings.only),
        "size": list(size),
        "frames": {"warmup": settings.warmup, "timed": settings.timed_frames, "rounds": settings.rounds},
        "floor_ms": m.floor_ms,
        "floors": {f"{size[0]}x{size[1]}": m.floor_ms},
        "psnr_cap": PSNR_CAP,
        "convergence": convergence(results),
        "legacy": {"included": legacy is not None, "gl_renderer": legacy_gl,
                   "note": legacy_note or "legacy group not run (--only)"},
        "seconds": time.perf_counter() - t_start,
        "results": results,
    }
    if truth is not None:
        report["ground_truth"] = {"pixels": int(truth["covered"].sum()), "unresolved": truth["unresolved"],
                                  "seconds": truth["seconds"]}
    if lights_base is not None:
        report["lights_size"] = list(lights_size)
        report["floors"][f"{lights_size[0]}x{lights_size[1]}"] = m.lights_floor_ms
        report["small_size"] = list(small_size)
        report["floors"][f"{small_size[0]}x{small_size[1]}"] = m.small_floor_ms
    return report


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


def lights_truth_of(lights_base, log) -> dict:
    """The lights group's truths, one per light set, on one traced surface (same camera, field, size)."""
    size = (lights_base.target.width, lights_base.target.height)
    log(f"ground truth of the light sets at {size[0]}x{size[1]}")
    scenes = {name: lights_scene(lights_base, name, "gouraud") for name in LIGHT_SETS}
    traced = surface(next(iter(scenes.values())))
    return {name: ground_truth(scene, traced) for name, scene in scenes.items()}


def time_everything(ctx, paths: dict, floors: dict, frames: dict, blocks: list, submit, settings: Settings,
                    log) -> dict:
    """Timed results by Key (the floors, every frame's, SUBMIT, and "gen" and "upload" per cells). All
    frames, of every path (`paths`: "glsl" and, where they run, "legacy" and "peer", each (context,
    renderer)), are measured in one interleaved pass so machine load hits them alike; the CPU block work in
    another, since it has no frame to finish and would only blur the frames' rounds."""
    timed = {key: Timed(f"{key.what} {key.kind}".strip(), f.run) for key, f in floors.items()}
    timed.update({key: Timed(cfg.name, frame_run(*paths[cfg.path], cfg)) for key, cfg in frames.items()})
    if submit is not None:
        timed[SUBMIT] = Timed("submit", submit.run)
    cpu = {}
    for b in blocks:
        cpu[Key("gen", cells=b.cells)] = Timed(f"block_draw {b.cells}x{b.cells}", cpu_run(b.generate))
        cpu[Key("upload", cells=b.cells)] = Timed(f"upload {b.cells}x{b.cells} block",
                                                  upload_run(ctx, b.generate()))
    log(f"timing {len(timed)} frame configurations: {settings.warmup} warm-up + "
        f"{settings.rounds} rounds x {settings.frames} frames each")
    measure(list(timed.values()), settings.warmup, settings.rounds, settings.frames)
    if cpu:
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
    """What every row is computed from: the configurations, their times and images, and the truths."""
    frames: dict
    timed: dict
    images: dict
    truth: dict
    lights_truth: dict             # light set -> its truth at the lights group's size
    floor_ms: float
    lights_floor_ms: float = None
    small_truth: dict = None       # the eight points' truth at the lights group's second size
    small_floor_ms: float = None

    def errors(self, img, covered=None, truth=None) -> dict:
        """Error against the truth over the pixels both cover (a GL image covers where alpha is 255)."""
        covered = img[..., 3] == 255 if covered is None else covered
        truth = self.truth if truth is None else truth
        return error_stats(img, covered, truth["image"], truth["covered"])

    def row(self, group: str, t: Timed, name: str = None, kind: str = "frame", floor_ms: float = None,
            **extra) -> dict:
        """One result: the time of `t` (and as a multiple of the floor of its size, `floor_ms`, by default
        the bench size's), null errors unless `extra` gives them (CPU-only work has no image)."""
        floor_ms = self.floor_ms if floor_ms is None else floor_ms
        r = {"group": group, "name": name or t.key, "kind": kind, "ms": t.ms, "ms_iqr": t.iqr_ms,
             "submit_ms": t.submit_ms, "samples": len(t.samples), "floor_ms": floor_ms,
             "ratio_to_floor": t.ms / floor_ms, "mean_err": None, "max_err": None, "p99_err": None, "psnr": None}
        r.update(extra)
        return r


def floor_row(m: Measured, image) -> dict:
    """The floor: the frame every ratio_to_floor divides by; it draws no terrain, so its error is 0."""
    return m.row("floor", m.timed[FLOOR], "clear + full-screen quad", mean_err=0.0, max_err=0.0,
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


def materials_rows(m: Measured) -> list:
    """The terrain with a material per block (COLORVERTEX off) beside the same draws with vertex colours:
    the ratio of their times. Their colours differ by design; the material frame's error is against the
    NumPy reference of its own frame (the bench's ground truth models the lab's one material)."""
    from ..reference import render as reference_render
    rows = []
    for k, cfg in m.frames.items():
        if cfg.group == "materials":
            base = density_key(cfg.shade, cfg.cells)
            ref, ref_cov = reference_render(cfg.scene, list(cfg.draws))
            rows.append(m.row("materials", m.timed[k], shade=cfg.shade, cells=cfg.cells, upload=cfg.upload,
                              triangles=cfg.triangles, ratio_to_vertex_colours=m.timed[k].ms / m.timed[base].ms,
                              **m.errors(m.images[k], truth={"image": ref, "covered": ref_cov})))
            rows.append(m.row("materials", m.timed[base], f"vertex colours {cfg.shade} {cfg.cells}", shade=cfg.shade,
                              cells=cfg.cells, upload="static", triangles=cfg.triangles, ratio_to_vertex_colours=1.0,
                              **m.errors(m.images[base])))
    return rows


def block_rows(m: Measured, blocks: list) -> list:
    """The CPU work behind a per-draw upload, without drawing: generating one block, uploading its buffers."""
    rows = []
    for b in blocks:
        rows.append(m.row("upload", m.timed[Key("gen", cells=b.cells)], kind="cpu", cells=b.cells, vertices=b.vertex_count,
                          note="app.scene.block_draw: heights, normals, gradient colours, indices "
                               "(float64 -> float32)"))
        rows.append(m.row("upload", m.timed[Key("upload", cells=b.cells)], kind="cpu", cells=b.cells,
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


def lights_rows(m: Measured, floor_image, small_floor_image) -> list:
    """The lights group at its own size, as multiples of its own floor: each light set under gouraud and
    perpixel, specialised and uber (the same image: uber/specialised is the whole story), and the peer
    program under the eight points, each with its error against its light set's truth; then specialised
    gouraud and the peer again at the second size, against its own floor and truth. The specialised
    gouraud rows under the eight points carry their time as a ratio of the peer's at the same size."""
    rows = []
    for image, floor_key, small in ((floor_image, LIGHTS_FLOOR, False), (small_floor_image, SMALL_FLOOR, True)):
        floor = m.small_floor_ms if small else m.lights_floor_ms
        size = [int(image.shape[1]), int(image.shape[0])]
        rows.append(m.row("lights", m.timed[floor_key], f"floor {size[0]}x{size[1]}", floor_ms=floor, size=size,
                          mean_err=0.0, max_err=0.0, p99_err=0.0, psnr=PSNR_CAP,
                          note="the lights group's reference point for ratio_to_floor at this size; its error "
                               "is defined as 0", pixels=size[0] * size[1]))
        rows += [lights_row(m, k, cfg, floor, size) for k, cfg in m.frames.items()
                 if cfg.group == "lights" and cfg.small == small]
    return rows


def lights_row(m: Measured, k: Key, cfg, floor: float, size: list) -> dict:
    img = m.images[k]
    extra = {"light_set": cfg.light_set, "shade": cfg.shade, "cells": LIGHTS_CELLS, "size": size,
             "path": cfg.path, "uber": cfg.uber, "triangles": cfg.triangles}
    if cfg.path == "glsl":
        special = lights_key(cfg.light_set, "specialised", cfg.shade, cfg.small)
        extra["ratio_to_specialised"] = m.timed[k].ms / m.timed[special].ms
        extra["max_diff_vs_specialised"] = agreement(img, m.images[special], img[..., 3] == 255)["max_diff"]
        peer_key = lights_key("points8", "peer", "gouraud", cfg.small)
        if not cfg.uber and cfg.shade == "gouraud" and cfg.light_set == "points8" and peer_key in m.frames:
            extra["ratio_to_peer"] = m.timed[k].ms / m.timed[peer_key].ms
    truth = m.small_truth if cfg.small else m.lights_truth[cfg.light_set]
    return m.row("lights", m.timed[k], floor_ms=floor, **extra, **m.errors(img, truth=truth))


def submit_rows(m: Measured, submit: SubmitParts) -> list:
    """The CPU submission of an unchanged frame of the lab terrain (the density frame at COMPARE_CELLS),
    in parts (timing.SubmitParts): all of it, its draw calls alone, and the renderer's own share."""
    ms, t = submit.ms(), m.timed[SUBMIT]
    cfg = submit.cfg
    common = {"kind": "cpu", "shade": cfg.shade, "cells": cfg.cells, "samples": len(submit.frame)}
    parts = (("renderer", "unchanged frame: the renderer's own CPU time",
              "draw_frame up to glFinish minus the same draw calls alone: plan replay, blocks, state"),
             ("calls", "unchanged frame: its draw calls alone",
              "llvmpipe's vertex shading, clipping and binning, on the calling thread"),
             ("frame", "unchanged frame: all of its submission", "draw_frame up to glFinish"))
    rows = []
    for part, name, note in parts:
        r = m.row("submit", t, f"{name} ({cfg.shade} {cfg.cells})", **common, note=note, part=part)
        r.update(ms=ms[part], ratio_to_floor=ms[part] / m.floor_ms, ms_iqr=None, submit_ms=None)
        rows.append(r)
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
