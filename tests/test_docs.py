"""The API reference covers every public name, and every public name has a docstring.

Public names are those a user reaches by attribute: the names in the namespace of each
module below that do not start with ``_`` and are not modules. Each must

- have a docstring, as the docs build reads it (griffe, statically: a class or function
  docstring, or a constant's ``#:`` comment, read by the griffe-sphinx extension), and
- be rendered by a ``::: identifier`` directive of one of the pages in ``docs/api/``,
  under any path that leads to the same object (``brdffit.load`` is ``brdffit.io.load``).

``make test`` then builds the site with ``mkdocs build --strict``, which fails on a broken
link or anchor and on a page that is not in the nav.
"""

from __future__ import annotations

import importlib
import importlib.util
import pathlib
import re
import types

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
API_DIR = ROOT / "docs" / "api"
MODULES = (
    "brdffit",
    "brdffit.fit",
    "brdffit.render",
    "brdffit.io",
    "brdffit.plot",
    "brdffit.select",
    "brdffit.export",
    "brdffit.merl",
    "data_synth",
)
_DIRECTIVE = re.compile(r"^::: *([\w.]+)\s*$", re.M)


def _public(modname: str) -> list[str]:
    mod = importlib.import_module(modname)
    # dir(), not vars(): it also lists the names a package loads on first use
    return sorted(
        n
        for n, v in ((n, getattr(mod, n)) for n in dir(mod))
        if not n.startswith("_")
        and not isinstance(v, types.ModuleType)
        and type(v).__module__ != "__future__"  # `from __future__ import annotations`
    )


def _resolve(ident: str):
    """The object at a dotted path: the longest importable module prefix, then getattr.

    A folder without ``__init__.py`` is not a module here: ``data_synth/recipes/`` holds
    TOML files, and importing it as a namespace package would bind it over the function
    ``data_synth.recipes``.
    """
    parts = ident.split(".")
    for i in range(len(parts), 0, -1):
        name = ".".join(parts[:i])
        try:
            spec = importlib.util.find_spec(name)
        except ImportError:
            continue
        if spec is None or (spec.origin is None and i > 1):
            continue
        obj = importlib.import_module(name)
        for p in parts[i:]:
            obj = getattr(obj, p)
        return obj
    raise ImportError(ident)


@pytest.fixture(scope="module")
def documented():
    """``id`` of every object a ``:::`` directive names.

    A module's directive does not count for its members: mkdocstrings does not render the
    names a module re-exports from a private one, so each needs a directive of its own.
    """
    idents = [m for f in sorted(API_DIR.glob("*.md")) for m in _DIRECTIVE.findall(f.read_text())]
    assert idents, f"no ::: directives in {API_DIR}"
    return {id(_resolve(ident)): ident for ident in idents}


@pytest.fixture(scope="module")
def griffe_modules():
    import griffe  # installed with mkdocstrings-python (the docs extra)

    # griffe-sphinx reads a constant's ``#:`` comment as its docstring, as the docs build does
    extensions = griffe.load_extensions("griffe_sphinx")
    loader = griffe.GriffeLoader(search_paths=[str(ROOT / "src"), str(ROOT)], extensions=extensions)
    loader.load("brdffit")
    loader.load("data_synth")
    loader.resolve_aliases(implicit=False, external=False)
    return loader.modules_collection


@pytest.mark.parametrize("modname", MODULES)
def test_every_public_name_is_in_the_api_pages(modname, documented):
    mod = importlib.import_module(modname)
    missing = [n for n in _public(modname) if id(getattr(mod, n)) not in documented]
    assert not missing, f"{modname}: not rendered by any ::: directive in docs/api/: {missing}"


@pytest.mark.parametrize("modname", MODULES)
def test_every_public_name_has_a_docstring(modname, griffe_modules):
    module = griffe_modules.get_member(modname)
    missing = []
    for n in _public(modname):
        doc = module[n].docstring
        if doc is None or not doc.value.strip():
            missing.append(n)
    assert not missing, f"{modname}: public names without a docstring: {missing}"


def test_api_directives_resolve():
    """A ``:::`` path that names nothing would fail the build; say which page holds it."""
    for f in sorted(API_DIR.glob("*.md")):
        for ident in _DIRECTIVE.findall(f.read_text()):
            try:
                _resolve(ident)
            except (ImportError, AttributeError) as err:
                pytest.fail(f"{f.relative_to(ROOT)}: ::: {ident} does not resolve ({err})")



def test_every_shipped_model_has_a_section_on_the_models_page():
    """``docs/models.md`` holds ``<!-- params NAME -->`` (formula and parameter table) for
    every model that brdffit itself registers (not those a test or a plugin adds)."""
    import brdffit

    text = (ROOT / "docs" / "models.md").read_text()
    listed = set(re.findall(r"<!-- params ([a-z0-9-]+) -->", text))
    shipped = {
        n for n in brdffit.model_names() if brdffit.model_class(n).__module__.startswith("brdffit.")
    }
    missing = sorted(shipped - listed)
    assert not missing, f"docs/models.md has no '<!-- params NAME -->' section for {missing}"
