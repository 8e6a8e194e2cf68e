"""docs/cli.md documents every command and every flag the parser has: a command or flag added to
app/cli/ without its line in the docs fails here (the list is taken from the parser itself, not from a
copy of it)."""
from __future__ import annotations

import re

import pytest

from app.cli.parser import build_parser
from app.resources import ROOT

DOC = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
SHARED = DOC[DOC.index("## Flags that several commands share"):DOC.index("## The commands")]


def commands() -> dict:
    """{command: its argparse parser}, from the parser itself."""
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    return dict(sub.choices)


def section(name: str, doc: str = DOC) -> str:
    """The '### `NAME ...`' section of the page, up to the next heading."""
    m = re.search(r"^### `" + re.escape(name) + r"\b[^\n]*\n.*?(?=^#|\Z)", doc, re.M | re.S)
    assert m, f"docs/cli.md has no '### `{name} ...`' section"
    return m.group(0)


def named(flag: str, text: str) -> bool:
    return re.search(r"(?<![\w-])" + re.escape(flag) + r"(?![\w-])", text) is not None


def undocumented(name: str, parser, text: str, shared: str) -> list:
    """The flags of `parser` that neither its section nor a row of the shared table naming it gives."""
    rows = [ln for ln in shared.splitlines() if re.search(rf"(?<![\w-]){name}(?![\w-])", ln)]
    missing = []
    for action in parser._actions:
        flags = action.option_strings
        if not flags or "--help" in flags:
            continue
        if not any(named(f, text) or any(named(f, r) for r in rows) for f in flags):
            missing.append(max(flags, key=len))
    return missing


@pytest.mark.parametrize("name", sorted(commands()))
def test_every_command_and_its_flags_are_documented(name):
    missing = undocumented(name, commands()[name], section(name), SHARED)
    assert not missing, f"docs/cli.md: `{name}` does not document {', '.join(missing)}"


def test_a_flag_left_out_of_the_page_is_found():
    render = commands()["render"]
    text = section("render").replace("`--upload`", "").replace("--upload", "")
    shared = "\n".join(ln for ln in SHARED.splitlines() if "--upload" not in ln)
    assert undocumented("render", render, text, shared) == ["--upload"]
    with pytest.raises(AssertionError, match="no '### `web"):
        section("web", "### `render SCENE`\n")
