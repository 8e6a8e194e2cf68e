"""`python -m app bench --quick --json`: the report's shape, its files, and the lecture's claim that more
vertices give better lighting (a real property of the measured errors). No timing thresholds: times
are only required to be finite and positive."""
from __future__ import annotations

import dataclasses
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
    assert {"density", "variants", "upload", "floor", "reference", "lights", "submit"} <= groups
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
        # each time is a multiple of the floor of its own size (the lights group has its own floor)
        assert r["ratio_to_floor"] == pytest.approx(r["ms"] / r["floor_ms"])
        assert r["floor_ms"] in report["floors"].values()
        if r["kind"] == "frame":      # CPU-only timings (block generation, upload) have no image
            for key in ("mean_err", "max_err", "psnr"):
                assert r[key] is not None and math.isfinite(r[key]), (r["name"], key)
            assert 0 <= r["mean_err"] <= r["max_err"] <= 255
            assert r["psnr"] <= report["psnr_cap"]
        else:
            assert r["kind"] == "cpu"


LIGHT_ROWS = {f"{kind}{shade} {label}" for kind in ("", "uber ") for shade in ("gouraud", "perpixel")
              for label in ("8 points", "8 lamps")} | {"peer 8 points"}


def test_lights_group_has_every_configuration_at_its_own_size(report):
    """The terrain under eight lights at the lights size, gouraud and perpixel, specialised and uber, under
    both light sets, and the peer; each timed against that size's floor and measured against its light
    set's truth. Catches rows measured at the bench size, against the wrong floor or the wrong truth."""
    w, h = report["lights_size"]
    sw, sh = report["small_size"]
    rows = [r for r in _results(report, "lights") if r["size"] != [sw, sh]]
    names = {r["name"] for r in rows}
    assert names == LIGHT_ROWS | {f"floor {w}x{h}"}
    (floor,) = [r for r in rows if r["name"].startswith("floor")]
    assert report["floors"][f"{w}x{h}"] == floor["ms"]
    for r in rows:
        assert r["size"] == [w, h] and r["floor_ms"] == floor["ms"], r["name"]
        if r["name"].startswith("uber"):
            # the same image as the specialised frame, bit for bit
            assert r["max_diff_vs_specialised"] == 0, r
    by = {r["name"]: r for r in rows}
    # same truth, same image: specialised and uber errors are equal; the two light sets differ
    assert by["gouraud 8 points"]["mean_err"] == by["uber gouraud 8 points"]["mean_err"]
    assert by["gouraud 8 points"]["mean_err"] != by["gouraud 8 lamps"]["mean_err"]
    assert by["gouraud 8 points"]["ratio_to_peer"] == pytest.approx(by["gouraud 8 points"]["ms"] / by["peer 8 points"]["ms"])


def test_the_peer_is_measured_at_both_sizes_of_the_lights_group(report):
    """Gouraud under the eight points and the peer again at the second size (vertex work dominates
    there), each against that size's own floor and truth, the ratio taken between rows of the same size.
    Catches small rows timed against the large floor, a ratio to the peer of the other size, or images
    rendered at the wrong size."""
    w, h = report["lights_size"]
    sw, sh = report["small_size"]
    assert (sw, sh) != (w, h)
    rows = {r["name"]: r for r in _results(report, "lights") if r["size"] == [sw, sh]}
    assert set(rows) == {f"floor {sw}x{sh}", f"gouraud 8 points {sw}x{sh}", f"peer 8 points {sw}x{sh}"}
    floor, ours, peer = (rows[f"{k} {sw}x{sh}"] for k in ("floor", "gouraud 8 points", "peer 8 points"))
    assert report["floors"][f"{sw}x{sh}"] == floor["ms"]
    assert ours["floor_ms"] == peer["floor_ms"] == floor["ms"] != report["floors"][f"{w}x{h}"]
    assert ours["ratio_to_peer"] == pytest.approx(ours["ms"] / peer["ms"])
    assert floor["pixels"] == sw * sh
    big = {r["name"]: r for r in _results(report, "lights") if r["size"] == [w, h]}
    # the same terrain and camera at a quarter of the width: the same exact image, smaller; its error
    # against its own truth stays far below the peer's
    assert peer["mean_err"] > 3 * ours["mean_err"], (peer, ours)
    assert ours["triangles"] == big["gouraud 8 points"]["triangles"]


