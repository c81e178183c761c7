"""MkDocs hook: render the Sphinx roles of the docstrings as plain code.

The docstrings cross-reference with Sphinx roles (``:func:`load_robot```,
``:class:`~smm_pin.collision.Scene```). mkdocstrings renders the backticked name as
code and leaves the role in front of it; this drops the role, and for ``~a.b.Name``
keeps only ``Name``, as Sphinx would show them.
"""

from __future__ import annotations

import re

ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|exc|obj|const):(?=<code>)")
TILDE = re.compile(r"<code>~(?:[\w]+\.)*([\w]+)</code>")


def on_page_content(html: str, **kwargs: object) -> str:
    """Drop ``:role:`` before inline code and shorten ``~dotted.Name`` to ``Name``."""
    return TILDE.sub(r"<code>\1</code>", ROLE.sub("", html))
