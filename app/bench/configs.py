"""What the bench measures: the lab terrain at each grid density and shade mode, the frame
configurations drawn from it (scene, draws, upload path, uber shader or not), the CPU-side block work,
and the run settings."""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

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


@dataclass(frozen=True)
class FrameConfig:
    """One timed frame: the lab terrain at `cells` and `shade` with its pre-built draws, drawn through
    `upload` ("static" buffers or per-draw "up") with the specialised or the `uber` shader, or (`path`
    "legacy") by GL's fixed function, which uploads per draw only."""
    key: str                      # "density/gouraud/32", "uber/gouraud/32", "up/gouraud/32", "legacy/gouraud/32"
    name: str                     # the row's name in the table and the plot
    group: str                    # "density", "variants", "upload" or "legacy"
    cells: int
    shade: str
    scene: Scene
    draws: tuple
    upload: str = "static"
    uber: bool = False
    path: str = "glsl"            # which renderer draws it: "glsl" (Renderer) or "legacy" (LegacyRenderer)

    @property
    def triangles(self) -> int:
        return sum(d.triangle_count for d in self.draws)

    @property
    def how(self) -> dict:
        """The keyword arguments of its renderer's draw_frame and render."""
        how = {"upload": self.upload, "draws": self.draws}
        return how if self.path == "legacy" else {**how, "uber": self.uber}


def density_key(shade: str, cells: int) -> str:
    """The key of the specialised static-buffer frame every uber and upload frame is compared with."""
    return f"density/{shade}/{cells}"


def frame_configs(base: Scene, legacy: bool = True) -> dict:
    """Every frame configuration, keyed and ordered as the rows: density (each shade at 8..64 cells),
    the uber shader at COMPARE_CELLS, per-draw upload of gouraud at UPLOAD_CELLS and, with `legacy`,
    GL's fixed function at each of LEGACY_SHADES and 8..64 cells. Each (cells, shade) scene and its
    draws are built once and shared by both paths, so every frame times drawing alone."""
    built = {}

    def frame(key, name, group, cells, shade, **how) -> FrameConfig:
        if (cells, shade) not in built:
            scene = lab_scene(base, cells, shade)
            built[cells, shade] = scene, tuple(frame_draws(scene))
        scene, draws = built[cells, shade]
        return FrameConfig(key, name, group, cells, shade, scene, draws, **how)

    configs = [frame(density_key(shade, cells), f"{shade} {cells}", "density", cells, shade)
               for shade in SHADES for cells in DENSITIES]
    configs += [frame(f"uber/{shade}/{COMPARE_CELLS}", f"uber {shade} {COMPARE_CELLS}", "variants",
                      COMPARE_CELLS, shade, uber=True) for shade in VARIANT_SHADES]
    configs += [frame(f"up/gouraud/{cells}", f"up gouraud {cells}", "upload", cells, "gouraud", upload="up")
                for cells in UPLOAD_CELLS]
    if legacy:
        configs += [frame(f"legacy/{shade}/{cells}", f"legacy {shade} {cells}", "legacy", cells, shade,
                          upload="up", path="legacy") for shade in LEGACY_SHADES for cells in DENSITIES]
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
