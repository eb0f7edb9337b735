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
for BRDF tables; the sandwich form is the default. The inverse is a
pseudo-inverse: a parameter the data cannot determine gets a large standard
error instead of a failure.
"""

from __future__ import annotations

import jax.numpy as jnp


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
    bread = jnp.linalg.pinv(jtj, hermitian=True)
    cov_sandwich = bread @ meat @ bread
    p = jtj.shape[0]
    s2 = jnp.sum(r * r) / jnp.maximum(n_res - p, 1)
    cov_classic = bread * s2
    t = transform_jac
    return t @ cov_sandwich @ t.T, t @ cov_classic @ t.T
