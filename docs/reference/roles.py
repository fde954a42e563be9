"""Docstrings in this project cite code the Sphinx way (:class:`Refused`, :mod:`gcs.client`);
mkdocstrings reads Markdown, where such a role would show with its colons. This griffe
extension turns each role into a plain code span before the docstring is rendered."""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|exc|obj|const):`~?([^`]+)`")


def _plain(text: str) -> str:
    return _ROLE.sub(lambda m: f"`{m.group(1)}`", text)


class SphinxRoles(griffe.Extension):
    """Rewrites Sphinx roles in every docstring griffe loads."""

    def _fix(self, obj) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _plain(obj.docstring.value)

    def on_instance(self, *, obj, **kwargs) -> None:
        self._fix(obj)