def test_the_peer_is_timed_and_pays_for_its_shortcuts_in_error(report):
    """The straightforward moderngl program draws the same terrain (about the same pixels: its pixel centres
    sit half a pixel off) but without specular or Range: its error against the truth is several times the
    exact Gouraud frame's. Catches a peer that draws nothing, or one measured on our image."""
    by = {r["name"]: r for r in _results(report, "lights")}
    peer, ours = by["peer 8 points"], by["gouraud 8 points"]
    assert peer["path"] == "peer" and math.isfinite(peer["ms"]) and peer["ms"] > 0
    assert abs(peer["pixels"] - ours["pixels"]) < 0.05 * ours["pixels"]
    assert peer["mean_err"] > 3 * ours["mean_err"], (peer, ours)


def test_submit_rows_split_the_unchanged_frame(report):
    """All of an unchanged frame's submission, its draw calls alone and the renderer's own share; the parts
    are measured on the same frames, so the share is the difference (per frame, then the median)."""
    rows = {r["part"]: r for r in _results(report, "submit")}
    assert set(rows) == {"frame", "calls", "renderer"}
    for r in rows.values():
        assert r["kind"] == "cpu" and r["ms"] > 0 and r["cells"] == 32, r
    assert rows["calls"]["ms"] <= rows["frame"]["ms"] * 1.5
    assert rows["renderer"]["ms"] < rows["frame"]["ms"]


@pytest.mark.slow
def test_only_runs_the_named_groups(gl_context):
    """--only lights: the floor and the lights group, nothing else (no truth for the density frames, no
    legacy context). Catches a filter that is ignored or that drops the floor every ratio needs."""
    from app.bench import run
    from app.bench.configs import QUICK
    settings = dataclasses.replace(QUICK, width=64, height=48, lights_width=64, lights_height=36, warmup=1,
                                   rounds=1, frames=1, only=("lights",))
    report = run.run_bench(gl_context, settings, device="software")
    assert {r["group"] for r in report["results"]} == {"floor", "lights"}
    assert "ground_truth" not in report and report["legacy"]["included"] is False
    assert report["only"] == ["lights"]


def test_density_grid_complete(report):
    for shade in ("flat", "gouraud", "perpixel", "perpixel+normalize"):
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


def test_legacy_group_has_time_and_error_for_each_row(report):
    """Every legacy row is timed and measured against the truth, beside the GLSL frame it ports. Catches
    legacy configurations dropped or not timed, a ratio taken against another row than the GLSL
    density frame at the same cells and shade, and a perpixel row faked from the gouraud frame."""
    rows = legacy_rows(report)
    assert {r["name"] for r in rows} == LEGACY
    assert "perpixel" in report["legacy"]["note"] and "gouraud" in report["legacy"]["note"]
    assert "Compatibility" in report["legacy"]["gl_renderer"]
    for r in rows:
        (glsl,) = _results(report, "density", shade=r["shade"], cells=r["cells"])
        assert r["kind"] == "frame" and r["upload"] == "up" and r["samples"] == report["frames"]["timed"]
        assert math.isfinite(r["ms"]) and r["ms"] > 0, r
        for key in ("mean_err", "p99_err", "max_err", "psnr"):
            assert r[key] is not None and math.isfinite(r[key]), (r["name"], key)
        assert r["ratio_to_glsl"] == pytest.approx(r["ms"] / glsl["ms"])
        assert r["glsl_ms"] == pytest.approx(glsl["ms"])
        assert r["triangles"] == glsl["triangles"]
        # the port carries matrices, y mirror, half-pixel shift and culling over: the same pixels covered
        assert abs(r["pixels"] - glsl["pixels"]) <= max(2, 1e-4 * glsl["pixels"]), (r, glsl)


