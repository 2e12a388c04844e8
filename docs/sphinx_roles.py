"""Griffe extension for the API pages: the docstrings' Sphinx roles become cross-references.

The docstrings name other objects the Sphinx way, ``:func:`check_fidelity```,
``:class:`~codesign.sim.simulate.Recording```, which the Google-style renderer of mkdocstrings
would print as text. Each role (``func``, ``class``, ``data``, ``mod``, ``meth``, ``attr``,
``exc``, ``obj``, ``const``) becomes an optional autorefs reference to the object's full path,
resolved in the scope of the object whose docstring names it: a link where the API pages
document the target, its name as code where they do not (``numpy.ndarray``, a module's internal
helper), so that ``mkdocs build --strict`` stays free of warnings. ``~`` shows only the last
component, as in Sphinx. Loaded by ``mkdocs.yml`` (the python handler's ``extensions``).
"""

from __future__ import annotations

import html
import re
from typing import Any

from griffe import AliasResolutionError, CyclicAliasError, Extension, Module, NameResolutionError, Object

#: ``:role:`target``` or ``:role:`~target``` (an optional ``py:`` domain, as Sphinx allows).
ROLE = re.compile(
    r":(?:py:)?(?:func|class|data|mod|meth|attr|exc|obj|const):`(?P<tilde>~?)(?P<target>[\w.]+?)(?:\(\))?`"
)


def full_path(scope: Object, target: str) -> str:
    """The dotted path ``target`` names in the docstring of ``scope``: absolute if it starts with
    the package name, else its first component looked up in ``scope`` and its parents (a member,
    or a name the module imports; an alias gives its target's path). Unresolvable: ``target``."""
    first, _, rest = target.partition(".")
    if first == scope.package.name:
        return target
    try:
        head = scope.resolve(first)
    except (NameResolutionError, AliasResolutionError, CyclicAliasError):
        return target
    return f"{head}.{rest}" if rest else head


def crossrefs(text: str, scope: Object) -> str:
    """``text`` with each Sphinx role replaced by an optional autorefs reference (HTML, which the
    docstring's Markdown passes through; autorefs links it or leaves the code text)."""

    def one(match: re.Match[str]) -> str:
        target = match["target"]
        shown = target.rsplit(".", 1)[-1] if match["tilde"] else target
        identifier = html.escape(full_path(scope, target), quote=True)
        return f'<autoref identifier="{identifier}" optional><code>{html.escape(shown)}</code></autoref>'

    return ROLE.sub(one, text)


def objects(obj: Object) -> list[Object]:
    """``obj`` and every object defined under it (aliases left out: their targets are walked)."""
    out = [obj]
    for member in obj.members.values():
        if isinstance(member, Object):
            out.extend(objects(member))
    return out


class SphinxRoles(Extension):
    """Rewrite the roles of every docstring of a package once it is loaded."""

    def on_package(self, *, pkg: Module, **kwargs: Any) -> None:
        for obj in objects(pkg):
            docstring = obj.docstring
            if docstring is None or ":" not in docstring.value:
                continue
            docstring.value = crossrefs(docstring.value, obj)
            docstring.__dict__.pop("parsed", None)  # parsed again from the new text
