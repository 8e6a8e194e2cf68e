"""Measure how much the golden scenes' pixels move between llvmpipe configurations.

Renders every scene under assets/scenes/ in a fresh process per configuration (llvmpipe reads its
environment once, at driver load) and compares each frame with its golden in assets/golden/. The
configurations stand in for what differs between CI machines: SIMD width (LP_NATIVE_VECTOR_WIDTH), the
CPU's instruction sets (GALLIUM_OVERRIDE_CPU_CAPS: sse4.1 = no AVX/FMA, avx = AVX2 without AVX-512),
rasterizer thread count (LP_NUM_THREADS) and, given --mesa-root, a second Mesa build (see
assets/golden/README.md for how to unpack Mesa 25 beside the system's without installing it).

    .venv/bin/python tests/tools/measure_golden_fuzz.py [--mesa-root /tmp/mesa25/root] [--json out.json]

It prints a Markdown table per scene and the tolerance the policy in assets/golden/README.md gives.
It changes no file unless --write-tolerances is given.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from app.compare.diff import compare                                       # noqa: E402
from app.files import write_text                                     # noqa: E402
from app.compare.goldens import GOLDEN, TOLERANCES, all_scenes, scene_name    # noqa: E402
from app.files import read_png, write_png                            # noqa: E402

VARIANTS = {        # short label: environment (the README explains each)
    "default": {},
    "threads=1": {"LP_NUM_THREADS": "1"},
    "threads=8": {"LP_NUM_THREADS": "8"},
    "width=128": {"LP_NATIVE_VECTOR_WIDTH": "128"},
    "caps=avx": {"GALLIUM_OVERRIDE_CPU_CAPS": "avx"},          # AVX2 + FMA, no AVX-512
    "caps=sse4.1": {"GALLIUM_OVERRIDE_CPU_CAPS": "sse4.1"},    # no AVX, no FMA: 128-bit
}
THRESHOLDS = (0, 1, 2, 3, 4, 8)     # report pixels with a difference above each


def render_worker(out_dir: Path) -> None:
    """Render every scene into out_dir/<name>.png (run inside the configured environment)."""
    from app.gl.contexts import create_context, renderer_name
    from app.gl.renderer import Renderer
    from app.scene import load_scene
    ctx = create_context(backend="egl", device="software")
    (out_dir / "renderer.txt").write_text(renderer_name(ctx) + "\n")   # before a render un-currents ctx
    r = Renderer(ctx)
    errors = {}
    for p in all_scenes():
        dest = out_dir / f"{scene_name(p)}.png"
        dest.parent.mkdir(parents=True, exist_ok=True)
        try:
            write_png(dest, r.render(load_scene(p)))
        except Exception as e:  # one broken scene must not hide the others' measurements
            errors[scene_name(p)] = f"{type(e).__name__}: {e}"
    (out_dir / "errors.json").write_text(json.dumps(errors))


def mesa_env(root: Path) -> dict:
    """Environment that makes glvnd load the EGL vendor library (and libgallium) unpacked under root."""
    lib = root / "usr/lib/x86_64-linux-gnu"
    vendor = Path(tempfile.mkdtemp(prefix="egl-vendor-")) / "mesa.json"
    vendor.write_text(json.dumps({"file_format_version": "1.0.0",
                                  "ICD": {"library_path": str(lib / "libEGL_mesa.so.0")}}))
    return {"__EGL_VENDOR_LIBRARY_FILENAMES": str(vendor),
            "LD_LIBRARY_PATH": os.pathsep.join(filter(None, [str(lib), os.environ.get("LD_LIBRARY_PATH")])),
            "GBM_BACKENDS_PATH": str(lib / "gbm")}


def stats(a: np.ndarray, b: np.ndarray) -> dict:
    """Max difference and the histogram of non-zero per-pixel differences between two frames."""
    d = compare(a, b).per_pixel
    values, counts = np.unique(d[d > 0], return_counts=True)
    return {"max": int(d.max(initial=0)), "hist": {str(v): int(c) for v, c in zip(values, counts)}}


def measure(configs: dict, work: Path) -> tuple:
    """Render every scene in every configuration; compare each frame with the golden and every pair.

    Returns ({config: {scene: stats vs golden}}, {scene: [stats of every pair of configurations]},
    {config: GL renderer string}). Pairs matter because a golden may be regenerated on any CI machine.
    """
    renderers, outs = {}, {}
    clean = {k: v for k, v in os.environ.items() if not k.startswith(("LP_", "GALLIUM_"))}
    for label, env in configs.items():
        out = outs[label] = work / f"c{len(outs)}"
        out.mkdir()
        subprocess.run([sys.executable, __file__, "--render-into", str(out)], env={**clean, **env},
                       check=True, cwd=ROOT)
        renderers[label] = (out / "renderer.txt").read_text().strip()
        for name, err in json.loads((out / "errors.json").read_text()).items():
            print(f"warning: {label}: {name}: not measured: {err}", file=sys.stderr)
    vs_golden, pairs = {label: {} for label in configs}, {}
    for p in all_scenes():
        name = scene_name(p)
        golden = GOLDEN / f"{name}.png"
        frames = {label: out / f"{name}.png" for label, out in outs.items()}
        if not golden.exists() or not all(f.exists() for f in frames.values()):
            continue
        imgs = {label: read_png(f) for label, f in frames.items()}
        ref = read_png(golden)
        for label, img in imgs.items():
            vs_golden[label][name] = stats(img, ref)
        labels = list(imgs)
        pairs[name] = [stats(imgs[x], imgs[y]) for i, x in enumerate(labels) for y in labels[i + 1:]]
    return vs_golden, pairs, renderers


FLIPS = 4          # at most this many pixels over a level in every configuration: edge flips, not rounding


def over(stats: dict, k: int) -> int:
    """Pixels of one measurement with a difference above k (exact for any k, from the histogram)."""
    return sum(n for d, n in stats["hist"].items() if int(d) > k)


def suggest(measurements: list) -> tuple:
    """The policy of assets/golden/README.md, as (max_diff, max_pixels).

    Each measurement is one frame against another (a configuration against the golden, or two
    configurations). R, the rounding level, is the smallest difference that every measurement exceeds in
    at most FLIPS pixels (a shading rounding change touches many pixels by a small amount; a rasterisation flip at a
    triangle edge touches a handful by a lot). max_diff = R + 1: one LSB more than measured, for LLVM
    versions and CPUs not emulated here. max_pixels = 2 x the most pixels any measurement has over
    max_diff, + 2: the flips measured, twice, and room for two unmeasured ones.
    """
    r = next(k for k in range(256) if all(over(s, k) <= FLIPS for s in measurements))
    max_diff = min(r + 1, 255)
    return max_diff, 2 * max((over(s, max_diff) for s in measurements), default=0) + 2


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--render-into", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--mesa-root", type=Path, help="a Mesa unpacked with dpkg-deb -x: add its variants")
    ap.add_argument("--json", type=Path, help="write all measurements here")
    ap.add_argument("--write-tolerances", action="store_true", help="rewrite assets/golden/tolerances.toml")
    args = ap.parse_args(argv)
    if args.render_into:
        render_worker(args.render_into)
        return 0
    configs = {f"sys {k}": v for k, v in VARIANTS.items()}
    if args.mesa_root:
        extra = mesa_env(args.mesa_root.resolve())
        configs.update({f"alt {k}": {**extra, **v} for k, v in VARIANTS.items()})
    with tempfile.TemporaryDirectory() as tmp:
        results, pairs, renderers = measure(configs, Path(tmp))
    scenes = sorted(pairs)
    print("| configuration | environment | renderer |\n| --- | --- | --- |")
    for label, name in renderers.items():
        env = " ".join(f"{k}={v}" for k, v in configs[label].items() if k.startswith(("LP_", "GALLIUM_")))
        print(f"| {label} | {env or '-'} | {name} |")
    tol = {name: suggest([r[name] for r in results.values()] + pairs[name]) for name in scenes}
    for name in scenes:
        d, n = suggest(pairs[name]) if pairs[name] else (0, 0)
        if all(over(r[name], d) > n for r in results.values()):
            print(f"warning: {name}: the golden differs from every configuration by more than they differ "
                  "from each other: stale golden? (pytest tests/compare/test_goldens.py --update-goldens)",
                  file=sys.stderr)
    # Columns whose frames match an earlier column's in every scene are folded into it.
    columns = {}
    for label, r in results.items():
        twin = next((c for c in columns if all(results[c][n] == r[n] for n in scenes)), None)
        columns.setdefault(twin or label, []).append(label)
    print("\n## Summary: max difference / pixels that differ at all, against the golden, and over all pairs"
          " of configurations\n")
    for c, same in columns.items():
        if len(same) > 1:
            print(f"- column {c} also stands for: {', '.join(same[1:])} (same measurements in every scene)")
    print("\n| scene | " + " | ".join(columns) + " | worst pair | max_diff | max_pixels |")
    print("| --- |" + " --- |" * (len(columns) + 3))
    for name in scenes:
        cells = [f"{results[c][name]['max']} / {over(results[c][name], 0)}" for c in columns]
        worst = max(pairs[name], key=lambda st: (st["max"], over(st, 0)), default={"max": 0, "hist": {}})
        print(f"| {name} | " + " | ".join(cells) +
              f" | {worst['max']} / {over(worst, 0)} | {tol[name][0]} | {tol[name][1]} |")
    for name in scenes:
        print(f"\n### {name} (against the golden)\n\n| configuration | max diff | " +
              " | ".join(f"px > {t}" for t in THRESHOLDS) + " |\n| --- |" + " --- |" * (len(THRESHOLDS) + 1))
        for label, r in results.items():
            st = r[name]
            print(f"| {label} | {st['max']} | " + " | ".join(str(over(st, t)) for t in THRESHOLDS) + " |")
        print(f"\nsuggested: max_diff = {tol[name][0]}, max_pixels = {tol[name][1]}")
    if args.json:
        write_text(args.json, json.dumps({"renderers": renderers, "vs_golden": results, "pairs": pairs,
                                         "tolerances": tol}, indent=1) + "\n")
    if args.write_tolerances:
        lines = ["# Per-scene fuzz for the goldens: measured by tests/tools/measure_golden_fuzz.py, policy in README.md.",
                 "# A pixel differs when a channel differs by more than max_diff; at most max_pixels may differ.",
                 "", "[default]   # a scene not measured yet: the loosest measured scene's values",
                 f"max_diff = {max((d for d, _ in tol.values()), default=0)}",
                 f"max_pixels = {max((p for _, p in tol.values()), default=0)}"]
        for name, (d, p) in tol.items():
            lines += ["", f'[scene."{name}"]', f"max_diff = {d}", f"max_pixels = {p}"]
        write_text(TOLERANCES, "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
