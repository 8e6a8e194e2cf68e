"""What the bench measures: the lab terrain at each grid density and shade mode, the frame
configurations drawn from it (scene, draws, upload path, uber shader or not), the terrain under eight
lights at a large size (the lights group, with the peer program), the CPU-side block work, and the run
settings."""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..d3d import Light, LightSlot
from ..plan.options import DrawOptions
from ..resources import SCENE_DIR
from ..scene import Block, Draw, HeightField, Scene, block_draw, frame_draws, load_scene

BASE_SCENE = SCENE_DIR / "lab" / "terrain_gouraud.toml"
DENSITIES = (8, 16, 32, 64)
SHADES = ("flat", "gouraud", "perpixel", "perpixel+normalize")
# "perpixel+normalize" is perpixel with D3DRS_NORMALIZENORMALS TRUE: the interpolated normal is shortened
# between vertices, and without renormalising, (N.H)^Power loses the highlights.
VARIANT_SHADES = ("flat", "gouraud", "perpixel")
# GL's fixed function lights per vertex only (GL_FLAT, GL_SMOOTH): the legacy path draws perpixel as
# gouraud, the legacy gouraud frame again, so perpixel gets no legacy row (LEGACY_PERPIXEL_NOTE says so).
LEGACY_SHADES = ("flat", "gouraud")
LEGACY_PERPIXEL_NOTE = ("perpixel has no legacy row: GL's fixed function lights per vertex only, so the "
                        "legacy path draws perpixel as gouraud (GL_SMOOTH), the legacy gouraud frame")
COMPARE_CELLS = 32                # where the uber shader and the NumPy reference meet the specialised frame
UPLOAD_CELLS = (32, 64)           # densities at which per-draw upload and the block work are timed
BLOCK_SIZE = 1024.0               # world units per block side: cell_width = BLOCK_SIZE / cells
DEFAULT_OUTPUT = Path("out") / "bench"
GROUPS = ("density", "variants", "upload", "reference", "legacy", "lights", "submit", "materials")
# --only names these; the floor always runs
LIGHTS_CELLS = 32                 # the lights group: the lab's 2x2 terrain of 32x32 blocks (64x64 cells)
LIGHTS_SHADES = ("gouraud", "perpixel")


def _lights(specs) -> tuple:
    return tuple(LightSlot(index=i, enabled=True, light=light) for i, light in enumerate(specs))


# Eight point lamps over the terrain, each lighting all of it (Range 4000 covers the 2048x2048 field):
# culling cannot help, the light loop itself is measured. Colours sum to about twice white near the middle.
_HUES = ((1.0, 0.55, 0.25), (0.35, 0.6, 1.0), (0.9, 0.9, 0.8), (0.4, 1.0, 0.5),
         (1.0, 0.4, 0.7), (0.6, 0.5, 1.0), (1.0, 0.85, 0.3), (0.3, 0.9, 0.9))
