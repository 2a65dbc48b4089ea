"""Every "docs/method.md section N" in shipped text names a section docs/method.md has, and no shipped
file cites a document users do not have.

Shipped text is every file under lfhcp_data/ with a suffix of .py, .toml, .json, .js, .html or .md,
plus README.md, CONTRIBUTING.md and docs/. A citation is "method.md" followed by "section N",
"sections N and M" (also "N, M", "N & M", "N-M"), or "section N.M"; line breaks, comment markers
and Markdown link syntax may sit between the words. "## N." headings of docs/method.md define
sections, "### N.M" headings subsections.
"""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SHIPPED_SUFFIXES = frozenset({".py", ".toml", ".json", ".js", ".html", ".md"})

_GAP = r"[\s#*/\"'`\])(]*"  # what may sit between the words: wraps, comment markers, quotes, link syntax
_NUMBER = r"\d+(?:\.\d+)?"
CITATION = re.compile(
    rf"method\.md(?:'s)?{_GAP}sections?{_GAP}(?P<refs>{_NUMBER}(?:{_GAP}(?:,|and|&|-|–){_GAP}{_NUMBER})*)",
    re.IGNORECASE,
)
SECTION = re.compile(r"^## (\d+)\. \S", re.MULTILINE)
SUBSECTION = re.compile(r"^### (\d+\.\d+)\.? \S", re.MULTILINE)
FORBIDDEN = ("METHOD.md", "../shared")  # the team's brief and folder: no user has them


def shipped_files(repo: Path) -> list[Path]:
    """The files whose text users see: lfhcp_data/ sources and data, README.md, CONTRIBUTING.md, docs/."""
    package = [
        p
        for p in (repo / "lfhcp_data").rglob("*")
        if p.is_file() and p.suffix in SHIPPED_SUFFIXES and "__pycache__" not in p.parts
    ]
    pages = [repo / name for name in ("README.md", "CONTRIBUTING.md") if (repo / name).is_file()]
    docs = [p for p in (repo / "docs").rglob("*") if p.is_file() and p.suffix in SHIPPED_SUFFIXES]
    return sorted(package + pages + docs)


def method_sections(method: Path) -> set[str]:
    """The section numbers docs/method.md defines: "3" for "## 3. ...", "3.2" for "### 3.2 ..."."""
    text = method.read_text(encoding="utf-8")
    return set(SECTION.findall(text)) | set(SUBSECTION.findall(text))


def cited_sections(refs: str) -> list[str]:
    """The section numbers of one citation's tail: "7 and 9" -> 7, 9; "2-4" -> 2, 3, 4; "8.2" -> 8.2."""
    numbers = re.findall(_NUMBER, refs)
    if len(numbers) == 2 and re.search(r"\d\s*[-–]\s*\d", refs) and "." not in refs:
        first, last = int(numbers[0]), int(numbers[1])
        return [str(n) for n in range(first, last + 1)]
    return numbers


def citations(text: str) -> list[tuple[int, str]]:
    """(line number, section number) of every citation of docs/method.md in text."""
    found = []
    for match in CITATION.finditer(text):
        line = text.count("\n", 0, match.start()) + 1
        found.extend((line, number) for number in cited_sections(match.group("refs")))
    return found


def bad_citations(repo: Path) -> list[str]:
    """One message per citation in shipped text of a section docs/method.md does not have."""
    sections = method_sections(repo / "docs" / "method.md")
    problems = []
    for path in shipped_files(repo):
        for line, number in citations(path.read_text(encoding="utf-8", errors="replace")):
            if number not in sections:
                problems.append(f"{path.relative_to(repo)}:{line}: docs/method.md has no section {number}")
    return problems


def forbidden_mentions(repo: Path) -> list[str]:
    """One message per shipped file line that names the team's brief or its folder."""
    problems = []
    for path in shipped_files(repo):
        for line, text in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), start=1):
            problems.extend(
                f"{path.relative_to(repo)}:{line}: mentions {word}" for word in FORBIDDEN if word in text
            )
    return problems


def test_method_has_its_twelve_sections_in_order():
    numbers = [int(n) for n in SECTION.findall((REPO / "docs" / "method.md").read_text(encoding="utf-8"))]
    assert numbers == list(range(1, 13))


def test_every_citation_names_a_section_of_method_md():
    assert bad_citations(REPO) == []


def test_the_citations_are_found():
    # the code cites docs/method.md in some sixty places; finding none would mean the pattern broke
    found = [
        c
        for path in shipped_files(REPO)
        for c in citations(path.read_text(encoding="utf-8", errors="replace"))
    ]
    assert len(found) >= 30
    assert {n for _, n in found} >= {"2", "3", "4", "5", "6", "7", "8", "9", "10", "11"}


def test_no_shipped_file_names_the_brief():
    assert forbidden_mentions(REPO) == []


def test_the_checker_finds_bad_citations(tmp_path: Path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "method.md").write_text("# Method\n\n## 1. One\n\n### 1.2 A part\n\n## 2. Two\n")
    (tmp_path / "lfhcp_data" / "pipelines").mkdir(parents=True)
    (tmp_path / "lfhcp_data" / "module.py").write_text(
        '"""Good: docs/method.md section 1 and docs/method.md section 1.2.\n\n'
        "Bad: docs/method.md section 3, docs/method.md sections 2 and 4, docs/method.md section 1.5.\n"
        '"""\n'
        "# wrapped: see docs/method.md\n# section 7\n"
    )
    (tmp_path / "lfhcp_data" / "pipelines" / "p.toml").write_text(
        "# docs/method.md sections 1-2 fine, METHOD.md section 1 forbidden\n"
    )
    (tmp_path / "lfhcp_data" / "notes.txt").write_text("docs/method.md section 99 (not a shipped suffix)\n")
    (tmp_path / "README.md").write_text("See [method.md](docs/method.md) section 9 and ../shared/data.\n")
    problems = bad_citations(tmp_path)
    assert sorted(p.rsplit(" ", 1)[1] for p in problems) == ["1.5", "3", "4", "7", "9"], problems
    assert any(p.startswith("lfhcp_data/module.py:5:") for p in problems), (
        problems
    )  # the wrapped one, on its first line
    mentions = forbidden_mentions(tmp_path)
    assert sorted(m.rsplit(" ", 1)[1] for m in mentions) == ["../shared", "METHOD.md"], mentions


def test_citation_forms():
    assert cited_sections("7 and 9") == ["7", "9"]
    assert cited_sections("2-4") == ["2", "3", "4"]
    assert cited_sections("8.2") == ["8.2"]
    assert [n for _, n in citations("docs/method.md section 8's ceil count")] == ["8"]
    assert citations("docs/method.md's 72 x 19 grid") == []
