"""Citations resolve inside the repository (issue 28 item 7): every ``name.md Sec. N`` in the
code, tests, benches and docs names a file of ``docs/`` with a heading numbered N, every
``docs/name.md`` exists, and every erratum or row tag (``model.md D13``) is in its file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = {p.stem: p.read_text() for p in (ROOT / "docs").glob("*.md")}
SECTION = re.compile(r"([\w-]+)\.md,? Secs?\. ?(\d+)")
FILE = re.compile(r"docs/([\w-]+)\.md")
TAG = re.compile(r"([\w-]+)\.md,? ([A-Z]\d+)\b")


def _sources() -> list[Path]:
    found = [ROOT / "README.md"]
    for folder in ("tethermodel", "app", "tests", "bench", "docs", "scripts"):
        found += [p for p in sorted((ROOT / folder).rglob("*")) if p.suffix in (".py", ".md")]
    return [p for p in found if p != Path(__file__).resolve()]  # (its cases below do not)


def broken(text: str) -> list[str]:
    """The citations of ``text`` that do not resolve in docs/."""
    text = re.sub(r"\s+", " ", text)  # (a citation may wrap, as may a comment's '#')
    text = re.sub(r"\s*# ", " ", text)
    bad = []
    for name, sec in SECTION.findall(text):
        if name in DOCS and not re.search(rf"^#+ {sec}[. ]", DOCS[name], re.M):
            bad.append(f"{name}.md Sec. {sec}: no such section")
        elif name not in DOCS:
            bad.append(f"{name}.md Sec. {sec}: no docs/{name}.md")
    bad += [f"docs/{name}.md: no such file" for name in FILE.findall(text) if name not in DOCS]
    bad += [f"{name}.md {tag}: not in the file" for name, tag in TAG.findall(text)
            if name in DOCS and not re.search(rf"(^|\W){tag}\W", DOCS[name])]
    return bad


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_citation_resolves_inside_the_repository(path):
    bad = broken(path.read_text())
    assert not bad, "\n".join(bad)


def test_the_check_finds_a_citation_that_does_not_resolve():
    assert broken("see lumped.md Sec. 4 and docs/model.md") == []
    assert len(broken("(lumped.md Sec. 99)")) == 1
    assert len(broken("docs/nowhere.md")) == 1
    assert len(broken("nowhere.md Sec. 1")) == 1
    assert len(broken("model.md D99")) == 1
    assert broken("model.md D13") == []
