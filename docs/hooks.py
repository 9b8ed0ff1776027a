"""MkDocs hooks of the site (mkdocs.yml ``hooks``): the docstrings' Sphinx cross-reference roles rendered as code.

The package's docstrings use Sphinx roles (``:func:`wmr_bench.evaluate```), which mkdocstrings' Markdown shows
literally, as ":func:" before the name; this hook drops the role and, for ``~a.b.c``, keeps the last name, as
Sphinx does."""

from __future__ import annotations

import re

ROLE = re.compile(r":(?:py:)?(?:mod|func|class|meth|attr|data|obj|exc|const):<code>(~?)([^<]*)</code>")


def plain_reference(match: re.Match) -> str:
    """The code of one role: ``~a.b.c`` -> ``c``, else the name as written."""
    short, name = match.group(1), match.group(2)
    return f"<code>{name.rsplit('.', 1)[-1] if short else name}</code>"


def on_page_content(html: str, **_: object) -> str:
    return ROLE.sub(plain_reference, html)
