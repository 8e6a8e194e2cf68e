"""What the bench measures: the lab terrain at each grid density and shade mode, and the run settings."""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..resources import SCENE_DIR
from ..scene import Block, Scene, load_scene

BASE_SCENE = SCENE_DIR / "lab" / "terrain_gouraud.toml"
DENSITIES = (8, 16, 32, 64)
SHADES = ("flat", "gouraud", "perpixel", "perpixel+normalize")
# "perpixel+normalize" is perpixel with D3DRS_NORMALIZENORMALS TRUE: the interpolated normal is shortened
# between vertices, and without renormalising, (N.H)^Power loses the highlights.
VARIANT_SHADES = ("flat", "gouraud", "perpixel")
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
