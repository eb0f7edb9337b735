r"""The Levenberg-Marquardt descent on normal equations formed once per linearisation.

optimistix's :class:`optimistix.DampedNewtonDescent` solves, at every step, the
augmented least-squares problem

.. math:: \begin{bmatrix} J \\ \sqrt{\lambda} I \end{bmatrix} \delta
          = \begin{bmatrix} r \\ 0 \end{bmatrix},

whose normal equations are :math:`(J^T J + \lambda I)\,\delta = J^T r`, with
:math:`\lambda = 1/\text{step size}` set by the trust region. Through
``lineax.Normal(lineax.Cholesky())`` that materialises the ``(n + p) x p``
augmented matrix and forms its normal matrix on *every* step, accepted or not,
although ``J`` and ``r`` change only when a step is accepted.

:class:`NormalDampedNewtonDescent` is the same descent with the work split as
MINPACK's ``lmpar`` splits it: ``query`` (called by optimistix once per accepted
point) forms ``J^T J`` and ``J^T r``; ``step`` (called once per trust-region
radius) adds ``lambda I`` and solves the ``p x p`` system with
``lineax.Cholesky``. Measured on the speed benchmark's Cook-Torrance fit (float64,
one XLA thread): the compiled solve took 1.0 against 1.4 ms at 1e3 samples and 140
against 165 ms at 1e5, in the same steps to the same cost.

The normal equations square the condition number of ``J``; fits use this descent
in float64 only (see :class:`~brdffit.fit._solve.SolveConfig`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
from jax import Array

#: :meth:`NormalDampedNewtonDescent.exhausted`: the relative cost reduction below
#: which no step is worth taking (MINPACK's ``ftol``; scipy's default is 1e-8). At
#: 1e-12 the speed benchmark's 1e4-sample fit stopped 1.3e-13 (relative) above the cost
#: that one more step reached, after which the reduction left was 1.8e-23 of the cost.
FTOL = 1e-14


class _NormalState(eqx.Module):
    jtj: Array  # J^T J at the last accepted point, (p, p)
    jtr: Array  # J^T r there, (p,)
    # R = 0.5 jtr^T jtj^-1 jtr, the cost reduction of the undamped step, where R could be
    # at most FTOL * cost; elsewhere a lower bound of R (above FTOL * cost)
    reduction: Array
    cost: Array  # 0.5 r^T r there


def indicators(channels, p: int) -> np.ndarray:
    """``(A, p)``: row ``a`` is one on the coordinates of parameter ``a``, zero elsewhere."""
    out = np.zeros((len(channels), p))
    for a, coords in enumerate(channels):
        out[a, list(coords)] = 1.0
    return out


def channel_normal(channels, jac, residual: Array, p: int, *, sandwich: bool = False):
    r"""``(J^T J, J^T r)`` of a Jacobian whose channels share no per-channel coordinate.

    The residuals are ``C`` channels one after another (row ``c n + k`` is channel
    ``c`` of sample ``k``). A BRDF's channel ``c`` depends on a per-channel parameter
    (``kd``, ``ks``) only through its entry ``c``, so each row of ``J`` has one
    non-zero per parameter ``a``: :math:`q_{a,c,k} = \partial r_{c,k} / \partial
    u_{a,c}` at the coordinate ``channels[a][c]`` (a shared parameter has the same
    coordinate in every channel). ``J`` applied to the indicator of parameter ``a``
    (ones on its coordinates) is therefore ``q_a``: ``A`` products give the whole
    Jacobian, where ``as_matrix`` needs ``p``, and its normal equations are per-channel
    ``A x A`` Gram matrices scattered into ``p x p``. With ``A = 4`` and ``p = 8``
    (Cook-Torrance, three channels) that is half the products and a quarter of the
    multiply-adds. ``jac`` is any lineax operator; ``sandwich=True`` adds the "meat"
    :math:`J^T \mathrm{diag}(r^2) J` of the sandwich covariance, formed alike.
    """
    index = np.asarray(channels)  # (A, C)
    n_par, n_ch = index.shape
    dtype = residual.dtype
    scatter = np.zeros((n_ch, n_par, p))  # one-hot: (c, a) -> coordinate
    for a in range(n_par):
        scatter[np.arange(n_ch), a, index[a]] = 1.0
    q = jax.vmap(jac.mv)(jnp.asarray(indicators(channels, p), dtype))
    q = q.reshape(n_par, n_ch, -1)
    r = residual.reshape(n_ch, -1)
    scatter = jnp.asarray(scatter, dtype)

    def spread(gram):  # (C, A, A) -> (p, p)
        return jnp.einsum("cap,cab,cbq->pq", scatter, gram, scatter)

    jtj = spread(jnp.einsum("ack,bck->cab", q, q))
    jtr = jnp.einsum("cap,ca->p", scatter, jnp.einsum("ack,ck->ca", q, r))
    if not sandwich:
        return jtj, jtr
    qr = q * r
    return jtj, jtr, spread(jnp.einsum("ack,bck->cab", qr, qr))


def _solve(matrix: Array, vector: Array) -> lx.Solution:
    """``matrix^-1 vector`` for a positive (semi)definite ``matrix``, by Cholesky."""
    operator = lx.MatrixLinearOperator(matrix, lx.positive_semidefinite_tag)
    return lx.linear_solve(operator, vector, lx.Cholesky(), throw=False)


class NormalDampedNewtonDescent(optx.AbstractDescent):
    """Damped Newton (Levenberg-Marquardt) steps ``-(J^T J + lambda I)^{-1} J^T r``.

    The solver's ``y`` must be a flat vector (``(p,)``): brdffit's solve iterates on
    one (see :func:`~brdffit.fit._solve.unravel`). ``lambda = 1 / step_size``, and a
    step size at or below the dtype's epsilon gives the largest finite ``lambda``
    (a zero step), both as in optimistix's ``damped_newton_step``.

    ``channels`` (static) says that the residuals are ``C`` channels one after another
    (row ``c n + k``) and that channel ``c`` depends on coordinate ``channels[a][c]`` of
    each parameter ``a`` and on no other: see :func:`channel_normal`. Without it, ``J``
    is taken as one channel with every coordinate a parameter of its own, that is as a
    dense matrix.
    """

    channels: tuple[tuple[int, ...], ...] | None = eqx.field(static=True, default=None)

    def init(self, y: Array, f_info_struct) -> _NormalState:
        del f_info_struct
        p = y.shape[-1]
        zero = jnp.zeros((), y.dtype)
        jtj, jtr = jnp.zeros((p, p), y.dtype), jnp.zeros((p,), y.dtype)
        return _NormalState(jtj, jtr, zero + jnp.inf, zero)

    def query(self, y: Array, f_info: optx.FunctionInfo.ResidualJac, state) -> _NormalState:
        del state
        p = y.shape[-1]
        channels = self.channels or tuple((j,) for j in range(p))
        jtj, jtr = channel_normal(channels, f_info.jac, f_info.residual, p)
        cost = 0.5 * jnp.sum(f_info.residual * f_info.residual)
        # R >= 0.5 |g|^2 / lambda_max(J^T J) >= 0.5 |g|^2 / trace(J^T J): while this bound
        # is above FTOL * cost (every step but the last few), R itself is not needed, and
        # its Cholesky solve is skipped (measured: 0.03 ms of a 1e3-sample fit)
        bound = 0.5 * (jtr @ jtr) / jnp.trace(jtj)
        reduction = jax.lax.cond(
            bound > FTOL * cost,
            lambda: bound,
            # NaN if J^T J is singular (a channel zero everywhere): then never exhausted
            lambda: 0.5 * jtr @ _solve(jtj, jtr).value,
        )
        return _NormalState(jtj, jtr, reduction, cost)

    def step(self, step_size: Array, state: _NormalState) -> tuple[Array, optx.RESULTS]:
        dtype = state.jtj.dtype
        ok = step_size > jnp.finfo(step_size.dtype).eps
        damping = jnp.where(ok, 1.0 / jnp.where(ok, step_size, 1.0), jnp.finfo(dtype).max)
        p = state.jtr.shape[0]
        solution = _solve(state.jtj + damping.astype(dtype) * jnp.eye(p, dtype=dtype), state.jtr)
        return -solution.value, optx.RESULTS.promote(solution.result)

    def exhausted(self, state: _NormalState) -> Array:
        r"""Whether even the undamped step would lower the cost by at most ``FTOL`` of it.

        At a minimum resolved to rounding, optimistix's Cauchy criterion (every change
        in ``y`` and in the residuals below ``atol + rtol |.|``) can stay unmet while
        no step can still be verified: a step that should lower the cost by a few ulps
        of it is rejected, the trust region shrinks, and the rejections run on until
        the steps fall below ``rtol`` (seen: 5 of 17 steps on a 1e3-sample fit, with
        ``y`` unchanged). This is MINPACK's ``ftol`` test on the Gauss-Newton step,
        the largest reduction the linear model offers:
        :math:`R = \tfrac12 g^T (J^T J)^{-1} g \le \text{FTOL} \cdot \text{cost}`.

        What it leaves: by Cauchy-Schwarz in the :math:`J^T J` metric, the remaining
        step moves a parameter by at most :math:`\sqrt{2R\,[(J^T J)^{-1}]_{jj}}`, that
        is at most :math:`\sqrt{\text{FTOL}\,(n - p)}` of its classic standard error:
        5e-5 of one at 2.5e5 residuals.
        """
        return state.reduction <= FTOL * state.cost
