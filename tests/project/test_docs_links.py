"""Every relative link and image in the README and docs/ points at a file in the repository, and
every ``#anchor`` at a heading of the page it names (GitHub's heading slugs)."""

from __future__ import annotations

import re
from pathlib import Path

from tests.conftest import REPO

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
INLINE_CODE = re.compile(r"`[^`\n]*`")
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.M)


def pages(repo: Path) -> list[Path]:
    return [repo / "README.md", *sorted((repo / "docs").rglob("*.md"))]


def _prose(text: str) -> str:
    """The page without code, where a bracket or parenthesis is not a link."""
    return INLINE_CODE.sub("", FENCE.sub("", text))


def heading_slugs(text: str) -> set[str]:
    """GitHub's anchors: lower case, punctuation dropped, spaces to hyphens, repeats numbered."""
    slugs: set[str] = set()
    for heading in HEADING.findall(FENCE.sub("", text)):
        base = "".join(ch for ch in heading.lower().replace("`", "") if ch.isalnum() or ch in " -_").replace(" ", "-")
        slug, n = base, 0
        while slug in slugs:
            n += 1
            slug = f"{base}-{n}"
        slugs.add(slug)
    return slugs


def broken_links(page: Path, repo: Path) -> list[str]:
    """'PAGE: TARGET (why)' for each relative link of one page that does not resolve."""
    problems = []
    for target in LINK.findall(_prose(page.read_text())):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto: ...
            continue
        path_part, _, anchor = target.partition("#")
        where = (page.parent / path_part).resolve() if path_part else page
        name = f"{page.relative_to(repo)}: {target}"
        if not where.is_relative_to(repo):
            problems.append(f"{name} (outside the repository)")
        elif not where.exists():
            problems.append(f"{name} (no such file)")
        elif anchor and where.suffix == ".md" and anchor not in heading_slugs(where.read_text()):
            problems.append(f"{name} (no heading #{anchor} in {where.relative_to(repo)})")
    return problems


def test_every_relative_link_and_image_resolves():
    problems = [p for page in pages(REPO) for p in broken_links(page, REPO)]
    assert problems == [], "\n".join(problems)


def test_a_broken_link_a_missing_image_and_a_missing_anchor_are_found(tmp_path: Path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "guide.md").write_text("# Guide\n\n## Scaling out\n")
    (tmp_path / "README.md").write_text(
        "[ok](docs/guide.md#scaling-out) [web](https://example.org) `[code](nowhere.md)`\n"
        "```\n[fenced](nowhere.md)\n```\n"
        "[gone](docs/gone.md) ![figure](docs/figure.png) [anchor](docs/guide.md#scaling-up)\n")
    assert broken_links(tmp_path / "README.md", tmp_path) == [
        "README.md: docs/gone.md (no such file)",
        "README.md: docs/figure.png (no such file)",
        "README.md: docs/guide.md#scaling-up (no heading #scaling-up in docs/guide.md)",
    ]
