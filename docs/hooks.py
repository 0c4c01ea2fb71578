"""MkDocs hooks of the mjgait docs (mkdocs.yml ``hooks:``); not a page of the site.

* The figures the docs show are the committed files that ``make renders`` writes into
  ``renders/``: they join the site as ``renders/NAME`` (nothing is copied by hand, and a
  missing figure fails ``mkdocs build --strict`` as a broken link).
* ``api/params.md`` gets the table of every ``WalkerParams`` field (unit, range, default,
  description) from the field metadata, the same source as validation and ``--help``.
* API pages: the docstrings' Sphinx roles (``:func:`x` ``) are shown as plain code.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parent.parent
FIGURES = ("*.png", "*.gif")
PARAMS_MARKER = "<!-- walker-params-fields -->"
_ROLE = re.compile(r":(?:py:)?(?:mod|func|class|data|attr|meth|exc|obj|const):(<code>)~?")


def on_files(files, config):
    for pattern in FIGURES:
        for path in sorted((ROOT / "renders").glob(pattern)):
            files.append(File.generated(config, f"renders/{path.name}", abs_src_path=str(path)))
    return files


def _params_table() -> str:
    from mjgait.walker.params import WalkerParams, range_text

    rows = ["| field | range | default | meaning |", "|---|---|---|---|"]
    for f in dataclasses.fields(WalkerParams):
        doc = " ".join((f.metadata.get("doc") or "").split()).replace("|", "\\|")
        if "choices" in f.metadata:  # a rule by name (knee_stop, heel_strike)
            rows.append(f"| `{f.name}` | {', '.join(f.metadata['choices'])} | {f.default} | {doc} |")
        else:
            rows.append(f"| `{f.name}` | {range_text(f.name)} | {f.default:g} | {doc} |")
    return "\n".join(rows)


def on_page_markdown(markdown, page, config, files):
    if PARAMS_MARKER in markdown:
        markdown = markdown.replace(PARAMS_MARKER, _params_table())
    return markdown


def on_page_content(html, page, config, files):
    if page.file.src_uri.startswith("api/"):
        html = _ROLE.sub(r"\1", html)
    return html
