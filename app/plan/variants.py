"""Shader variant keys: model only what a scene needs, decided without GL.

A key holds exactly the render state that changes the shape of the shader: the vertex format, how many
lights of each type reach the draw, which terms and colour sources are live, the shade mode, LOCALVIEWER
and NORMALIZENORMALS. Values (colours, positions, matrices) are uniforms and never enter the key, so
changing one never recompiles, except that a light moving into or out of a draw's reach picks another
(cached) variant, and so does a draw whose vertex alphas become or stop being all 0 or all 1. The key turns into #defines in front of the files in shaders/.

Lights are keyed by count per type, as Wine's fixed-function settings are: the enabled lights take
their slots sorted by type (directional, point, spot), each type in index order (slot_order), so the
same lights in another order are the same program. A point or spot light that provably cannot reach a
draw (lights_reaching) is left out of its variant: D3D9's Range is a hard cut and a spot's cone has a
hard outer edge, so such a light adds exactly zero to every vertex and every fragment of the draw.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Optional

import numpy as np

from .. import d3d
from ..d3d import FVF, RenderState


LIGHT_FUNCTIONS = {"directional": "directional_light", "point": "point_light", "spot": "spot_light"}
LIGHT_TYPE_ORDER = ("directional", "point", "spot")     # slot order, and the codes the uber shader reads
SOURCE_CODES = {"material": 0, "color1": 1, "color2": 2}


def slot_order(lights) -> list:
    """The enabled lights (anything with a .type, in index order) in slot order: by type, then index."""
    return sorted(lights, key=lambda v: LIGHT_TYPE_ORDER.index(v.type))


# --- which lights reach a draw ---------------------------------------------------------------------------

# How far the float32 shader may stray from the float64 geometry here: positions, distances and
# interpolated fragment positions carry a few float32 roundings (about 1e-7 relative each) of the
# magnitudes involved; a light is left out only when it misses by far more than that.
REACH_MARGIN = 1e-5


def view_box(draw, world_view) -> Optional[tuple]:
    """(lo, hi) view-space corners of a box holding every vertex of `draw` and so every position
    interpolated between them, or None where none is known: World·View not affine (P = P4.xyz/P4.w is
    not an affine map of the vertex), non-finite after the transform, or no vertices."""
    m = np.asarray(world_view, np.float64)
    if draw.fvf.rhw or not draw.vertex_count or not np.array_equal(m[:, 3], (0.0, 0.0, 0.0, 1.0)):
        return None
    pos = draw.vertices["position"]
    lo, hi = pos.min(axis=0).astype(np.float64), pos.max(axis=0).astype(np.float64)
    corners = np.array([[(lo, hi)[(k >> j) & 1][j] for j in range(3)] for k in range(8)])
    with np.errstate(over="ignore", invalid="ignore"):
        v = corners @ m[:3, :3] + m[3, :3]
    if not np.all(np.abs(v) < d3d.FLT_MAX):
        return None
    return v.min(axis=0), v.max(axis=0)


def cut_off(light: d3d.ViewLight, P: np.ndarray) -> tuple:
    """D3D9's two hard cuts of a point or spot light at view-space points P (n, 3), as the shaders make
    them: (distance d from the light, d > Range, rho = cos of the angle off the spot's axis, rho <=
    cos(Phi/2)); a point light's rho is 1 (no cone). reaches() asks the same of a whole box."""
    delta = np.asarray(P, np.float64) - np.asarray(light.position, np.float64)      # light to point
    dist = np.linalg.norm(delta, axis=1)
    if light.type != "spot":
        return dist, dist > light.light.range, np.ones(len(dist)), np.zeros(len(dist), bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = np.where(dist > 0, (delta @ np.asarray(light.direction, np.float64)) / np.where(dist > 0, dist, 1.0),
                       np.nan)
    return dist, dist > light.light.range, rho, ~(rho > light.cos_half_phi)


def reaches(light: d3d.ViewLight, box: Optional[tuple]) -> bool:
    """False only when `light` adds exactly zero everywhere in `box`: a point or spot light whose Range
    sphere misses the box (d > Range at every point), or a spot whose outer cone misses it (rho <=
    cos(Phi/2) at every point), and a light that View left adding nothing (lost in view space).
    Directional lights otherwise always reach; so does everything without a box."""
    if light.adds_nothing:
        return False
    if box is None or light.type == "directional":
        return True
    lo, hi = box
    p = np.asarray(light.position, np.float64)
    rng = float(light.light.range)
    scale = max(float(np.abs(lo).max()), float(np.abs(hi).max())) + float(np.abs(p).max()) + rng
    nearest = np.clip(p, lo, hi)
    if float(np.linalg.norm(nearest - p)) > rng + REACH_MARGIN * scale:
        return False
    if light.type != "spot":
        return True
    # The box's bounding sphere seen from the light: if even its nearest direction to the spot's axis
    # is outside the outer cone, so is every point of the box.
    centre, radius = (lo + hi) / 2.0, float(np.linalg.norm(hi - lo)) / 2.0
    to_centre = centre - p
    dist = float(np.linalg.norm(to_centre))
    if dist <= radius * (1.0 + REACH_MARGIN) + REACH_MARGIN * scale:
        return True                                     # the light is inside (or at) the sphere
    axis = np.asarray(light.direction, np.float64)
    angle = math.acos(max(-1.0, min(1.0, float(np.dot(to_centre / dist, axis)))))
    nearest_angle = max(angle - math.asin(min(1.0, radius / dist)), 0.0)
    return math.cos(nearest_angle) >= light.cos_half_phi - REACH_MARGIN


@dataclass(frozen=True)
class Drops:
    """What a per-pixel variant may leave out of one light's code for a draw, exactly (light_drops)."""
    ambient: bool = False        # its Ambient is zero: the term adds 0
    attenuation1: bool = False   # Attenuation1 is zero: a1·d adds 0 (d finite within Range)
    attenuation2: bool = False   # Attenuation2 is zero: a2·d² adds 0
    range_cut: bool = False      # the draw lies inside its Range sphere: the cut never happens

    def __bool__(self) -> bool:
        return self.ambient or self.attenuation1 or self.attenuation2 or self.range_cut

    @property
    def letters(self) -> str:
        """As the variant label shows them: "a", "1", "2", "r" for each term left out."""
        return "".join(c for c, on in zip("a12r", (self.ambient, self.attenuation1, self.attenuation2,
                                                    self.range_cut)) if on)


def light_drops(light: d3d.ViewLight, box: Optional[tuple]) -> Drops:
    """What a per-pixel variant may leave out of `light`'s code for a draw in `box`, exactly (Drops)."""
    L = light.light
    ambient = not any(L.ambient[:3])
    if light.type == "directional":
        return Drops(ambient=ambient)
    inside = False
    if box is not None:
        lo, hi = box
        p = np.asarray(light.position, np.float64)
        scale = max(float(np.abs(lo).max()), float(np.abs(hi).max())) + float(np.abs(p).max()) + L.range
        farthest = np.maximum(np.abs(lo - p), np.abs(hi - p))
        inside = float(np.linalg.norm(farthest)) < L.range - REACH_MARGIN * scale
    return Drops(ambient=ambient, attenuation1=L.attenuation1 == 0.0, attenuation2=L.attenuation2 == 0.0,
                 range_cut=inside)


def lights_reaching(lights, box: Optional[tuple]) -> list:
    """The lights (ViewLights, slot order kept) that can add something inside `box`."""
    return [v for v in lights if reaches(v, box)]


# --- when the light loop needs no clamps -----------------------------------------------------------------

# A bound on every product and sum of the light loop must stay this far below FLT_MAX: room for the
# float32 roundings of the bounds themselves and for the sums of up to eight lights.
BOUND_LIMIT = d3d.FLT_MAX / 1024.0


def light_sums_bounded(lights, draw, world_view, material, box: Optional[tuple]) -> bool:
    """True when, for every vertex and fragment of `draw` and these values, every product and sum of the
    light loop (shaders/d3d9_lighting.glsl: finite1/finite3) stays below BOUND_LIMIT in magnitude, so that
    clamping them to ±FLT_MAX changes nothing and a variant may leave the clamps out (GUARDS 0).

    Bounds, in float64: |N| from the draw's normals and the normal matrix (1 with NORMALIZENORMALS; a
    position interpolated between vertices has a normal no longer than theirs), vertex colours in 0..1,
    Atten <= 1/(a0 + a1·dmin + a2·dmin²) with dmin the light's distance to the draw's box (Attenuation >= 0),
    Spot <= 1, the specular factor <= max(1, |N·H|)^Power (reflect: |E·R| <= 2|N|² + 1)."""
    st = draw.render_state
    if draw.fvf.rhw or not st.lighting:
        return True
    fvf = draw.fvf
    if not fvf.normal:
        nmax = 0.0
    elif st.normalizenormals:
        nmax = 1.0 + REACH_MARGIN
    else:
        normals = draw.vertices["normal"].astype(np.float64)
        nmax = float(np.linalg.norm(normals, axis=1).max(initial=0.0))
        nmax *= float(np.linalg.norm(d3d.normal_matrix(world_view), 2)) * (1.0 + REACH_MARGIN)
    if not nmax < BOUND_LIMIT:
        return False

    def colour(which: str) -> float:
        if d3d.material_source(st, which, fvf) != "material":
            return 1.0                                   # a D3DCOLOR: 0..1
        return float(np.abs(np.asarray(getattr(material, which), np.float64)[:3]).max())

    specular = st.specularenable and fvf.normal
    if specular and material.power > 0.0:
        base = max(1.0, nmax if st.specular_model == "halfway" else 2.0 * nmax * nmax + 1.0)
        log_factor = material.power * math.log(base)
        if log_factor > math.log(BOUND_LIMIT):
            return False
        factor = math.exp(log_factor)
    else:
        factor = 1.0
    sums = np.zeros(3)                                   # ambient, diffuse, specular: sums of |terms|
    for v in lights:
        L = v.light
        if L.type == "directional":
            scale = 1.0
        else:
            if box is None:
                return False                             # P unknown: P and Lpos - P unbounded
            lo, hi = box
            p = np.asarray(v.position, np.float64)
            if max(float(np.abs(lo).max()), float(np.abs(hi).max())) + float(np.abs(p).max()) > BOUND_LIMIT:
                return False
            dmin = float(np.linalg.norm(np.clip(p, lo, hi) - p)) * (1.0 - REACH_MARGIN)
            denominator = L.attenuation0 + L.attenuation1 * dmin + L.attenuation2 * dmin * dmin
            if not denominator > 1.0 / BOUND_LIMIT:
                return False                             # Atten can reach 1/0 (a light on the draw)
            scale = 1.0 / denominator
        colours = [float(np.abs(np.asarray(c, np.float64)[:3]).max()) for c in (L.ambient, L.diffuse, L.specular)]
        terms = np.array([colours[0] * scale, colours[1] * nmax * scale,
                          colours[2] * factor * scale if specular else 0.0])
        if not (scale < BOUND_LIMIT and nmax * scale < BOUND_LIMIT and factor * scale < BOUND_LIMIT
                and np.all(terms < BOUND_LIMIT)):
            return False
        sums += terms
    finals = sums * [colour("ambient"), colour("diffuse"), colour("specular")]
    emissive = colour("emissive") + colour("ambient")    # Ce + Ca·Ga, Ga <= 1
    return bool(np.all(sums < BOUND_LIMIT) and np.all(finals < BOUND_LIMIT) and emissive < BOUND_LIMIT)


# --- the key ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class VariantKey:
    fvf: FVF
    shade: str                   # "flat" | "gouraud" | "perpixel" ("phong" renders as gouraud)
    uber: bool = False           # everything live, states read from the Draw block at run time
    lighting: bool = True
    light_types: tuple = ()      # type of each light that reaches the draw, in slot order (by type)
    specular: bool = False       # D3DRS_SPECULARENABLE
    specular_model: str = "halfway"
    localviewer: bool = True
    normalizenormals: bool = False
    sources: tuple = ("material", "material", "material", "material")  # Cd, Cs, Ca, Ce after fall-back
    guards: bool = True          # clamp the light loop's products and sums (False: proven bounded)
    light_drops: tuple = ()      # perpixel: per light, its Drops (the terms that are zero or dead for it)
    alpha: str = ""              # flat/gouraud: "0" or "1" where colour0.a is that for every vertex, else ""

    @classmethod
    def for_draw(cls, fvf: FVF, state: RenderState, light_types, uber: bool = False,
                 guards: bool = True, light_drops=(), alpha: str = "") -> "VariantKey":
        """The smallest key that renders this draw exactly: dead states are normalised away, and the
        light types are sorted (count per type). `light_types`: those of the lights that reach it;
        `guards`: False where light_sums_bounded proved the clamps of the light loop unnecessary;
        `light_drops`: per light, what light_drops found it can leave out (kept for perpixel only, where
        it shortens the per-fragment code; per vertex it would only multiply the variants); `alpha`: what
        constant_alpha found (kept where colour0 is interpolated or flat, not per pixel nor in the uber)."""
        key = cls._for_draw(fvf, state, light_types, uber, guards, light_drops)
        if alpha and not key.uber and key.shade != "perpixel":
            key = replace(key, alpha=alpha)
        return key

    @classmethod
    def _for_draw(cls, fvf, state, light_types, uber, guards, light_drops) -> "VariantKey":
        shade = "gouraud" if state.shademode == "phong" else state.shademode
        if fvf.rhw:
            # Pre-transformed vertices are never lit, whatever LIGHTING says: only the vertex colours
            # remain, and per-pixel lighting of nothing is Gouraud shading of them.
            return cls(fvf=fvf, shade="flat" if shade == "flat" else "gouraud", uber=uber, lighting=False,
                       specular=state.specularenable and not uber)
        if uber:
            return cls(fvf=fvf, shade=shade, uber=True)
        if not state.lighting:
            # Unlit: only the vertex colours and whether the specular colour is added remain, and
            # interpolating them per pixel is Gouraud shading (the same interpolation, the same add).
            return cls(fvf=fvf, shade="flat" if shade == "flat" else "gouraud", lighting=False,
                       specular=state.specularenable)
        drops = tuple(light_drops) or (Drops(),) * len(light_types)
        pairs = sorted(zip(light_types, drops), key=lambda p: LIGHT_TYPE_ORDER.index(p[0]))
        types = tuple(t for t, _ in pairs)
        drops = tuple(d for _, d in pairs) if shade == "perpixel" and any(d for _, d in pairs) else ()
        specular = state.specularenable
        lit_specular = specular and fvf.normal and bool(types)
        sources = tuple(d3d.material_source(state, w, fvf) for w in ("diffuse", "specular", "ambient", "emissive"))
        if not lit_specular:
            sources = (sources[0], "material", sources[2], sources[3])
        return cls(fvf=fvf, shade=shade, lighting=True, light_types=types, specular=specular,
                   specular_model=state.specular_model if lit_specular else "halfway",
                   localviewer=state.localviewer if lit_specular else True,
                   normalizenormals=state.normalizenormals and fvf.normal, sources=sources,
                   guards=guards or not types, light_drops=drops)

    def uses_color(self, n: int) -> bool:
        """Whether the lighting reads vertex colour n (1: diffuse, 2: specular)."""
        present = self.fvf.diffuse if n == 1 else self.fvf.specular
        return present and (self.uber or not self.lighting or f"color{n}" in self.sources)

    def defines(self) -> dict:
        d = {"UBER": int(self.uber), "FVF_XYZRHW": int(self.fvf.rhw), "FVF_NORMAL": int(self.fvf.normal),
             "FVF_DIFFUSE": int(self.fvf.diffuse),
             "FVF_SPECULAR": int(self.fvf.specular), "SHADE_FLAT": int(self.shade == "flat"),
             "SHADE_PERPIXEL": int(self.shade == "perpixel"),
             "USES_COLOR1": int(self.uses_color(1)), "USES_COLOR2": int(self.uses_color(2)),
             "GUARDS": int(self.guards or self.uber), "CONSTANT_ALPHA": int(bool(self.alpha)),
             "ALPHA_VALUE": f"{float(self.alpha or 0):.1f}"}
        if self.uber:
            return d
        d.update(LIGHTING=int(self.lighting), SPECULARENABLE=int(self.specular),
                 SPECULAR_REFLECT=int(self.specular_model == "reflect"), LOCALVIEWER=int(self.localviewer),
                 NORMALIZENORMALS=int(self.normalizenormals),
                 DIFFUSE_SOURCE=SOURCE_CODES[self.sources[0]], SPECULAR_SOURCE=SOURCE_CODES[self.sources[1]],
                 AMBIENT_SOURCE=SOURCE_CODES[self.sources[2]], EMISSIVE_SOURCE=SOURCE_CODES[self.sources[3]],
                 LIGHT_COUNT=len(self.light_types),
                 LIGHT_CALLS=" ".join(f"{LIGHT_FUNCTIONS[t]}(LIGHT{i}, P, N, E, s);"
                                      for i, t in enumerate(self.light_types)) or "/* no lights */")
        return d

    @property
    def label(self) -> str:
        if self.uber:
            return f"uber/{self.fvf.name}/{self.shade}"
        drops = self.light_drops or (Drops(),) * len(self.light_types)
        lights = "+".join(t[0] + (f"-{d.letters}" if d else "") for t, d in zip(self.light_types, drops)) or "none"
        bits = [self.fvf.name, self.shade, "lit" if self.lighting else "unlit", f"lights={lights}"]
        if self.specular:
            bits.append(f"spec={self.specular_model}{'' if self.localviewer else ',nonlocal'}")
        if self.normalizenormals:
            bits.append("normalize")
        if not self.guards:
            bits.append("bounded")
        if self.alpha:
            bits.append(f"alpha={self.alpha}")
        bits.append("src=" + ",".join(s.replace("material", "mat").replace("color", "c") for s in self.sources))
        return "/".join(bits)


def constant_alpha(draw, state: RenderState) -> str:
    """"1" or "0" where colour0's alpha comes from the vertices (the diffuse source's D3DCOLOR, or the
    vertex diffuse when unlit) and is that at every vertex of `draw`, else "". Then the vertex stage need
    not pass alpha: interpolating a constant (perspective-correct, so within a few ulps of it) and storing
    it in a fixed-point buffer gives exactly 255 or 0, as the constant does. Other constants are left
    interpolated (those few ulps can round either way there), and so is the material's alpha: it is a
    value, and values never change the key."""
    fvf = draw.fvf
    lit = state.lighting and not fvf.rhw
    source = d3d.material_source(state, "diffuse", fvf) if lit else ("color1" if fvf.diffuse else "white")
    if source == "white":
        return "1"                                       # no diffuse in the format: white, alpha 1
    if source == "material" or not draw.vertex_count:
        return ""
    top = np.unique(draw.vertices["diffuse" if source == "color1" else "specular"] >> 24)   # alpha bytes
    return {255: "1", 0: "0"}.get(int(top[0]), "") if len(top) == 1 else ""


def draw_variant(scene_lights: list, draw, world_view, material, uber: bool = False) -> tuple:
    """(VariantKey, the lights it evaluates in slot order) of one draw. `scene_lights`: the enabled
    lights as ViewLights in slot order. No lights for pre-transformed or unlit vertices; for the uber
    variant every enabled light that can add anything (not lost in view space); otherwise those that can
    reach the draw, with the clamps of the light loop left out where light_sums_bounded allows."""
    st = draw.render_state
    if draw.fvf.rhw or not st.lighting:
        lights = []
    elif uber:
        lights = [v for v in scene_lights if not v.adds_nothing]
    else:
        box = view_box(draw, world_view)
        lights = lights_reaching(scene_lights, box)
        guards = not light_sums_bounded(lights, draw, world_view, material, box)
        drops = [light_drops(v, box) for v in lights] if st.shademode == "perpixel" else ()
        return VariantKey.for_draw(draw.fvf, st, [v.type for v in lights], guards=guards, light_drops=drops,
                                   alpha=constant_alpha(draw, st)), lights
    alpha = "" if uber else constant_alpha(draw, st)
    return VariantKey.for_draw(draw.fvf, st, [v.type for v in lights], uber=uber, alpha=alpha), lights


def state_lights(state) -> list:
    """The lights enabled under `state` (a DrawState) in view space by its View, in slot order."""
    return slot_order(d3d.view_lights(state.lights, state.view))


def scene_variants(scene, draws, uber: bool = False) -> list:
    """[(VariantKey, lights)] of each draw of the frame, as the renderer draws them (each under the
    View, material and lights in force at it)."""
    out = []
    for d in draws:
        st = scene.state_at(d)
        out.append(draw_variant(state_lights(st), d, d.world @ st.view, st.material, uber))
    return out
