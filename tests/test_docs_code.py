"""Every Python code block of README.md and docs/*.md runs as shown: a complete program, in a fresh
interpreter, in an empty folder, with `d3d9gl` importable as `pip install .` makes it (bug caught: an
example that lost an import, calls an API that changed, or only ran pasted after another block).

A block that must not run here (it needs a display, or is a fragment on purpose) says so on the line
before its opening fence, with the reason:

    <!-- no-run: needs a display -->

Blank lines may sit between the marker and the fence; nothing else may.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from app.resources import ROOT

FENCE = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
NO_RUN = re.compile(r"<!--\s*no-run\b[^>]*-->\s*\Z")


def documents() -> list:
    docs = ROOT / "docs"
    return [ROOT / "README.md"] + (sorted(docs.glob("*.md")) if docs.is_dir() else [])


def blocks(text: str) -> list:
    """(line number, code, runs) of each ```python block of `text`."""
    out = []
    for m in FENCE.finditer(text):
        before = text[:m.start()]
        out.append((before.count("\n") + 1, m.group(1), not NO_RUN.search(before)))
    return out


BLOCKS = [(path, line, code) for path in documents() for line, code, runs in blocks(path.read_text("utf-8"))
          if runs]


def test_the_block_finder_sees_fences_and_markers():
    text = ("x\n```python\nprint(1)\n```\n<!-- no-run: needs a display -->\n\n```python\nopen_window()\n```\n"
            "```sh\nls\n```\n<!-- no-run -->\nprose\n```python\nprint(2)\n```\n")
    assert blocks(text) == [(2, "print(1)\n", True), (7, "open_window()\n", False), (15, "print(2)\n", True)]


def test_the_readme_has_blocks_that_run():
    assert any(path.name == "README.md" for path, _, _ in BLOCKS)


@pytest.mark.parametrize("path, line, code", BLOCKS,
                         ids=[f"{p.relative_to(ROOT).as_posix()}:{n}" for p, n, _ in BLOCKS])
def test_code_block_runs_as_shown(path, line, code, tmp_path, d3d9gl_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = os.pathsep.join([str(d3d9gl_path), str(ROOT)])
    (tmp_path / "block.py").write_text(code, encoding="utf-8")
    p = subprocess.run([sys.executable, "block.py"], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    where = f"{path.relative_to(ROOT).as_posix()}:{line}"
    assert p.returncode == 0, f"the block at {where} failed (exit {p.returncode}):\n{p.stderr[-3000:]}"
