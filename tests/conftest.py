"""Shared fixtures: one GL context per session, the three backends, golden-image checks
(--update-goldens rewrites), a private Xvfb display for the window tests, and `d3d9gl_path`."""
from __future__ import annotations

import os
import select
import shutil
import subprocess

import numpy as np
import pytest
from app.plan.options import DrawOptions


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite assets/golden/**/*.png from the current renderer instead of comparing")


# Markers that follow from a fixture, so a new test using it is marked without being told: the private
# X display, the pip install of the project, the bench's one full run (tens of seconds).
FIXTURE_MARKERS = {"xvfb": ("display",), "installed": ("network", "slow"), "bench_run": ("slow",)}


def pytest_collection_modifyitems(config, items):
    for item in items:
        for fixture, names in FIXTURE_MARKERS.items():
            if fixture in getattr(item, "fixturenames", ()):
                for name in names:
                    item.add_marker(name)


@pytest.fixture(scope="session")
def d3d9gl_path(tmp_path_factory):
    """A folder that makes `import d3d9gl` work from the checkout as `pip install .` does: d3d9gl in it
    is app/d3d9gl (a symlink), the top-level alias package whose d3d9gl.X is app.X. Put it on sys.path
    or PYTHONPATH (with the checkout) to run a program written for the installed package."""
    from app.resources import ROOT
    folder = tmp_path_factory.mktemp("d3d9gl-path")
    (folder / "d3d9gl").symlink_to(ROOT / "app" / "d3d9gl", target_is_directory=True)
    return folder


@pytest.fixture(scope="session")
def gl_context():
    """One headless llvmpipe context for the whole run: creating one costs far more than a frame."""
    from app.gl.contexts import create_context
    ctx = create_context(backend="egl", device="software")
    yield ctx
    ctx.release()


@pytest.fixture(scope="session")
def renderer(gl_context):
    from app.gl.renderer import Renderer
    r = Renderer(gl_context)
    yield r
    r.release()


@pytest.fixture
def fresh(gl_context):
    """A renderer of its own on the session's context: empty program, buffer and plan caches, for
    counting compiles, writes and vertex arrays."""
    from app.gl.renderer import Renderer
    r = Renderer(gl_context)
    yield r
    r.release()


# A small lit frame (96x64): a lit, smooth strip (its normals normalised: no warning) under a point light
# with specular, and an unlit flat triangle in front. For commands that need any good scene file.
LIT_SCENE = """
[target]
width = 96
height = 64
clear = 0xFF203040
[render_state]
ambient = 0x00101010
specularenable = true
normalizenormals = true
cullmode = "none"
[material]
diffuse = [1.0, 1.0, 1.0, 1.0]
ambient = [1.0, 1.0, 1.0, 1.0]
specular = [0.5, 0.5, 0.5, 1.0]
power = 8.0
[[light]]
type = "point"
diffuse = [1.0, 0.8, 0.6, 1.0]
specular = [1.0, 1.0, 1.0, 1.0]
position = [0.3, 0.4, -1.0]
range = 10.0
attenuation0 = 0.5
attenuation1 = 0.2
[[draw]]
primitive = "trianglestrip"
fvf = "xyz|normal|diffuse"
positions = [[-0.9, -0.8, 0.5], [-0.7, 0.9, 0.3], [0.8, -0.9, 0.7], [0.9, 0.8, 0.4]]
normals = [[0.0, 0.0, -1.0], [0.3, 0.0, -1.0], [0.0, 0.3, -1.0], [-0.2, -0.2, -1.0]]
diffuse = [0xFFFF8040, 0xFF40FF80, 0xFF8040FF, 0xFFFFFFFF]
[[draw]]
fvf = "xyz|diffuse"
positions = [[-0.5, -0.5, 0.2], [0.0, 0.6, 0.6], [0.6, -0.4, 0.9]]
diffuse = [0xFFFF0000, 0xFF00FF00, 0xFF0000FF]
[draw.render_state]
lighting = false
shademode = "flat"
"""


