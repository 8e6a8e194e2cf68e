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

import json
import math
import os
import platform
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from . import d3d
from .scene import Block, Scene, load_scene

ROOT = Path(__file__).resolve().parent.parent
BASE_SCENE = ROOT / "assets" / "scenes" / "lab" / "terrain_gouraud.toml"
DENSITIES = (8, 16, 32, 64)
SHADES = ("flat", "gouraud", "perpixel", "perpixel+normalize")
# "perpixel+normalize" is perpixel with D3DRS_NORMALIZENORMALS TRUE: the interpolated normal is shortened
# between vertices, and without renormalising, (N.H)^Power loses the highlights.
VARIANT_SHADES = ("flat", "gouraud", "perpixel")
BLOCK_SIZE = 1024.0               # world units per block side: cell_width = BLOCK_SIZE / cells
PSNR_CAP = 99.0                   # dB reported for identical images (MSE = 0)
DEFAULT_OUTPUT = Path("out") / "bench"


@dataclass(frozen=True)
class Settings:
    width: int = 640
    height: int = 480
    warmup: int = 3               # frames per configuration before timing
    rounds: int = 6               # interleaved rounds over all configurations
    frames: int = 8               # timed frames per configuration per round
    cpu_repeats: int = 40         # block generation / upload timings
    reference_runs: int = 3       # NumPy reference renders per scene (timed, median)
    reference_shades: tuple = VARIANT_SHADES
    quick: bool = False

    @property
    def timed_frames(self) -> int:
        return self.rounds * self.frames


FULL = Settings()
QUICK = Settings(width=320, height=240, warmup=2, rounds=4, frames=5, cpu_repeats=10, reference_runs=1,
                 quick=True)


# --- scenes -------------------------------------------------------------------------------------------

def lab_scene(base: Scene, cells: int, shade: str) -> Scene:
    """The 2x2 terrain of `base` at `cells` cells per block (same footprint), shaded `shade`.

    The clear colour's alpha is set to 0 (terrain pixels have alpha 1) so coverage can be read back.
    """
    mode, _, extra = shade.partition("+")
    changes = {"shademode": mode}
    if extra == "normalize":
        changes["normalizenormals"] = True
    elif extra:
        raise ValueError(f"unknown shade {shade!r}")
    items = []
    for it in base.items:
        if isinstance(it, Block):
            it = replace(it, cells=int(cells), cell_width=BLOCK_SIZE / cells,
                         render_state=replace(it.render_state, **changes))
        items.append(it)
    target = replace(base.target, clear=base.target.clear & 0x00FFFFFF)
    return replace(base, items=tuple(items), target=target,
                   render_state=replace(base.render_state, **changes))


def base_scene(width: int, height: int) -> Scene:
    return load_scene(BASE_SCENE).with_size(width, height)


# --- float64 ground truth -----------------------------------------------------------------------------

