"""Lab exercise 2 of "3D Game Programming 05", with the device API:

    위의 32x32 Block을 동적으로 4개를 생성해서 이들을 연속적인 지형으로 출력해 보시오.

The 32x32 Block of exercise 1 (blocks.py), created at run time four times, one after another, and drawn
as one terrain. It has no seam because every block samples the same ground at world coordinates: where
two blocks meet they build the same vertices, normals included, bit for bit. The frame is the shipped
scene assets/scenes/lab/terrain_<shade>.toml, pixel for pixel.

    python -m app.exercises.terrain [-o terrain.png] [--shade flat|gouraud|perpixel]
    python -m app.exercises.terrain --window       # the lab's keys and camera (H lists them)
"""
from __future__ import annotations

import sys

import numpy as np

from app.device import Device

from . import blocks
from .blocks import CELL_WIDTH, Block, Waves

CELLS = 32
GROUND = Waves(amplitude=70.0, wavelength_x=700.0, wavelength_z=520.0)
LOW, HIGH = 0xFF3A7D2C, 0xFFD8C8A0                  # grass in the valleys, sand on the hills
CAMERA = ((1024.0, 900.0, -600.0), (1024.0, 0.0, 1024.0), 45.0, 10.0, 6000.0)   # eye, at, fov_y°, near, far


def height_color(y):
    """D3DCOLORs from LOW at the lowest height (-70) to HIGH at the highest (+70), blended byte by byte
    (A, R, G, B of 0xAARRGGBB) and rounded to the nearest byte."""
    t = np.clip((y - -70.0) / (70.0 - -70.0), 0.0, 1.0)
    color = np.zeros(len(y), dtype=np.uint32)
    for shift in (24, 16, 8, 0):                      # one byte (channel) at a time
        lo, hi = (LOW >> shift) & 0xFF, (HIGH >> shift) & 0xFF
        color |= np.floor(lo + (hi - lo) * t + 0.5).astype(np.uint32) << shift
    return color


def create_terrain(count: int = 4) -> list:
    """new Block, `count` times, one after another: row by row, 2 blocks per row."""
    size = CELLS * CELL_WIDTH                         # 1024 world units per block
    blocks = []
    for i in range(count):
        bx, bz = i % 2, i // 2
        blocks.append(Block(CELLS, bx * size, bz * size, GROUND, height_color))
    return blocks


def setup(device: Device, shade: int) -> None:
    """Exercise 1's lights, material and states, with this exercise's camera."""
    blocks.setup(device, shade, CAMERA)


def main(argv=None) -> int:
    from .run import run_exercise
    return run_exercise("terrain", __doc__, setup, create_terrain, CAMERA, blocks.render, argv)


if __name__ == "__main__":
    sys.exit(main())
