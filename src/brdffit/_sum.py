r"""Sums of lobes: ``model_a + model_b`` (or ``Sum(a, b, ...)``) is a model.

.. math:: f(\omega_i, \omega_o) = \sum_j f_j(\omega_i, \omega_o)

A sum is a model like any other: the fitter, the JSON, the CLI, the renderer and
``data_synth`` read its parameters through the same methods (:meth:`Sum.parameters`,
:meth:`Sum.get`, :meth:`Sum.values`, :meth:`Sum.rebuild`, ...), with no code of their own
for sums.

**Names.** Each lobe's parameters are namespaced by the lobe's label: its registry name,
with ``2``, ``3``, ... appended to the second, third, ... lobe of the same name. The sum
``lambert+ggx+ggx`` has the parameters ``lambert.kd``, ``ggx.ks``, ``ggx.alpha``,
``ggx.eta``, ``ggx2.ks``, ``ggx2.alpha`` and ``ggx2.eta``: these are the keys of
``fit(init=..., fixed=..., bounds=...)``, of the fit JSON's ``params`` and of the CLI's
``--init ggx2.alpha=0.3``. Options are namespaced the same way (``microfacet.fresnel``),
beside the sum's own option ``diffuse``.

**One diffuse albedo.** A Lambertian ``kd`` in two lobes is one parameter twice (their
sum is all the data can tell). With ``diffuse="first"`` (the default) the first lobe that
has a parameter ``kd`` keeps it, and every later lobe's ``kd`` is held at 0: it is not a
parameter of the sum (the ``kd`` of ``ggx`` and ``ggx2`` above). A sum built by name
(``brdffit.model_class("lambert+ggx+ggx")``, ``fit(model="lambert+ggx+ggx")``) sets those
to 0; a sum of model objects must have them at 0 already. ``diffuse="each"`` keeps every
lobe's ``kd`` as a parameter.

**The registry.** ``brdffit.model_class("a+b+c")`` is the sum class of the registered
models ``a``, ``b`` and ``c``: calling it with no arguments builds every lobe at its
defaults, and with namespaced keyword arguments (``Sum(**{"ggx.alpha": 0.1})``) sets
them; :func:`brdffit.model_from_dict` reads its JSON back.

**The fit's guess** (:meth:`Sum.guess_grid`) takes each lobe's own candidates, gives the
``r``-th of ``R`` lobes of the same model and options the ``r``-th of ``R`` contiguous
parts of its first candidate axis (the lobe width, so that two GGX lobes start one narrow
and one wide, not as copies of each other), and then thins the longest axes until the
product grid has at most :data:`GRID_BUDGET` points.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from ._models import AbstractBRDF, Geometry
from ._parameters import Param, show

#: Most points of a sum's product guess grid (``Sum.guess_grid``).
GRID_BUDGET = 256

DIFFUSE = ("first", "each")


def _flatten(lobes) -> tuple[AbstractBRDF, ...]:
    out = []
    for lobe in lobes:
        if isinstance(lobe, Sum):
            out.extend(lobe.lobes)
        elif isinstance(lobe, AbstractBRDF):
            out.append(lobe)
        else:
            raise ValueError(
                f"`Sum(...)` adds brdffit models (AbstractBRDF), got {type(lobe).__name__}."
            )
    if len(out) < 2:
        raise ValueError(f"`Sum(...)` needs at least two lobes, got {len(out)}.")
    return tuple(out)


@functools.cache
def labels(classes: tuple[type, ...]) -> tuple[str, ...]:
    """Each lobe's label: its registry name, with 2, 3, ... on later lobes of that name."""
    seen: dict[str, int] = {}
    out = []
    for cls in classes:
        base = cls.name
        seen[base] = seen.get(base, 0) + 1
        out.append(base if seen[base] == 1 else f"{base}{seen[base]}")
    if len(set(out)) != len(out):
        raise ValueError(f"`Sum`: the lobe labels {out} collide; rename a model.")
    return tuple(out)


def _held(lobes, diffuse: str) -> frozenset[int]:
    """Indices of the lobes whose ``kd`` the sum holds at 0 (every ``kd`` after the first)."""
    if diffuse == "each":
        return frozenset()
    with_kd = [j for j, lobe in enumerate(lobes) if "kd" in lobe.parameters()]
    return frozenset(with_kd[1:])