def _normalize(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _lipschitz(field) -> float:
    """An upper bound of |grad h| over the field."""
    s = field.spec
    if s.kind == "waves":
        kx, kz = 2 * np.pi / s.wavelength[0], 2 * np.pi / s.wavelength[1]
        return abs(s.amplitude) * math.hypot(kx, kz)
    if s.kind == "flat":
        return 0.0
    # heightmap (bilinear): its slope is bounded by the steepest neighbour difference per spacing
    img = field._img
    g = max(np.abs(np.diff(img, axis=0)).max(initial=0.0), np.abs(np.diff(img, axis=1)).max(initial=0.0))
    return float(g) / s.spacing * math.sqrt(2.0) * 1.01


def pixel_rays(scene: Scene) -> tuple:
    """(eye (3,), unit directions (H, W, 3)) in world space, one ray through each D3D9 pixel centre."""
    W, H = scene.target.width, scene.target.height
    vp = scene.view @ scene.projection
    inv = np.linalg.inv(vp)
    eye = np.linalg.inv(scene.view)[3, :3]
    jj, ii = np.mgrid[0:H, 0:W].astype(np.float64)
    ndc = np.stack([2.0 * ii / W - 1.0, 1.0 - 2.0 * jj / H, np.ones_like(ii), np.ones_like(ii)], axis=-1)
    far = ndc @ inv
    far = far[..., :3] / far[..., 3:4]
    return eye, _normalize(far - eye)


def intersect_heightfield(field, eye, dirs, box, tol=1e-5, max_iter=5000) -> tuple:
    """First intersection of each ray with y = h(x, z) inside box = (x0, x1, y0, y1, z0, z1).

    Returns (t (n,), hit (n,) bool, unresolved count). Sphere tracing with a per-ray Lipschitz bound
    never passes the first root; a ray is a hit once f(t) <= tol world units.
    """
    d = dirs.reshape(-1, 3)
    n = len(d)
    lo = np.array([box[0], box[2], box[4]])
    hi = np.array([box[1], box[3], box[5]])
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1, t2 = (lo - eye) * inv, (hi - eye) * inv
    tmin = np.where(np.isnan(t1), -np.inf, np.minimum(t1, t2))
    tmax = np.where(np.isnan(t1), np.inf, np.maximum(t1, t2))
    # a ray parallel to a slab is inside it or never
    par = d == 0
    outside = par & ((eye < lo) | (eye > hi))
    tmin = np.where(par, -np.inf, tmin)
    tmax = np.where(par, np.inf, tmax)
    t_in = np.maximum(tmin.max(axis=1), 0.0)
    t_out = tmax.min(axis=1)
    alive = (t_in <= t_out) & ~outside.any(axis=1)
    G = _lipschitz(field)
    L = np.abs(d[:, 1]) + G * np.hypot(d[:, 0], d[:, 2])
    L = np.maximum(L * 1.0001, 1e-12)
    t = t_in.copy()
    hit = np.zeros(n, dtype=bool)
    active = np.flatnonzero(alive)
    ex, ey, ez = eye
    for _ in range(max_iter):
        if not len(active):
            break
        ta = t[active]
        da = d[active]
        x, y, z = ex + ta * da[:, 0], ey + ta * da[:, 1], ez + ta * da[:, 2]
        f = y - field.height(x, z)
        done = f <= tol
        hit[active[done]] = True
        ta = ta + np.maximum(f, 0.0) / L[active]
        t[active] = ta
        keep = ~done & (ta <= t_out[active])
        active = active[keep]
    return t, hit, int(len(active))


def d3d_lighting(P, N, diffuse, scene: Scene, state: d3d.RenderState) -> np.ndarray:
    """D3D9's lighting at view-space points P (n, 3) with normals N and vertex diffuse (n, 4):
    the output merge's RGBA in 0..1, float64 (the spec's equations, written out again here)."""
    n = len(P)
    fvf = d3d.FVF(normal=True, diffuse=True)
    mat = scene.material

    def source(which):
        src = d3d.material_source(state, which, fvf)
        if src == "color1":
            return diffuse
        return np.broadcast_to(np.asarray(getattr(mat, which), np.float64), (n, 4))   # no COLOR2

    Cd, Cs, Ca, Ce = (source(w) for w in ("diffuse", "specular", "ambient", "emissive"))
    if not state.lighting:
        return np.clip(np.concatenate([diffuse[:, :3], diffuse[:, 3:]], axis=1), 0, 1)
    if state.normalizenormals:
        N = _normalize(N)
    Ga = d3d.d3dcolor_to_rgba([state.ambient])[0][:3]
    A, D, S = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    E = _normalize(-P) if state.localviewer else np.broadcast_to([0.0, 0.0, -1.0], P.shape)
    power = float(mat.power)
    view = scene.view
    for slot in scene.enabled_lights:
        lt = slot.light
        direction = _normalize((np.append(lt.direction, 0.0) @ view)[None, :3])[0]
        if lt.type == "directional":
            L = np.broadcast_to(-direction, P.shape)
            atten = np.ones(n)
        else:
            lp = (np.append(lt.position, 1.0) @ view)[:3]
            delta = lp - P
            dist = np.linalg.norm(delta, axis=1)
            L = _normalize(delta)
            with np.errstate(divide="ignore"):
                atten = 1.0 / (lt.attenuation0 + lt.attenuation1 * dist + lt.attenuation2 * dist * dist)
            atten = np.where(dist > lt.range, 0.0, atten)
            if lt.type == "spot":
                rho = np.einsum("ij,j->i", -L, direction)
                ct, cp = math.cos(lt.theta / 2), math.cos(lt.phi / 2)
                spot = np.where(rho > ct, 1.0, 0.0)
                mid = (rho > cp) & (rho <= ct)
                if mid.any():
                    spot[mid] = ((rho[mid] - cp) / (ct - cp)) ** lt.falloff
                atten = atten * spot
        NdotL = np.einsum("ij,ij->i", N, L)
        A += np.asarray(lt.ambient[:3]) * atten[:, None]
        D += np.asarray(lt.diffuse[:3]) * (np.maximum(NdotL, 0.0) * atten)[:, None]
        if state.specular_model == "reflect":
            base = np.einsum("ij,ij->i", E, 2.0 * NdotL[:, None] * N - L)
        else:
            base = np.einsum("ij,ij->i", N, _normalize(L + E))
        lit = (NdotL > 0) & (base > 0)
        factor = np.where(lit, 1.0 if power == 0 else np.power(np.where(lit, base, 1.0), power), 0.0)
        S += np.asarray(lt.specular[:3]) * (factor * atten)[:, None]
    c0 = np.clip(Ce[:, :3] + Ca[:, :3] * Ga + Ca[:, :3] * A + Cd[:, :3] * D, 0.0, 1.0)
    rgb = c0 + (np.clip(Cs[:, :3] * S, 0.0, 1.0) if state.specularenable else 0.0)
    return np.concatenate([np.clip(rgb, 0.0, 1.0), np.clip(Cd[:, 3:4], 0.0, 1.0)], axis=1)


def ground_truth(scene: Scene) -> dict:
    """Per-pixel float64 lighting of the analytic height field the scene's blocks sample.

    Returns {"image": (H, W, 4) uint8, "covered": (H, W) bool, "unresolved": int, "seconds": float}.
    """
    from .geometry import HeightField

    t0 = time.perf_counter()
    blocks = [it for it in scene.items if isinstance(it, Block)]
    if not blocks:
        raise ValueError("ground truth needs a scene with [[block]] tables")
    for b in blocks:
        if not np.allclose(b.world, np.identity(4)):
            raise ValueError(f"{b.where}: ground truth assumes an identity world matrix")
    hf = HeightField(scene.heightfield)
    W, H = scene.target.width, scene.target.height
    oy = blocks[0].origin[1]
    lo_h, hi_h = hf.range
    box = (min(b.origin[0] for b in blocks), max(b.origin[0] + b.cells * b.cell_width for b in blocks),
           oy + lo_h - 1e-6, oy + hi_h + 1e-6,
           min(b.origin[2] for b in blocks), max(b.origin[2] + b.cells * b.cell_width for b in blocks))
    eye, dirs = pixel_rays(scene)
    t, hit, unresolved = intersect_heightfield(hf, eye, dirs, box)
    d = dirs.reshape(-1, 3)[hit]
    Pw = eye + t[hit, None] * d
    x, z = Pw[:, 0], Pw[:, 2]
    Pw[:, 1] = oy + hf.height(x, z)          # onto the surface exactly (f <= tol above it)
    Nw = hf.normal(x, z)
    b0 = blocks[0]
    if b0.gradient is not None:
        lo_c, hi_c = (d3d.d3dcolor_to_rgba([c])[0] for c in b0.gradient)
        span = hi_h - lo_h
        s = np.zeros(len(x)) if span <= 0 else np.clip((Pw[:, 1] - oy - lo_h) / span, 0.0, 1.0)
        diffuse = lo_c + (hi_c - lo_c) * s[:, None]
    else:
        diffuse = np.broadcast_to(d3d.d3dcolor_to_rgba([b0.diffuse])[0], (len(x), 4))
    view = scene.view
    Pv = Pw @ view[:3, :3] + view[3, :3]
    Nv = Nw @ d3d.normal_matrix(view)
    rgba = d3d_lighting(Pv, Nv, np.asarray(diffuse, np.float64), scene, b0.render_state)
    img = np.zeros((H * W, 4), dtype=np.uint8)
    img[:] = d3d.d3dcolor_bytes([scene.target.clear])[0][[2, 1, 0, 3]]
    img[hit] = np.floor(rgba * 255.0 + 0.5).astype(np.uint8)
    return {"image": img.reshape(H, W, 4), "covered": hit.reshape(H, W), "unresolved": unresolved,
            "seconds": time.perf_counter() - t0}


# --- error measures -----------------------------------------------------------------------------------

def error_stats(img: np.ndarray, covered: np.ndarray, truth: np.ndarray, truth_covered: np.ndarray) -> dict:
    """Mean / max |difference| per RGB channel in 8-bit levels and PSNR, over pixels covered in both."""
    both = covered & truth_covered
    a = img[both][:, :3].astype(np.float64)
    b = truth[both][:, :3].astype(np.float64)
    out = {"pixels": int(both.sum()), "coverage_mismatch": int((covered ^ truth_covered).sum())}
    if not len(a):
        return {**out, "mean_err": None, "max_err": None, "p99_err": None, "psnr": None}
    diff = np.abs(a - b)
    mse = float(np.mean(diff ** 2))
    psnr = PSNR_CAP if mse == 0 else min(PSNR_CAP, 10.0 * math.log10(255.0 ** 2 / mse))
    return {**out, "mean_err": float(diff.mean()), "max_err": float(diff.max()),
            "p99_err": float(np.percentile(diff.max(axis=1), 99)), "psnr": psnr}


def agreement(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> dict:
    """Max channel difference (RGBA) anywhere, and the share of `mask` pixels within 1 LSB."""
    per = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2)
    within = float(np.mean(per[mask] <= 1)) if mask.any() else 1.0
    return {"max_diff": int(per.max(initial=0)), "within_1lsb": within}


# --- timing -------------------------------------------------------------------------------------------

@dataclass
class Timed:
    """One timed configuration: `run()` does one frame (or one operation) and waits for it."""
    key: str
    run: Callable[[], Optional[float]]     # may return perf_counter() at the end of CPU submission
    samples: list = field(default_factory=list)
    submit: list = field(default_factory=list)

    @property
    def ms(self) -> float:
        return float(np.median(self.samples)) * 1e3

    @property
    def submit_ms(self) -> Optional[float]:
        return float(np.median(self.submit)) * 1e3 if self.submit else None

    @property
    def iqr_ms(self) -> list:
        return [float(np.percentile(self.samples, q)) * 1e3 for q in (25, 75)]


def measure(configs: list, warmup: int, rounds: int, frames: int) -> None:
    """Warm every configuration up, then time `frames` runs of each, round by round (interleaved)."""
    for c in configs:
        for _ in range(warmup):
            c.run()
    clock = time.perf_counter
    for _ in range(rounds):
        for c in configs:
            for _ in range(frames):
                t0 = clock()
                t_submit = c.run()
                c.samples.append(clock() - t0)
                if t_submit is not None:
                    c.submit.append(t_submit - t0)


FLOOR_VS = """#version 330 core
in vec2 in_pos;
void main() { gl_Position = vec4(in_pos, 0.0, 1.0); }
"""
FLOOR_FS = """#version 330 core
out vec4 frag_color;
void main() { frag_color = vec4(0.25, 0.5, 0.75, 1.0); }
"""


def make_current(ctx) -> None:
    """Make `ctx` current and leave it so (Renderer.make_current's convention). Not `with ctx:`: its
    exit leaves no context current, whatever was current before, and then GL state set next (a new
    Renderer's provoking vertex) is lost and glFinish returns at once, timing nothing."""
    ctx.__enter__()


def finish(ctx) -> None:
    """glFinish on `ctx`, whichever context the last call left current."""
    make_current(ctx)
    ctx.finish()


class Floor:
    """Clear colour and depth, then one full-screen quad with a constant-colour shader: the least a
    frame into a framebuffer of this size can cost (made current and finished like every frame)."""

    def __init__(self, ctx, size):
        import moderngl
        self.ctx, self.size = ctx, size
        make_current(ctx)
        self.fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer(size, 4)],
                                   depth_attachment=ctx.depth_renderbuffer(size))
        self.prog = ctx.program(vertex_shader=FLOOR_VS, fragment_shader=FLOOR_FS)
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4")
        self.vbo = ctx.buffer(quad.tobytes())
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, "2f", "in_pos")])
        self.mode = moderngl.TRIANGLE_STRIP

    def run(self) -> float:
        import moderngl
        ctx = self.ctx
        make_current(ctx)
        self.fbo.use()
        ctx.viewport = (0, 0, *self.size)
        self.fbo.depth_mask = True
        self.fbo.clear(0.1, 0.1, 0.1, 0.0, depth=1.0)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.vao.render(self.mode)
        t = time.perf_counter()
        finish(ctx)
        return t

    def image(self) -> np.ndarray:
        make_current(self.ctx)
        data = self.fbo.read(components=4, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(self.size[1], self.size[0], 4)

    def release(self) -> None:
        make_current(self.ctx)
        for o in (self.vao, self.vbo, self.prog, *self.fbo.color_attachments, self.fbo.depth_attachment,
                  self.fbo):
            o.release()


def machine_description() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu or platform.machine(), "machine": platform.machine(), "nproc": os.cpu_count(),
            "platform": platform.platform(), "python": platform.python_version()}


