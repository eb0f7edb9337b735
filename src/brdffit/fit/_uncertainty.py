r"""Standard errors of fitted parameters.

At the solution ``u*`` (unconstrained coordinates) with residuals ``r`` (length
``n``) and Jacobian ``J = dr/du`` (``n x p``):

- **sandwich** (heteroscedasticity-consistent, White 1980, HC0):

  .. math:: \Sigma_u = (J^T J)^{-1} J^T \mathrm{diag}(r^2) J (J^T J)^{-1}

- **classic**: :math:`\Sigma_u = (J^T J)^{-1} s^2` with :math:`s^2 = r^T r / (n - p)`.

Both are mapped to physical units by the Jacobian ``T = dx/du`` of the
parameter transform (and of derived parameters such as the coupled ``kd``):
:math:`\Sigma_x = T \Sigma_u T^T`. Measurement noise is roughly proportional to
the signal and highlights are orders of magnitude brighter than the diffuse
part, so the constant-variance assumption behind the classic form does not hold
for BRDF tables; the sandwich form is the default.

``(J^T J)^{-1}`` comes from a Cholesky factor. A parameter at its bound 0 (a ``kd``
whose ``log`` runs to ``-inf``) makes ``J^T J`` ill-conditioned, not singular: its
column ``x df/dx`` vanishes with ``x``, and the factor, unaffected by the scale of a
coordinate, still gives through ``T`` the standard error the data put on ``x`` itself
(cayman.brdf's red ``kd`` of 4e-19: 0.0041, beside 0.0044 and 0.0048 for green and
blue; a pseudo-inverse, which drops such a direction, gave 7e-40). Only where the factor
fails (a parameter that no residual depends on, such as the ``kd`` of a channel that is
zero everywhere) is the pseudo-inverse used instead, and that parameter's standard
error is then 0, not a failure: read it as undetermined.

The compiled solve computes both forms, with the factor of the Jacobi-scaled
``J^T J`` (:func:`~brdffit.fit._solver.cholesky_solve`, so the program calls no
LAPACK); the host computes them again here, in float64 numpy, only where that factor
failed: the pseudo-inverse's branch in the compiled program alone doubled the compile
time of a fit.
"""

from __future__ import annotations

import numpy as np


def inverse(jtj: np.ndarray) -> np.ndarray:
    """``(J^T J)^{-1}`` by Cholesky; the pseudo-inverse where the factor fails (singular)."""
    try:
        factor = np.linalg.cholesky(jtj)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(jtj, hermitian=True)
    inv_factor = np.linalg.inv(factor)
    return inv_factor.T @ inv_factor


def covariances(rss: float, jtj, meat, transform_jac, n_res: int):
    """``(sandwich, classic)`` covariance matrices in physical units (host, float64).

    Args:
        rss: ``r^T r`` of the residuals at the solution.
        jtj: ``(p, p)`` normal matrix ``J^T J`` of the residual Jacobian ``J`` in
            unconstrained coordinates.
        meat: ``(p, p)`` ``J^T diag(r^2) J``.
        transform_jac: ``(q, p)`` Jacobian of the physical parameters.
        n_res: number of residuals that carry weight (padding excluded).
    """
    jtj, meat, t = (np.asarray(a, np.float64) for a in (jtj, meat, transform_jac))
    if not (np.isfinite(jtj).all() and np.isfinite(meat).all()):
        nan = np.full((t.shape[0], t.shape[0]), np.nan)
        return nan, nan
    return physical(inverse(jtj), meat, t, float(rss), int(n_res), np)


def physical(bread, meat, t, rss, n_res, xp):
    """Both covariances in physical units from ``bread = (J^T J)^{-1}`` (``xp``: numpy or
    jax.numpy, for the host and the compiled solve)."""
    p = bread.shape[0]
    dof = xp.maximum(n_res - p, 1)
    cov_classic = bread * (rss / xp.asarray(dof, bread.dtype))
    return t @ (bread @ meat @ bread) @ t.T, t @ cov_classic @ t.T


def correlation(cov, xp=np):
    """The correlation matrix of a covariance (0 where a variance is 0)."""
    d = xp.sqrt(xp.abs(xp.diagonal(cov)))
    inv = 1.0 / xp.where(d > 0, d, xp.inf)
    return cov * inv[:, None] * inv[None, :]
