"""Every document the repository cites is in the repository, and every cited section exists.

Scans the .py, .md, .yaml/.yml and .json files of the repository (not .git, .venv, build
output or caches) and checks:

* each cited ``name.md`` (``docs/fusion.md``, ``README.md``, ``../x/y.md``) names a file of the
  repository: a path relative to the root or to the citing file, or a bare name found in
  ``docs/``, the root or the citing file's directory;
* each ``docs/<name>.md §a, §b`` chain names sections that exist in that document: a numbered
  heading (``## 4.``, ``### 4.2``) or item n of a numbered list directly under heading N
  (``§7.15``, ``§2.12``);
* each ``docs/<name>.md, "Heading"`` names a heading of that document;
* nothing points at the lab's shared folder (``shared/docs``, ``shared/data``);
* a bare ``§n`` inside docs/protocol.md, docs/fusion.md or docs/paper.md is a section of that
  page; in navfusion and cli code (and their tests) it must name its document; in any other
  code (the driver, the mock, their tests) and in the driver and mock docs it is a section of
  docs/protocol.md, as docs/protocol.md says.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SUFFIXES = {".py", ".md", ".yaml", ".yml", ".json"}
SKIP_DIRS = {".git", ".venv", "venv", "build", "dist", "__pycache__", ".pytest_cache",
             ".ruff_cache", ".mypy_cache", ".hypothesis", "node_modules", ".tox"}

PROTOCOL_DOCS = ("docs/driver.md", "docs/mock.md", "docs/wire-capture.md")
"""Documents whose bare § mean sections of docs/protocol.md (as do those of any .py file
outside NAMED_ONLY: the driver, the mock and their tests)."""

NAMED_ONLY = ("navfusion/", "cli/", "tests/navfusion/", "tests/mission/", "tests/cli/")
"""Code where a bare § would be ambiguous (protocol, fusion design or paper): name the page."""

SELF_CONTEXT = ("docs/protocol.md", "docs/fusion.md", "docs/paper.md")
"""Documents whose bare § refer to their own sections."""

_URL = re.compile(r"[a-z][a-z0-9+.-]*://\S+", re.IGNORECASE)
_MD_NAME = re.compile(r"(?<![\w.\-/])((?:\.{1,2}/)*(?:[\w.\-]+/)*[\w\-][\w.\-]*\.md)(?![\w.])")
_SEC = r"§(\d+(?:\.\d+)?)"
_CHAIN = re.compile(rf"(docs/[\w\-]+\.md)((?:(?:\s*,\s*|\s+and\s+|\s+){_SEC})+)")
_QUOTED = re.compile(r'(docs/[\w\-]+\.md),\s+"([^"]+)"')
_BARE = re.compile(_SEC)
_SHARED = re.compile(r"(?<![\w/])(?:\.\./)*shared/(?:docs|data)\b")
_HEADING = re.compile(r"^(#{1,6})\s+(.*)$")
_HEADING_NUM = re.compile(r"^(\d+(?:\.\d+)*)\.?(?:\s|$)")
_ITEM = re.compile(r"^(\d+)\.\s")
_NAMED_BEFORE = re.compile(r"(?:\b(?:seed|paper|Seed|Paper)|\.md)\s*$")


def _files() -> list[Path]:
    out = []
    for p in ROOT.rglob("*"):
        if p.suffix not in SUFFIXES or not p.is_file():
            continue
        rel = p.relative_to(ROOT).parts
        if any(part in SKIP_DIRS or part.endswith(".egg-info") for part in rel[:-1]):
            continue
        out.append(p)
    return sorted(out)


def _line(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


@cache
def _structure(doc: str) -> tuple[frozenset[str], tuple[str, ...]]:
    """(section numbers, heading texts) of docs/<name>.md: numbered headings and list items."""
    path = ROOT / doc
    numbers: set[str] = set()
    headings: list[str] = []
    current: str | None = None
    in_code = False
    for raw in path.read_text(encoding="utf-8").splitlines():
        if raw.startswith("```"):
            in_code = not in_code
            continue
        if in_code:
            continue
        m = _HEADING.match(raw)
        if m:
            title = m.group(2).strip()
            headings.append(title)
            n = _HEADING_NUM.match(title)
            current = n.group(1) if n else None
            if current:
                numbers.add(current)
            continue
        item = _ITEM.match(raw)
        if item and current:
            numbers.add(f"{current}.{item.group(1)}")
    return frozenset(numbers), tuple(headings)


def _resolves(name: str, citing: Path) -> bool:
    candidates = [ROOT / name, citing.parent / name]
    if "/" not in name:
        candidates += [ROOT / "docs" / name]
    for c in candidates:
        c = c.resolve()
        if c.is_file() and (c == ROOT or ROOT in c.parents):
            return True
    return False


def check_text(rel: str, text: str) -> list[str]:
    """The problems of one file's text; ``rel`` is its path relative to the repository root."""
    citing = ROOT / rel
    text = _URL.sub(lambda m: " " * len(m.group(0)), text)
    problems: list[str] = []
    for m in _MD_NAME.finditer(text):
        if not _resolves(m.group(1), citing):
            problems.append(f"{rel}:{_line(text, m.start())}: cites {m.group(1)}, which is "
                            "not in the repository (cite a page of docs/)")
    for m in _SHARED.finditer(text):
        problems.append(f"{rel}:{_line(text, m.start())}: points at the lab's shared folder, "
                        "outside the repository")
    covered: list[tuple[int, int]] = []
    for m in _CHAIN.finditer(text):
        doc = m.group(1)
        covered.append((m.start(2), m.end(2)))
        if not (ROOT / doc).is_file():
            continue  # reported above
        numbers, _ = _structure(doc)
        for s in _BARE.finditer(m.group(2)):
            if s.group(1) not in numbers:
                problems.append(f"{rel}:{_line(text, m.start())}: {doc} has no §{s.group(1)}")
    for m in _QUOTED.finditer(text):
        doc, title = m.group(1), " ".join(m.group(2).split())
        if (ROOT / doc).is_file():
            _, headings = _structure(doc)
            if not any(title.lower() in h.lower() for h in headings):
                problems.append(f'{rel}:{_line(text, m.start())}: {doc} has no heading "{title}"')
    if rel in SELF_CONTEXT:
        target: str | None = rel
    elif rel.endswith(".py") and rel.startswith(NAMED_ONLY):
        target = None
    elif rel.endswith(".py") or rel in PROTOCOL_DOCS:
        target = "docs/protocol.md"
    else:
        return problems
    for s in _BARE.finditer(text):
        if any(a <= s.start() < b for a, b in covered):
            continue
        if _NAMED_BEFORE.search(text[max(0, s.start() - 12):s.start()]):
            continue  # "seed §4.2", "paper §2.5": the paper's own numbering
        where = f"{rel}:{_line(text, s.start())}"
        if target is None:
            problems.append(f"{where}: bare §{s.group(1)}: say which document "
                            "(docs/protocol.md §n, docs/fusion.md §n, docs/paper.md §n)")
        elif s.group(1) not in _structure(target)[0]:
            problems.append(f"{where}: §{s.group(1)} is not a section of {target}")
    return problems


