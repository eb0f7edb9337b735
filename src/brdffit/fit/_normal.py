"""The normal equations of a residual whose channels are independent (no optimistix).

Shared by the solver's descent (:mod:`~brdffit.fit._solver`), the solve's summary and
the residual's Jacobian (:mod:`~brdffit.fit._residual`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array


def indicators(channels, p: int) -> np.ndarray:
    """``(A, p)``: row ``a`` is one on the coordinates of parameter ``a``, zero elsewhere."""
    out = np.zeros((len(channels), p))
    for a, coords in enumerate(channels):
        out[a, list(coords)] = 1.0
    return out


def channel_normal(channels, jvp, residual: Array, p: int, *, sandwich: bool = False):
    r"""``(J^T J, J^T r)`` (and ``J^T diag(r^2) J`` if ``sandwich``) of a residual Jacobian.

    The residuals are ``C`` channels one after another (row ``c n + k`` is channel ``c``
    of sample ``k``), and channel ``c`` depends on parameter ``a`` only through the
    coordinate ``channels[a][c]``. Each row of ``J`` then has one non-zero per parameter,
    and ``J`` applied to the indicator of parameter ``a`` is that column for every
    channel, ``q_a``: ``A`` products give the whole Jacobian, and its normal equations
    are per-channel ``A x A`` Gram matrices scattered into ``p x p``. With
    ``channels[j] = (j,)`` (one channel, every coordinate its own parameter) this is the
    dense ``J^T J``. ``jvp(t)`` is ``J t`` (a lineax operator's ``mv``, or a linearised
    function).
    """
    index = np.asarray(channels)  # (A, C)
    n_par, n_ch = index.shape
    dtype = residual.dtype
    scatter = np.zeros((n_ch, n_par, p))  # one-hot: (c, a) -> coordinate
    for a in range(n_par):
        scatter[np.arange(n_ch), a, index[a]] = 1.0
    q = jax.vmap(jvp)(jnp.asarray(indicators(channels, p), dtype))
    q = q.reshape(n_par, n_ch, -1)
    r = residual.reshape(n_ch, -1)
    scatter = jnp.asarray(scatter, dtype)

    def spread(gram):  # (C, A, A) -> (p, p)
        return jnp.einsum("cap,cab,cbq->pq", scatter, gram, scatter)

    jtj = spread(jnp.einsum("ack,bck->cab", q, q))
    jtr = jnp.einsum("cap,ca->p", scatter, jnp.einsum("ack,ck->ca", q, r))
    if not sandwich:
        return jtj, jtr
    qr = q * r[None]
    return jtj, jtr, spread(jnp.einsum("ack,bck->cab", qr, qr))
