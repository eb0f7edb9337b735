"""A griffe extension for the API pages: the docstrings' reStructuredText bits as Markdown.

The docstrings are Google style with a few reStructuredText constructs, which the API pages
would otherwise show verbatim:

- ``.. math::`` blocks become ``$$ ... $$`` blocks and ``:math:`x``` becomes ``\\(x\\)``
  (pymdownx.arithmatex renders both);
- a cross-reference role (``:func:`~brdffit.fit.fit```, ``:class:`Samples```) becomes the
  code span of its target, the last component where the target starts with ``~``;
- ``.. code-block:: python`` and a paragraph ending in ``::`` introduce a fenced block of
  the indented lines that follow.
"""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|obj|exc|const):`(~?)([^`]+)`")
_MATH_ROLE = re.compile(r":math:`([^`]+)`")


def _role(m: re.Match) -> str:
    target = m.group(2)
    if "<" in target:  # :func:`text <target>`
        target = target.split("<", 1)[0].strip()
    if m.group(1):
        target = target.rsplit(".", 1)[-1]
    return f"`{target}`"


def _blocks(text: str) -> str:
    """Indented blocks after ``.. math::``, ``.. code-block::`` or a trailing ``::``."""
    lines = text.splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        kind = None
        if stripped.startswith(".. math::"):
            kind, first = "math", stripped[len(".. math::") :].strip()
        elif stripped.startswith(".. code-block::"):
            kind, first = "code", ""
            lang = stripped[len(".. code-block::") :].strip() or "text"
        elif stripped.endswith("::") and not stripped.startswith(".."):
            kind, first, lang = "code", "", "text"
            out.append(line[:-1] if not stripped == "::" else "")  # "Example::" -> "Example:"
        if kind is None:
            out.append(line)
            i += 1
            continue
        body = [first] if first else []
        j = i + 1
        while j < len(lines) and (not lines[j].strip() or _indent(lines[j]) > indent):
            body.append(lines[j])
            j += 1
        while body and not body[-1].strip():
            body.pop()
        while body and not body[0].strip():
            body.pop(0)
        pad = " " * indent
        if kind == "math":
            math = [b.strip() for b in body if b.strip()]
            out += ["", pad + "$$", *(pad + b for b in math), pad + "$$", ""]
        else:
            cut = min((_indent(b) for b in body if b.strip()), default=0)
            out += ["", pad + "```" + lang, *(pad + b[cut:] for b in body), pad + "```", ""]
        i = j
    return "\n".join(out)


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def markdown(text: str) -> str:
    """A docstring's reStructuredText constructs rewritten as Markdown."""
    text = _blocks(text)
    text = _MATH_ROLE.sub(lambda m: f"\\({m.group(1)}\\)", text)
    return _ROLE.sub(_role, text)


class RstToMarkdown(griffe.Extension):
    """Rewrites every docstring of a package once it is loaded."""

    def on_package(self, *, pkg, **kwargs) -> None:
        seen: set[int] = set()
        stack = [pkg]
        while stack:
            obj = stack.pop()
            if id(obj) in seen or obj.is_alias:
                continue
            seen.add(id(obj))
            if obj.docstring is not None:
                obj.docstring.value = markdown(obj.docstring.value)
            stack.extend(m for m in obj.members.values() if not m.is_alias)
