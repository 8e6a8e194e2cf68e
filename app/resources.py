"""Where the GLSL files and the shipped assets live, in a checkout and in an installed copy.

In the repository they are the top-level shaders/ and assets/ folders beside app/. An installed copy
(pip install .) carries them inside the package, as app/shaders and app/assets (pyproject.toml maps
the folders there). Every module that needs one of them asks here, so there is one definition of
where they are, of the shipped-scenes folder and of its glob.
"""
from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
ROOT = PACKAGE.parent          # the checkout (in an installed copy: the site-packages folder)


def data_dir(name: str) -> Path:
    """PACKAGE/name when installed, else the checkout's top-level ROOT/name."""
    inside = PACKAGE / name
    return inside if inside.is_dir() else ROOT / name


SHADER_DIR = data_dir("shaders")
ASSET_DIR = data_dir("assets")
SCENE_DIR = ASSET_DIR / "scenes"


def shipped_scenes(folder: Path = SCENE_DIR) -> list:
    """Every *.toml under `folder`, recursively, in a stable order."""
    return sorted(Path(folder).rglob("*.toml"))
