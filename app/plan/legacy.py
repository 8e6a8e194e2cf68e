"""The obvious port: D3D9's lighting states mapped onto GL's legacy fixed-function pipeline.

This is what a careful porter hands to glLight, glMaterial, glLightModel, glShadeModel and
glColorMaterial in a compatibility-profile context, worked out as plain numbers (no GL here, so
`explain --path legacy` can print it). app/gl/legacy_renderer.py issues it; app/diagnostics/legacy.py
says what it loses against D3D9.

The mapping, and the choices in it:
- Eye space. D3D's view space is left-handed (the eye looks along +z); GL's fixed function assumes a
  right-handed one (the eye looks along -z: its non-local viewer sits at +z). So MODELVIEW is
  World·View·EYE_FLIP (z negated), the lights get the same flip, and PROJECTION undoes it, so clip
  space is D3D's exactly. The flip is a reflection: every dot product in the lighting is unchanged.
- PROJECTION also carries what d3d9.vert does on the GLSL path: the half-pixel shift, y mirrored (GL's
  row 0 is D3D's top row, and the winding flips with it, as there) and clip z from 0..w to -w..w.
- Lights: GL_POSITION w = 0 for directional (xyz = -Direction: where the light comes from), w = 1 for
  point and spot; D3D's attenuation0/1/2 as GL's constant/linear/quadratic; GL_SPOT_CUTOFF = phi/2.
  GL_SPOT_EXPONENT e (GL's spot factor is rho^e) is chosen to give D3D's factor at the middle of the
  penumbra, the half angle (theta/2 + phi/2)/2: e = ln(D3D factor there) / ln(cos of that angle),
  clamped to GL's 0..128. theta = phi (a hard cone) and falloff 0 (a flat cone) give e = 0, which is
  D3D's cone exactly. Range has no GL counterpart and is dropped.
- Material: GL_SHININESS = Power clamped to GL's 0..128 (GL refuses more); the specular colour is
  loaded as zero when SPECULARENABLE is off (GL has no such switch). GL_LIGHT_MODEL_AMBIENT =
  D3DRS_AMBIENT, GL_LIGHT_MODEL_LOCAL_VIEWER = LOCALVIEWER, GL_SEPARATE_SPECULAR_COLOR (D3D saturates
  colour0 and colour1 apart, then adds them), GL_NORMALIZE = NORMALIZENORMALS.
- Vertex colours: glColorMaterial lets one vertex colour array feed one material colour, or ambient and
  diffuse together. The D3DCOLOR bytes go to glColorPointer(GL_BGRA, GL_UNSIGNED_BYTE) as they lie in
  memory. Sources it cannot also feed fall back to the material colour (see color_material).
- Unlit draws: the vertex diffuse as the primary colour, the vertex specular as the secondary colour
  (glSecondaryColorPointer(GL_BGRA)) added by GL_COLOR_SUM when SPECULARENABLE is on: exact.
- Shade modes: GL_FLAT with the first vertex provoking (glProvokingVertex), GL_SMOOTH for gouraud,
  phong, and the project's perpixel (GL's fixed function lights per vertex only).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Optional

import numpy as np

from .. import d3d
from ..d3d import FVF, RenderState
from ..scene import Draw, Scene

# GL enums (gl.h values), so this module needs no GL binding.
GL_FLAT, GL_SMOOTH = 0x1D00, 0x1D01
GL_AMBIENT, GL_DIFFUSE, GL_SPECULAR, GL_EMISSION, GL_AMBIENT_AND_DIFFUSE = 0x1200, 0x1201, 0x1202, 0x1600, 0x1602
GL_COLOR_MATERIAL_MODES = {("diffuse",): GL_DIFFUSE, ("ambient",): GL_AMBIENT, ("specular",): GL_SPECULAR,
                           ("emissive",): GL_EMISSION, ("ambient", "diffuse"): GL_AMBIENT_AND_DIFFUSE}
GL_NAMES = {GL_FLAT: "GL_FLAT", GL_SMOOTH: "GL_SMOOTH", GL_AMBIENT: "GL_AMBIENT", GL_DIFFUSE: "GL_DIFFUSE",
            GL_SPECULAR: "GL_SPECULAR", GL_EMISSION: "GL_EMISSION",
            GL_AMBIENT_AND_DIFFUSE: "GL_AMBIENT_AND_DIFFUSE"}
MAX_SHININESS = 128.0        # GL_SHININESS and GL_SPOT_EXPONENT must lie in 0..128
MAX_SPOT_EXPONENT = 128.0
NO_SPOT_CUTOFF = 180.0       # GL_SPOT_CUTOFF for a light that is no spot
EYE_FLIP = np.diag([1.0, 1.0, -1.0, 1.0])   # D3D's left-handed view space -> GL's right-handed eye space
COLOR_ORDER = ("diffuse", "ambient", "emissive", "specular")   # which a vertex colour feeds first
VERTEX_FIELDS = {"color1": "diffuse", "color2": "specular"}    # D3D colour source -> FVF field


def spot_exponent(theta: float, phi: float, falloff: float) -> float:
    """GL_SPOT_EXPONENT for D3D's (theta, phi, falloff): D3D's spot factor at the penumbra's middle."""
    if theta >= phi or falloff == 0.0:
        return 0.0                  # a hard-edged or flat cone: rho^0 = 1 inside the cutoff is D3D's
    cos_in, cos_out = math.cos(theta / 2.0), math.cos(phi / 2.0)
    cos_mid = math.cos((theta + phi) / 4.0)
    d3d_mid = ((cos_mid - cos_out) / (cos_in - cos_out)) ** falloff
    if d3d_mid <= 0.0:
        return MAX_SPOT_EXPONENT
    return float(min(math.log(d3d_mid) / math.log(cos_mid), MAX_SPOT_EXPONENT))


