"""`pip install .` gives a working `d3d9gl`: pyproject.toml agrees with requirements.txt and ships every
package, and a wheel built from this tree, installed into a fresh venv, renders a shipped scene from
outside the checkout to the same pixels as `python -m app render` in the checkout.

The install test needs the configured package index (for setuptools and the dependencies; pip's cache
makes it a few seconds); where that cannot be reached it is skipped, with pip's reason."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from app.files import read_png
from app.resources import ROOT

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
SCENE = Path("lab") / "heightmap_gouraud.toml"    # reads a height map: its relative path must resolve too
# what the build reads; the rest of the checkout (tests, .venv, out/) stays out of the copy
BUILD_INPUTS = ("pyproject.toml", "README.md", "app", "shaders", "assets")
NOT_SHIPPED = {"assets/readme"}                   # the README's pictures
OFFLINE = re.compile(r"No matching distribution found|Could not find a version that satisfies|"
                     r"NewConnectionError|Failed to establish a new connection|Temporary failure in name "
                     r"resolution|Network is unreachable|ConnectTimeoutError|ReadTimeoutError|ProxyError")


def requirement_lines(text: str) -> list:
    return [ln.split("#", 1)[0].replace(" ", "") for ln in text.splitlines() if ln.split("#", 1)[0].strip()]


def test_pyproject_dependencies_are_requirements_txt():
    """One list of dependencies: runtime ones in [project], test-only ones in the test extra."""
    req = requirement_lines((ROOT / "requirements.txt").read_text(encoding="utf-8"))
    project = PYPROJECT["project"]
    declared = [d.replace(" ", "") for d in project["dependencies"] + project["optional-dependencies"]["test"]]
    assert sorted(declared) == sorted(req), ("requirements.txt and pyproject.toml disagree: add a runtime "
                                            "dependency to [project] dependencies, a test-only one to the "
                                            "test extra")


ALIAS = "d3d9gl"                                  # app/d3d9gl, installed as the top-level package d3d9gl


def test_every_package_is_shipped_with_its_data():
    tool = PYPROJECT["tool"]["setuptools"]
    code = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "app").rglob("__init__.py")}
    code = {ALIAS if c == f"app.{ALIAS}" else c for c in code}
    data = set(tool["package-dir"])
    assert set(tool["packages"]) == code | data, "list every package of app/ in pyproject.toml"
    assert tool["package-dir"][ALIAS] == f"app/{ALIAS}"
    for package, folder in tool["package-dir"].items():
        assert (ROOT / folder).is_dir()
        assert package == ALIAS or package in PYPROJECT["tool"]["setuptools"]["package-data"]
    assert PYPROJECT["project"]["scripts"]["d3d9gl"] == "app.cli:main"


def _pip(*args, cwd):
    p = subprocess.run([sys.executable, "-m", "pip", "--disable-pip-version-check", "--retries", "1",
                        "--timeout", "30", *args], cwd=cwd, capture_output=True, text=True, timeout=600)
    if p.returncode:
        out = p.stdout + p.stderr
        hit = OFFLINE.search(out)
        if hit:
            line = [ln for ln in out.splitlines() if OFFLINE.search(ln)][-1].strip()   # pip's last word
            pytest.skip(f"cannot install from the package index here: {line}")
        pytest.fail(f"pip {' '.join(args[:1])} failed:\n{out[-3000:]}", pytrace=False)
    return p


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh venv with the wheel built from this tree; (venv, scratch folder outside the checkout)."""
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"
    src.mkdir()
    for name in BUILD_INPUTS:
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy2
        kw = {"ignore": shutil.ignore_patterns("__pycache__", "*.pyc")} if (ROOT / name).is_dir() else {}
        copy(ROOT / name, src / name, **kw)
    _pip("wheel", "--no-deps", "-q", "-w", str(tmp / "wheel"), str(src), cwd=tmp)
    wheels = list((tmp / "wheel").glob("d3d9gl-*.whl"))
    assert len(wheels) == 1
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    _pip("--python", str(venv / "bin" / "python"), "install", "-q", str(wheels[0]), cwd=tmp)
    work = tmp / "work"
    work.mkdir()
    return venv, work


def _clean_env():
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    return env


