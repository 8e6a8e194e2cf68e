"""Every link and repository path in the tracked files is true, and none points outside the checkout.

A clone must explain itself: a Markdown link to a file that moved, a comment naming a module that was
renamed, or a pointer to a folder beside the repository (dead in every clone and on GitHub) is caught
here. Checked in every tracked text file: relative Markdown links (and their #anchors, as GitHub makes
them from headings), repository paths (app/..., shaders/..., tests/..., assets/..., docs/...) and dotted
module names (app.x.y) wherever they are written: comments, docstrings, shader headers, docs.
"""
from __future__ import annotations

import importlib
import re
import subprocess
from functools import lru_cache
from pathlib import Path

import pytest

from app.resources import ROOT

# Spelled in two parts so that this file does not itself name the folder beside the checkout.
OUTSIDE = "../" + "shared"
TOP = ("app", "shaders", "tests", "assets", "docs", ".ci", ".github")
# Paths of an installed copy (pip install .), not of the repository: pyproject.toml maps shaders/ and
# assets/ into the package there.
INSTALLED = ("app/shaders", "app/assets", "app.shaders", "app.assets")

PATH = re.compile(r"(?<![\w./-])((?:%s)/[\w./*<>{}-]*)" % "|".join(re.escape(t) for t in TOP))
MODULE = re.compile(r"(?<![\w./-])(app(?:\.[A-Za-z_]\w*)+)")
LINK = re.compile(r"(?<!!)\[[^\]\n]*\]\(([^)\s]+)\)|!\[[^\]\n]*\]\(([^)\s]+)\)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$", re.M)
FENCE = re.compile(r"^```.*?^```", re.M | re.S)


def tracked() -> list:
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT, capture_output=True, check=True).stdout
        files = [ROOT / p for p in out.decode().split("\0") if p]
    except (OSError, subprocess.CalledProcessError):      # not a git checkout: the source folders
        files = [p for t in TOP for p in (ROOT / t).rglob("*") if "__pycache__" not in p.parts]
        files += [p for p in ROOT.iterdir() if p.is_file() and not p.name.startswith(".")]
    return [p for p in files if p.is_file() and text_of(p) is not None]


@lru_cache(maxsize=None)
def text_of(path: Path):
    data = path.read_bytes()
    if b"\0" in data[:4096]:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


FILES = tracked()
MARKDOWN = [p for p in FILES if p.suffix == ".md"]
THIS = Path(__file__).resolve()


def rel(p: Path) -> str:
    return p.relative_to(ROOT).as_posix()


def exists(path: str) -> bool:
    """A repository path as written in prose: a placeholder (<name>, {name}) stands for any part of a
    path below it, a glob (*) for what glob means; a module may be named without its .py; a trailing
    full stop or comma belongs to the sentence, and text from a lone '>' on closes a placeholder
    opened before the path ('<path below assets/scenes>.png')."""
    if ">" in path and "<" not in path.split(">")[0]:
        path = path.split(">")[0]
    path = path.rstrip(".,:;")
    if re.search(r"[<{*]", path):
        head = re.split(r"[<{*]", path, 1)[0]
        folder, _, stem = head.rpartition("/")
        tail = re.sub(r"<[^>]*>?|\{[^}]*\}?", "\0", path[len(head):])
        folder = ROOT / folder
        if not folder.is_dir():
            return False
        if "\0" in tail:           # a placeholder: any file below, whose name ends as written
            end = tail.rpartition("\0")[2]
            return any(p.is_file() and p.as_posix().endswith(end) for p in folder.rglob(stem + "*"))
        return any(folder.glob(stem + tail))
    p = ROOT / path
    return p.exists() or (ROOT / (path + ".py")).is_file()


