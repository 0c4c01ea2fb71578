"""The README stays short and its links resolve; no page names a tracker issue.

The docs site itself is checked by ``mkdocs build --strict`` (``make test`` runs it before
pytest): broken links, missing figures and API targets fail there.
"""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"
MAX_README_LINES = 200

#: "issue 13", "Issue #4", "issues 3 and 5": references to a tracker's issue numbers
_ISSUE = re.compile(r"\bissues?\s*#?\s*\d+", re.IGNORECASE)
#: Markdown links and images, [text](target) or ![alt](target "title")
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def _pages() -> list[Path]:
    return [README, *sorted(DOCS.rglob("*.md"))]


def _without_code(text: str) -> str:
    """The text with fenced code blocks and inline code spans blanked out."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def test_readme_is_short() -> None:
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines (at most {MAX_README_LINES}: the rest belongs in docs/)"


def test_docs_exist() -> None:
    for name in ("index", "model", "commands", "studies", "explorer", "opensim", "performance", "crosscheck",
                 "layout"):
        assert (DOCS / f"{name}.md").is_file(), name
    assert list((DOCS / "api").glob("*.md"))
    assert (ROOT / "mkdocs.yml").is_file()


@pytest.mark.parametrize("page", _pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_issue_numbers(page: Path) -> None:
    hits = [m.group(0) for m in _ISSUE.finditer(page.read_text(encoding="utf-8"))]
    assert not hits, f"{page.relative_to(ROOT)} names tracker issues: {hits}"


def test_readme_relative_links_exist() -> None:
    targets = _LINK.findall(_without_code(README.read_text(encoding="utf-8")))
    assert targets, "README.md has no links"
    broken = []
    for target in targets:
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE) or target.startswith("#"):
            continue  # https:, mailto:, an anchor in the README itself
        path = unquote(target.split("#", 1)[0])
        if not (ROOT / path).exists():
            broken.append(target)
    assert not broken, f"README.md links to missing files: {broken}"


def test_readme_links_stay_in_the_repository() -> None:
    for target in _LINK.findall(_without_code(README.read_text(encoding="utf-8"))):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE) or target.startswith("#"):
            continue
        resolved = (ROOT / unquote(target.split("#", 1)[0])).resolve()
        assert resolved.is_relative_to(ROOT), target
