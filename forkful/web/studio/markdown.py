"""User text inside the studio's markdown: always shown as text, never as markup.

viser renders GUI markdown with raw HTML enabled, so a session name such as
``<iframe srcdoc=...>`` would run in every studio tab. Every piece of text a person
wrote (names, notes, reasons, error messages that quote them) goes through
:func:`escape` before it is put into markdown.
"""

from __future__ import annotations

import re

_HTML = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"}
_MARKDOWN = re.compile(r"([\\`*_{}\[\]#|~])")  # what makes markup mid-line


def escape(text: object) -> str:
    """``text`` as literal markdown: HTML entities for markup, backslashes for syntax."""
    out = "".join(_HTML.get(c, c) for c in str(text))
    return _MARKDOWN.sub(r"\\\1", out).replace("\n", " ")