def module_exists(name: str) -> bool:
    """app.x.y names a module, or a module and a name defined in it (app.cli.main)."""
    name = name.rstrip(".")
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        mod = ".".join(parts[:i])
        spec_path = ROOT / Path(*parts[:i])
        if spec_path.with_suffix(".py").is_file() or (spec_path / "__init__.py").is_file():
            obj = importlib.import_module(mod)
            for attr in parts[i:]:
                if not hasattr(obj, attr):
                    return False
                obj = getattr(obj, attr)
            return True
    return False


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: markup dropped, lower case, punctuation removed, spaces to '-'."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    text = re.sub(r"[`*_]", "", text).strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


@lru_cache(maxsize=None)
def anchors(path: Path) -> set:
    text = FENCE.sub("", text_of(path))
    seen, out = {}, set()
    for _, title in HEADING.findall(text):
        s = slug(title)
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}-{n}")
    return out


@pytest.mark.parametrize("path", FILES, ids=rel)
def test_no_path_outside_the_repository(path):
    if path.resolve() == THIS:
        return
    lines = [f"{rel(path)}:{i}" for i, line in enumerate(text_of(path).splitlines(), 1) if OUTSIDE in line]
    assert not lines, f"names a folder outside the repository (dead in every clone): {', '.join(lines)}"


@pytest.mark.parametrize("path", FILES, ids=rel)
def test_every_repository_path_named_exists(path):
    if path.resolve() == THIS:          # its own examples name missing paths on purpose
        return
    text = text_of(path)
    bad = []
    for i, line in enumerate(text.splitlines(), 1):
        for m in PATH.finditer(line):
            p = m.group(1)
            if p.startswith(INSTALLED) or p.rstrip(".,:;") in TOP:
                continue
            if not exists(p):
                bad.append(f"{rel(path)}:{i}: {p}")
        for m in MODULE.finditer(line):
            name = m.group(1)
            if name.startswith(INSTALLED) or name.rstrip(".").split(".")[-1].isupper():
                continue            # the installed copy's data packages; app.exercises.NAME is a placeholder
            if not module_exists(name):
                bad.append(f"{rel(path)}:{i}: {name}")
    assert not bad, "names a path or module that does not exist:\n" + "\n".join(bad)


@pytest.mark.parametrize("path", MARKDOWN, ids=rel)
def test_every_relative_markdown_link_resolves(path):
    text = FENCE.sub("", text_of(path))
    bad = []
    for m in LINK.finditer(text):
        target = m.group(1) or m.group(2)
        if re.match(r"[a-z][a-z0-9+.-]*:", target):       # https:, mailto:
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path.resolve()
        if not dest.exists() or ROOT.resolve() not in (dest, *dest.parents):
            bad.append(f"{target}: no such file in the repository")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{target}: {rel(dest)} has no heading with the anchor #{anchor}")
    assert not bad, f"{rel(path)}: dead links:\n" + "\n".join(bad)


def test_the_checks_catch_what_they_are_for(tmp_path):
    """The matchers themselves: a moved file, a renamed module, a dead anchor and placeholders."""
    assert exists("app/gl/variants.py") and not exists("app/variants.py")
    assert exists("assets/scenes/lab/blocks_<shade>.toml") and not exists("assets/scenes/lighting/<x>.toml")
    assert exists("app/scene/reader") and exists("app/gl/renderer.py.")
    assert module_exists("app.cli.main") and not module_exists("app.geometry.frame_draws")
    assert [m.group(1) for m in PATH.finditer("see `app/gl/variants.py`, tests/gl/.")] == \
        ["app/gl/variants.py", "tests/gl/."]
    assert not list(PATH.finditer("ROOT / 'app' and x/app/y"))
    assert slug("Speed against error (`bench`)") == "speed-against-error-bench"
    assert slug("Tolerance policy: 1 LSB") == "tolerance-policy-1-lsb"
    assert [LINK.search(s).group(1) or LINK.search(s).group(2) for s in ("[a](b.md#c)", "![p](x.png)")] == \
        ["b.md#c", "x.png"]
