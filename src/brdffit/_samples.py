"""``Samples``: the one in-memory form of reflectance measurements.

io readers return it, data_synth produces it, and the fitter consumes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from ._frame import (
    check_directions,
    dir_to_spherical,
    dirs_to_half_diff,
    half_diff_to_dirs,
    spherical_to_dir,
)


@dataclass(frozen=True)
class SampleMeta:
    """Where samples came from. Hashable, so it rides along as a static field.

    Attributes:
        source: the file path or generator description.
        format: e.g. ``"csv"``, ``"merl"``, ``"pbrt-brdf"``, ``"npz"``, ``"synthetic"``.
        units: units of ``values`` (``"sr^-1"``).
        n_dropped: samples flagged invalid in the source and dropped on load.
        n_negative: kept samples with at least one negative channel.
        notes: free-form ``(key, value)`` pairs (e.g. the recipe or seed).
    """

    source: str = ""
    format: str = ""
    units: str = "sr^-1"
    n_dropped: int = 0
    n_negative: int = 0
    notes: tuple[tuple[str, str], ...] = field(default_factory=tuple)


class Samples(eqx.Module):
    """Reflectance samples: direction pairs and per-channel BRDF values.

    Attributes:
        wi: ``(N, 3)`` unit vectors toward the light, local frame (normal ``+z``).
        wo: ``(N, 3)`` unit vectors toward the viewer.
        values: ``(N, C)`` BRDF values ``f`` in sr^-1 (without the cosine).
        weight: optional ``(N,)`` per-sample weights (``None`` means all 1).
        channels: channel names, e.g. ``("r", "g", "b")``, or wavelengths in nm.
        meta: :class:`SampleMeta`.
    """

    wi: Array
    wo: Array
    values: Array
    weight: Array | None = None
    channels: tuple = eqx.field(static=True, default=("r", "g", "b"))
    meta: SampleMeta = eqx.field(static=True, default=SampleMeta())

    def __check_init__(self):
        check_directions("Samples(wi)", self.wi)
        check_directions("Samples(wo)", self.wo)
        n = self.wi.shape[0]
        if self.wo.shape[0] != n or self.values.shape[0] != n or self.values.ndim != 2:
            raise ValueError(
                "`Samples`: wi (N, 3), wo (N, 3) and values (N, C) must agree, got "
                f"{self.wi.shape}, {self.wo.shape}, {self.values.shape}."
            )
        if self.values.shape[1] != len(self.channels):
            raise ValueError(
                f"`Samples`: values has {self.values.shape[1]} channels but channels="
                f"{self.channels!r}."
            )
        if self.weight is not None and self.weight.shape != (n,):
            raise ValueError(f"`Samples(weight)` must have shape ({n},), got {self.weight.shape}.")

    # -- sizes ---------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.wi.shape[0])

    @property
    def n_channels(self) -> int:
        return int(self.values.shape[1])

    # -- angles --------------------------------------------------------------
    @classmethod
    def from_angles(
        cls,
        theta_i: ArrayLike,
        phi_i: ArrayLike,
        theta_o: ArrayLike,
        phi_o: ArrayLike,
        values: ArrayLike,
        *,
        degrees: bool = False,
        **kwargs,
    ) -> Samples:
        """Build from spherical angles (radians, or degrees with ``degrees=True``)."""
        conv = np.deg2rad if degrees else np.asarray
        # NumPy angles: spherical_to_dir computes on the host (no program per operation)
        angles = (theta_i, phi_i, theta_o, phi_o)
        ti, pi_, to, po = (conv(np.asarray(a, np.float64)) for a in angles)
        values = jnp.asarray(values)
        if values.ndim == 1:
            values = values[:, None]
        return cls(spherical_to_dir(ti, pi_), spherical_to_dir(to, po), values, **kwargs)

    def angles(self, *, degrees: bool = False) -> tuple[Array, Array, Array, Array]:
        """``(theta_i, phi_i, theta_o, phi_o)``, radians unless ``degrees=True``."""
        ti, pi_ = dir_to_spherical(self.wi)
        to, po = dir_to_spherical(self.wo)
        out = (ti, pi_, to, po)
        return tuple(jnp.rad2deg(a) for a in out) if degrees else out

    @classmethod
    def from_half_diff(
        cls,
        theta_h: ArrayLike,
        phi_h: ArrayLike,
        theta_d: ArrayLike,
        phi_d: ArrayLike,
        values: ArrayLike,
        **kwargs,
    ) -> Samples:
        """Build from Rusinkiewicz half/difference angles (radians)."""
        wi, wo = half_diff_to_dirs(theta_h, phi_h, theta_d, phi_d)
        values = jnp.asarray(values)
        if values.ndim == 1:
            values = values[:, None]
        return cls(wi, wo, values, **kwargs)

    def half_diff(self) -> tuple[Array, Array, Array, Array]:
        """Rusinkiewicz angles ``(theta_h, phi_h, theta_d, phi_d)`` in radians."""
        return dirs_to_half_diff(self.wi, self.wo)

    # -- selection -------------------------------------------------------------
    def select(self, index) -> Samples:
        """A subset by boolean mask or integer index array (host-side, not jittable)."""
        index = np.asarray(index)

        def pick(a):  # on the host: a JAX gather (or jnp.asarray) compiles per index shape
            out = np.asarray(a)[index]
            return jax.device_put(out) if isinstance(a, Array) else out

        return Samples(
            pick(self.wi),
            pick(self.wo),
            pick(self.values),
            None if self.weight is None else pick(self.weight),
            channels=self.channels,
            meta=self.meta,
        )

    def with_meta(self, **changes) -> Samples:
        """A copy with some :class:`SampleMeta` fields replaced."""
        return Samples(
            self.wi,
            self.wo,
            self.values,
            self.weight,
            channels=self.channels,
            meta=replace(self.meta, **changes),
        )

    def with_values(self, values: ArrayLike, channels: tuple | None = None) -> Samples:
        """The same geometry with other values (e.g. RGB instead of spectral)."""
        values = jnp.asarray(values)
        return Samples(
            self.wi,
            self.wo,
            values,
            self.weight,
            channels=self.channels if channels is None else tuple(channels),
            meta=self.meta,
        )