def _problems() -> list[str]:
    problems: list[str] = []
    for path in _files():
        rel = path.relative_to(ROOT).as_posix()
        if rel == "tests/test_doc_citations.py":
            continue  # this file's docstring and cases show the forms it checks
        problems += check_text(rel, path.read_text(encoding="utf-8", errors="replace"))
    return problems


def test_the_checker_reads_the_documents_it_checks() -> None:
    """Guard against a checker that passes because it parses nothing."""
    protocol, _ = _structure("docs/protocol.md")
    fusion, fusion_headings = _structure("docs/fusion.md")
    assert {"1.2", "2.3", "6.4", "7.15"} <= protocol
    assert {"2.12", "3.1", "12"} <= fusion
    assert "99.9" not in protocol
    assert any("Covariance laws" in h for h in fusion_headings)
    assert len(_files()) > 50


@pytest.mark.parametrize(
    ("rel", "snippet", "ok"),
    [
        ("navfusion/x.py", "see docs/protocol.md §1.2, §7.15 and docs/fusion.md §2.12", True),
        ("navfusion/x.py", "see docs/protocol.md §7.99", False),
        ("navfusion/x.py", "see docs/nowhere.md", False),
        ("navfusion/x.py", "see " + "pioneer-protocol" + ".md §6", False),  # a page not in docs/
        ("p2dx/x.py", "JSON lines as in ``shared/data/captures/``", False),
        ("navfusion/x.py", "the seed's law (§4.2)", False),
        ("navfusion/x.py", "seed §4.2 and https://example.org/README.md", True),
        ("p2dx/x.py", "checksum (§1.2)", True),
        ("p2dx/x.py", "checksum (§1.9)", False),
        ("tests/somewhere/x.py", "checksum (§1.2)", True),
        ("cli/x.py", "checksum (§1.2)", False),
        ("docs/fusion.md", "as in §2.13 and paper §4.2", True),
        ("docs/fusion.md", "as in §2.99", False),
        ("docs/x.md", 'see docs/design.md, "Telemetry"', True),
        ("docs/x.md", 'see docs/design.md, "No such heading"', False),
    ],
)
def test_the_checker_flags_what_it_should(rel: str, snippet: str, ok: bool) -> None:
    """The rules on one synthetic text: a bad citation is reported, a good one is not."""
    problems = check_text(rel, snippet)
    assert (problems == []) is ok, problems


def test_every_cited_document_and_section_exists() -> None:
    problems = _problems()
    assert not problems, "\n".join(problems)
