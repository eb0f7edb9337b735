"""The evaluation cost of a model: nanoseconds per ``f(wi, wo)`` sample, float32, compiled."""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["ns_per_sample"]


def _float32(tree):
    def cast(x):
        if isinstance(x, jax.Array | np.ndarray) and jnp.issubdtype(x.dtype, jnp.floating):
            return jnp.asarray(x, jnp.float32)
        return x

    return jax.tree_util.tree_map(cast, tree)


@jax.jit
def _eval(model, wi, wo):
    return model(wi, wo)


def ns_per_sample(model, *, n: int = 1 << 16, repeats: int = 7, seed: int = 0) -> float:
    """Wall nanoseconds per sample of ``model(wi, wo)`` on ``n`` random pairs, float32.

    The model's arrays are cast to float32 and the call is jitted and run twice before
    timing (compilation and warm-up excluded); the figure is the fastest of ``repeats``
    runs divided by ``n`` (the fastest, because other work on the machine only ever adds
    time). Directions are uniform on the upper hemisphere.
    """
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.0, 1.0, (2, n))
    phi = rng.uniform(0.0, 2 * np.pi, (2, n))
    r = np.sqrt(1.0 - z * z)
    d = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1).astype(np.float32)
    with jax.enable_x64(False):
        m32 = _float32(model)
        wi, wo = jnp.asarray(d[0]), jnp.asarray(d[1])
        for _ in range(2):
            jax.block_until_ready(_eval(m32, wi, wo))
        best = np.inf
        for _ in range(int(repeats)):
            t = time.perf_counter()
            jax.block_until_ready(_eval(m32, wi, wo))
            best = min(best, time.perf_counter() - t)
    return float(best / n * 1e9)
