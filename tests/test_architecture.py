"""The house rules of app/, checked on the source: imports only point down the pipeline, no module
imports another module's private names, and the model and the renderers keep to their side of TOML
and GL. Every import counts, including the ones inside functions."""
from __future__ import annotations

import ast

import pytest

from app.resources import ROOT

APP = ROOT / "app"

# Pipeline stages, lowest first. A module may import its own stage and any lower one; stages of the
# same rank are siblings and may not import each other (the reference checks GL, so it must not use it).
# plan decides, without GL, what gl then does and diagnostics prints. web is a back end like gl (a scene
# in, a page out) that packs what gl packs and the lab's states, so it sits above both and below the
# commands.
RANK = {"files": 0, "resources": 0, "args": 0, "d3d": 1, "scene": 2, "plan": 3, "gl": 4, "reference": 4,
        "compare": 5, "diagnostics": 5, "bench": 6, "lab": 6, "device": 6, "web": 7, "cli": 8, "exercises": 8,
        "__main__": 9, "d3d9gl": 10,     # the public import name: d3d9gl.X is app.X, whatever X is
        "__init__": 0}   # app/__init__.py holds only the version


def stage(module: str) -> str:
    """'app.scene.model' -> 'scene'; 'app' -> '__init__'."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def module_name(path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path):
    """(imported module, [names], line) for every import in the file, relative ones resolved."""
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, [], node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            yield target, [a.name for a in node.names], node.lineno


SOURCES = sorted(APP.rglob("*.py"))


def test_every_stage_is_ranked():
    stages = {stage(module_name(p)) for p in SOURCES}
    assert stages <= set(RANK), f"give these packages a rank: {sorted(stages - set(RANK))}"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.relative_to(APP).as_posix())
def test_imports_point_down_the_pipeline(path):
    own = stage(module_name(path))
    for target, names, line in imports(path):
        if target != "app" and not target.startswith("app."):
            continue
        candidates = [target] if target != "app" else [
            f"app.{n}" if (APP / n).is_dir() or (APP / f"{n}.py").is_file() else "app" for n in names]
        for t in candidates:
            other = stage(t)
            if other == own:
                continue
            assert RANK[other] < RANK[own], (f"{path.relative_to(ROOT)}:{line} imports {t}: {own} may only "
                                             f"import stages below it (rank {RANK[own]}, {other} has "
                                             f"{RANK[other]})")


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.relative_to(APP).as_posix())
def test_no_private_names_from_other_modules(path):
    for target, names, line in imports(path):
        if not target.startswith("app"):
            continue
        private = [n for n in names if n.startswith("_") and not n.startswith("__")]
        assert not private, f"{path.relative_to(ROOT)}:{line} imports private {private} from {target}"


def imported_roots(folder) -> set:
    return {t.split(".")[0] for p in (APP / folder).rglob("*.py") for t, _, _ in imports(p)}


def test_renderers_know_nothing_of_toml():
    for folder in ("gl", "reference", "d3d"):
        assert not {"tomllib", "tomli", "tomli_w"} & imported_roots(folder), folder


def test_model_and_reference_know_nothing_of_gl():
    gl_libs = {"moderngl", "glcontext", "glfw", "OpenGL"}
    for folder in ("d3d", "scene", "reference", "compare", "diagnostics"):
        assert not gl_libs & imported_roots(folder), folder


def test_only_the_reader_parses_toml():
    users = {p.name for p in (APP / "scene").rglob("*.py")
             if "tomllib" in {t.split(".")[0] for t, _, _ in imports(p)}}
    assert users == {"reader.py"}


def app_imports(folder) -> set:
    """The app stages the modules of app/<folder> import."""
    return {stage(t) for p in (APP / folder).rglob("*.py") for t, _, _ in imports(p)
            if t == "app" or t.startswith("app.")}


def test_the_reference_is_independent_of_the_planning_stage():
    """The reference checks what GL draws, so it takes none of the plan's decisions either (a light the
    plan wrongly culls must still light the reference's frame)."""
    assert "plan" not in app_imports("reference")


def test_diagnostics_know_no_gl_stage():
    """explain and the caveats print what the planning stage decides (variant keys, reach, the glLight
    mapping), never what the GL stage does: diagnostics imports no app.gl."""
    assert "gl" not in app_imports("diagnostics")


def test_the_device_checks_its_calls_by_the_rules_not_through_the_loader():
    """Issue 22: the device used to turn a D3DLIGHT9 into a TOML-shaped dict for the loader's parsers and
    rewrite the loader's key strings into its own names. Both front ends now ask app.d3d.rules with typed
    values; the device imports neither the TOML reader nor the section parsers."""
    loader = {"app.scene.reader", "app.scene.sections"}
    for p in (APP / "device").rglob("*.py"):
        used = {t for t, _, _ in imports(p)} | {f"{t}.{n}" for t, names, _ in imports(p) for n in names}
        assert not loader & used, f"{p.relative_to(ROOT)} imports {sorted(loader & used)}"