POINTS8 = _lights(Light(type="point", diffuse=(0.45 * r, 0.45 * g, 0.45 * b, 1.0),
                        specular=(0.3 * r, 0.3 * g, 0.3 * b, 1.0), ambient=(0.01, 0.01, 0.01, 1.0),
                        position=(256.0 + 512.0 * (i % 4), 260.0, 512.0 + 1024.0 * (i // 4)), range=4000.0,
                        attenuation0=0.6, attenuation1=0.0012)
                  for i, (r, g, b) in enumerate(_HUES))
# Eight local lamps of small Range just above the terrain, two over each block and 300 units from its
# edges: each reaches only its own block, so per-draw culling leaves each block's variant two of eight.
_LAMP_AT = tuple((bx + dx, bz + dz) for bz in (0.0, 1024.0) for bx in (0.0, 1024.0)
                 for dx, dz in ((300.0, 300.0), (724.0, 724.0)))
LAMPS8 = _lights(Light(type="point", diffuse=(1.2 * r, 1.2 * g, 1.2 * b, 1.0),
                       specular=(0.8 * r, 0.8 * g, 0.8 * b, 1.0), position=(x, 140.0, z), range=250.0,
                       attenuation0=0.4, attenuation1=0.002)
                 for (x, z), (r, g, b) in zip(_LAMP_AT, _HUES))
LIGHT_SETS = {"points8": ("8 points", POINTS8), "lamps8": ("8 lamps", LAMPS8)}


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
    lights_width: int = 1280      # the lights group's target (the size)
    lights_height: int = 720
    small_width: int = 320        # the lights group's second size, for gouraud and the peer only: where
    small_height: int = 180       # vertex work dominates the frame (pixels do at the first)
    only: tuple = ()              # groups to run (GROUPS); empty: all
    quick: bool = False

    def runs(self, group: str) -> bool:
        return not self.only or group in self.only

    @property
    def timed_frames(self) -> int:
        return self.rounds * self.frames


FULL = Settings()
QUICK = Settings(width=320, height=240, warmup=2, rounds=4, frames=5, cpu_repeats=10, reference_runs=1,
                 lights_width=320, lights_height=180, small_width=160, small_height=90, quick=True)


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


# The materials group: each of the four blocks coloured by a material of its own (SetMaterial per draw,
# COLORVERTEX off) instead of by its vertex colours: per-draw state must cost no more than vertex colours.
BLOCK_HUES = ((0.23, 0.49, 0.17), (0.85, 0.78, 0.63), (0.75, 0.5, 0.38), (0.38, 0.56, 0.82))


def materials_scene(scene: Scene) -> Scene:
    """`scene` with every [[block]] given its own material (BLOCK_HUES) and COLORVERTEX off for it."""
    items, hues = [], iter(BLOCK_HUES * len(scene.items))
    for it in scene.items:
        if isinstance(it, Block):
            hue = (*next(hues), 1.0)
            it = replace(it, material=replace(scene.material, diffuse=hue, ambient=hue),
                         render_state=replace(it.render_state, colorvertex=False))
        items.append(it)
    return replace(scene, items=tuple(items))


def base_scene(width: int, height: int) -> Scene:
    return load_scene(BASE_SCENE).with_size(width, height)


def lights_scene(base: Scene, light_set: str, shade: str) -> Scene:
    """The lab terrain at LIGHTS_CELLS under one of LIGHT_SETS instead of its own three lights."""
    return replace(lab_scene(base, LIGHTS_CELLS, shade), lights=LIGHT_SETS[light_set][1])


@dataclass(frozen=True)
class Key:
    """What a timed result measures, by name: the work (`what`: "density", the specialised static-buffer
    frame; "uber"; "up", per-draw upload; "legacy"; "lights"; "floor"; "submit"; and the CPU block work
    "gen" and "upload"), with the shade, cells, light set and lights kind ("specialised", "uber", "peer";
    for a floor, "lights": the lights group's size) it has."""
    what: str
    shade: str = ""
    cells: int = 0
    light_set: str = ""
    kind: str = ""
    small: bool = False           # the lights group's second, smaller size


FLOOR, LIGHTS_FLOOR, SUBMIT = Key("floor"), Key("floor", kind="lights"), Key("submit")
SMALL_FLOOR = Key("floor", kind="lights", small=True)


@dataclass(frozen=True)
class FrameConfig:
    """One timed frame: the lab terrain at `cells` and `shade` with its pre-built draws, drawn through
    `upload` ("static" buffers or per-draw "up") with the specialised or the `uber` shader, or (`path`
    "legacy") by GL's fixed function, which uploads per draw only."""
    key: Key
    name: str                     # the row's name in the table and the plot
    group: str                    # "density", "variants", "upload", "legacy" or "lights"
    cells: int
    shade: str
    scene: Scene
    draws: tuple
    upload: str = "static"
    uber: bool = False
    path: str = "glsl"            # who draws it: "glsl" (Renderer), "legacy" (LegacyRenderer) or "peer" (Peer)
    light_set: str = ""           # the lights group: which of LIGHT_SETS
    small: bool = False           # the lights group: at its second size (Settings.small_width, small_height)

    @property
    def triangles(self) -> int:
        return sum(d.triangle_count for d in self.draws)

    @property
    def how(self) -> dict:
        """The keyword arguments of its renderer's draw_frame and render."""
        return {"options": DrawOptions(self.upload, self.uber), "draws": self.draws}


def density_key(shade: str, cells: int) -> Key:
    """The key of the specialised static-buffer frame every uber and upload frame is compared with."""
    return Key("density", shade, cells)


def lights_key(light_set: str, kind: str, shade: str, small: bool = False) -> Key:
    """The lights group's frame of `light_set` drawn by `kind` ("specialised", "uber" or "peer"), at its
    second size if `small`."""
    return Key("lights", shade, LIGHTS_CELLS, light_set, kind, small)


def frame_configs(base: Scene, legacy: bool = True, lights_base: Scene = None, settings: Settings = FULL,
                  small_base: Scene = None) -> dict:
    """Every frame configuration of the groups `settings` runs, keyed and ordered as the rows: density
    (each shade at 8..64 cells), the uber shader at COMPARE_CELLS, per-draw upload of gouraud at
    UPLOAD_CELLS, with `legacy` GL's fixed function at each of LEGACY_SHADES and 8..64 cells, and, on
    `lights_base` (the terrain at the lights size), each light set at each of LIGHTS_SHADES, specialised
    and uber, and the peer program under the eight points, and on `small_base` (the terrain at the second
    size) specialised gouraud and the peer again. Each scene and its draws are built once and
    shared by every path, so every frame times drawing alone. The density frames are built whenever a
    group compares with them."""
    built = {}

    def frame(key, name, group, cells, shade, **how) -> FrameConfig:
        if (cells, shade) not in built:
            scene = lab_scene(base, cells, shade)
            built[cells, shade] = scene, tuple(frame_draws(scene))
        scene, draws = built[cells, shade]
        return FrameConfig(key, name, group, cells, shade, scene, draws, **how)

    def lit(light_set, shade, kind, small=False) -> FrameConfig:
        """kind: "specialised", "uber" or "peer" (the straightforward moderngl program, app.bench.peer);
        small: at the second size (Key.small; its name ends in the size)."""
        if (light_set, shade, small) not in built:
            scene = lights_scene(small_base if small else lights_base, light_set, shade)
            built[light_set, shade, small] = scene, tuple(frame_draws(scene))
        scene, draws = built[light_set, shade, small]
        label = LIGHT_SETS[light_set][0]
        name = {"specialised": f"{shade} {label}", "uber": f"uber {shade} {label}", "peer": f"peer {label}"}[kind]
        how = {"uber": {"uber": True}, "peer": {"upload": "up", "path": "peer"}}.get(kind, {})
        size = f" {scene.target.width}x{scene.target.height}" if small else ""
        return FrameConfig(lights_key(light_set, kind, shade, small), name + size, "lights", LIGHTS_CELLS, shade,
                           scene, draws, light_set=light_set, small=small, **how)

    configs = []
    if any(settings.runs(g) for g in ("density", "variants", "upload", "reference", "legacy", "materials")):
        configs += [frame(density_key(shade, cells), f"{shade} {cells}", "density", cells, shade)
                    for shade in SHADES for cells in DENSITIES]
    elif settings.runs("submit"):            # its unchanged frame is the density frame at COMPARE_CELLS
        configs.append(frame(density_key("gouraud", COMPARE_CELLS), f"gouraud {COMPARE_CELLS}", "density",
                             COMPARE_CELLS, "gouraud"))
    if settings.runs("variants"):
        configs += [frame(Key("uber", shade, COMPARE_CELLS), f"uber {shade} {COMPARE_CELLS}", "variants",
                          COMPARE_CELLS, shade, uber=True) for shade in VARIANT_SHADES]
    if settings.runs("upload"):
        configs += [frame(Key("up", "gouraud", cells), f"up gouraud {cells}", "upload", cells, "gouraud", upload="up")
                    for cells in UPLOAD_CELLS]
    if settings.runs("materials"):
        frame(density_key("gouraud", COMPARE_CELLS), "", "density", COMPARE_CELLS, "gouraud")   # built once
        scene = materials_scene(built[COMPARE_CELLS, "gouraud"][0])
        configs.append(FrameConfig(f"materials/gouraud/{COMPARE_CELLS}", f"materials gouraud {COMPARE_CELLS}",
                                   "materials", COMPARE_CELLS, "gouraud", scene, tuple(frame_draws(scene))))
    if legacy and settings.runs("legacy"):
        configs += [frame(Key("legacy", shade, cells), f"legacy {shade} {cells}", "legacy", cells, shade,
                          upload="up", path="legacy") for shade in LEGACY_SHADES for cells in DENSITIES]
    if lights_base is not None and settings.runs("lights"):
        for light_set in LIGHT_SETS:
            for shade in LIGHTS_SHADES:
                configs += [lit(light_set, shade, "specialised"), lit(light_set, shade, "uber")]
        configs.append(lit("points8", "gouraud", "peer"))
    if small_base is not None and settings.runs("lights"):
        configs += [lit("points8", "gouraud", kind, small=True) for kind in ("specialised", "peer")]
    return {c.key: c for c in configs}


@dataclass(frozen=True)
class BlockWork:
    """One lab block at `cells`: generating it on the CPU (block_draw) and uploading its buffers are
    timed apart from any frame, to show what DrawIndexedPrimitiveUP-style drawing pays per draw."""
    cells: int
    block: Block
    field: HeightField
    anchor: tuple

    def generate(self) -> Draw:
        return block_draw(self.block, self.field, self.anchor)

    @property
    def vertex_count(self) -> int:
        return (self.cells + 1) ** 2

    @property
    def upload_bytes(self) -> int:
        """28-byte vertices (position, normal, D3DCOLOR) and two triangles of 16-bit indices per cell."""
        return self.vertex_count * 28 + self.cells * self.cells * 12


def block_work(base: Scene) -> list:
    """The first block of `base` at each of UPLOAD_CELLS (same footprint), anchored where the lab puts it."""
    field = HeightField(base.heightfield)
    block0 = next(it for it in base.items if isinstance(it, Block))
    return [BlockWork(cells, replace(block0, cells=cells, cell_width=BLOCK_SIZE / cells), field, block0.origin)
            for cells in UPLOAD_CELLS]