@pytest.fixture
def lit_scene(tmp_path):
    """LIT_SCENE as tmp_path/lit.toml: a good scene file of the test's own (it may be overwritten)."""
    path = tmp_path / "lit.toml"
    path.write_text(LIT_SCENE)
    return path


class Backend:
    """One implementation of D3D9's pipeline: the GL renderer's specialised or uber variant, or the
    NumPy reference. The same cases run on each (tests/backends)."""

    def __init__(self, name, renderer=None):
        self.name, self.renderer, self.uber = name, renderer, name == "gl-uber"

    def colors(self, scene, item=0):
        """(colour0, colour1) of the vertices of the frame's draw `item`, float64 (n, 4) each."""
        from app.scene import frame_draws
        draw = frame_draws(scene)[item]
        if self.renderer is None:
            from app.reference import vertex_colors
            c0, c1 = vertex_colors(scene, draw)
        else:
            c0, c1 = self.renderer.vertex_colors(scene, draw, DrawOptions(uber=self.uber))
        return np.asarray(c0, np.float64), np.asarray(c1, np.float64)

    def render(self, scene):
        """The frame, (H, W, 4) uint8 RGBA, top row first."""
        if self.renderer is None:
            from app.reference import render
            return render(scene)[0]
        return self.renderer.render(scene, DrawOptions(uber=self.uber))


BACKENDS = ("gl", "gl-uber", "reference")


@pytest.fixture(scope="session", params=BACKENDS)
def backend(request):
    if request.param == "reference":
        return Backend("reference")
    return Backend(request.param, request.getfixturevalue("renderer"))


class Golden:
    """golden(scene_path): render the scene and compare it with its golden (fails with a report)."""

    def __init__(self, renderer, store):
        self.renderer, self.store = renderer, store

    def with_store(self, store) -> "Golden":
        return Golden(self.renderer, store)

    def render(self, scene_path):
        from app.scene import load_scene
        return self.renderer.render(load_scene(scene_path))

    def check_image(self, name, image):
        outcome = self.store.check(name, image)
        if not outcome.passed:
            pytest.fail(outcome.message(), pytrace=False)
        return outcome

    def __call__(self, scene_path):
        from app.compare.goldens import scene_name
        return self.check_image(scene_name(scene_path), self.render(scene_path))


@pytest.fixture(scope="session")
def golden(renderer, pytestconfig):
    from app.compare.goldens import GoldenStore
    return Golden(renderer, GoldenStore(update=pytestconfig.getoption("--update-goldens")))


@pytest.fixture(scope="module")
def xvfb():
    """A private Xvfb display: yields the environment for subprocesses that need DISPLAY.

    Xvfb picks a free display number itself and writes it to -displayfd once it accepts clients, so
    there is no number to guess and no socket to poll (PyVirtualDisplay does the same, in more lines).
    """
    from app.resources import ROOT
    exe = shutil.which("Xvfb")
    if exe is None:
        print("SKIP: Xvfb is not installed (Debian package xvfb); the window test needs a display")
        pytest.skip("Xvfb is not installed (apt-get install xvfb)")
    read_end, write_end = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(write_end), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            pass_fds=(write_end,), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    os.close(write_end)
    with os.fdopen(read_end) as ready:
        number = ready.readline().strip() if select.select([ready], [], [], 20)[0] else ""
    if not number.isdigit():
        proc.kill()
        err = proc.communicate()[1].decode(errors="replace").strip().splitlines()[-3:]
        pytest.fail(f"Xvfb did not start within 20 s (exit {proc.returncode}): {' / '.join(err)}")
    env = {k: v for k, v in os.environ.items() if k not in ("WAYLAND_DISPLAY",)}
    env["DISPLAY"] = f":{number}"
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    try:
        yield env
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
