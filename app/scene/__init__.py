"""The scene model and its front end for scene files.

model.py holds the frame as validated objects (no GL, no TOML); reader.py and sections.py turn a TOML
file into it; heightfield.py, blocks.py, terrain.py and frame.py turn [[block]] tables into the draw
calls a D3D9 program would make (frame_draws).
"""
from .blocks import BLOCK_FVF, block_draw, block_indices, block_vertices, gradient_colors
from .frame import frame_draws
from .heightfield import HeightField
from .model import Block, Camera, Draw, DrawState, HeightFieldSpec, Scene, Target, f32
from .reader import SceneError, description
from .sections import load_scene, parse_scene
from .terrain import Terrain

__all__ = ["BLOCK_FVF", "block_draw", "block_indices", "block_vertices", "gradient_colors", "frame_draws",
           "HeightField", "Block", "Camera", "Draw", "DrawState", "f32", "HeightFieldSpec", "Scene", "Target", "SceneError",
           "description",
           "load_scene", "parse_scene", "Terrain"]