def test_legacy_loses_range_and_cone_on_the_lab_terrain(report):
    """The lab terrain's lamp has a Range and its spot an inner cone, neither of which glLight can say:
    the legacy frames differ from the GLSL ones by far more than an LSB, and are further from the truth.
    The loss does not shrink with the mesh, so at 64 cells gouraud's error is several times GLSL's. Catches
    the legacy rows measured on the GLSL images (paths or keys mixed up: max diff 0, equal errors)."""
    rows = {(r["shade"], r["cells"]): r for r in legacy_rows(report)}
    for (shade, cells), r in rows.items():
        (glsl,) = _results(report, "density", shade=shade, cells=cells)
        assert r["max_diff_vs_glsl"] >= 32, r        # the Range cut alone is a step of tens of levels
        assert r["within_1lsb_vs_glsl"] < 0.99, r
        if shade == "gouraud" or cells >= 32:     # flat at 8 and 16 cells: the mesh's error hides it
            assert r["mean_err"] > glsl["mean_err"], (r, glsl)
    (glsl64,) = _results(report, "density", shade="gouraud", cells=64)
    assert rows["gouraud", 64]["mean_err"] > 2 * glsl64["mean_err"]


@pytest.mark.slow
def test_a_missing_compat_context_leaves_the_legacy_group_out_with_a_note(gl_context, monkeypatch):
    """Where no compatibility-profile context can be made, every other group is still measured and the
    report and the log say why the legacy group is missing. Catches a bench that fails (or drops the
    group silently) on a driver with core contexts only."""
    from app.bench import run
    from app.bench.configs import QUICK
    from app.bench.report import markdown
    from app.gl.contexts import ContextError

    def no_compat(device="auto"):
        raise ContextError("EGL: this driver makes no OpenGL 3.3 compatibility-profile context")
    monkeypatch.setattr(run, "create_compat_context", no_compat)
    logged = []
    settings = dataclasses.replace(QUICK, width=64, height=48, warmup=1, rounds=1, frames=1,
                                   reference_shades=("flat",))
    report = run.run_bench(gl_context, settings, log=logged.append, device="software")
    note = "legacy GL fixed function group left out: EGL: this driver makes no OpenGL 3.3 compatibility-profile context"
    assert report["legacy"] == {"included": False, "gl_renderer": None, "note": note}
    assert note in logged
    assert not _results(report, "legacy")
    assert {"floor", "density", "variants", "upload", "reference"} <= {r["group"] for r in report["results"]}
    assert note + "." in markdown(report).splitlines()
    osmesa = run.open_legacy("osmesa", "auto")
    assert osmesa[0] is None and "--backend osmesa" in osmesa[1]


def test_files_written_and_parse(bench_run, report):
    out, _ = bench_run
    from PIL import Image
    png, md, js = out / "bench.png", out / "bench.md", out / "bench.json"
    for p in (png, md, js):
        assert p.is_file() and p.stat().st_size > 0, p
    with Image.open(png) as im:
        im.verify()
    with Image.open(png) as im:
        # the figure is 11 x 7.2 inches at 100 dpi: any cropping (bbox "tight") or dpi mix-up changes it
        assert (im.format, im.mode, im.size) == ("PNG", "RGBA", (1100, 720))
        im.load()
    saved = json.loads(js.read_text())
    assert [r["name"] for r in saved["results"]] == [r["name"] for r in report["results"]]
    text = md.read_text()
    assert "| group | configuration | ms | x floor" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == len(report["results"]) + 1
    assert not list(out.glob(".*.tmp")), "temporary files left behind"


# --- the plot, read back from matplotlib's figure -------------------------------------------------------

SHADES = ("flat", "gouraud", "perpixel", "perpixel+normalize")
# One point per frame configuration; the "specialised"/"static" rows repeat a density measurement.
PLOTTED = ({f"{shade} {cells}" for shade in SHADES for cells in (8, 16, 32, 64)}
           | {f"uber {shade} 32" for shade in ("flat", "gouraud", "perpixel")}
           | {"up gouraud 32", "up gouraud 64"}
           | {f"reference {shade} 32" for shade in ("flat", "gouraud", "perpixel")})