class Sum(AbstractBRDF):
    r"""The sum of models (lobes), ``f = sum_j f_j``; see the module docstring.

    Args:
        *lobes: two or more brdffit models (sums among them are flattened).
        diffuse: ``"first"`` (default): only the first lobe with a ``kd`` fits it, the later
            ones hold theirs at 0; ``"each"``: every lobe's ``kd`` is a parameter.
        **named: for a sum class of the registry (``brdffit.model_class("a+b")``), the
            lobes' parameters and options by namespaced name, instead of ``lobes``.

    ``a + b`` is ``Sum(a, b)``. The channel counts of the lobes broadcast (a scalar ``kd``
    with a three-channel lobe gives three channels).
    """

    lobes: tuple[AbstractBRDF, ...]
    diffuse: str = eqx.field(static=True, default="first")
    lobe_classes: ClassVar[tuple[type, ...] | None] = None
    name: ClassVar[str] = "sum"

    def __new__(cls, *lobes, **named):
        # a sum of objects is an instance of its lobes' sum class, so that it rebuilds by
        # name (``type(model)(**values, **options)``) like a sum from the registry
        if cls.lobe_classes is None:
            cls = sum_class(tuple(type(lobe) for lobe in _flatten(lobes)))
        return super().__new__(cls)

    def __init__(self, *lobes, diffuse: str = "first", **named):
        classes = type(self).lobe_classes
        if diffuse not in DIFFUSE:
            raise ValueError(f"`Sum(diffuse=...)` must be 'first' or 'each', got {diffuse!r}.")
        if lobes:
            if named:
                raise ValueError(
                    f"`Sum(...)` takes lobes or namespaced values, not both: {sorted(named)}."
                )
            lobes = _flatten(lobes)
            if tuple(type(lobe) for lobe in lobes) != classes:
                raise ValueError(f"`{type(self).__name__}(...)`: lobes of other models.")
        else:
            lobes = _build(classes, named, diffuse)
        self.lobes = lobes
        self.diffuse = diffuse

    def __check_init__(self):
        labs = labels(type(self).lobe_classes)
        for j in _held(self.lobes, self.diffuse):
            kd = self.lobes[j].get("kd")
            if isinstance(kd, jax.core.Tracer):
                continue
            if np.any(np.asarray(kd, np.float64) != 0.0):
                raise ValueError(
                    f"`Sum(...)`: with diffuse='first' the diffuse albedo is the first lobe's "
                    f"kd; {labs[j]}.kd = {show(kd)}: give that lobe kd=0, or pass "
                    "diffuse='each' to fit every lobe's kd."
                )

    # -- the lobes' parameters, namespaced ----------------------------------------------------
    def _labels(self) -> tuple[str, ...]:
        return labels(type(self).lobe_classes)

    def _split(self, name: str) -> tuple[int, str]:
        label, _, param = name.partition(".")
        labs = self._labels()
        if label not in labs or not param:
            raise KeyError(f"{type(self).__name__} has no parameter {name!r}")
        return labs.index(label), param

    def parameters(self) -> dict[str, Param]:
        held = _held(self.lobes, self.diffuse)
        out = {}
        for j, (label, lobe) in enumerate(zip(self._labels(), self.lobes, strict=True)):
            for n, p in lobe.parameters().items():
                if not (j in held and n == "kd"):
                    out[f"{label}.{n}"] = dataclasses.replace(p, name=f"{label}.{n}")
        return out

    def get(self, name: str):
        j, param = self._split(name)
        if j in _held(self.lobes, self.diffuse) and param == "kd":
            raise KeyError(f"{name!r} is held at 0 (diffuse='first')")
        return self.lobes[j].get(param)

    def values(self) -> dict[str, np.ndarray]:
        held = _held(self.lobes, self.diffuse)
        out = {}
        for j, (label, lobe) in enumerate(zip(self._labels(), self.lobes, strict=True)):
            for n, v in lobe.values().items():
                if not (j in held and n == "kd"):
                    out[f"{label}.{n}"] = v
        return out

    def options(self) -> dict:
        out = {"diffuse": self.diffuse}
        for label, lobe in zip(self._labels(), self.lobes, strict=True):
            out.update({f"{label}.{k}": v for k, v in lobe.options().items()})
        return out

    def rebuild(self, **values) -> Sum:
        per_lobe = [{} for _ in self.lobes]
        for name, v in values.items():
            j, param = self._split(name)
            per_lobe[j][param] = v
        lobes = tuple(
            lobe.rebuild(**{**lobe.values(), **given})
            for lobe, given in zip(self.lobes, per_lobe, strict=True)
        )
        return type(self)(*lobes, diffuse=self.diffuse)

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, g: Geometry) -> Array:
        f = self.lobes[0].evaluate(g)
        for lobe in self.lobes[1:]:
            f = f + lobe.evaluate(g)
        return f

    # -- the fit's guess ----------------------------------------------------------------------
    def guess_grid(self, data) -> dict[str, Array]:
        """The lobes' candidates, split between repeated lobes and thinned to the budget."""
        held = _held(self.lobes, self.diffuse)
        axes = []  # [lobe index, position in the lobe, name, candidates]
        for j, (label, lobe) in enumerate(zip(self._labels(), self.lobes, strict=True)):
            params = lobe.parameters()
            grid = lobe.guess_grid(data)
            for pos, n in enumerate(n for n in params if n in grid):
                if not (j in held and n == "kd"):
                    axes.append([j, pos, f"{label}.{n}", jnp.ravel(jnp.asarray(grid[n]))])
        # repeated lobes: the r-th of R takes the r-th contiguous part of its first axis
        groups: dict = {}
        for j, lobe in enumerate(self.lobes):
            key = (type(lobe), tuple(sorted(lobe.options().items())))
            groups.setdefault(key, []).append(j)
        for members in groups.values():
            if len(members) < 2:
                continue
            for r, j in enumerate(members):
                first = next((a for a in axes if a[0] == j), None)
                if first is not None and first[3].shape[0] >= len(members):
                    values = jnp.sort(first[3])
                    size = values.shape[0]
                    lo, hi = (r * size) // len(members), ((r + 1) * size) // len(members)
                    first[3] = values[lo:hi]
        # thin the longest axis (the later one in its lobe on a tie) to the budget
        while math.prod(a[3].shape[0] for a in axes) > GRID_BUDGET:
            longest = max(axes, key=lambda a: (a[3].shape[0], a[1]))
            if longest[3].shape[0] <= 2:
                break
            longest[3] = longest[3][::2]
        return {a[2]: a[3] for a in axes}