@dataclass(frozen=True)
class GLLight:
    """One enabled D3DLIGHT9 as GL_LIGHT0 + slot, in GL eye space (positions set under an identity
    MODELVIEW, so GL keeps them as given)."""
    index: int                  # its D3D SetLight index
    slot: int
    type: str
    position: tuple             # GL_POSITION (x, y, z, w)
    spot_direction: tuple       # GL_SPOT_DIRECTION
    spot_cutoff: float          # GL_SPOT_CUTOFF, degrees
    spot_exponent: float        # GL_SPOT_EXPONENT
    attenuation: tuple          # GL_CONSTANT_, GL_LINEAR_, GL_QUADRATIC_ATTENUATION
    ambient: tuple
    diffuse: tuple
    specular: tuple
    range: float                # D3D's, which GL drops (kept here for what explain says about it)


def _floats(v) -> tuple:
    return tuple(float(x) + 0.0 for x in v)     # + 0.0: no -0 in what explain prints


def gl_lights(scene: Scene, draw: Optional[Draw] = None) -> list:
    """The enabled lights in force at `draw` (default: the frame's), in index order and moved into eye
    space by the View in force there, as the GL lights a careful port sets."""
    at = scene.frame_state if draw is None else scene.state_at(draw)
    out = []
    lit = [v for v in d3d.view_lights(at.lights, at.view) if not v.adds_nothing]
    for slot, v in enumerate(lit):
        L = v.light
        if v.lost:      # a directional light without direction: its ambient term only (L = 0)
            L = replace(L, diffuse=(0.0,) * 4, specular=(0.0,) * 4, direction=(0.0, 0.0, 1.0))
            v = d3d.to_view(L, np.identity(4), v.index)
        pos = np.append(v.position, 1.0) @ EYE_FLIP
        direction = np.append(v.direction, 0.0) @ EYE_FLIP
        if L.type == "directional":
            position, cutoff, exponent, atten = (*(-direction[:3]), 0.0), NO_SPOT_CUTOFF, 0.0, (1.0, 0.0, 0.0)
        else:
            position = tuple(pos)
            atten = (L.attenuation0, L.attenuation1, L.attenuation2)
            if L.type == "spot":
                cutoff = min(math.degrees(L.phi / 2.0), 90.0)
                exponent = spot_exponent(L.theta, L.phi, L.falloff)
            else:
                cutoff, exponent = NO_SPOT_CUTOFF, 0.0
        out.append(GLLight(index=v.index, slot=slot, type=L.type, position=_floats(position),
                           spot_direction=_floats(direction[:3]), spot_cutoff=float(cutoff),
                           spot_exponent=float(exponent), attenuation=tuple(map(float, atten)),
                           ambient=tuple(L.ambient), diffuse=tuple(L.diffuse), specular=tuple(L.specular),
                           range=float(L.range)))
    return out


@dataclass(frozen=True)
class ColorMaterial:
    """glColorMaterial for one draw: which vertex colour array feeds which material colours."""
    field: Optional[str]        # the FVF field given to glColorPointer ("diffuse" or "specular"), None: off
    mode: Optional[int]         # GL_DIFFUSE, GL_AMBIENT_AND_DIFFUSE, ...
    tracks: tuple               # the D3D colours it feeds: "diffuse", "ambient", "emissive", "specular"
    dropped: tuple              # (colour, D3D source) pairs GL cannot feed as well: the material stands in


def color_material(state: RenderState, fvf: FVF) -> ColorMaterial:
    """The most a single glColorMaterial can carry of D3D9's four colour sources.

    D3D takes each of Cd, Ca, Ce, Cs from the material, color1 or color2 independently; GL tracks one
    colour array into one material colour, or into ambient and diffuse together. Of the two vertex
    colours, the one that feeds more colours wins (the diffuse first, on a tie); the rest keep the
    material's colour. Cs counts only with SPECULARENABLE, since GL computes no specular otherwise.
    """
    wanted = [w for w in COLOR_ORDER if w != "specular" or state.specularenable]
    sources = {w: d3d.material_source(state, w, fvf) for w in wanted}
    best = (None, None, ())
    for src in ("color1", "color2"):
        feeds = [w for w in COLOR_ORDER if sources.get(w) == src]
        if not feeds:
            continue
        tracks = ("ambient", "diffuse") if {"ambient", "diffuse"} <= set(feeds) else (feeds[0],)
        rank = (len(tracks), "diffuse" in tracks)
        if best[0] is None or rank > best[0]:
            best = (rank, src, tracks)
    _, src, tracks = best
    dropped = tuple((w, s) for w, s in sources.items() if s != "material" and w not in tracks)
    if src is None:
        return ColorMaterial(field=None, mode=None, tracks=(), dropped=dropped)
    return ColorMaterial(field=VERTEX_FIELDS[src], mode=GL_COLOR_MATERIAL_MODES[tracks], tracks=tracks,
                         dropped=dropped)