# GL's fixed function (the legacy group): flat and gouraud at every density, where a compat context exists.
LEGACY = {f"legacy {shade} {cells}" for shade in ("flat", "gouraud") for cells in (8, 16, 32, 64)}


def plotted_names(report) -> set:
    return PLOTTED | (LEGACY if report["legacy"]["included"] else set())


def legacy_rows(report) -> list:
    """The legacy group's rows, or a skip that prints why the bench left it out."""
    if not report["legacy"]["included"]:
        pytest.skip(report["legacy"]["note"])
    return _results(report, "legacy")


@pytest.fixture(scope="module")
def figure(report):
    from app.bench.report import plot
    return plot(report)


def _row(report, name):
    (r,) = [r for r in report["results"] if r["name"] == name]
    return r


def test_plot_is_log_log_and_holds_every_point_and_the_floor(figure, report):
    (ax,) = figure.axes
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for name in plotted_names(report):
        r = _row(report, name)
        assert x0 < r["ms"] < x1 and y0 < r["mean_err"] < y1, name
    assert x0 < report["floor_ms"] < x1
    # the floor stays in view however far below every frame it lies (a faster machine, a busier one)
    from app.bench.report import plot
    far = {**report, "floor_ms": min(_row(report, n)["ms"] for n in PLOTTED) / 30}
    x0, x1 = plot(far).axes[0].get_xlim()
    assert x0 < far["floor_ms"] < x1


def test_every_frame_configuration_has_one_labelled_point(figure, report):
    (ax,) = figure.axes
    labels = {}
    for t in ax.texts:
        labels.setdefault(t.get_text(), []).append(t)
    for name in plotted_names(report):
        assert len(labels.get(name, [])) == 1, name
        r = _row(report, name)
        assert labels[name][0].xy == pytest.approx((r["ms"], r["mean_err"])), name   # at its own point
        markers = [ln for ln in ax.get_lines() if ln.get_gid() == name]
        assert len(markers) == 1, name
        assert (markers[0].get_xdata()[0], markers[0].get_ydata()[0]) == pytest.approx((r["ms"], r["mean_err"]))
    point_labels = {t.get_text() for t in ax.texts if not t.get_text().startswith("floor")}
    assert point_labels == plotted_names(report)


def test_density_lines_join_each_shade_in_cell_order(figure, report):
    (ax,) = figure.axes
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    for shade in SHADES:
        line = lines[f"{shade}: 8-64 cells per block"]
        rows = [_row(report, f"{shade} {cells}") for cells in (8, 16, 32, 64)]
        assert list(line.get_xdata()) == pytest.approx([r["ms"] for r in rows]), shade
        assert list(line.get_ydata()) == pytest.approx([r["mean_err"] for r in rows]), shade
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    legacy = ["legacy GL fixed function (glLight port): flat, gouraud 8-64 cells"] if report["legacy"]["included"] else []
    assert legend == [f"{shade}: 8-64 cells per block" for shade in SHADES] + [
        "uber shader (32 cells)", "per-draw upload (up)", "NumPy reference (32 cells)"] + legacy


