"""Imports only point down: every module of brdffit and data_synth, parsed with ``ast``.

The layers of ``brdffit``, lowest first (a module imports only from its own layer or below):

- 0: the kernels and leaves: ``_safe``, ``_frame``, ``_terms``, ``_version``, ``_atomic``, ``_aot``,
  ``_lazy``, ``_jit``;
- 1: ``_parameters``, ``_models``, ``_registry``, ``_materials``, ``_merl_table``, ``_samples``,
  ``_ngan``, and every other top-level module not named here (``_srgb``, the public
  ``merl`` re-export module, and whatever is added later);
- 2: the subpackages ``fit`` and ``render``, which must not import each other;
- 3: the subpackages ``io``, ``plot`` and ``select`` (which must not import each other);
- 4: the subpackage ``cli``, and the package top ``brdffit/__init__.py``.

Rules:

- within one subpackage anything goes;
- from another subpackage, only public names through the subpackage itself
  (``from ..fit import FitResult``, not ``from ..fit._result import FitResult``);
- never a name with a leading underscore from another package (dunders such as
  ``__version__`` are public);
- the top-level private modules (``brdffit._x``) are the shared lower layers: any
  subpackage above them may import them;
- ``data_synth`` sits beside brdffit and uses its public API only, the way a user's
  script does: no ``brdffit._x``, no ``brdffit.sub._x``, no ``_name`` from brdffit (in an
  import or as an attribute); only the CLI imports ``data_synth``.

Every import is checked, including those inside functions. A violation reads
``file:line: what``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Top-level modules of brdffit on layer 0; any other top-level module is on layer 1.
LAYER_0 = frozenset(
    {"_safe", "_frame", "_terms", "_version", "_atomic", "_aot", "_lazy", "_jit"}
)
#: Named layer-1 modules (for the docs; unnamed top-level modules default to this layer too).
LAYER_1 = frozenset(
    {"_parameters", "_models", "_registry", "_materials", "_merl_table", "_samples", "_ngan"}
)
#: Subpackage -> layer.
SUBPACKAGES = {"fit": 2, "render": 2, "io": 3, "plot": 3, "select": 3, "cli": 4}
#: The package top, ``brdffit/__init__.py``.
TOP_LAYER = 4

def _modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module under src/brdffit and data_synth."""
    found = {}
    for base, pkg in ((ROOT / "src", "brdffit"), (ROOT, "data_synth")):
        for path in sorted((base / pkg).rglob("*.py")):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _place(mod: str) -> tuple[int, str]:
    """(layer, package) of a brdffit module; the package is where "anything goes"."""
    parts = mod.split(".")
    if len(parts) == 1:
        return TOP_LAYER, "brdffit"
    if parts[1] in SUBPACKAGES:
        return SUBPACKAGES[parts[1]], f"brdffit.{parts[1]}"
    return (0 if parts[1] in LAYER_0 else 1), "brdffit"


def _imports(tree: ast.Module, mod: str, is_package: bool, known: set[str]):
    """Yield ``(line, target module, imported name or None)`` for every import in ``tree``.

    Relative imports are resolved against ``mod``; ``from pkg import sub`` names the
    module ``pkg.sub`` when that is a module.
    """
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, None
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if is_package else mod.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in known:
                    yield node.lineno, sub, None
                else:
                    yield node.lineno, target, alias.name


def _brdffit_attributes(tree: ast.Module):
    """Yield ``(line, dotted attribute)`` for attribute chains on a name bound to ``brdffit``."""
    names = {
        alias.asname or "brdffit"
        for node in ast.walk(tree)
        if isinstance(node, ast.Import)
        for alias in node.names
        if alias.name == "brdffit" or (alias.asname is None and alias.name.startswith("brdffit."))
    }
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            chain, inner = [node.attr], node.value
            while isinstance(inner, ast.Attribute):
                chain.append(inner.attr)
                inner = inner.value
            if isinstance(inner, ast.Name) and inner.id in names:
                yield node.lineno, ".".join(["brdffit", *reversed(chain)])


def violations_of(mod: str, source: str, known: set[str], is_package: bool = False) -> list:
    """``(line, what)`` for each import of module ``mod`` (its ``source``) that breaks a rule."""
    tree = ast.parse(source)
    found = []
    in_brdffit = mod == "brdffit" or mod.startswith("brdffit.")
    for line, target, name in _imports(tree, mod, is_package, known):
        top = target.split(".")[0]
        if top == "data_synth" and in_brdffit and _place(mod)[0] < SUBPACKAGES["cli"]:
            found.append((line, f"data_synth imported below the CLI, by layer {_place(mod)[0]}"))
        if top != "brdffit":
            continue
        parts = target.split(".")
        if not in_brdffit:  # data_synth: brdffit's public API only
            private = [p for p in parts[1:] if _is_private(p)]
            if private:
                found.append((line, f"private module {target} imported from outside brdffit"))
            if name is not None and _is_private(name):
                found.append((line, f"private name {name} of {target} imported from outside"))
            continue
        layer, package = _place(mod)
        t_layer, t_package = _place(target)
        if t_layer > layer:
            found.append((line, f"upward import of {target} (layer {t_layer}) from layer {layer}"))
        if t_package == package:
            continue  # within one package anything goes
        if name is not None and _is_private(name):
            found.append((line, f"private name {name} imported from another package, {target}"))
        if t_package != "brdffit":  # another subpackage
            if t_layer == layer:
                found.append((line, f"{package} imports its sibling subpackage {t_package}"))
            if target != t_package:
                found.append((line, f"{target} reached into; import public names from {t_package}"))
    for line, attr in _brdffit_attributes(tree):
        private = [p for p in attr.split(".")[1:] if _is_private(p)]
        if private and mod != "brdffit":
            found.append((line, f"private attribute {attr} used"))
    return sorted(set(found))


