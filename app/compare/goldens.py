"""Golden images: every scene under assets/scenes/ has a reference PNG under assets/golden/.

A scene `assets/scenes/<rel>.toml` has its golden at `assets/golden/<rel>.png` and its fuzz in
`assets/golden/tolerances.toml` (`[scene."<rel>"]`, else `[default]`). Kept out of tests/conftest.py so
that the test fixture, the fuzz measurement tool and any CLI share one definition of names and rules.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..files import read_png, write_png
from ..resources import ASSET_DIR, ROOT, SCENE_DIR, shipped_scenes
from .diff import CompareResult, compare
from .report import remove_report, write_report

SCENES = SCENE_DIR
GOLDEN = ASSET_DIR / "golden"
TOLERANCES = GOLDEN / "tolerances.toml"
RESULTS = ROOT / "test-results" / "golden"


class ToleranceError(ValueError):
    """tolerances.toml is malformed: one line naming the file, the table and the key."""


@dataclass(frozen=True)
class Tolerance:
    max_diff: int = 0       # per-channel difference a pixel may have and still be equal
    max_pixels: int = 0     # pixels allowed over max_diff


def scene_name(scene_path, scenes_dir=SCENES) -> str:
    """'lights/spot' for assets/scenes/lights/spot.toml: the key for golden and tolerance."""
    return Path(scene_path).resolve().relative_to(Path(scenes_dir).resolve()).with_suffix("").as_posix()


def all_scenes(scenes_dir=SCENES) -> list:
    return shipped_scenes(scenes_dir)


def load_tolerances(path=TOLERANCES) -> tuple:
    """(default Tolerance, {scene name: Tolerance}) from tolerances.toml; a missing file means exact."""
    path = Path(path)
    if not path.exists():
        return Tolerance(), {}
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ToleranceError(f"{path}: malformed TOML: {e}") from None
    for k in data:
        if k not in ("default", "scene"):
            raise ToleranceError(f"{path}: [{k}]: unknown table; allowed: [default], [scene.\"<name>\"]")

    def tol(t, where, base: Tolerance) -> Tolerance:
        if not isinstance(t, dict):
            raise ToleranceError(f"{path}: [{where}]: must be a table")
        vals = {}
        for k, v in t.items():
            if k not in ("max_diff", "max_pixels"):
                raise ToleranceError(f"{path}: [{where}] {k}: unknown key; allowed: max_diff, max_pixels")
            if isinstance(v, bool) or not isinstance(v, int) or v < 0 or (k == "max_diff" and v > 255):
                raise ToleranceError(f"{path}: [{where}] {k}: must be an integer >= 0"
                                     f"{' and <= 255' if k == 'max_diff' else ''}, got {v!r}")
            vals[k] = v
        return Tolerance(max_diff=vals.get("max_diff", base.max_diff),
                         max_pixels=vals.get("max_pixels", base.max_pixels))

    default = tol(data.get("default", {}), "default", Tolerance())
    scenes = data.get("scene", {})
    if not isinstance(scenes, dict):
        raise ToleranceError(f"{path}: scene: must be tables [scene.\"<name>\"]")
    return default, {name: tol(t, f'scene."{name}"', default) for name, t in scenes.items()}


@dataclass
class Outcome:
    name: str
    result: Optional[CompareResult]
    tolerance: Tolerance
    golden: Path
    updated: bool = False
    report: Optional[Path] = None

    @property
    def passed(self) -> bool:
        return self.updated or (self.result is not None and self.result.matches(self.tolerance.max_pixels))

    def message(self) -> str:
        rel = _rel(self.golden)
        if self.updated:
            return f"{rel}: golden written"
        if self.result is None:
            return f"{rel}: no golden image; create it with: pytest --update-goldens"
        r, t = self.result, self.tolerance
        msg = (f"{rel}: max difference {r.max_difference}, {r.differing_pixels} pixels differ by more "
               f"than {t.max_diff} (allowed {t.max_pixels})")
        return msg + (f"; report: {_rel(self.report)}" if self.report else "")


def _rel(p: Path) -> str:
    try:
        return Path(p).resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(p)


class GoldenStore:
    """Compares images with goldens (or rewrites them), writing a report folder for failures."""

    def __init__(self, golden_dir=GOLDEN, results_dir=RESULTS, tolerances=TOLERANCES, update: bool = False):
        self.golden_dir, self.results_dir = Path(golden_dir), Path(results_dir)
        self.default, self.tolerances = load_tolerances(tolerances)
        self.update = update

    def tolerance(self, name: str) -> Tolerance:
        return self.tolerances.get(name, self.default)

    def path(self, name: str) -> Path:
        return self.golden_dir / f"{name}.png"

    def check(self, name: str, actual: np.ndarray) -> Outcome:
        """Compare `actual` with the golden `name` (or write it when updating). Never raises on mismatch."""
        golden, tol = self.path(name), self.tolerance(name)
        if self.update:
            if not golden.exists() or not np.array_equal(read_png(golden), actual):
                golden.parent.mkdir(parents=True, exist_ok=True)
                write_png(golden, actual)
            remove_report(self.results_dir, name)
            return Outcome(name, None, tol, golden, updated=True)
        if not golden.exists():
            return Outcome(name, None, tol, golden)
        expected = read_png(golden)
        if expected.shape != actual.shape:
            # A size change is a mismatch of every pixel; the report shows both at their own sizes.
            result = CompareResult(per_pixel=np.full(actual.shape[:2], 255, np.uint8), max_diff=tol.max_diff,
                                   max_difference=255, differing_pixels=actual.shape[0] * actual.shape[1])
            out = Outcome(name, result, tol, golden)
            out.report = write_report(self.results_dir, name, actual, expected, result, tol.max_pixels)
            return out
        result = compare(actual, expected, tol.max_diff)
        out = Outcome(name, result, tol, golden)
        if out.passed:
            remove_report(self.results_dir, name)
        else:
            out.report = write_report(self.results_dir, name, actual, expected, result, tol.max_pixels)
        return out
