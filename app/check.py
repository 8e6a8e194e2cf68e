"""`reference` and `check`: the NumPy reference renderer from the command line, and the GL renderer
checked against it.

The GL renderer is used as it is: its coverage comes from rendering the frame twice with two clear
colours that differ in every channel; a pixel that comes out the same both times was written by a
draw (nothing blends), one that differs shows the clear colour. Tolerance: coverage may differ on at
most 0.01% of the target's pixels, and at least 99.9% of the pixels both cover must agree within one
LSB in every channel (float32 on the GPU side, float64 here; vertices that snap to another 1/256
pixel move an edge by one pixel now and then).
"""
from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .cli import add_context_args, add_size_args, check_output_file, open_context, sized, write_output_png

COVERAGE_TOLERANCE = 1e-4     # coverage mismatches, as a fraction of the target's pixels
LSB_TOLERANCE = 1e-3          # pixels over 1 LSB, as a fraction of the pixels both cover


def register(subparsers) -> None:
    r = subparsers.add_parser("reference", help="render one scene with the NumPy reference renderer",
                              description="Render a scene with the independent NumPy reference (D3D9 "
                                          "lighting from the spec, llvmpipe's rasterization) to an 8-bit "
                                          "RGBA PNG, written atomically.")
    r.add_argument("scene", help="scene file (.toml)")
    r.add_argument("-o", "--output", required=True, help="output PNG")
    add_size_args(r)
    r.set_defaults(func=cmd_reference)

    c = subparsers.add_parser("check", help="check the GL renderer against the NumPy reference",
                              description="Render a scene with GL and with the reference and compare "
                                          "coverage and colour. Exit 0 within tolerance (coverage "
                                          "mismatches <= 0.01% of pixels, >= 99.9% of covered pixels "
                                          "within 1 LSB), 1 outside it, 2 bad scene, 3 no GL context.")
    c.add_argument("scene", help="scene file (.toml)")
    c.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_size_args(c)
    add_context_args(c)
    c.set_defaults(func=cmd_check)


def cmd_reference(args) -> int:
    from .reference import render
    from .scene import load_scene

    out = Path(args.output)
    scene = sized(load_scene(args.scene), args)
    check_output_file(out)
    t0 = time.perf_counter()
    img, _ = render(scene)
    ms = (time.perf_counter() - t0) * 1e3
    write_output_png(out, img)
    print(f"{args.scene} -> {out} ({img.shape[1]}x{img.shape[0]}, reference {ms:.1f} ms)")
    return 0


def gl_render_with_coverage(renderer, scene) -> tuple:
    """(image, coverage, ms) from the GL renderer: two clear colours, equal pixels were covered.
    The first render also compiles the shaders; the second, timed one is the frame time."""
    other = replace(scene, target=replace(scene.target, clear=scene.target.clear ^ 0xFFFFFFFF))
    first = renderer.render(other)
    t0 = time.perf_counter()
    img = renderer.render(scene)
    ms = (time.perf_counter() - t0) * 1e3
    coverage = np.all(first == img, axis=2)
    return img, coverage, ms


def agreement(gl: np.ndarray, gl_cov: np.ndarray, ref: np.ndarray, ref_cov: np.ndarray) -> dict:
    """Coverage and colour agreement of two frames, with the pass/fail verdict of the tolerance."""
    total = int(gl_cov.size)
    both = gl_cov & ref_cov
    mismatch = int(np.count_nonzero(gl_cov != ref_cov))
    diff = np.abs(gl.astype(np.int16) - ref.astype(np.int16)).max(axis=2)[both]
    compared = int(both.sum())
    over = int(np.count_nonzero(diff > 1))
    coverage_limit = int(np.floor(COVERAGE_TOLERANCE * total))
    lsb_limit = int(np.floor(LSB_TOLERANCE * compared))
    return {"pixels": compared, "total_pixels": total, "covered_gl": int(gl_cov.sum()),
            "covered_reference": int(ref_cov.sum()), "coverage_mismatch": mismatch,
            "coverage_mismatch_limit": coverage_limit, "max_diff": int(diff.max(initial=0)),
            "over_1lsb": over, "over_1lsb_limit": lsb_limit,
            "ok": mismatch <= coverage_limit and over <= lsb_limit}


def cmd_check(args) -> int:
    from .contexts import renderer_name
    from .reference import render
    from .renderer import Renderer
    from .scene import load_scene

    scene = sized(load_scene(args.scene), args)
    ctx = open_context(args)
    try:
        gl_name = renderer_name(ctx)
        renderer = Renderer(ctx)
        gl, gl_cov, gl_ms = gl_render_with_coverage(renderer, scene)
        renderer.release()
    finally:
        ctx.release()
    t0 = time.perf_counter()
    ref, ref_cov = render(scene)
    ref_ms = (time.perf_counter() - t0) * 1e3
    result = agreement(gl, gl_cov, ref, ref_cov)
    result.update(scene=str(args.scene), width=scene.target.width, height=scene.target.height,
                  gl_ms=round(gl_ms, 3), reference_ms=round(ref_ms, 3), gl_renderer=gl_name)
    if args.json:
        print(json.dumps(result))
    else:
        r = result
        print(f"{args.scene} ({r['width']}x{r['height']}, {gl_name}): {r['pixels']} pixels compared, "
              f"coverage mismatches {r['coverage_mismatch']} (limit {r['coverage_mismatch_limit']}), "
              f"max channel difference {r['max_diff']}, over 1 LSB {r['over_1lsb']} "
              f"(limit {r['over_1lsb_limit']}); GL {gl_ms:.1f} ms, reference {ref_ms:.1f} ms: "
              f"{'OK' if r['ok'] else 'OUTSIDE TOLERANCE'}")
    return 0 if result["ok"] else 1
