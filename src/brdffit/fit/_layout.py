"""The solver's coordinates of a model: its free parameters as one flat vector.

A :class:`Layout` is read off a template model's declarations (no table of models):
which parameters are free (not ``fixed``), each one's shape (``(C,)`` per channel,
``()`` shared), and its constraint (after ``bounds``), from which the unconstrained
coordinate follows. The solver iterates on one flat vector of those coordinates: its
Jacobian is then one ``(C n) x p`` matrix that the linear solves use directly, where a
pytree of blocks would first be transposed and concatenated. :meth:`Layout.model`
turns a vector back into the model object with ``eqx.tree_at`` over the free leaves of
the template (which holds the fixed values and the static options).

A layout is hashable: with the template's static structure it keys the compiled solve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from .._parameters import Constraint, show


@dataclass(frozen=True)
class Layout:
    """Free parameter names, shapes and constraints, in solver order.

    Attributes:
        names: the free parameters (model names, e.g. ``"kd"``).
        shapes: ``(C,)`` or ``()`` each.
        constraints: each one's constraint (``bounds`` applied).
        n_channels: ``C``.
        independent: the model declares its channels independent (the fitter's
            Jacobian then takes one forward product per parameter).
    """

    names: tuple[str, ...]
    shapes: tuple[tuple[int, ...], ...]
    constraints: tuple[Constraint, ...]
    n_channels: int
    independent: bool

    @property
    def sizes(self) -> tuple[int, ...]:
        return tuple(math.prod(s) for s in self.shapes)

    @property
    def size(self) -> int:
        """``p``, the number of coordinates."""
        return sum(self.sizes)

    def unravel(self, v) -> dict:
        """Unconstrained values by name from the flat vector ``v`` (``(..., p)``)."""
        out, at = {}, 0
        for name, size, shape in zip(self.names, self.sizes, self.shapes, strict=True):
            out[name] = v[..., at : at + size].reshape(v.shape[:-1] + shape)
            at += size
        return out

    def physical(self, v) -> dict:
        """Physical values by name from the flat vector ``v`` (jittable)."""
        u = self.unravel(v)
        return {n: c.to_physical(u[n]) for n, c in zip(self.names, self.constraints, strict=True)}

    def model(self, v, template):
        """The model with its free parameters set from ``v`` (jittable)."""
        if not self.names:
            return template
        return template.replace(**self.physical(v))

    def flat_physical(self, v):
        """The physical values of ``v`` as one flat vector (for the covariance's ``T``)."""
        phys = self.physical(v)
        return jnp.concatenate([jnp.ravel(phys[n]) for n in self.names])

    def to_unconstrained(self, values: dict, check: bool = True) -> np.ndarray:
        """The flat unconstrained vector of physical ``values`` (host, float64).

        Raises ``ValueError`` naming the parameter and its range if a value is outside
        the open range that the transform reaches (``check=False``: the caller has
        tested that).
        """
        parts = []
        for name, shape, c in zip(self.names, self.shapes, self.constraints, strict=True):
            x = np.asarray(values[name], np.float64)
            if x.shape != shape:
                x = np.broadcast_to(x, shape)
            if check and not c.contains(x).all():
                raise ValueError(
                    f"{name!r}: start value {show(x)} is outside the open range "
                    f"{c.describe()} that a fit moves in"
                )
            parts.append(c.to_unconstrained(x).ravel())
        return np.concatenate(parts) if parts else np.zeros(0)

    def channel_index(self) -> tuple[tuple[int, ...], ...]:
        """``index[a][c]``: the coordinate of free parameter ``a`` that channel ``c`` uses.

        A per-channel parameter has one coordinate per channel, a shared one the same
        coordinate in every channel.
        """
        index, at = [], 0
        for size in self.sizes:
            c = self.n_channels
            index.append(tuple(at + k for k in range(c)) if size > 1 else (at,) * c)
            at += size
        return tuple(index)