@dataclass(frozen=True)
class LegacyDraw:
    """Everything the legacy path sets for one draw."""
    lighting: bool              # GL_LIGHTING
    shade: int                  # glShadeModel
    normalize: bool             # GL_NORMALIZE
    local_viewer: bool          # GL_LIGHT_MODEL_LOCAL_VIEWER
    global_ambient: tuple       # GL_LIGHT_MODEL_AMBIENT, D3DRS_AMBIENT as RGBA
    ambient: tuple              # glMaterial GL_AMBIENT, GL_DIFFUSE, GL_SPECULAR, GL_EMISSION
    diffuse: tuple
    specular: tuple
    emission: tuple
    shininess: float            # GL_SHININESS
    color: ColorMaterial        # lit draws: glColorMaterial
    primary: Optional[str]      # unlit draws: the FVF field given to glColorPointer (None: white)
    secondary: Optional[str]    # unlit draws: the FVF field given to glSecondaryColorPointer, GL_COLOR_SUM


def legacy_draw(scene: Scene, draw: Draw) -> LegacyDraw:
    st, m, fvf = draw.render_state, scene.state_at(draw).material, draw.fvf
    lit = st.lighting and not fvf.rhw           # D3DFVF_XYZRHW is never lit
    color = color_material(st, fvf) if lit else ColorMaterial(None, None, (), ())
    return LegacyDraw(
        lighting=lit, shade=GL_FLAT if st.shademode == "flat" else GL_SMOOTH,
        normalize=bool(st.normalizenormals and fvf.normal), local_viewer=bool(st.localviewer),
        global_ambient=tuple(map(float, d3d.d3dcolor_to_rgba([st.ambient])[0])),
        ambient=tuple(m.ambient), diffuse=tuple(m.diffuse),
        specular=tuple(m.specular) if st.specularenable else (0.0, 0.0, 0.0, 0.0),
        emission=tuple(m.emissive), shininess=float(min(max(m.power, 0.0), MAX_SHININESS)), color=color,
        primary=None if lit or not fvf.diffuse else "diffuse",
        secondary="specular" if not lit and st.specularenable and fvf.specular else None)


def modelview(draw: Draw, scene: Scene) -> np.ndarray:
    """GL_MODELVIEW as glLoadMatrixf reads it: World·View·EYE_FLIP, row-major D3D = GL's column-major;
    the identity for pre-transformed vertices."""
    if draw.fvf.rhw:
        return np.identity(4, dtype="f4")
    return np.ascontiguousarray(draw.world @ scene.state_at(draw).view @ EYE_FLIP, dtype="f4")


def _to_gl(scene: Scene) -> np.ndarray:
    """d3d9.vert's last step as a matrix on the right of D3D's row vectors: x + w/W, -y + w/H (y
    mirrored, half a pixel shifted), 2z - w."""
    w, h = scene.target.width, scene.target.height
    return np.array([[1.0, 0.0, 0.0, 0.0],
                     [0.0, -1.0, 0.0, 0.0],
                     [0.0, 0.0, 2.0, 0.0],
                     [1.0 / w, 1.0 / h, -1.0, 1.0]])


def projection(scene: Scene, draw: Draw = None) -> np.ndarray:
    """GL_PROJECTION as glLoadMatrixf reads it: EYE_FLIP·Projection, then D3D clip space to GL's.

    For a D3DFVF_XYZRHW draw, what a porter loads instead: an orthographic map of the back buffer's
    pixels (glOrtho), so x, y, z go straight through. GL's vertex array then takes w = 1: rhw, and with
    it perspective-correct interpolation, is dropped.
    """
    if draw is not None and draw.fvf.rhw:
        w, h = scene.target.width, scene.target.height
        pixels = np.array([[2.0 / w, 0.0, 0.0, 0.0],
                           [0.0, -2.0 / h, 0.0, 0.0],
                           [0.0, 0.0, 1.0, 0.0],
                           [-1.0, 1.0, 0.0, 1.0]])
        return np.ascontiguousarray(pixels @ _to_gl(scene), dtype="f4")
    proj = scene.projection if draw is None else scene.state_at(draw).projection
    return np.ascontiguousarray(EYE_FLIP @ proj @ _to_gl(scene), dtype="f4")
