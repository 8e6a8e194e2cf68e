"""The mutation check (tests/tools/mutations.py) stays alive: each mutation's first snippet is the code
as it reads today, found exactly once in app/ and shaders/. Without this, a refactor that rewrites a
line silently drops its mutation (issue 22 found ten of 65 matching nothing: the shader half was no
longer checked, and nothing said so)."""
from __future__ import annotations

import importlib.util
import sys

import pytest

from app.resources import ROOT

_spec = importlib.util.spec_from_file_location("mutations", ROOT / "tests" / "tools" / "mutations.py")
mutations = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("mutations", mutations)      # dataclasses look their module up there
_spec.loader.exec_module(mutations)
TEXTS = mutations.source_texts(ROOT)


@pytest.mark.parametrize("m", mutations.MUTATIONS, ids=lambda m: m.name)
def test_each_mutation_matches_the_code_exactly_once(m):
    """Catches a snippet that matches nothing (a stale mutation, never applied) or more than once (the
    runner cannot tell which to change)."""
    hits = {str(p.relative_to(ROOT)): t.count(m.find) for p, t in TEXTS.items() if m.find in t}
    assert sum(hits.values()) == 1, f"{m.name}: {m.find!r} found {hits or 'nowhere'}"
    assert m.replace != m.find


def test_mutation_names_are_unique_and_locate_picks_the_first_snippet():
    names = [m.name for m in mutations.MUTATIONS]
    assert len(names) == len(set(names))
    m = mutations.MUTATIONS[0]
    path, pair, total = mutations.locate(TEXTS, m)
    assert pair == (m.find, m.replace) and total == 1 and path.is_file()


def test_a_snippet_that_matches_nothing_is_not_located():
    """The runner's own rule, on a made-up mutation: nowhere (and twice) is refused, not applied."""
    ghost = mutations.Mutation("ghost", "this text is in no source file", "x", "none")
    assert mutations.locate(TEXTS, ghost) == (None, None, 0)
    twice = mutations.Mutation("twice", "import", "x", "none")
    path, pair, total = mutations.locate(TEXTS, twice)
    assert path is None and pair is None and total > 1