def _build(classes, named: dict, diffuse: str) -> tuple[AbstractBRDF, ...]:
    """The lobes of a sum class from namespaced values and options; held ``kd`` at 0."""
    labs = labels(classes)
    per_lobe = [{} for _ in classes]
    for key, value in named.items():
        label, _, field = key.partition(".")
        if label not in labs or not field:
            raise ValueError(
                f"`{'+'.join(c.name for c in classes)}`: unknown argument {key!r}; the lobes "
                f"are {', '.join(labs)} (arguments 'lobe.name', e.g. '{labs[-1]}.alpha')."
            )
        per_lobe[labs.index(label)][field] = value
    lobes = [cls(**kw) for cls, kw in zip(classes, per_lobe, strict=True)]
    for j in _held(lobes, diffuse):
        if "kd" not in per_lobe[j]:
            lobe = lobes[j]
            values = lobe.values()
            lobes[j] = lobe.rebuild(**{**values, "kd": np.zeros_like(values["kd"])})
    return tuple(lobes)


@functools.cache
def sum_class(classes: tuple[type, ...]) -> type:
    """The sum class of the model classes ``classes`` (one class per tuple, cached)."""
    for cls in classes:
        if not (isinstance(cls, type) and issubclass(cls, AbstractBRDF)):
            raise ValueError(f"`Sum`: {cls!r} is not a brdffit model class.")
    labels(classes)  # the labels must not collide
    name = "+".join(cls.name for cls in classes)
    title = f"Sum[{name}]"
    doc = f"Sum of lobes {' + '.join(cls.__name__ for cls in classes)} (``{name}``)."
    return type(
        title,
        (Sum,),
        {
            "__module__": __name__,
            "__qualname__": title,
            "__doc__": doc,
            "lobe_classes": classes,
            "name": name,
            "channels_independent": all(c.channels_independent for c in classes),
            "isotropic": all(c.isotropic for c in classes),
        },
    )


__all__ = ["GRID_BUDGET", "Sum", "labels", "sum_class"]