def test_legacy_points_can_be_told_from_the_glsl_ones(figure, report):
    """The legacy group is drawn as itself: its points at their values, in one colour whatever the shade,
    with a marker shape and a colour no GLSL point has, and a line per shade through its densities in
    cell order that looks unlike the GLSL density lines. Catches legacy points drawn in a GLSL group's
    style (indistinguishable on the plot), misplaced, or joined out of order."""
    rows = legacy_rows(report)
    from matplotlib.colors import to_hex
    (ax,) = figure.axes
    points = {ln.get_gid(): ln for ln in ax.get_lines() if ln.get_gid() in plotted_names(report)}
    legacy = [points[r["name"]] for r in rows]
    for r, ln in zip(rows, legacy):
        assert (ln.get_xdata()[0], ln.get_ydata()[0]) == pytest.approx((r["ms"], r["mean_err"])), r["name"]
    glsl = [ln for name, ln in points.items() if name in PLOTTED]
    (colour,) = {to_hex(ln.get_color()) for ln in legacy}
    assert colour not in {to_hex(ln.get_color()) for ln in glsl}
    assert {ln.get_marker() for ln in legacy}.isdisjoint({ln.get_marker() for ln in glsl})
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    density = {ln.get_linestyle() for label, ln in lines.items() if label.endswith("cells per block")
               and not label.startswith("legacy")}
    for shade in ("flat", "gouraud"):
        line = lines[f"legacy {shade}: 8-64 cells per block"]
        assert to_hex(line.get_color()) == colour and line.get_linestyle() not in density, shade
        pts = [_row(report, f"legacy {shade} {cells}") for cells in (8, 16, 32, 64)]
        assert list(line.get_xdata()) == pytest.approx([r["ms"] for r in pts]), shade
        assert list(line.get_ydata()) == pytest.approx([r["mean_err"] for r in pts]), shade


def test_floor_is_a_labelled_vertical_line_at_floor_ms(figure, report):
    """One line from the bottom of the axes to the top at floor_ms, unlike the data lines, with its
    label. Catches a floor drawn at another time, as a data point, or mistakable for a density line."""
    (ax,) = figure.axes
    floor = [ln for ln in ax.get_lines() if ln.get_gid() == "floor"]
    assert len(floor) == 1
    (line,) = floor
    data = {ln.get_linestyle() for ln in ax.get_lines() if ln.get_label().endswith("cells per block")}
    assert line.get_linestyle() not in data | {"None", "none"}
    assert list(line.get_xdata()) == pytest.approx([report["floor_ms"]] * 2)
    assert list(line.get_ydata()) == [0, 1]            # axes fraction: bottom to top
    assert f"floor {report['floor_ms']:.2f} ms" in {t.get_text() for t in ax.texts}


def test_plot_title_names_size_renderer_cpu_and_frames(figure, report):
    (ax,) = figure.axes
    title = figure.get_suptitle()
    assert "320x240" in title and report["gl_renderer"] in title
    sub = ax.get_title(loc="left")
    assert report["machine"]["cpu"] in sub and f"{report['frames']['timed']} timed frames" in sub


def test_writing_the_plot_leaves_no_figure_open(report, tmp_path):
    import matplotlib.pyplot as plt
    from app.bench.report import write_outputs
    before = plt.get_fignums()
    for i in range(2):
        write_outputs(report, tmp_path / str(i))
    assert plt.get_fignums() == before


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


def test_block_work_counts_what_is_uploaded():
    """The upload rows' `vertices` and `bytes`: 28-byte XYZ|NORMAL|DIFFUSE vertices, 16-bit indices."""
    from app.bench.configs import base_scene, block_work
    for b in block_work(base_scene(64, 48)):
        draw = b.generate()
        assert b.vertex_count == len(draw.vertices) == (b.cells + 1) ** 2
        assert b.upload_bytes == len(draw.vertices.tobytes()) + 2 * len(draw.indices)


def test_materials_row_times_a_material_per_block_against_vertex_colours(report):
    """The materials group: the terrain with one material per block (COLORVERTEX off) beside the same draws
    with vertex colours, as a ratio of one run. Catches a row that times or images the vertex-colour frame
    twice (its error against the material frame's own reference would be large: other colours), and a
    baseline that is not the density frame at the same cells."""
    rows = {r["name"]: r for r in _results(report, "materials")}
    assert set(rows) == {"materials gouraud 32", "vertex colours gouraud 32"}
    mat, vc = rows["materials gouraud 32"], rows["vertex colours gouraud 32"]
    assert mat["ratio_to_vertex_colours"] == pytest.approx(mat["ms"] / vc["ms"])
    assert vc["ms"] == _row(report, "gouraud 32")["ms"] and vc["triangles"] == mat["triangles"]
    assert mat["max_err"] <= 2 and mat["mean_err"] < 0.1, mat          # GL against the reference: 1 LSB