def _all_violations() -> list[tuple[str, int, str]]:
    mods = _modules()
    known = set(mods)
    out = []
    for mod, path in mods.items():
        rel = path.relative_to(ROOT).as_posix()
        is_package = path.name == "__init__.py"
        for line, what in violations_of(mod, path.read_text(), known, is_package):
            out.append((rel, line, what))
    return out


def _report(items) -> str:
    return "\n".join(f"{rel}:{line}: {what}" for rel, line, what in items)


def test_every_module_is_found():
    mods = _modules()
    # a sample of each kind: a top-level private module, a subpackage, a module in one,
    # the package top and data_synth; an empty result would make the test below vacuous
    for name in ("brdffit", "brdffit._frame", "brdffit.fit", "brdffit.render._mesh",
                 "brdffit.io._obj", "brdffit.cli", "data_synth._rigs"):  # fmt: skip
        assert name in mods
    assert len(mods) > 60


def test_imports_point_down_and_stay_public():
    found = list(_all_violations())
    assert not found, "layer violations:\n" + _report(found)


KNOWN_MODULES = {
    "brdffit",
    "brdffit._frame",
    "brdffit._safe",
    "brdffit._models",
    "brdffit.fit",
    "brdffit.fit._result",
    "brdffit.render",
    "brdffit.render._mesh",
    "brdffit.io",
    "brdffit.cli",
}


@pytest.mark.parametrize(
    "mod, source, words",
    [
        # upward: a kernel importing a model, a subpackage importing the package top
        ("brdffit._frame", "from ._models import Lambert\n", "upward import of brdffit._models"),
        ("brdffit.fit._fit", "def f():\n    from .. import __version__\n", "upward import"),
        # io is above render: render may not import it, even lazily inside a function
        ("brdffit.render._x", "def f():\n    from ..io import load\n", "upward import"),
        # plot sits beside io: it takes loaded data, and never reads files through io
        ("brdffit.plot._x", "from ..io import load\n", "sibling subpackage brdffit.io"),
        # siblings on one layer
        ("brdffit.fit._x", "from ..render import Mesh\n", "sibling subpackage brdffit.render"),
        # reaching into another subpackage's private module, or a private name
        ("brdffit.io._x", "from ..render._mesh import Mesh\n", "reached into"),
        ("brdffit.io._x", "from ..render import _build_mesh\n", "private name _build_mesh"),
        ("brdffit.cli._x", "from brdffit.fit._result import FitResult\n", "reached into"),
        ("brdffit.cli._x", "import brdffit as bf\nbf.render._image\n", "private attribute"),
        # data_synth: public names only, however they are spelled
        ("data_synth._x", "from brdffit import _merl_table\n", "private name _merl_table"),
        ("data_synth._x", "import brdffit._merl_table\n", "private module"),
        ("data_synth._x", "from brdffit.render._mesh import Mesh\n", "private module"),
        ("data_synth._x", "from brdffit.fit import _x\n", "private name _x"),
        ("data_synth._x", "import brdffit\nbrdffit._merl_table.MERL_CELLS\n", "private attr"),
        ("brdffit._models", "import data_synth\n", "data_synth imported below the CLI"),
    ],
)
def test_the_checker_finds_each_kind_of_violation(mod, source, words):
    found = violations_of(mod, source, KNOWN_MODULES)
    assert any(words in what for _, what in found), found


@pytest.mark.parametrize(
    "mod, source",
    [
        ("brdffit.fit._x", "from .._frame import half_vector\nfrom ._result import FitResult\n"),
        ("brdffit.io._x", "from ..render import Mesh, make_mesh\nfrom .._atomic import x\n"),
        ("brdffit.plot._x", "from ..fit import FitResult\nfrom ..render import exact\n"),
        ("brdffit.render._x", "from ._raster import _gather_rows\n"),  # within a subpackage
        ("brdffit.cli._x", "import brdffit as bf\nfrom brdffit._version import __version__\n"),
        ("brdffit", "from . import merl as merl\nfrom .fit import fit as fit\n"),
        ("data_synth._x", "import brdffit\nbrdffit.merl.MERL_CELLS\nfrom brdffit import Samples\n"),
    ],
)
def test_the_checker_allows_what_the_rules_allow(mod, source):
    assert violations_of(mod, source, KNOWN_MODULES | {"brdffit.merl"}, mod == "brdffit") == []
