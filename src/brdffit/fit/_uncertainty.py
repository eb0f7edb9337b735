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
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl


def inverse(jtj):
    """``(J^T J)^{-1}`` by Cholesky; the pseudo-inverse where the factor fails (singular).

    See the module docstring. The factor and two triangular solves of the ``p x p``
    matrix also take a fifth of the time of ``pinv``'s eigendecomposition (measured on
    the CPU at ``p = 8``: 5 against 26 us).
    """
    factor = jnp.linalg.cholesky(jtj)
    regular = jnp.all(jnp.isfinite(factor))
    eye = jnp.eye(jtj.shape[0], dtype=jtj.dtype)
    return jax.lax.cond(
        regular,
        lambda: jsl.cho_solve((factor, True), eye),
        lambda: jnp.linalg.pinv(jtj, hermitian=True),
    )


def covariances(r, jtj, meat, transform_jac, n_res):
    """``(sandwich, classic)`` covariance matrices in physical units.

    Args:
        r: ``(n,)`` residuals at the solution.
        jtj: ``(p, p)`` normal matrix ``J^T J`` of the residual Jacobian ``J`` in
            unconstrained coordinates.
        meat: ``(p, p)`` ``J^T diag(r^2) J``.
        transform_jac: ``(q, p)`` Jacobian of the physical parameters.
        n_res: number of residuals that carry weight (padding excluded).
    """
    bread = inverse(jtj)
    cov_sandwich = bread @ meat @ bread
    p = jtj.shape[0]
    s2 = jnp.sum(r * r) / jnp.maximum(n_res - p, 1)
    cov_classic = bread * s2
    t = transform_jac
    return t @ cov_sandwich @ t.T, t @ cov_classic @ t.T
