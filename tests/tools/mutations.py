"""Mutation check of the test suite: does it catch plausible one-line bugs in app/ and shaders/?

Each mutation replaces one snippet of code with a plausible mistake. The runner copies a checkout to a
temporary folder (the checkout itself is never touched), applies one mutation there, runs
`pytest -x -q` on the chosen tests (the fast ones first, then the slow, display and network ones) and
records whether the suite failed (killed) or passed (survived).
A mutation finds its file by searching app/ and shaders/ for the snippet, which must occur exactly
once, so the same list works on checkouts with different package layouts. The first snippet is the
code as this checkout writes it (tests/test_mutation_snippets.py fails when one matches nothing or more
than once, so a refactor that rewrites a line must update its mutation); alternatives stand for the
same mistake in older checkouts, for --table comparisons.

Every mutation here changes what some output shows on llvmpipe. Left out because they cannot: NaN-making
GLSL changes that llvmpipe's max() and comparisons swallow (normalize(0) unguarded, L = 0/0 for a light
on a vertex, H = 0 normalised), and snippets whose change is the same value (pow(x, 0) = 1 for Power 0).

    python tests/tools/mutations.py CHECKOUT [--tests tests/] [--only NAME,...] [--json OUT.json]
    python tests/tools/mutations.py CHECKOUT --where        # where each snippet is, nothing run
    python tests/tools/mutations.py --table BEFORE.json AFTER.json   # the two kill sets side by side

An unmutated baseline run comes first: if it fails, every "killed" would be meaningless, so the runner
stops there. Exit code: 0 when every applicable mutation was killed, 1 when one survived, 2 on a
failed baseline or a snippet that is missing or ambiguous.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Mutation:
    name: str
    find: str         # exact text, unique in app/**/*.py and shaders/*
    replace: str
    bug: str          # the mistake it stands for
    alt: tuple = ()   # (find, replace) pairs for the same mistake where the code reads differently

    def pairs(self) -> tuple:
        return ((self.find, self.replace),) + self.alt


M = Mutation
MUTATIONS = [
    # --- GL lighting (shaders/d3d9_lighting.glsl) ---------------------------------------------------
    M("glsl-ambient-unattenuated", "finite3(l.ambient.rgb * scale)", "finite3(l.ambient.rgb)",
      "light ambient not scaled by Atten·Spot",
      alt=(("u_light_ambient[i].rgb * scale", "u_light_ambient[i].rgb"),)),
    M("glsl-diffuse-abs-ndotl", "max(NdotL, 0.0) * scale", "abs(NdotL) * scale", "back faces lit (|N·L|)"),
    M("glsl-specular-without-ndotl-gate", "if (!STATE_SPECULAR || !(NdotL > 0.0)) return;",
      "if (!STATE_SPECULAR) return;", "specular where N·L <= 0"),
    M("glsl-localviewer-sign", "E = dP > 0.0 ? -P / dP : vec3(0.0);", "E = dP > 0.0 ? P / dP : vec3(0.0);",
      "eye vector points away from the eye"),
    M("glsl-infinite-viewer-sign", "vec3 E = vec3(0.0, 0.0, -1.0);", "vec3 E = vec3(0.0, 0.0, 1.0);",
      "LOCALVIEWER FALSE eye along +z"),
    M("glsl-no-ndoth-gate", "if (!(NdotH > 0.0)) return;", "if (false) return;",
      "specular where N·H <= 0 (Power 0 gives 1 there)"),
    M("glsl-reflect-sign", "vec3 R = 2.0 * NdotL * N - L;", "vec3 R = 2.0 * NdotL * N + L;",
      "the lecture's reflection vector wrong"),
    M("glsl-range-cut-ge", "if (d > l.position.w) return 0.0;", "if (d >= l.position.w) return 0.0;",
      "a vertex exactly at Range cut off",
      alt=(("if (d > u_light_range[i]) return 0.0;", "if (d >= u_light_range[i]) return 0.0;"),)),
    M("glsl-range-no-cut", "if (d > l.position.w) return 0.0;", "if (d > 1e30) return 0.0;",
      "Range ignored", alt=(("if (d > u_light_range[i]) return 0.0;", "if (d > 1e30) return 0.0;"),)),
    M("glsl-attenuation-a2-linear", "return finite_rcp(a.x + a.y * d + a.z * d * d);",
      "return finite_rcp(a.x + a.y * d + a.z * d);", "attenuation2 times d, not d²"),
    M("glsl-spot-rho-sign", "float rho = dot(-L, l.direction.xyz);", "float rho = dot(L, l.direction.xyz);",
      "spot cone measured from the wrong end",
      alt=(("float rho = dot(-L, u_light_direction[i]);", "float rho = dot(L, u_light_direction[i]);"),)),
    M("glsl-spot-falloff-ignored", "else spot = finite_pow((rho - cone.y) / (cone.x - cone.y), falloff);",
      "else spot = (rho - cone.y) / (cone.x - cone.y);", "Falloff exponent dropped",
      alt=(("else spot = finite_pow((rho - cone.y) / (cone.x - cone.y), cone.z);",
            "else spot = (rho - cone.y) / (cone.x - cone.y);"),)),
    M("glsl-spot-umbra-ge", "if (rho > cone.x) spot = 1.0;", "if (rho >= cone.x - 1e-4) spot = 1.0;",
      "inner cone a little too wide"),
    M("glsl-global-ambient-times-cd", ".rgb + Ca.rgb * GLOBAL_AMBIENT.rgb;", ".rgb + Cd.rgb * GLOBAL_AMBIENT.rgb;",
      "Ga multiplied by Cd instead of Ca (a colour source for Ca or Ce)",
      alt=(("Ce.rgb + Ca.rgb * u_global_ambient.rgb", "Ce.rgb + Cd.rgb * u_global_ambient.rgb"),)),
    M("glsl-alpha-from-ca", "color0 = clamp(vec4(rgb, Cd.a), 0.0, 1.0);",
      "color0 = clamp(vec4(rgb, Ca.a), 0.0, 1.0);", "colour0 alpha from the ambient source"),
    M("glsl-specular-off-drops-vertex-specular", ": vspecular;\n}", ": vec4(0.0);\n}",
      "SPECULARENABLE FALSE: colour1 0 instead of the vertex specular"),
    M("glsl-ambient-source-ignored", "vec4 Ca = material_color(src.z, MAT_AMBIENT, vdiffuse, vspecular);",
      "vec4 Ca = MAT_AMBIENT;", "AMBIENTMATERIALSOURCE ignored",
      alt=(("vec4 Ca = material_color(src.z, u_mat_ambient, vdiffuse, vspecular);", "vec4 Ca = u_mat_ambient;"),)),
    M("glsl-color2-source-reads-color1", "(source == SOURCE_COLOR2 ? color2 : material)",
      "(source == SOURCE_COLOR2 ? color1 : material)", "COLOR2 source reads the diffuse"),
    M("glsl-ambient-sum-unclamped", "s.ambient = finite3(s.ambient + finite3(l.ambient.rgb * scale));",
      "s.ambient = s.ambient + l.ambient.rgb * scale;", "inf light sums give 0·inf = NaN",
      alt=(("s.ambient = finite3(s.ambient);", "s.ambient = s.ambient;"),
           ("s.ambient = finite3(s.ambient + finite3(u_light_ambient[i].rgb * scale));",
            "s.ambient = s.ambient + u_light_ambient[i].rgb * scale;"))),
    # --- GL transform and raster (shaders/d3d9.vert, app/gl/renderer.py) ----------------------------
    M("vert-diffuse-no-swizzle", "vec4 vdiffuse = in_diffuse.bgra;", "vec4 vdiffuse = in_diffuse.rgba;",
      "D3DCOLOR bytes read as RGBA"),
    M("vert-specular-no-swizzle", "vec4 vspecular = in_specular.bgra;", "vec4 vspecular = in_specular.rgba;",
      "specular D3DCOLOR bytes read as RGBA"),
    M("vert-no-normal-matrix", "vec3 N = in_normal * u_normal_matrix;", "vec3 N = in_normal;",
      "normals not carried into view space"),
    M("vert-clip-z-not-remapped", "2.0 * clip.z - clip.w,", "clip.z,", "D3D clip z 0..w used as GL's -w..w"),
    M("vert-no-half-pixel-x", "gl_Position = vec4(clip.x + clip.w * u_pixel_offset.x,",
      "gl_Position = vec4(clip.x,", "no half-pixel shift in x"),
    M("vert-half-pixel-y-sign", "-clip.y + clip.w * u_pixel_offset.y,", "-clip.y - clip.w * u_pixel_offset.y,",
      "half-pixel shift in y the wrong way"),
    M("gl-provoking-last", 'moderngl.FIRST_VERTEX_CONVENTION if shade == "flat"',
      'moderngl.LAST_VERTEX_CONVENTION if shade == "flat"', "FLAT takes GL's last vertex",
      alt=(("ctx.provoking_vertex = moderngl.FIRST_VERTEX_CONVENTION\n",
            "ctx.provoking_vertex = moderngl.LAST_VERTEX_CONVENTION\n"),)),
    M("gl-cull-mapping-swapped", '("back" if st.cullmode == "ccw" else "front")',
      '("front" if st.cullmode == "ccw" else "back")', "CULL_CCW culls the clockwise side",
      alt=(('ctx.cull_face = "back" if st.cullmode == "ccw" else "front"',
            'ctx.cull_face = "front" if st.cullmode == "ccw" else "back"'),)),
    M("gl-lessequal-as-less", '"lessequal": "<=",', '"lessequal": "<",', "LESSEQUAL mapped to GL_LESS"),
    M("gl-attenuation-order", '+ 3] = (L.attenuation0, L.attenuation1, L.attenuation2)',
      '+ 3] = (L.attenuation0, L.attenuation2, L.attenuation1)', "attenuation1 and 2 swapped in the Lights block",
      alt=(('u["u_light_attenuation"][i] = (L.attenuation0, L.attenuation1, L.attenuation2)',
            'u["u_light_attenuation"][i] = (L.attenuation0, L.attenuation2, L.attenuation1)'),)),
    M("gl-base-color-times-cd", "base = f32(m.emissive[:3]) + f32(m.ambient[:3]) * f32(ga[:3])",
      "base = f32(m.emissive[:3]) + f32(m.diffuse[:3]) * f32(ga[:3])",
      "the CPU's Ce + Ca·Ga fold multiplies Ga by Cd"),
    # --- planning a draw's variant: light reach and culling, terms left out, flat varyings, bounds ------
    M("plan-reach-to-box-centre", "nearest = np.clip(p, lo, hi)", "nearest = (lo + hi) / 2.0",
      "Range measured to the draw's centre: a lamp that reaches a corner is left out"),
    M("plan-spot-reach-inner-cone", "return math.cos(nearest_angle) >= light.cos_half_phi - REACH_MARGIN",
      "return math.cos(nearest_angle) >= light.cos_half_theta - REACH_MARGIN",
      "a spot culled by its inner cone: a draw in its penumbra loses it"),
    M("plan-spot-reach-centre-only", "nearest_angle = max(angle - math.asin(min(1.0, radius / dist)), 0.0)",
      "nearest_angle = angle", "the cone test looks only at the direction of the box's centre"),
    M("plan-view-box-no-translation", "v = corners @ m[:3, :3] + m[3, :3]", "v = corners @ m[:3, :3]",
      "World·View's translation left out of the draw's view-space box"),
    M("plan-no-culling", "lights = lights_reaching(scene_lights, box)", "lights = list(scene_lights)",
      "no light is ever left out of a variant (every lamp costs every draw)"),
    M("plan-range-drop-nearest", "farthest = np.maximum(np.abs(lo - p), np.abs(hi - p))",
      "farthest = np.minimum(np.abs(lo - p), np.abs(hi - p))",
      "the Range cut left out though part of the draw lies beyond Range"),
    M("plan-attenuation2-drop-copied", "attenuation2=L.attenuation2 == 0.0", "attenuation2=L.attenuation1 == 0.0",
      "Attenuation2 left out where Attenuation1 is zero",
      alt=(('out += "2" if L.attenuation2 == 0.0 else ""', 'out += "2" if L.attenuation1 == 0.0 else ""'),)),
    M("bounds-normal-matrix-ignored",
      "nmax *= float(np.linalg.norm(d3d.normal_matrix(world_view), 2)) * (1.0 + REACH_MARGIN)",
      "nmax *= 1.0 + REACH_MARGIN", "|N| bounded without the normal matrix's stretch"),
    M("bounds-reflect-as-halfway",
      'base = max(1.0, nmax if st.specular_model == "halfway" else 2.0 * nmax * nmax + 1.0)', "base = max(1.0, nmax)",
      "the reflect model's |E·R| bounded by |N|, not 2|N|² + 1"),
    M("bounds-material-ignored", 'finals = sums * [colour("ambient"), colour("diffuse"), colour("specular")]',
      "finals = sums", "the bound forgets the material colours the light sums are multiplied by"),
    M("flat-falloff-dropped", 'read.update({("direction", c): None for c in "xyzw"})',
      'read.update({("direction", c): None for c in "xyz"})',
      "a per-pixel spot's Falloff (direction.w) not read: 0, so no falloff"),
    M("flat-budget-overrun", "budget = 4 * (varying_vec4s - 1 - int(key.fvf.normal)",
      "budget = 4 * (varying_vec4s - int(key.fvf.normal)",
      "the varying budget forgets the stage's own position varying"),
    # --- D3D types shared by both renderers (app/d3d) -------------------------------------------------
    M("d3d-normal-matrix-no-transpose", "return np.linalg.inv(m).T[:3, :3]", "return np.linalg.inv(m)[:3, :3]",
      "inverse instead of inverse-transpose",
      alt=(("return np.linalg.inv(m3).T", "return np.linalg.inv(m3)"),)),
    M("d3d-singular-fallback-identity", "        return m[:3, :3].copy()\n", "        return np.identity(3)\n",
      "singular World·View: identity",
      alt=(("        return m3.copy()\n    return np.linalg.inv(m3).T",
            "        return np.identity(3)\n    return np.linalg.inv(m3).T"),)),
    M("d3d-rgba-unswizzled", "return bgra[:, [2, 1, 0, 3]]", "return bgra[:, [0, 1, 2, 3]]",
      "the reference reads D3DCOLOR bytes as RGBA"),
    M("d3d-color2-fallback-missing", 'if src == "color2" and state.colorvertex and fvf.specular:',
      'if src == "color2" and state.colorvertex:', "COLOR2 source without a vertex specular"),
    M("d3d-colorvertex-ignored", 'if src == "color1" and state.colorvertex and fvf.diffuse:',
      'if src == "color1" and fvf.diffuse:', "COLORVERTEX FALSE still uses the vertex diffuse"),
    # --- the NumPy reference's lighting (app/reference/lighting.py) -----------------------------------
    M("ref-range-cut-ge", "atten = np.where(d > lt.range, 0.0,", "atten = np.where(d >= lt.range, 0.0,",
      "a vertex exactly at Range cut off"),
    M("ref-spot-rho-sign", "rho = -_dot3(L, lt.direction)", "rho = _dot3(L, lt.direction)",
      "spot cone measured from the wrong end"),
    M("ref-spot-falloff-ignored", "spot[between] = ((rho[between] - cp) / (ct - cp)) ** lt.falloff",
      "spot[between] = ((rho[between] - cp) / (ct - cp))", "Falloff exponent dropped"),
    M("ref-spot-penumbra-le", "between = (rho > cp) & (rho <= ct)", "between = (rho >= cp) & (rho <= ct)",
      "rho = cos(phi/2) takes the falloff branch (0/0 when theta = phi)"),
    M("ref-ambient-unattenuated", "A += _mul(lt.ambient[:3, None], atten)", "A += lt.ambient[:3, None]",
      "light ambient not scaled by Atten·Spot"),
    M("ref-diffuse-abs-ndotl", "_mul(np.maximum(NdotL, 0.0), atten)", "_mul(np.abs(NdotL), atten)",
      "back faces lit (|N·L|)"),
    M("ref-specular-without-ndotl-gate", "lit = (NdotL > 0.0) & (base > 0.0)", "lit = (base > 0.0)",
      "specular where N·L <= 0"),
    M("ref-localviewer-sign", "E = _normalize3(-P) if state.localviewer", "E = _normalize3(P) if state.localviewer",
      "eye vector points away from the eye"),
    M("ref-alpha-from-ca", "c0[3] = Cd[3]", "c0[3] = Ca[3]", "colour0 alpha from the ambient source"),
    M("ref-specularenable-ignored", "    if state.specularenable:     # colour1.a is Cs.a",
      "    if True:     # colour1.a is Cs.a", "SPECULARENABLE FALSE still lights colour1",
      alt=(("c1 = _mul(Cs, S) if state.specularenable else vertex_spec", "c1 = _mul(Cs, S)"),)),
    M("ref-global-ambient-times-cd", "c0[:3] = Ce[:3] + Ca[:3] * Ga[:3]", "c0[:3] = Ce[:3] + Cd[:3] * Ga[:3]",
      "Ga multiplied by Cd instead of Ca"),
    M("ref-power-zero-ungated", "factor = lit.astype(np.float64)", "factor = np.ones(n)",
      "Power 0 gives 1 even where unlit"),
    M("ref-lighting-off-black", "c0 = color1 if color1 is not None else np.ones((4, n))",
      "c0 = color1 if color1 is not None else np.zeros((4, n))", "LIGHTING FALSE without diffuse: black"),
    M("ref-always-normalize", "    if normalizenormals:\n        N = safe_normalize(N)",
      "    if True:\n        N = safe_normalize(N)", "normals normalised without NORMALIZENORMALS"),
    # --- the NumPy reference's rasterizer (app/reference/raster.py, render.py) -----------------------
    M("ref-fill-rule-bottom-left", "top_left = (dy < 0) | ((dy == 0) & (dx > 0))",
      "top_left = (dy > 0) | ((dy == 0) & (dx > 0))", "right edges owned instead of left"),
    M("ref-fill-rule-no-tie-break", "C = C - np.where(top_left, 0, 1)", "C = C - np.where(top_left, 0, 0)",
      "pixels on shared edges drawn twice"),
    M("ref-cull-ccw-swapped", "keep &= area > 0", "keep &= area < 0", "CULL_CCW culls the clockwise side"),
    M("ref-flat-last-vertex", "flat_all = attrs[tris[:, 0]]", "flat_all = attrs[tris[:, 2]]",
      "FLAT takes the last vertex"),
    M("ref-near-plane-gl", "[0.0, 0.0, 2.0, 0.0],           # w + z_gl", "[0.0, 0.0, 1.0, 1.0],           # w + z_gl",
      "near plane at z = -w (GL's clip z) instead of D3D's 0"),
    M("ref-half-pixel-x", "x = (clip[..., 0] * inv_w + 1.0) * (width / 2.0)",
      "x = (clip[..., 0] * inv_w + 1.0) * (width / 2.0) - 0.5", "GL's pixel centres at +0.5"),
    M("ref-screen-linear-attributes", "values = np.concatenate([s.attrs * s.inv_w[..., None], s.inv_w[..., None]], axis=2)",
      "values = np.concatenate([s.attrs, np.ones_like(s.inv_w)[..., None]], axis=2)",
      "attributes interpolated screen-linearly"),
    M("ref-lessequal-as-less", 'first = zfunc in ("less", "greater")', 'first = zfunc in ("less", "greater", "lessequal")',
      "LESSEQUAL ties keep the first fragment"),
    M("ref-round-down", "    c += 0.5\n", "    c += 0.0\n", "float to 8 bits truncates"),
    # --- the loader's validation (app/scene) ------------------------------------------------------
    M("load-nine-lights", "if len(on) > d3d.MAX_ACTIVE_LIGHTS:", "if len(on) > d3d.MAX_ACTIVE_LIGHTS + 1:",
      "a ninth enabled light accepted",
      alt=(("if len(enabled) > d3d.MAX_ACTIVE_LIGHTS:", "if len(enabled) > d3d.MAX_ACTIVE_LIGHTS + 1:"),)),
    # SetLight's rules, shared by the loader and the device (app/d3d/rules.py since issue 22; the alts
    # are the loader's own code before it).
    M("load-negative-attenuation", '"attenuation0": Bounds(0.0)', '"attenuation0": ANY',
      "negative attenuation0 accepted", alt=(('attenuation0=num("attenuation0", lo=0.0)', 'attenuation0=num("attenuation0")'),)),
    M("load-range-unbounded", '"range": Bounds(0.0, MAX_RANGE)', '"range": Bounds(0.0)',
      "Range above sqrt(FLT_MAX) accepted",
      alt=(('range=num("range", lo=0.0, hi=d3d.MAX_RANGE)', 'range=num("range", lo=0.0)'),)),
    M("load-phi-over-pi", '"phi": Bounds(0.0, PI_F32, unit="radians")', '"phi": Bounds(0.0, unit="radians")',
      "phi > pi accepted", alt=(('phi=num("phi", lo=0.0, hi=PI_F32, unit="radians")', 'phi=num("phi", lo=0.0, unit="radians")'),
                                ('phi=num("phi", lo=0.0, hi=math.pi)', 'phi=num("phi", lo=0.0)'))),
    M("load-theta-eq-phi-refused", 'if L.type == "spot" and L.phi < L.theta:',
      'if L.type == "spot" and L.phi <= L.theta:', "theta = phi (a hard-edged cone) refused",
      alt=(('if kind == "spot" and light.phi < light.theta:', 'if kind == "spot" and light.phi <= light.theta:'),)),
    M("load-zero-attenuation-point", 'if L.type in ("point", "spot") and L.attenuation0 == L.attenuation1 == L.attenuation2 == 0.0:',
      'if L.type == "spot" and L.attenuation0 == L.attenuation1 == L.attenuation2 == 0.0:',
      "a point light with all attenuations zero accepted",
      alt=(("if light.attenuation0 == light.attenuation1 == light.attenuation2 == 0.0:",
            'if kind == "spot" and light.attenuation0 == light.attenuation1 == light.attenuation2 == 0.0:'),)),
    M("rules-cross-checks-unrounded", "    L = held(light)\n", "    L = light\n",
      "the checks across fields read the values before float32 (an Attenuation0 that float32 makes 0 passes)"),
    M("rules-rows-from-zero", "(start + int(i), int(j))", "(int(i), int(j))",
      "a bad vertex named without min_vertex_index: the device points at the wrong vertex"),
    M("struct-names-lowercase", "return field[:1].upper() + field[1:]", "return field",
      "D3DLIGHT9's fields under the model's lower-case names"),
    M("load-list-count", 'if primitive == "trianglelist" and count % 3:',
      'if primitive == "trianglelist" and count % 3 == 1:', "a list of 3k+2 indices accepted"),
    M("load-index16-limit", "if n > d3d.MAX_INDEX16_VERTICES:", "if n > d3d.MAX_INDEX16_VERTICES + 1:",
      "65537 vertices behind 16-bit indices accepted"),
]

SEARCHED = ("app", "shaders")
SNIPPET_TEST = "tests/test_mutation_snippets.py"
IGNORED = shutil.ignore_patterns(".git", ".venv", "__pycache__", "*.pyc", ".pytest_cache", "test-results",
                                 "out", ".gl")


def source_files(root: Path):
    for top in SEARCHED:
        for p in sorted((root / top).rglob("*")):
            if p.is_file() and (p.suffix in (".py", ".glsl", ".vert", ".frag")):
                yield p


def source_texts(root: Path) -> dict:
    return {p: p.read_text(encoding="utf-8") for p in source_files(root)}


def locate(texts: dict, m: Mutation) -> tuple:
    """(path, (find, replace), total count) for the first of the mutation's snippets found exactly once
    in `texts` (source_texts); else (None, None, count of the first snippet)."""
    first_total = None
    for find, replace in m.pairs():
        hits = [(p, t.count(find)) for p, t in texts.items() if find in t]
        total = sum(n for _, n in hits)
        first_total = total if first_total is None else first_total
        if total == 1:
            return hits[0][0], (find, replace), 1
    return None, None, first_total


def copy_checkout(src: Path, dst: Path) -> None:
    shutil.copytree(src, dst, ignore=IGNORED, symlinks=True)


def suite_order(root: Path, source: Path) -> list:
    """The whole of tests/, as pytest paths, with the tests nearest the mutated file first: tests/backends
    (every lighting case on GL and the reference) and tests/<its package> (tests/gl for shaders/), then
    the rest. Same tests, same verdict; a killed mutation (pytest -x) just stops sooner."""
    rel = source.relative_to(root).parts
    near = "gl" if rel[0] == "shaders" else rel[1] if len(rel) > 2 else ""
    tests = root / "tests"
    first = [tests / "backends"] + ([tests / near] if near and near != "backends" else [])
    rest = [p for p in sorted(tests.iterdir())
            if p not in first and (p.is_dir() and p.name not in ("tools", "__pycache__")
                                   or p.name.startswith("test_") and p.suffix == ".py")
            and str(p.relative_to(root)) != SNIPPET_TEST]
    return [str(p.relative_to(root)) for p in first if p.is_dir()] + [str(p.relative_to(root)) for p in rest]


# The whole suite in two runs: `make test-fast`'s tests first, the rest only if those all pass. A kill
# usually comes in the first; only a survivor pays for the slow tests.
HALVES = ("not slow and not display and not network", "slow or display or network")


def run_pytest(root: Path, tests: list, timeout: float) -> tuple:
    """(outcome, seconds, first failure line, output) of `pytest -x -q` in `root`, in HALVES."""
    t0 = time.monotonic()
    for half in HALVES:
        outcome, _, first, out = _pytest(root, ["-m", half, *tests], timeout - (time.monotonic() - t0))
        if outcome != "survived":
            break
    return outcome, time.monotonic() - t0, first, out


def _pytest(root: Path, args: list, timeout: float) -> tuple:
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    # The snippet test fails on every mutated copy (its snippet is gone): it checks this file, not app/.
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
           f"--ignore={SNIPPET_TEST}", *args]
    t0 = time.monotonic()
    try:
        p = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=max(timeout, 1.0), env=env)
    except subprocess.TimeoutExpired:
        return "killed", time.monotonic() - t0, f"timeout after {timeout:.0f} s", ""
    dt = time.monotonic() - t0
    lines = (p.stdout + p.stderr).splitlines()
    first = next((l for l in lines if l.startswith(("FAILED ", "ERROR "))), "")
    out = p.stdout + p.stderr
    if p.returncode in (0, 5):         # passed, or this half selected nothing
        return "survived", dt, "", out
    if p.returncode in (1, 2, 3):      # failures, interrupted (collection error), internal error
        return "killed", dt, first or (lines[-1] if lines else f"exit {p.returncode}"), out
    return f"invalid (pytest exit {p.returncode})", dt, lines[-1] if lines else "", out


def table(before: Path, after: Path) -> int:
    """Print a Markdown table of two runs' outcomes; exit 1 if a mutation killed before survives after."""
    b, a = (json.loads(Path(p).read_text())["mutations"] for p in (before, after))
    print("| mutation | killed before | killed after |\n| --- | --- | --- |")
    lost = []
    for m in MUTATIONS:
        kb, ka = (r[m.name]["outcome"] == "killed" if m.name in r else None for r in (b, a))
        print(f"| {m.name} | {'-' if kb is None else 'yes' if kb else 'no'} | {'-' if ka is None else 'yes' if ka else 'no'} |")
        if kb and ka is False:
            lost.append(m.name)
    kills = [sum(r[n]["outcome"] == "killed" for n in r if n in {m.name for m in MUTATIONS}) for r in (b, a)]
    missing = [m.name for m in MUTATIONS if m.name not in a or m.name not in b]
    print(f"\nkilled: {kills[0]} before, {kills[1]} after; killed before but not after: {lost or 'none'}"
          + (f"; not run in both: {missing}" if missing else ""))
    return 1 if lost else 0


