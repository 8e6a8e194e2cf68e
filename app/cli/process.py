"""`process SCENE [--json]`: D3D9's ProcessVertices. Only the vertex pipeline runs (the same vertex shader
as the frame, read back with transform feedback): every vertex of every draw and block, in file order and
vertex-buffer order, as ProcessVertices writes it into a D3DFVF_XYZRHW|DIFFUSE|SPECULAR buffer."""
from __future__ import annotations

import json

import numpy as np

from .. import d3d
from ..files import count, shown
from .common import add_context_args, add_size_args, open_context, sized, warn

TABLE_ROWS = 20            # vertices shown per draw without --json; the rest are counted


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "process", help="the lit, transformed vertices of every draw (D3D9's ProcessVertices)",
        description="Run only the vertex pipeline and print, for every draw and block in file order, each "
                    "vertex in vertex-buffer order: its screen position [x, y, z, rhw] (pixels, D3D9's "
                    "integer pixel centres; null for w <= 0) and its lit diffuse and specular as D3DCOLOR. "
                    f"Without --json a table, {TABLE_ROWS} vertices per draw.")
    p.add_argument("scene", help="scene file (.toml)")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object (scene-format.md)")
    p.add_argument("-q", "--quiet", action="store_true", help="no diagnostics on stderr")
    add_size_args(p)
    add_context_args(p)
    p.set_defaults(func=cmd_process)


def records(draw, clip, color0, color1, width: int, height: int) -> dict:
    """One draw's vertices as the JSON of scene-format.md ("Per-vertex output")."""
    if draw.fvf.rhw:        # pre-transformed: the positions go through untouched
        screen = draw.vertices["position"].astype(np.float64)
    else:
        screen = d3d.viewport_transform(clip, width, height)
    diffuse, specular = d3d.rgba_to_d3dcolor(color0), d3d.rgba_to_d3dcolor(color1)
    return {"name": draw.where, "vertices": [
        {"position": None if np.isnan(p[3]) else [_f32(x) for x in p],
         "diffuse": f"0x{int(c0):08X}", "specular": f"0x{int(c1):08X}"}
        for p, c0, c1 in zip(screen, diffuse, specular)]}


def _f32(x) -> float:
    """A float32 result as its shortest decimal (319.50003, not 319.500030517578)."""
    return float(np.format_float_positional(np.float32(x), unique=True, trim="-"))


def cmd_process(args) -> int:
    from ..gl.renderer import Renderer
    from ..scene import frame_draws, load_scene

    scene = sized(load_scene(args.scene), args)
    draws = frame_draws(scene)
    warn(scene, args, draws)
    ctx = open_context(args)
    try:
        renderer = Renderer(ctx)
        w, h = scene.target.width, scene.target.height
        out = [records(d, *renderer.process_vertices(scene, d), w, h) for d in draws]
        renderer.release()
    finally:
        ctx.release()
    if args.json:
        print(json.dumps({"scene": shown(args.scene), "draws": out}))
        return 0
    print(f"{shown(args.scene)}: {count(len(out), 'draw')}, {w}x{h}; screen x, y in pixels (D3D9 pixel centres on "
          "integers), z = z/w, rhw = 1/w; colours after lighting as D3DCOLOR")
    for d in out:
        verts = d["vertices"]
        print(f"{d['name']}: {count(len(verts), 'vertex', 'vertices')}")
        print(f"  {'#':>5}  {'x':>11} {'y':>11} {'z':>9} {'rhw':>11}  {'diffuse':>10}  {'specular':>10}")
        for i, v in enumerate(verts[:TABLE_ROWS]):
            pos = ("(w <= 0: not on screen)".rjust(45) if v["position"] is None else
                   " ".join(f"{x:>{n}.{p}g}" for x, n, p in zip(v["position"], (11, 11, 9, 11), (8, 8, 6, 8))))
            print(f"  {i:>5}  {pos}  {v['diffuse']:>10}  {v['specular']:>10}")
        if len(verts) > TABLE_ROWS:
            print(f"  ... {count(len(verts) - TABLE_ROWS, 'more vertex', 'more vertices')} (--json prints them all)")
    return 0
