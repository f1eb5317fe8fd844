"""A griffe extension for the API reference: the package's docstrings are reStructuredText-flavoured
(``code``, :class:`~rmptree.x.Y`); Markdown reads ``code`` as code already, and this turns the roles into code
spans (the short name when the target starts with ``~``), so the pages show names, not role markup."""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|obj|exc|const):`(~?)([^`]+)`")


def _code(m: re.Match) -> str:
    short, target = m.group(1), m.group(2).strip()
    return f"`{target.rsplit('.', 1)[-1] if short else target}`"


class RstRoles(griffe.Extension):
    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _ROLE.sub(_code, obj.docstring.value)