def main(argv=None) -> int:
    # SIGTERM ends the run like Ctrl+C: the running pytest is killed and the temporary copies removed.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkout", type=Path, nargs="?", help="a checkout of the project (its root folder)")
    ap.add_argument("--table", nargs=2, type=Path, metavar=("BEFORE", "AFTER"),
                    help="compare two --json results instead of running")
    ap.add_argument("--tests", nargs="+", default=["tests"],
                    help="pytest selection (default: tests, all of it, the mutated file's tests first)")
    ap.add_argument("--only", default="", help="comma-separated mutation names")
    ap.add_argument("--json", type=Path, help="write the results here (updated after each mutation)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per pytest run")
    ap.add_argument("--where", action="store_true", help="only show where each snippet is")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    args = ap.parse_args(argv)
    if args.table:
        return table(*args.table)
    if args.checkout is None:
        ap.error("give a checkout (or --table BEFORE AFTER)")
    root = args.checkout.resolve()
    chosen = [m for m in MUTATIONS if not args.only or m.name in args.only.split(",")]
    if args.only and len(chosen) != len(set(args.only.split(","))):
        known = {m.name for m in MUTATIONS}
        print(f"unknown mutations: {sorted(set(args.only.split(',')) - known)}", file=sys.stderr)
        return 2

    texts = source_texts(root)
    located = {m.name: locate(texts, m) for m in chosen}
    bad = [(m.name, located[m.name][2]) for m in chosen if located[m.name][0] is None]
    if args.where:
        for m in chosen:
            path, pair, total = located[m.name]
            which = "" if pair is None or pair == m.pairs()[0] else f" (alternative {m.pairs().index(pair)})"
            print(f"{m.name:42s} {total} x {path.relative_to(root) if path else '-'}{which}")
        return 2 if bad else 0
    for name, total in bad:
        print(f"{name}: snippet found {total} times (must be exactly once)", file=sys.stderr)
    chosen = [m for m in chosen if located[m.name][0] is not None]

    results = {"checkout": str(root), "tests": args.tests, "mutations": {},
               "unlocated": {name: total for name, total in bad}}

    def save():
        if args.json:
            args.json.write_text(json.dumps(results, indent=1) + "\n")

    with tempfile.TemporaryDirectory(prefix="mutations-") as tmp:
        if not args.no_baseline:
            base = Path(tmp) / "baseline"
            copy_checkout(root, base)
            outcome, dt, first, output = run_pytest(base, args.tests, args.timeout)
            results["baseline"] = {"outcome": outcome, "seconds": round(dt, 1), "first_failure": first}
            save()
            print(f"{'(baseline)':42s} {'passes' if outcome == 'survived' else 'FAILS'} {dt:6.1f} s {first}",
                  flush=True)
            if outcome != "survived":
                print(output[-3000:], file=sys.stderr)
                return 2
            shutil.rmtree(base)
        for m in chosen:
            work = Path(tmp) / m.name
            copy_checkout(root, work)
            source, (find, replace), _ = located[m.name]
            path = work / source.relative_to(root)
            text = path.read_text(encoding="utf-8")
            path.unlink()                      # a new file: never write through to the original
            path.write_text(text.replace(find, replace, 1), encoding="utf-8")
            tests = suite_order(work, path) if args.tests == ["tests"] else args.tests
            outcome, dt, first, _ = run_pytest(work, tests, args.timeout)
            shutil.rmtree(work)
            results["mutations"][m.name] = {"outcome": outcome, "seconds": round(dt, 1), "first_failure": first,
                                            "file": str(located[m.name][0].relative_to(root)), "bug": m.bug}
            save()
            short = " ".join(first.split())[:110]
            print(f"{m.name:42s} {outcome:9s} {dt:6.1f} s {short}", flush=True)
    survived = [n for n, r in results["mutations"].items() if r["outcome"] != "killed"]
    return 2 if bad else 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
