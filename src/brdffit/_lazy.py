"""Names of a package that import their module on first use (PEP 562).

A package lists its public names once, as imports under ``if typing.TYPE_CHECKING:`` in
its ``__init__.py``: that block is what the docs (griffe) and type checkers read, and
:func:`lazy_names` reads the same block to learn where each name loads from.
"""

from __future__ import annotations

import ast
import importlib
import sys
import types
from collections.abc import Callable
from pathlib import Path

#: name -> (module relative to the package, attribute of it; None: the module itself)
Table = dict[str, tuple[str, str | None]]


def static_imports(init_file: str) -> Table:
    """The relative imports of the ``if typing.TYPE_CHECKING:`` block of ``init_file``."""
    tree = ast.parse(Path(init_file).read_text(encoding="utf-8"))
    block = next(node for node in tree.body if isinstance(node, ast.If)
                 and ast.unparse(node.test) == "typing.TYPE_CHECKING")  # fmt: skip
    table: Table = {}
    for node in block.body:
        if not (isinstance(node, ast.ImportFrom) and node.level == 1):
            raise TypeError(f"{init_file}:{node.lineno}: only 'from .x import y' belongs here")
        for alias in node.names:
            name = alias.asname or alias.name
            table[name] = (alias.name, None) if node.module is None else (node.module, alias.name)
    return table


def lazy_names(package: str, table: Table) -> tuple[Callable, Callable]:
    """``(__getattr__, __dir__)`` for ``package``: each name of ``table`` is imported when
    first asked for, then kept as a plain attribute of the package."""

    def __getattr__(name: str):
        if name not in table:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, attr = table[name]
        value = importlib.import_module(f".{module}", package)
        if attr is not None:
            value = getattr(value, attr)
        vars(sys.modules[package])[name] = value  # the next lookup is a plain attribute
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(sys.modules[package]), *table})

    return __getattr__, __dir__


def keep_functions(package: str, table: Table) -> None:
    """Importing a subpackage binds it as an attribute of ``package``; where the table names
    a function of the same name (``brdffit.fit`` is ``brdffit.fit.fit``), keep the function."""
    shadowed = {name for name, (module, attr) in table.items() if module == attr == name}

    class _Package(types.ModuleType):
        def __setattr__(self, name: str, value) -> None:
            if name in shadowed and isinstance(value, types.ModuleType):
                return
            super().__setattr__(name, value)

    sys.modules[package].__class__ = _Package
