"""`reference SCENE -o OUT.png` and `check SCENE`: the NumPy reference from the command line, and the
GL renderer checked against it (the tolerance is app.compare.agreement's)."""
from __future__ import annotations

import json
import time

from ..files import shown
from .common import (add_context_args, add_path_arg, add_size_args, check_reference_memory, image_job, open_renderer,
                     sized, warn, write_output_image)


def register(subparsers) -> None:
    r = subparsers.add_parser("reference", help="render one scene with the NumPy reference renderer",
                              description="Render a scene with the independent NumPy reference (D3D9 "
                                          "lighting from the spec, llvmpipe's rasterization) to an 8-bit "
                                          "RGBA PNG, written atomically.")
    r.add_argument("scene", help="scene file (.toml)")
    r.add_argument("-o", "--output", required=True,
                   help="output image: .png (8-bit RGBA, top row first) or .jpg/.jpeg (RGB JPEG)")
    add_size_args(r)
    r.add_argument("-q", "--quiet", action="store_true", help="no diagnostics on stderr")
    r.set_defaults(func=cmd_reference)

    c = subparsers.add_parser("check", help="check the GL renderer against the NumPy reference",
                              description="Render a scene with GL and with the reference and compare "
                                          "coverage and colour. Exit 0 within tolerance (coverage "
                                          "mismatches <= 0.01% of pixels, >= 99.9% of covered pixels "
                                          "within 1 LSB), 1 outside it, 2 bad scene, 3 no GL context. "
                                          "--path legacy checks GL's own fixed-function lighting instead, "
                                          "to measure what that port gets wrong.")
    c.add_argument("scene", help="scene file (.toml)")
    c.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_size_args(c)
    add_context_args(c)
    add_path_arg(c)
    c.set_defaults(func=cmd_check)


def cmd_reference(args) -> int:
    from ..reference import render

    out, target, scene, draws = image_job(args)
    check_reference_memory(scene, draws)
    warn(scene, args, draws)
    t0 = time.perf_counter()
    img, _ = render(scene, draws)
    ms = (time.perf_counter() - t0) * 1e3
    write_output_image(target, img)
    print(f"{shown(args.scene)} -> {shown(out)} ({img.shape[1]}x{img.shape[0]}, reference {ms:.1f} ms)")
    return 0


def cmd_check(args) -> int:
    from ..compare.agreement import agreement
    from ..gl.contexts import renderer_name
    from ..reference import render
    from ..scene import frame_draws, load_scene

    scene = sized(load_scene(args.scene), args)
    draws = frame_draws(scene)
    check_reference_memory(scene, draws)
    path = getattr(args, "path", "glsl")
    ctx, renderer = open_renderer(args)
    try:
        gl_name = renderer_name(ctx)
        gl, gl_cov, gl_ms = renderer.render_with_coverage(scene)
        renderer.release()
    finally:
        ctx.release()
    t0 = time.perf_counter()
    ref, ref_cov = render(scene, draws)
    ref_ms = (time.perf_counter() - t0) * 1e3
    result = agreement(gl, gl_cov, ref, ref_cov)
    result.update(scene=shown(args.scene), path=path, width=scene.target.width, height=scene.target.height,
                  gl_ms=round(gl_ms, 3), reference_ms=round(ref_ms, 3), gl_renderer=gl_name)
    if args.json:
        print(json.dumps(result))
    else:
        r = result
        print(f"{shown(args.scene)} ({r['width']}x{r['height']}, {gl_name}, {path} path): {r['pixels']} pixels "
              f"compared, "
              f"coverage mismatches {r['coverage_mismatch']} (limit {r['coverage_mismatch_limit']}), "
              f"max channel difference {r['max_diff']}, over 1 LSB {r['over_1lsb']} "
              f"(limit {r['over_1lsb_limit']}); GL {gl_ms:.1f} ms, reference {ref_ms:.1f} ms: "
              f"{'OK' if r['ok'] else 'OUTSIDE TOLERANCE'}")
    return 0 if result["ok"] else 1
