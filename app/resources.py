"""Where the GLSL files and the shipped assets live.

In a checkout they are the top-level shaders/ and assets/ folders beside app/. Every module that needs
one of them asks here, so there is one definition of the shipped-scenes folder and its glob.
"""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHADER_DIR = ROOT / "shaders"
ASSET_DIR = ROOT / "assets"
SCENE_DIR = ASSET_DIR / "scenes"


def shipped_scenes(folder: Path = SCENE_DIR) -> list:
    """Every *.toml under `folder`, recursively, in a stable order."""
    return sorted(Path(folder).rglob("*.toml"))
