"""Every relative link and image in the user's pages points at a file of the repository, and every
``#anchor`` at a heading of the page it names.

The pages are README.md, CONTRIBUTING.md and docs/**/*.md. External links (any ``scheme:``, such as
http, https or mailto) are skipped; links inside fenced code blocks and inline code are not links.
Anchors are checked against GitHub's heading ids (lower case, punctuation dropped, spaces to hyphens,
``-1``, ``-2`` ... for repeats) and explicit ``<a id="...">`` / ``name`` targets.
"""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

import pytest

REPO = Path(__file__).resolve().parents[2]

FENCE = re.compile(r"^\s{0,3}(`{3,}|~{3,})")
INLINE_CODE = re.compile(r"(`+)(?:(?!\1).)+?\1")
INLINE_LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*(<[^>]*>|[^)\s]+)(?:\s+(?:\"[^\"]*\"|'[^']*'))?\s*\)")
REFERENCE_DEFINITION = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*(<[^>]*>|\S+)")
HTML_LINK = re.compile(r"<(?:a|img)\b[^>]*?\b(?:href|src)\s*=\s*[\"']([^\"']+)[\"']", re.IGNORECASE)
HTML_ANCHOR = re.compile(r"<a\b[^>]*?\b(?:id|name)\s*=\s*[\"']([^\"']+)[\"']", re.IGNORECASE)
HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def pages(repo: Path) -> list[Path]:
    """The Markdown pages whose links are checked: README.md, CONTRIBUTING.md and docs/**/*.md."""
    found = [repo / name for name in ("README.md", "CONTRIBUTING.md") if (repo / name).is_file()]
    return found + sorted((repo / "docs").glob("**/*.md"))


def prose_lines(text: str, *, blank_code: bool = True) -> list[tuple[int, str]]:
    """(line number, line) outside fenced code blocks, with inline code spans blanked unless told not to."""
    lines, fence = [], None
    for number, line in enumerate(text.splitlines(), start=1):
        opening = FENCE.match(line)
        if fence is None and opening:
            fence = opening.group(1)[0]
            continue
        if fence is not None:
            if opening and opening.group(1)[0] == fence:
                fence = None
            continue
        lines.append((number, INLINE_CODE.sub(lambda m: " " * len(m.group(0)), line) if blank_code else line))
    return lines


def link_targets(text: str) -> list[tuple[int, str]]:
    """(line number, target) of every inline link, image, reference definition and HTML a/img."""
    targets = []
    for number, line in prose_lines(text):
        for pattern in (INLINE_LINK, REFERENCE_DEFINITION, HTML_LINK):
            for match in pattern.finditer(line):
                targets.append((number, match.group(1).strip("<>")))
    return targets


def slug(heading: str) -> str:
    """GitHub's id of a heading's text: markup dropped, lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text stays, its target goes
    text = re.sub(r"<[^>]+>", "", text).replace("`", "").replace("*", "")
    text = re.sub(r"[^\w\- ]", "", text.lower())
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The ids a link may name with ``#...`` in page: its headings' slugs and explicit HTML anchors."""
    ids: set[str] = set()
    seen: dict[str, int] = {}
    text = page.read_text(encoding="utf-8")
    for _, line in prose_lines(text, blank_code=False):
        heading = HEADING.match(line)
        if heading:
            base = slug(heading.group(2))
            count = seen.get(base, 0)
            ids.add(base if count == 0 else f"{base}-{count}")
            seen[base] = count + 1
        ids.update(HTML_ANCHOR.findall(line))
    return ids


def broken_links(page: Path, repo: Path) -> list[str]:
    """One message per relative link of page that names no file of repo, or no heading of that file."""
    problems = []
    root = repo.resolve()
    for number, target in link_targets(page.read_text(encoding="utf-8")):
        if SCHEME.match(target):
            continue
        path_part, _, anchor = target.partition("#")
        where = f"{page.relative_to(repo)}:{number}: {target}"
        destination = (page.parent / unquote(path_part)).resolve() if path_part else page.resolve()
        if not destination.is_relative_to(root):
            problems.append(f"{where}: points outside the repository")
        elif not destination.exists():
            problems.append(f"{where}: no such file")
        elif anchor and destination.suffix == ".md" and unquote(anchor) not in anchors(destination):
            problems.append(f"{where}: no heading #{anchor} in {destination.relative_to(root)}")
    return problems


def test_the_pages_are_there():
    names = {p.relative_to(REPO).as_posix() for p in pages(REPO)}
    assert {"README.md", "CONTRIBUTING.md", "docs/method.md", "docs/glossary.md", "docs/cluster.md"} <= names


@pytest.mark.parametrize("page", pages(REPO), ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_relative_link_resolves(page: Path):
    assert broken_links(page, REPO) == []


def test_the_readme_leads_to_every_page():
    linked = {
        (REPO / target.partition("#")[0]).resolve()
        for _, target in link_targets((REPO / "README.md").read_text(encoding="utf-8"))
        if not SCHEME.match(target)
    }
    unlinked = [
        p.relative_to(REPO).as_posix()
        for p in pages(REPO)
        if p.name != "README.md" and p.resolve() not in linked
    ]
    assert unlinked == [], f"README.md does not link {unlinked}"


def test_the_checker_finds_broken_links(tmp_path: Path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "there.md").write_text(
        "# There\n\n## A `code` heading (with punctuation)\n\n## Twice\n\n## Twice\n"
    )
    (tmp_path / "docs" / "picture.png").write_bytes(b"\x89PNG")
    (tmp_path / "README.md").write_text(
        "# Front\n\n"
        "[good](docs/there.md), [good anchor](docs/there.md#a-code-heading-with-punctuation), "
        "[second twice](docs/there.md#twice-1), [own heading](#front), ![image](docs/picture.png),\n"
        "[web](https://example.org/missing.md), [mail](mailto:someone@example.org), `[in code](gone.md)`\n\n"
        "```\n[in a fence](also-gone.md)\n```\n\n"
        "[missing file](docs/gone.md) and ![missing image](docs/gone.png)\n"
        "[missing anchor](docs/there.md#nowhere) and [outside](../elsewhere.md)\n"
        "[ref]: docs/gone-too.md\n"
    )
    problems = broken_links(tmp_path / "README.md", tmp_path)
    assert len(problems) == 5, problems
    assert [p.split(": ")[1] for p in problems] == [
        "docs/gone.md",
        "docs/gone.png",
        "docs/there.md#nowhere",
        "../elsewhere.md",
        "docs/gone-too.md",
    ]
    assert "no heading #nowhere" in problems[2] and "outside the repository" in problems[3]


def test_slugs_follow_github():
    assert slug("Inputs (`ingest`)") == "inputs-ingest"
    assert slug("1. Input: raw odometry") == "1-input-raw-odometry"
    assert (
        slug("Why `public` accepts more than the public code's 3,741")
        == "why-public-accepts-more-than-the-public-codes-3741"
    )
    assert slug("What `make demo` makes") == "what-make-demo-makes"
