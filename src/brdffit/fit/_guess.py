r"""The data-driven starts of a fit, by variable projection on a grid (any model).

Nothing here knows a model: everything comes from the declarations.

1. **Grid.** Each free nonlinear parameter without a user start takes its candidate
   values from ``model.guess_grid(data)`` (by default its declared ``grid``); the
   grid is their product.
2. **Linear parameters.** A model is affine in its ``linear`` parameters jointly
   (``f = b_0 + sum_j x_j b_j`` per channel, with the ``b`` set by the nonlinear ones:
   a diffuse level, a specular scale). At each grid point the model itself is
   evaluated with the linear parameters at 0 and at 1 (no formula is repeated here),
   and per channel the ``x`` follow from a non-negative least-squares solve (exact,
   over every subset of active parameters). Its weights linearise the fit's metric
   around the data (``cos theta_i`` for ``cosine-weighted``,
   ``cos_i/(1 + f cos_i)`` for ``log``, ``f^{-2/3}/3`` for ``cube-root``, the same of
   ``f cos_i`` for ``lightness``), so the
   guess minimises nearly what the fit will.
3. **Score.** Each grid point's residual sum of squares in the fit's metric.
4. **Starts.** The best grid point for each value of the first gridded parameter (a
   lobe width, say) in order of score, then the next best overall, up to
   ``multistart``: the starts spread over the widths that the data allow, so that a
   narrow highlight on a bright diffuse base gets a start of its own.

Tables of more than 4096 samples run the grid on 4096 of them: the 1024 brightest
(the highlight, which a sharp lobe confines to a few samples) and 3072 at an even
stride (the rest).
"""

from __future__ import annotations

import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np

from ._metrics import residual
from ._residual import model_values

_GRID_BRIGHT, _GRID_STRIDED = 1024, 3072
#: Grid points evaluated together (vectorised); more would leave the cache.
_BATCH = 8


