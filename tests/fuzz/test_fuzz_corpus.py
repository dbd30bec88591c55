"""Every input that ever failed a fuzz target (tests/data/fuzz/TARGET/) keeps its contract."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.fuzz.targets import TARGETS

CORPUS = Path(__file__).resolve().parents[1] / "data" / "fuzz"
CASES = sorted(p for p in CORPUS.glob("*/*") if p.is_file() and p.suffix != ".md")


def test_the_corpus_has_the_issue_cases_and_only_known_targets():
    folders = {p.parent.name for p in CASES}
    assert folders <= set(TARGETS)
    assert {"mission", "world", "world-in-mission"} <= folders
    assert len(CASES) >= 20


@pytest.mark.timeout(30)
@pytest.mark.parametrize("path", CASES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_corpus_case_keeps_its_contract(path):
    TARGETS[path.parent.name](path.read_bytes())
