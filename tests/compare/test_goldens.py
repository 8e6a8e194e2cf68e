"""Every scene under assets/scenes/ renders like its golden, within the fuzz measured for it.

Tolerances and how they were measured: assets/golden/README.md. Regenerate goldens with
`pytest tests/compare/test_goldens.py --update-goldens` after an intended rendering change.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from app.compare.report import report_stem
from app.files import read_png
from app.compare.goldens import (GOLDEN, RESULTS, ROOT, SCENES, GoldenStore, Tolerance, all_scenes, load_tolerances,
                         scene_name)

SCENE_FILES = all_scenes()


def test_there_are_scenes():
    """An empty scenes folder would make the parametrised test below pass vacuously."""
    assert SCENE_FILES, f"no *.toml scenes under {SCENES}"


@pytest.mark.parametrize("scene_path", SCENE_FILES, ids=[scene_name(p) for p in SCENE_FILES])
def test_golden(golden, scene_path):
    golden(scene_path)


def test_goldens_and_tolerances_name_existing_scenes():
    """A golden or tolerance left behind by a renamed scene would silently stop being checked."""
    names = {scene_name(p) for p in SCENE_FILES}
    orphans = sorted(p.relative_to(GOLDEN).with_suffix("").as_posix() for p in GOLDEN.rglob("*.png"))
    assert [n for n in orphans if n not in names] == []
    _, per_scene = load_tolerances()
    assert sorted(set(per_scene) - names) == []


def test_perturbed_image_fails_and_writes_report(golden, tmp_path):
    """Push pixels just past a scene's tolerance: the check must fail and leave a readable report.

    The golden itself is perturbed (not a fresh render), so the counts are exact on any Mesa.
    """
    name = scene_name(SCENE_FILES[0])
    store = GoldenStore(results_dir=tmp_path / "golden")       # never --update-goldens here
    check = golden.with_store(store)
    tol = store.tolerance(name)
    image = read_png(store.path(name))
    assert check.check_image(name, image).passed               # the unperturbed frame passes
    bad = image.copy()
    n = tol.max_pixels + 1                                     # one pixel more than allowed
    ys, xs = np.unravel_index(np.arange(n) * 7919 % (image.shape[0] * image.shape[1]), image.shape[:2])
    c = bad[ys, xs, 1].astype(int)
    step = tol.max_diff + 1                                    # one LSB more than allowed
    bad[ys, xs, 1] = np.where(c + step <= 255, c + step, c - step).astype(np.uint8)
    with pytest.raises(pytest.fail.Exception) as exc:
        check.check_image(name, bad)
    assert f"max difference {step}, {n} pixels differ by more than {tol.max_diff}" in str(exc.value)
    stem = report_stem(name)
    folder = tmp_path / "golden"
    assert f"report: {folder / stem}.html" in str(exc.value)
    for f in (f"{stem}-actual.png", f"{stem}-expected.png", f"{stem}-diff.png", f"{stem}.html", "index.html"):
        assert (folder / f).is_file(), f
    assert np.array_equal(read_png(folder / f"{stem}-actual.png"), bad)
    diff = read_png(folder / f"{stem}-diff.png")
    assert np.all(diff[ys, xs, 0] == 255) and np.all(diff[ys, xs, 2] < 255)   # heat colour, not grey
    page = (folder / f"{stem}.html").read_text()
    assert f"<td>{n} of {image.shape[0] * image.shape[1]} (difference &gt; {tol.max_diff})</td>" in page
    first = np.argmin(ys * image.shape[1] + xs)                # ties list in raster order
    assert f"<tr><td>{xs[first]}, {ys[first]}</td><td>{step}</td>" in page   # the largest-differences table
    assert f'href="{stem}.html"' in (folder / "index.html").read_text()
    # One pixel fewer is within the tolerance; then the report goes and the index no longer lists it.
    bad[ys[0], xs[0]] = image[ys[0], xs[0]]
    assert check.check_image(name, bad).passed
    assert not (folder / f"{stem}.html").exists()
    assert f'href="{stem}.html"' not in (folder / "index.html").read_text()


def test_tolerance_file_is_checked(tmp_path):
    """A typo in tolerances.toml is an error naming the key, not a silently exact comparison."""
    p = tmp_path / "tolerances.toml"
    p.write_text('[default]\nmax_diff = 1\n[scene."a/b"]\nmax_pixel = 3\n')
    with pytest.raises(ValueError, match=r'\[scene\."a/b"\] max_pixel: unknown key'):
        load_tolerances(p)
    p.write_text('[default]\nmax_diff = 1\nmax_pixels = 2\n[scene."a/b"]\nmax_pixels = 30\n')
    default, scenes = load_tolerances(p)
    assert default == Tolerance(1, 2) and scenes == {"a/b": Tolerance(1, 30)}   # inherits max_diff


@pytest.mark.slow
def test_goldens_hold_without_avx(tmp_path):
    """The largest variation measured: llvmpipe without AVX/FMA (an older CI CPU) rounds differently.

    Every scene rendered that way must still pass its golden, so a shader change that widens the
    difference fails here, on any machine, and not first on some other CI runner.
    """
    env = {**os.environ, "GALLIUM_OVERRIDE_CPU_CAPS": "sse4.1"}
    subprocess.run([sys.executable, str(ROOT / "tests" / "tools" / "measure_golden_fuzz.py"), "--render-into",
                    str(tmp_path)], env=env, check=True, cwd=ROOT, timeout=600)
    assert "128 bits" in (tmp_path / "renderer.txt").read_text()      # the override took effect
    assert json.loads((tmp_path / "errors.json").read_text()) == {}
    store = GoldenStore(results_dir=RESULTS.parent / "golden-sse4.1")
    outcomes = [store.check(scene_name(p), read_png(tmp_path / f"{scene_name(p)}.png")) for p in SCENE_FILES]
    assert [o.message() for o in outcomes if not o.passed] == []