def grid_subset(values: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Indices of the samples the grid search uses (host): those with weight, all of them
    up to 4096, else the brightest and a strided set of them. Padding rows (weight 0, as
    fit_many adds) take no place of a sample; they only fill the subset up to
    ``min(n, 4096)`` rows, so that its shape, and so its program, is that of the table's."""
    n = values.shape[1]
    size = min(n, _GRID_BRIGHT + _GRID_STRIDED)
    real = np.flatnonzero(weight > 0)
    if real.size <= size:
        fill = np.flatnonzero(weight <= 0)[: size - real.size]
        return np.concatenate([real, fill])
    brightness = values[:, real].mean(axis=0)
    bright = real[np.argpartition(-brightness, _GRID_BRIGHT)[:_GRID_BRIGHT]]
    strided = real[np.linspace(0, real.size - 1, _GRID_STRIDED).round().astype(np.int64)]
    return np.concatenate([bright, strided])


def _metric_weight(metric: str, values, cos_i, weight):
    """``(C, n)`` weights of a linear least-squares fit that linearises ``metric``."""
    w = jnp.broadcast_to(weight, values.shape)
    cos_i = jnp.broadcast_to(cos_i, values.shape)
    if metric == "l2":
        return w
    if metric == "cosine-weighted":
        return w * cos_i
    if metric == "log":
        return w * cos_i / (1.0 + jnp.maximum(values * cos_i, 0.0))
    if metric in ("cube-root", "lightness"):
        x = values * cos_i if metric == "lightness" else values
        # the floor from the samples with weight (padding rows hold zeros)
        used = w > 0
        mean = jnp.sum(jnp.where(used, jnp.abs(x), 0.0)) / jnp.maximum(
            jnp.sum(used, dtype=x.dtype), 1
        )
        floor = 1e-3 * jnp.maximum(mean, jnp.finfo(values.dtype).tiny)
        scale = cos_i if metric == "lightness" else 1.0
        return w * scale * jnp.maximum(jnp.abs(x), floor) ** (-2.0 / 3.0) / 3.0
    raise ValueError(metric)


def _spd_solve(a, b):
    """``a^-1 b`` for a small symmetric positive definite ``a``: Cholesky, unrolled.

    Written out element by element (the size is static and tiny), so that under
    ``vmap`` over channels, subsets and grid points it is plain vectorised arithmetic.
    """
    n = a.shape[-1]
    tiny = jnp.finfo(a.dtype).tiny
    low = [[None] * n for _ in range(n)]
    for j in range(n):
        d = jnp.sqrt(jnp.maximum(a[j, j] - sum(low[j][k] ** 2 for k in range(j)), tiny))
        low[j][j] = d
        for i in range(j + 1, n):
            low[i][j] = (a[i, j] - sum(low[i][k] * low[j][k] for k in range(j))) / d
    z = []
    for i in range(n):  # L z = b
        z.append((b[i] - sum(low[i][k] * z[k] for k in range(i))) / low[i][i])
    x = [None] * n
    for i in reversed(range(n)):  # L^T x = z
        x[i] = (z[i] - sum(low[k][i] * x[k] for k in range(i + 1, n))) / low[i][i]
    return jnp.stack(x)


def _nnls(a, b):
    """``argmin_{x >= 0} x^T a x - 2 b^T x`` for small ``a`` (L x L), by trying every subset."""
    n = a.shape[-1]
    masks = np.array(list(itertools.product((0.0, 1.0), repeat=n)), dtype=np.float64)
    ridge = 1e-12 * jnp.trace(a) + jnp.finfo(a.dtype).tiny

    def one(mask):
        mask = jnp.asarray(mask, a.dtype)
        outer = mask[:, None] * mask[None, :]
        sub = a * outer + jnp.diag(1.0 - mask) + ridge * jnp.eye(n, dtype=a.dtype)
        x = _spd_solve(sub, b * mask) * mask
        ok = jnp.all(x >= 0) & jnp.all(jnp.isfinite(x))
        cost = x @ a @ x - 2.0 * b @ x
        return x, jnp.where(ok, cost, jnp.inf)

    xs, costs = jax.vmap(one)(masks)
    return xs[jnp.argmin(costs)]


def grid_search(template, data: dict, metric: str, gridded: tuple[str, ...], linear: tuple):
    """Score every grid point (jittable); see the module docstring.

    Args:
        template: the model with every parameter at its start or fixed value.
        data: ``wi (n, 3)``, ``wo``, ``values (C, n)``, ``weight (n,)``: the grid subset.
        gridded: the nonlinear parameters on the grid, in order.
        linear: the linear parameters to solve for.

    Returns:
        ``(grid, scores, solved)``: each gridded parameter's value at every point
        (``(G,)`` each), the metric's sum of squares ``(G,)``, and each linear
        parameter's solved value ``(G, C)``.
    """
    params = template.parameters()
    candidates = template.guess_grid(data)
    axes = [jnp.asarray(candidates[n], data["values"].dtype).reshape(-1) for n in gridded]
    mesh = jnp.meshgrid(*axes, indexing="ij") if axes else []
    grid = {n: m.reshape(-1) for n, m in zip(gridded, mesh, strict=True)}
    n_points = math.prod(int(a.shape[0]) for a in axes)
    n_ch = data["values"].shape[0]
    cos_i = data["wi"][:, 2]
    w = _metric_weight(metric, data["values"], cos_i, data["weight"])
    w2 = w * w

    def shaped(name, value):
        return jnp.broadcast_to(value, jnp.shape(template.get(name))).astype(value.dtype)

    def point(k):
        model = template.replace(**{n: shaped(n, grid[n][k]) for n in gridded})
        zero = {n: jnp.zeros_like(model.get(n)) for n in linear}
        base = model_values(model.replace(**zero), data)  # (C, n)
        basis = []
        for n in linear:
            one = {**zero, n: jnp.ones_like(model.get(n))}
            basis.append(model_values(model.replace(**one), data) - base)
        if linear:
            b = jnp.stack(basis, 1)  # (C, L, n)
            a = jnp.einsum("cjn,cln,cn->cjl", b, b, w2)
            rhs = jnp.einsum("cjn,cn,cn->cj", b, data["values"] - base, w2)
            x = jax.vmap(_nnls)(a, rhs)  # (C, L)
            hi = jnp.asarray([params[n].constraint.hi for n in linear], x.dtype)
            x = jnp.minimum(x, hi[None, :])
            pred = base + jnp.einsum("cl,cln->cn", x, b)
        else:
            x = jnp.zeros((n_ch, 0), base.dtype)
            pred = base
        r = residual(metric, pred, data["values"], cos_i, data["weight"], channel_axis=0)
        ss = jnp.sum(r * r)
        return jnp.where(jnp.isfinite(ss), ss, jnp.inf), x.T  # (L, C)

    # the points in batches of _BATCH, one batch after another ((G, n) intermediates would
    # not stay in cache); the last batch padded with the last point, since lax.map
    # compiles a remainder as a second copy of the whole evaluation
    points = jnp.minimum(jnp.arange(-(-n_points // _BATCH) * _BATCH), n_points - 1)
    if n_points == 1 and not gridded:
        scores, solved = jax.tree_util.tree_map(lambda a: a[None], point(0))
    elif not linear:
        # the scores alone: lax.map's batching fails on the empty (0, C) solved values
        scores = jax.lax.map(lambda k: point(k)[0], points, batch_size=_BATCH)[:n_points]
        solved = None
    else:
        scores, solved = jax.lax.map(point, points, batch_size=_BATCH)
        scores, solved = scores[:n_points], solved[:n_points]
    return grid, scores, {n: solved[:, j] for j, n in enumerate(linear)}


def pick_starts(grid: dict, scores: np.ndarray, gridded: tuple[str, ...], n: int) -> np.ndarray:
    """Indices of ``n`` grid points: the best per value of the first gridded parameter,
    by score, then the best of the rest (host)."""
    order = np.argsort(np.where(np.isfinite(scores), scores, np.inf), kind="stable")
    chosen = []
    if gridded:
        first = np.asarray(grid[gridded[0]])
        seen = set()
        for k in order:
            if first[k] not in seen and np.isfinite(scores[k]):
                seen.add(first[k])
                chosen.append(int(k))
    chosen = chosen[:n]
    for k in order:
        if len(chosen) >= n:
            break
        if int(k) not in chosen:
            chosen.append(int(k))
    # the best point first: it is the start a single-start fit uses
    return np.asarray(sorted(chosen, key=lambda k: scores[k]))