def _status(args, msg: str) -> None:
    if not getattr(args, "quiet", False):
        print(f"bench: {msg}", file=sys.stderr, flush=True)


# --- the run ------------------------------------------------------------------------------------------

def run_bench(ctx, settings: Settings, log=lambda msg: None) -> dict:
    """Measure everything; returns the report (the JSON object without file paths)."""
    from .contexts import renderer_name
    from .geometry import HeightField, block_draw, frame_draws
    from .renderer import Renderer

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
    from . import reference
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


# --- output -------------------------------------------------------------------------------------------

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
    from .images import write_png, write_text
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"png": out_dir / "bench.png", "md": out_dir / "bench.md", "json": out_dir / "bench.json"}
    write_png(paths["png"], plot(report))
    write_text(paths["md"], markdown(report))
    report = {**report, "files": {k: str(v) for k, v in paths.items()}}
    write_text(paths["json"], json.dumps(report, indent=2, allow_nan=False) + "\n")
    return report


# --- command line -------------------------------------------------------------------------------------

def cmd_bench(args) -> int:
    from .cli import make_output_dir, open_context

    out_dir = Path(args.output)
    make_output_dir(out_dir)
    settings = QUICK if args.quick else FULL
    changes = {}
    if args.width or args.height:
        changes.update(width=args.width or settings.width, height=args.height or settings.height)
    if args.frames:
        changes.update(rounds=1 if args.frames < settings.frames else args.frames // settings.frames,
                       frames=min(args.frames, settings.frames))
    settings = replace(settings, **changes)
    ctx = open_context(args)
    report = run_bench(ctx, settings, log=lambda m: _status(args, m))
    report = write_outputs(report, out_dir)
    if args.json:
        sys.stdout.write(json.dumps(report, allow_nan=False) + "\n")
    else:
        sys.stdout.write(markdown(report))
        print(f"plot: {report['files']['png']}\ntable: {report['files']['md']}\njson: {report['files']['json']}")
    return 0


def register(subparsers) -> None:
    from .cli import positive_int, add_context_args
    p = subparsers.add_parser(
        "bench", help="frame time against lighting error on this machine",
        description="Time grid densities, shader variants, upload paths and the NumPy reference against "
                    "a clear-and-fill floor, measure each one's error against a float64 per-pixel ground "
                    "truth, and write a plot (bench.png), a Markdown table (bench.md) and JSON (bench.json).")
    p.add_argument("--quick", action="store_true", help="320x240 and few frames (well under a minute)")
    p.add_argument("--json", action="store_true", help="stdout is exactly one JSON object")
    p.add_argument("-o", "--output", default=str(DEFAULT_OUTPUT), help="output folder (default out/bench)")
    p.add_argument("--width", type=positive_int, help="target width (default 640, quick 320)")
    p.add_argument("--height", type=positive_int, help="target height (default 480, quick 240)")
    p.add_argument("--frames", type=positive_int, help="timed frames per configuration")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    add_context_args(p)
    p.set_defaults(func=cmd_bench)
