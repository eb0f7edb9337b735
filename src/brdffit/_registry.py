"""The model registry: model names (``fit(model=...)``, ``--model``, the JSON) -> classes.

Built-in models register themselves with :func:`register_model`. A plugin package adds
models without any edit here, in either of two ways:

- call ``brdffit.register_model(MyModel)`` when it is imported, or
- declare an entry point in the group ``brdffit.models`` (``name = "pkg.module:MyModel"``
  in its ``pyproject.toml`` under ``[project.entry-points."brdffit.models"]``). Entry
  points are scanned whenever a name is not found among the registered ones.

Registered names joined by ``+`` name sums of lobes (:func:`model_class`).
"""

from __future__ import annotations

import difflib
import importlib
from importlib.metadata import entry_points

#: Entry-point group that plugin packages use to add models.
ENTRY_POINT_GROUP = "brdffit.models"

_MODELS: dict[str, type] = {}

#: The modules of the built-in models, imported at the first lookup (``import brdffit``
#: imports no model: its names load on first use).
_BUILTIN = ("._models", "._microfacet", "._oren_nayar", "._ashikhmin_shirley", "._abc")


def register_model(cls: type | None = None, *, name: str | None = None):
    """Register a model class under ``name`` (default: its ``name`` class attribute).

    Usable as a decorator (``@register_model``) or a call. Registering another class
    under a name already taken raises ``ValueError``; registering the same class again
    (a reloaded module) replaces it. Returns the class.
    """

    def add(c: type) -> type:
        key = name or getattr(c, "name", None)
        if not key or not isinstance(key, str) or key == "brdf":
            raise ValueError(f"`register_model({c.__name__})`: the class needs a `name`.")
        if "+" in key:
            raise ValueError(f"`register_model`: {key!r}: '+' joins lobes; pick another name.")
        old = _MODELS.get(key)
        if old is not None and old.__qualname__ != c.__qualname__:
            raise ValueError(
                f"`register_model`: {key!r} is taken by {old.__module__}.{old.__qualname__}."
            )
        _MODELS[key] = c
        return c

    return add if cls is None else add(cls)


def _load_builtins() -> None:
    for module in _BUILTIN:
        importlib.import_module(module, __package__)


def _load_entry_points() -> None:
    """Register the entry points' models not registered yet (a scan costs milliseconds)."""
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in _MODELS:
            continue
        try:
            obj = ep.load()
        except Exception as err:  # a broken plugin must not break the other models
            raise ValueError(f"model plugin {ep.name!r} ({ep.value}) failed to load: {err}")
        if isinstance(obj, type):
            register_model(obj, name=ep.name)


def model_class(name: str) -> type:
    """The class registered as ``name``; a ``ValueError`` with the known names otherwise.

    A name of registered names joined by ``+`` (``"lambert+ggx+ggx"``) is the sum class of
    those models (:class:`brdffit.Sum`): called with no arguments it builds every lobe at
    its defaults, each later lobe's ``kd`` at 0.
    """
    if "+" in name:
        parts = [part.strip() for part in name.split("+")]
        if len(parts) < 2 or not all(parts):
            raise ValueError(f"model {name!r}: a sum joins model names with '+', as 'a+b'.")
        from ._sum import sum_class  # sums sit on the models, which import this module

        return sum_class(tuple(model_class(part) for part in parts))
    if name not in _MODELS:
        _load_builtins()
    if name not in _MODELS:
        _load_entry_points()
    if name not in _MODELS:
        close = difflib.get_close_matches(name, list(_MODELS), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown model {name!r}; known: {', '.join(sorted(_MODELS))}.{hint}")
    return _MODELS[name]


def model_names() -> tuple[str, ...]:
    """Every registered name (entry points included), in registration order."""
    _load_builtins()
    _load_entry_points()
    return tuple(_MODELS)


def model_from_dict(d: dict):
    """The model of a ``to_dict()`` dict: ``{"model": name, "params": ..., "options": ...}``."""
    if not isinstance(d, dict) or "model" not in d:
        raise ValueError(f"not a model description (no 'model' key): {d!r}")
    return model_class(d["model"]).from_dict(d)


__all__ = ["ENTRY_POINT_GROUP", "model_class", "model_from_dict", "model_names", "register_model"]