def test_installed_copy_reads_its_own_shaders_and_assets(installed):
    venv, work = installed
    p = subprocess.run([str(venv / "bin" / "python"), "-c", "import app.resources as r; "
                        "print(r.SHADER_DIR); print(r.ASSET_DIR); print(len(r.shipped_scenes()))"],
                       cwd=work, env=_clean_env(), capture_output=True, text=True, timeout=60, check=True)
    shaders, assets, count = p.stdout.split()
    site = venv.resolve()
    assert site in Path(shaders).parents and site in Path(assets).parents, p.stdout
    # every shader and asset of the checkout is in the installed copy (the README's pictures aside)
    for folder, there in (("shaders", Path(shaders)), ("assets", Path(assets))):
        here = {f.relative_to(ROOT / folder).as_posix() for f in (ROOT / folder).rglob("*") if f.is_file()
                and not any(f.is_relative_to(ROOT / x) for x in NOT_SHIPPED) and "__pycache__" not in f.parts}
        shipped = {f.relative_to(there).as_posix() for f in there.rglob("*") if f.is_file()}
        assert here == shipped, f"{folder}: not shipped {sorted(here - shipped)}, extra {sorted(shipped - here)}"
    assert int(count) == len(list((ROOT / "assets" / "scenes").rglob("*.toml")))


def test_installed_d3d9gl_renders_like_the_checkout(installed):
    venv, work = installed
    assets = subprocess.run([str(venv / "bin" / "python"), "-c", "import app.resources as r; print(r.SCENE_DIR)"],
                            cwd=work, env=_clean_env(), capture_output=True, text=True, timeout=60,
                            check=True).stdout.strip()
    flags = ["--backend", "egl", "--device", "software", "-q"]
    p = subprocess.run([str(venv / "bin" / "d3d9gl"), "render", str(Path(assets) / SCENE), "-o", "installed.png",
                        *flags], cwd=work, env=_clean_env(), capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    here = subprocess.run([sys.executable, "-m", "app", "render", str(Path("assets") / "scenes" / SCENE), "-o",
                           str(work / "checkout.png"), *flags], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert here.returncode == 0, here.stderr
    a, b = read_png(work / "installed.png"), read_png(work / "checkout.png")
    assert a.shape == (480, 640, 4) and (a == b).all()
    assert len(set(map(tuple, a[::16, ::16, :3].reshape(-1, 3)))) > 50     # a lit terrain, not a cleared frame


DEVICE_PROGRAM = """
import numpy as np
import app.device
import d3d9gl
import d3d9gl.device as d3d9
from d3d9gl.device import *

assert d3d9 is app.device and d3d9.D3DError is app.device.D3DError and D3DLIGHT9 is app.device.D3DLIGHT9
assert d3d9gl.device is d3d9 and app.device.__spec__.name == "app.device"
with Device(8, 8, device="software") as device:
    device.SetRenderState(D3DRS_LIGHTING, FALSE)
    device.SetRenderState(D3DRS_CULLMODE, D3DCULL_NONE)
    device.SetFVF(D3DFVF_XYZ | D3DFVF_DIFFUSE)
    v = vertex_array(D3DFVF_XYZ | D3DFVF_DIFFUSE, 3)
    v["position"] = [(-1, -1, 0.5), (-1, 3, 0.5), (3, -1, 0.5)]
    v["diffuse"] = 0xFF204080
    device.Clear(0, None, D3DCLEAR_TARGET | D3DCLEAR_ZBUFFER, 0xFF000000, 1.0, 0)
    device.BeginScene()
    device.DrawPrimitiveUP(D3DPT_TRIANGLELIST, 1, v, v.itemsize)
    device.EndScene()
    image = device.Present()
    try:
        device.SetLight(0, D3DLIGHT9())
    except d3d9gl.device.D3DError as e:
        caught = type(e) is app.device.structs.D3DError
print(image[4, 4].tolist(), caught, d3d9gl.__version__)
"""


def test_installed_d3d9gl_device_imports_and_draws_from_outside_the_checkout(installed):
    """`import d3d9gl.device` in a student's own script (bug: only `app` was importable, and only with
    PYTHONPATH in the checkout). d3d9gl.X must be app.X itself, or D3DError would be two classes and an
    `except` of the one would miss the other."""
    venv, work = installed
    (work / "my_lab.py").write_text(DEVICE_PROGRAM)
    p = subprocess.run([str(venv / "bin" / "python"), "my_lab.py"], cwd=work, env=_clean_env(),
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    version = subprocess.run([sys.executable, "-c", "import app; print(app.__version__)"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.strip()
    assert p.stdout == f"[32, 64, 128, 255] True {version}\n"


def test_installed_d3d9gl_names_itself_in_help_and_errors(installed):
    # a wrong `python -m app` in the console script's messages would send users to a command they may not have
    venv, work = installed
    p = subprocess.run([str(venv / "bin" / "d3d9gl"), "render"], cwd=work, env=_clean_env(), capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2 and p.stderr.startswith("error: d3d9gl render: "), p.stderr
