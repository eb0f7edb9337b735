"""Recipes: named, reproducible synthetic data sets in small TOML files.

A recipe file (``data_synth/recipes/NAME.toml``) holds a description, a seed and
three tables, the model spec, the geometry spec and the noise (see
:mod:`data_synth._specs` and :class:`data_synth.Noise`)::

    description = "Gold, in-plane scans, 1 % multiplicative noise"
    seed = 0

    [model]
    model = "cook-torrance"
    material = "gold"
    m = 0.15

    [geometry]
    type = "in-plane"
    theta_i_deg = [0, 15, 30, 45, 60, 75]

    [noise]
    relative = 0.01
    retro_cutoff_deg = 5.0
"""

from __future__ import annotations

import difflib
import json
import os
import tomllib
from dataclasses import dataclass, field
from importlib import resources

import brdffit

from ._noise import Noise
from ._random import check_seed
from ._specs import make_geometry, make_model
from ._synthesize import synthesize

_KEYS = {"description", "seed", "model", "geometry", "noise"}


@dataclass(frozen=True)
class Recipe:
    """A named synthetic data set: model spec, geometry spec, noise and seed."""

    name: str
    model: dict
    geometry: dict
    noise: dict = field(default_factory=dict)
    seed: int = 0
    description: str = ""


def _from_toml(name: str, data: dict, where: str) -> Recipe:
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; a recipe has {sorted(_KEYS)}.")
    for key in ("model", "geometry"):
        if not isinstance(data.get(key), dict):
            raise ValueError(f"{where}: a recipe needs a [{key}] table.")
    if not isinstance(data.get("noise", {}), dict):
        raise ValueError(f"{where}: [noise] must be a table.")
    return Recipe(
        name=name,
        model=dict(data["model"]),
        geometry=dict(data["geometry"]),
        noise=dict(data.get("noise", {})),
        seed=check_seed(f"recipe {name!r}", data.get("seed", 0)),
        description=str(data.get("description", "")),
    )


def _recipe_dir():
    return resources.files("data_synth").joinpath("recipes")


def recipes() -> list[str]:
    """Names of the shipped recipes, sorted."""
    return sorted(p.name[:-5] for p in _recipe_dir().iterdir() if p.name.endswith(".toml"))


def read_recipe(path: str | os.PathLike) -> Recipe:
    """A recipe from your own TOML file; errors name the file (and line, for TOML syntax)."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path}: not a valid recipe TOML file: {err}") from None
    name = os.path.splitext(os.path.basename(path))[0]
    return _from_toml(name, data, path)


def recipe(name: str) -> Recipe:
    """The shipped recipe ``name``, or a recipe file if ``name`` ends in ``.toml``."""
    if name.endswith(".toml"):
        return read_recipe(name)
    known = recipes()
    if name not in known:
        close = difflib.get_close_matches(name, known, n=3, cutoff=0.4)
        hint = f" Did you mean {', '.join(map(repr, close))}?" if close else ""
        raise ValueError(f"unknown recipe {name!r}.{hint} Known: {', '.join(known)}.")
    text = _recipe_dir().joinpath(f"{name}.toml").read_text()
    return _from_toml(name, tomllib.loads(text), f"recipe {name!r}")


def build(name_or_recipe: str | Recipe, *, seed: int | None = None) -> brdffit.Samples:
    """Synthesise a recipe's data set; ``seed`` overrides the recipe's own.

    The seed drives both the random geometry (if any) and the noise, so
    ``build(name)`` is bit-for-bit reproducible. ``meta.notes`` record the recipe
    name, its geometry spec, the seed, the model and the noise.
    """
    r = recipe(name_or_recipe) if isinstance(name_or_recipe, str) else name_or_recipe
    seed = r.seed if seed is None else check_seed("build", seed)
    model = make_model(r.model)
    geometry = make_geometry(r.geometry, seed=seed)
    return synthesize(
        model,
        geometry,
        noise=Noise.of(r.noise),
        seed=seed,
        source=f"data_synth recipe {r.name}",
        notes=(("recipe", r.name), ("geometry", json.dumps(r.geometry, sort_keys=True))),
    )
