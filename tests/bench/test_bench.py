"""`python -m app bench --quick --json`: the report's shape, its files, and the lecture's claim that more
vertices give better lighting (a real property of the measured errors). No timing thresholds: times
are only required to be finite and positive."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from app.resources import ROOT
NO_GL_EXIT = 3


@pytest.fixture(scope="module")
def bench_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    proc = subprocess.run([sys.executable, "-m", "app", "bench", "--quick", "--json", "-o", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    if proc.returncode == NO_GL_EXIT:
        pytest.skip(f"no headless OpenGL context: {proc.stderr.strip()}")
    assert proc.returncode == 0, f"bench failed ({proc.returncode}):\n{proc.stderr}"
    return out, proc


@pytest.fixture(scope="module")
def report(bench_run):
    _, proc = bench_run
    return json.loads(proc.stdout)   # stdout is exactly one JSON object


def _results(report, group, **match):
    return [r for r in report["results"]
            if r["group"] == group and all(r.get(k) == v for k, v in match.items())]


def test_stdout_is_one_json_object(bench_run):
    _, proc = bench_run
    text = proc.stdout.strip()
    obj, end = json.JSONDecoder().raw_decode(text)
    assert end == len(text) and isinstance(obj, dict)


def test_top_level_keys(report):
    for key in ("renderer", "floor_ms", "results", "size", "frames", "psnr_cap"):
        assert key in report
    assert isinstance(report["renderer"], str) and report["renderer"]
    assert report["quick"] is True
    assert math.isfinite(report["floor_ms"]) and report["floor_ms"] > 0


def test_groups_present(report):
    groups = {r["group"] for r in report["results"]}
    assert {"density", "variants", "upload", "floor", "reference"} <= groups
    assert {r["shade"] for r in _results(report, "reference")} == {"flat", "gouraud", "perpixel"}
    for r in _results(report, "reference"):
        assert r["max_diff_vs_gl"] >= 0
        # GL and the reference draw the same frame: nearly every pixel within 1 LSB (a lost
        # provoking-vertex setting, for one, drops flat shading to about 1 %)
        assert r["within_1lsb_vs_gl"] > 0.99, r


def test_every_configuration_has_time_and_error(report):
    required = ("group", "name", "ms", "ratio_to_floor", "mean_err", "max_err", "psnr")
    for r in report["results"]:
        for key in required:
            assert key in r, (r["name"], key)
        assert math.isfinite(r["ms"]) and r["ms"] > 0, r["name"]
        assert math.isfinite(r["ratio_to_floor"]) and r["ratio_to_floor"] > 0, r["name"]
        assert r["ratio_to_floor"] == pytest.approx(r["ms"] / report["floor_ms"])
        if r["kind"] == "frame":      # CPU-only timings (block generation, upload) have no image
            for key in ("mean_err", "max_err", "psnr"):
                assert r[key] is not None and math.isfinite(r[key]), (r["name"], key)
            assert 0 <= r["mean_err"] <= r["max_err"] <= 255
            assert r["psnr"] <= report["psnr_cap"]
        else:
            assert r["kind"] == "cpu"


def test_density_grid_complete(report):
    for shade in ("flat", "gouraud", "perpixel"):
        cells = sorted(r["cells"] for r in _results(report, "density", shade=shade))
        assert cells == [8, 16, 32, 64], shade


def test_gouraud_error_falls_with_density(report):
    """The lecture: more vertices, better (Gouraud) lighting. Strictly, at every step 8 -> 64."""
    rows = sorted(_results(report, "density", shade="gouraud"), key=lambda r: r["cells"])
    errs = [r["mean_err"] for r in rows]
    assert all(a > b for a, b in zip(errs, errs[1:])), errs
    psnr = [r["psnr"] for r in rows]
    assert all(a < b for a, b in zip(psnr, psnr[1:])), psnr
    assert errs[0] > 3 * errs[-1], errs


def test_perpixel_at_64_cells_is_close_to_truth(report):
    for shade in ("perpixel", "perpixel+normalize"):
        (r,) = _results(report, "density", shade=shade, cells=64)
        assert r["mean_err"] < 1.0, r
        assert r["psnr"] > 40.0, r
    # renormalising the interpolated normal can only help a per-pixel evaluation
    (plain,) = _results(report, "density", shade="perpixel", cells=64)
    (norm,) = _results(report, "density", shade="perpixel+normalize", cells=64)
    assert norm["mean_err"] <= plain["mean_err"]


def test_variants_and_upload_paths_render_the_same_image(report):
    uber = [r for r in _results(report, "variants") if r["name"].startswith("uber")]
    assert {r["shade"] for r in uber} == {"flat", "gouraud", "perpixel"}
    for r in uber:
        assert r["max_diff_vs_specialised"] == 0, r
        assert r["ratio_to_specialised"] > 0
    up = _results(report, "upload", upload="up")
    assert up
    for r in up:
        assert r["max_diff_vs_static"] == 0, r
    cpu = {r["name"] for r in _results(report, "upload", kind="cpu")}
    assert {"block_draw 32x32", "block_draw 64x64"} <= cpu


def test_files_written_and_parse(bench_run, report):
    out, _ = bench_run
    from PIL import Image
    png, md, js = out / "bench.png", out / "bench.md", out / "bench.json"
    for p in (png, md, js):
        assert p.is_file() and p.stat().st_size > 0, p
    with Image.open(png) as im:
        im.verify()
    with Image.open(png) as im:
        assert im.format == "PNG" and im.size[0] >= 400 and im.size[1] >= 300
        px = np.asarray(im.convert("RGB"))
    assert len(np.unique(px.reshape(-1, 3), axis=0)) > 10     # something was drawn
    saved = json.loads(js.read_text())
    assert [r["name"] for r in saved["results"]] == [r["name"] for r in report["results"]]
    text = md.read_text()
    assert "| group | configuration | ms | x floor" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == len(report["results"]) + 1
    assert not list(out.glob(".*.tmp")), "temporary files left behind"


# --- the ground truth itself (NumPy only, no GL) ------------------------------------------------------

def test_ray_cast_hits_a_flat_field_exactly():
    from app.bench.truth import intersect_heightfield
    from app.scene import HeightField
    from app.scene import HeightFieldSpec

    field = HeightField(HeightFieldSpec(kind="flat", height=5.0))
    eye = np.array([0.0, 100.0, 0.0])
    dirs = np.array([[0.0, -1.0, 0.0], [0.6, -0.8, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    t, hit, unresolved = intersect_heightfield(field, eye, dirs, (-1e3, 1e3, 5.0, 5.0, -1e3, 1e3))
    assert hit.tolist() == [True, True, False, False] and unresolved == 0
    np.testing.assert_allclose(t[:2], [95.0, 95.0 / 0.8], atol=1e-4)


def test_ray_cast_finds_the_first_wave_crossing():
    from app.bench.truth import intersect_heightfield
    from app.scene import HeightField
    from app.scene import HeightFieldSpec

    field = HeightField(HeightFieldSpec(kind="waves", amplitude=70.0, wavelength=(700.0, 520.0)))
    eye = np.array([1024.0, 900.0, -600.0])
    rng = np.random.default_rng(1)
    tx, tz = rng.uniform(0, 2048, 200), rng.uniform(0, 2048, 200)
    targets = np.column_stack([tx, field.height(tx, tz), tz])      # points on the surface
    d = targets - eye
    dist = np.linalg.norm(d, axis=1)
    d /= dist[:, None]
    t, hit, _ = intersect_heightfield(field, eye, d, (0, 2048, -70, 70, 0, 2048))
    assert hit.all()
    assert (t <= dist + 1e-3).all()          # at the target or at something in front of it
    p = eye + t[:, None] * d
    np.testing.assert_allclose(p[:, 1], field.height(p[:, 0], p[:, 2]), atol=1e-4)
    # nothing above the surface earlier on the ray: sample densely before the hit
    s = np.linspace(0.0, 1.0, 400)[None, :, None] * t[:, None, None]
    q = eye + s * d[:, None, :]
    gap = q[..., 1] - field.height(q[..., 0], q[..., 2])
    assert (gap[:, :-1] > -1e-6).all()


def test_identical_images_give_the_capped_psnr():
    from app.bench.metrics import PSNR_CAP, error_stats
    img = np.zeros((4, 4, 4), np.uint8)
    img[..., 3] = 255
    cov = np.ones((4, 4), bool)
    e = error_stats(img, cov, img.copy(), cov)
    assert e["mean_err"] == 0 and e["max_err"] == 0 and e["psnr"] == PSNR_CAP
    other = img.copy()
    other[0, 0, 0] = 10
    e = error_stats(other, cov, img, cov)
    assert e["max_err"] == 10 and 0 < e["psnr"] < PSNR_CAP
