"""Gaussian mixture regression (Malekzadeh, Calinon et al. 2014, eq. 3).

Notation
--------
A fitted GMM over xi = [xi^I; xi^O] (input dims I, output dims O) has, per component i,
mu_i = [mu_i^I; mu_i^O] and S_i = [[S_i^II, S_i^IO], [S_i^OI, S_i^OO]].

For an input x (one row of ``x_in``):
  h_i(x)   = pi_i N(x | mu_i^I, S_i^II) / sum_k pi_k N(x | mu_k^I, S_k^II)   (log space)
  m_i(x)   = mu_i^O + S_i^OI (S_i^II)^-1 (x - mu_i^I)        conditional mean of component i
  C_i      = S_i^OO - S_i^OI (S_i^II)^-1 S_i^IO               conditional covariance of i
  mean(x)  = sum_i h_i m_i                                    eq. (3), a convex combination

Output covariance, two choices:
  "total"  sum_i h_i (C_i + m_i m_i^T) - mean mean^T, the exact covariance of the conditional
           mixture (law of total covariance; PbDlib's choice).  It is computed in the equivalent
           centred form sum_i h_i (C_i + (m_i - mean)(m_i - mean)^T), which avoids cancellation.
  "paper"  sum_i h_i^2 C_i, the expression printed as eq. (3) in the paper.

Speed
-----
Everything that depends on the GMM and the split of dims but not on x is computed once by
``condition`` (Cholesky factors L_i of S_i^II and their inverses, log-determinants, the gains
S_i^OI (S_i^II)^-1, the C_i); a query is then one batched product [z_i | gain_i (x - mu_i^I)] =
(x - mu_i^I) [L_i^-T | gain_i^T] per component, with z_i = L_i^-1 (x - mu_i^I), and
responsibilities normalised after subtracting their maximum (log-sum-exp).  ``mean_on_grid``
evaluates the mean on a tensor grid of inputs (DS-GMR's t x s grid) from per-axis terms: the
quadratic forms and conditional means are affine in each input, so only their sums over the
axes are formed on the grid.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from stiffflop_learning.gmm import GMM

_COVARIANCE_MODES = ("total", "paper")
_LOG_2PI = np.log(2.0 * np.pi)


def _check_dims(dims: Sequence[int], name: str, dim: int) -> tuple[int, ...]:
    try:  # a flat sequence of ints (Python or numpy integers, not bools or floats)
        values = tuple(operator.index(d) for d in dims if not isinstance(d, bool | np.bool_))
        if len(values) != len(dims):
            raise TypeError
    except TypeError:
        raise ValueError(f"{name}={dims!r} must be a non-empty sequence of ints") from None
    if not values:
        raise ValueError(f"{name}={dims!r} must be a non-empty sequence of ints")
    if min(values) < 0 or max(values) >= dim:
        raise ValueError(f"{name}={list(values)} out of range; allowed dims are 0..{dim - 1}")
    if len(set(values)) != len(values):
        raise ValueError(f"{name}={list(values)} repeats a dimension")
    return values


@dataclass(frozen=True, eq=False)
class ConditionalGMM:
    """GMR of one GMM for one split of dims, with every x-independent term precomputed.

    mu_in (K, Di), mu_out (K, Do): the component centres split; proj (K, Di, Di + Do):
    [L_i^-T | gain_i^T] with gain_i = S_i^OI (S_i^II)^-1; log_const (K,):
    log pi_i - (Di log 2 pi + log|S_i^II|) / 2; cond_covs (K, Do, Do): the C_i.
    Built by ``condition``; ``predict`` and ``mean`` take (N, Di) inputs in in_dims order.
    """

    in_dims: tuple[int, ...]
    out_dims: tuple[int, ...]
    mu_in: np.ndarray
    mu_out: np.ndarray
    proj: np.ndarray
    log_const: np.ndarray
    cond_covs: np.ndarray

    @property
    def n_in(self) -> int:
        return self.mu_in.shape[1]

    def _check_inputs(self, x_in) -> np.ndarray:
        x_in = np.asarray(x_in, dtype=float)
        if x_in.ndim != 2 or x_in.shape[1] != self.n_in:
            raise ValueError(
                f"x_in must be (N, {self.n_in}) to match in_dims={list(self.in_dims)}; "
                f"got {x_in.shape}"
            )
        if not np.all(np.isfinite(x_in)):
            raise ValueError("x_in has non-finite entries; only finite inputs allowed")
        return x_in

    def _components(self, x_in: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Responsibilities h (K, N) and component conditional means m_i(x) (K, N, Do)."""
        n_in = self.n_in
        mapped = (x_in[None] - self.mu_in[:, None]) @ self.proj  # (K, N, Di + Do)
        z = mapped[..., :n_in]  # L_i^-1 (x - mu_i^I)
        quad = np.einsum("kna,kna->kn", z, z)
        log_weighted = self.log_const[:, None] - 0.5 * quad  # log pi_i N(x | mu_i^I, S_i^II)
        cond_means = self.mu_out[:, None] + mapped[..., n_in:]  # mu^O + gain (x - mu^I)
        return _responsibilities(log_weighted, in_place=True), cond_means

    def mean(self, x_in) -> np.ndarray:
        """Conditional mean (N, Do) of the outputs given inputs x_in (N, Di)."""
        h, cond_means = self._components(self._check_inputs(x_in))
        return np.einsum("kn,kno->no", h, cond_means)  # sum_i h_i m_i

    def predict(self, x_in, *, covariance: str = "total") -> tuple[np.ndarray, np.ndarray]:
        """Conditional mean (N, Do) and covariance (N, Do, Do); see ``gmr``."""
        if covariance not in _COVARIANCE_MODES:
            raise ValueError(f"covariance={covariance!r}; allowed: {_COVARIANCE_MODES}")
        h, cond_means = self._components(self._check_inputs(x_in))
        mean = np.einsum("kn,kno->no", h, cond_means)  # sum_i h_i m_i
        n_comp, n_points, n_out = cond_means.shape
        flat_covs = self.cond_covs.reshape(n_comp, n_out * n_out)
        if covariance == "paper":
            cov = (h * h).T @ flat_covs  # sum_i h_i^2 C_i
            return mean, cov.reshape(n_points, n_out, n_out)
        dev = cond_means - mean  # m_i - mean, (K, N, Do)
        weighted = (h[..., None] * dev).transpose(1, 2, 0)  # (N, Do, K)
        spread = weighted @ dev.transpose(1, 0, 2)  # sum_i h_i (m_i - mean)(m_i - mean)^T
        cov = (h.T @ flat_covs).reshape(n_points, n_out, n_out) + spread  # + sum_i h_i C_i
        return mean, cov

    def mean_on_grid(self, axes: Sequence[np.ndarray]) -> np.ndarray:
        """Conditional mean (n_1, ..., n_Di, Do) on the tensor grid of the 1-D ``axes``.

        The numbers of ``mean`` on the flattened grid (``indexing="ij"``), to round-off, from
        per-axis terms: with L_i^-1 lower-triangular, z_ia = sum_(d <= a) (L_i^-1)_ad
        (g_d - mu_id), and m_i = mu_i^O + sum_d gain_i[:, d] (g_d - mu_id), so the grid
        mean sum_i h_i m_i is, for each axis d, a product over i batched along that axis.
        """
        if len(axes) != self.n_in:
            raise ValueError(f"axes must hold {self.n_in} grids (one per input); got {len(axes)}")
        axes = [np.asarray(axis, dtype=float) for axis in axes]
        for d, axis in enumerate(axes):
            if axis.ndim != 1 or axis.size == 0 or not np.all(np.isfinite(axis)):
                raise ValueError(f"axes[{d}] must be a non-empty finite 1-D grid")
        n_in, n_comp, n_out = self.n_in, self.mu_in.shape[0], self.mu_out.shape[1]
        shape = tuple(axis.size for axis in axes)
        offsets = [axis[None, :] - self.mu_in[:, d, None] for d, axis in enumerate(axes)]

        def on_axis(values: np.ndarray, d: int) -> np.ndarray:  # (K, n_d) -> (K, 1.., n_d, 1..)
            return values.reshape((n_comp,) + tuple(-1 if e == d else 1 for e in range(n_in)))

        def z_row(a: int) -> np.ndarray:  # z_ia, broadcast over the axes d <= a it depends on
            z_a = on_axis(offsets[0] * self.proj[:, 0, a, None], 0)
            for d in range(1, a + 1):
                z_a = z_a + on_axis(offsets[d] * self.proj[:, d, a, None], d)
            return z_a

        partial = on_axis(self.log_const[:, None], 0)  # log_const_i - sum_(a < Di-1) z_ia^2 / 2
        for a in range(n_in - 1):
            partial = partial - 0.5 * z_row(a) ** 2
        log_weighted = z_row(n_in - 1)  # a new full-grid array (all axes), updated in place
        log_weighted *= log_weighted
        log_weighted *= -0.5
        log_weighted += partial  # log pi_i N(x | mu_i^I, S_i^II) = log_const_i - |z_i|^2 / 2
        h = _responsibilities(log_weighted, in_place=True)  # (K, n_1, ..., n_Di)

        mean = np.empty(shape + (n_out,))
        for d in reversed(range(n_in)):  # sum_i h_i [gain_i[:, d] (g_d - mu_id) (+ mu_i^O)]
            coef = offsets[d][..., None] * self.proj[:, d, None, n_in:]  # (K, n_d, Do)
            if d == 0:
                coef += self.mu_out[:, None, :]
            others = tuple(e + 1 for e in range(n_in) if e != d)
            h_d = h.transpose((d + 1,) + others + (0,))  # (n_d, other axes..., K)
            batched = h_d.reshape(shape[d], -1, n_comp)
            coef = coef.transpose(1, 0, 2)  # (n_d, K, Do)
            to_d = (d,) + tuple(e for e in range(n_in + 1) if e != d)  # axis d first
            if d == n_in - 1 and n_in <= 2:  # written straight into mean (a view for Di <= 2)
                target = mean.transpose(to_d).reshape(batched.shape[:2] + (n_out,))
                np.matmul(batched, coef, out=target)
                continue
            term = np.matmul(batched, coef).reshape(h_d.shape[:-1] + (n_out,))
            back = np.argsort(to_d)  # the inverse permutation: axis d back in place
            if d == n_in - 1:
                mean[...] = term.transpose(back)
            else:
                mean += term.transpose(back)
        return mean


def _responsibilities(log_weighted: np.ndarray, *, in_place: bool = False) -> np.ndarray:
    """h_i = exp(l_i - max) / sum_k exp(l_k - max) along axis 0 (log-sum-exp shift)."""
    h = log_weighted if in_place else log_weighted.copy()
    h -= np.max(h, axis=0)
    np.exp(h, out=h)
    h /= np.sum(h, axis=0)
    return h


def condition(gmm: GMM, in_dims: Sequence[int], out_dims: Sequence[int]) -> ConditionalGMM:
    """Precompute GMR of ``gmm`` for outputs ``out_dims`` given inputs ``in_dims``."""
    if gmm.means is None:
        raise ValueError("GMM is not fitted; call fit(X) or use GMM.from_parameters")
    dim = gmm.dim
    in_dims = _check_dims(in_dims, "in_dims", dim)
    out_dims = _check_dims(out_dims, "out_dims", dim)
    overlap = sorted(set(in_dims) & set(out_dims))
    if overlap:
        raise ValueError(f"in_dims and out_dims overlap on {overlap}; they must be disjoint")
    in_idx, out_idx = np.array(in_dims), np.array(out_dims)
    covs = gmm.covariances
    s_ii = covs[:, in_idx[:, None], in_idx]  # (K, Di, Di)
    s_oi = covs[:, out_idx[:, None], in_idx]  # (K, Do, Di)
    s_oo = covs[:, out_idx[:, None], out_idx]
    n_in = in_idx.size
    try:
        chol = np.linalg.cholesky(s_ii)  # L_i, S_i^II = L_i L_i^T
    except np.linalg.LinAlgError:
        for i, block in enumerate(s_ii):  # name the first block that does not factorise
            try:
                np.linalg.cholesky(block)
            except np.linalg.LinAlgError:
                raise ValueError(
                    f"input block S^II of component {i} is not positive-definite"
                ) from None
        raise
    chol_inv = np.tril(np.linalg.inv(chol))  # L_i^-1, lower-triangular (tril drops round-off)
    chol_inv_t = chol_inv.transpose(0, 2, 1)
    half = s_oi @ chol_inv_t  # S^OI L^-T
    gain_t = (half @ chol_inv).transpose(0, 2, 1)  # gain^T, gain = S^OI (S^II)^-1
    proj = np.concatenate([chol_inv_t, gain_t], axis=2)  # z^T = (x - mu)^T L^-T
    log_det = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)  # log|S^II|
    cond_covs = s_oo - half @ half.transpose(0, 2, 1)  # C_i = S^OO - S^OI S^II^-1 S^IO
    cond_covs = 0.5 * (cond_covs + cond_covs.transpose(0, 2, 1))
    with np.errstate(divide="ignore"):  # a prior of 0 gives log 0 = -inf, which is fine
        log_priors = np.log(gmm.priors)
    return ConditionalGMM(
        in_dims=in_dims,
        out_dims=out_dims,
        mu_in=gmm.means[:, in_idx].copy(),
        mu_out=gmm.means[:, out_idx].copy(),
        proj=proj,
        log_const=log_priors - 0.5 * (n_in * _LOG_2PI + log_det),
        cond_covs=cond_covs,
    )


def gmr(
    gmm: GMM,
    x_in: np.ndarray,
    in_dims: Sequence[int],
    out_dims: Sequence[int],
    *,
    covariance: str = "total",
) -> tuple[np.ndarray, np.ndarray]:
    """Conditional mean and covariance of the output dims given the input dims.

    Parameters
    ----------
    gmm : fitted GMM over D dimensions.
    x_in : (N, Di) inputs, columns in the order of ``in_dims``.
    in_dims, out_dims : disjoint index lists into 0..D-1 (Di and Do entries).
    covariance : "total" (law of total covariance, default) or "paper" (sum_i h_i^2 C_i).

    Returns
    -------
    mean (N, Do), cov (N, Do, Do).  For many queries on one GMM, ``condition`` once and call
    its ``predict`` (or ``mean``, without the covariances).
    """
    if covariance not in _COVARIANCE_MODES:
        raise ValueError(f"covariance={covariance!r}; allowed: {_COVARIANCE_MODES}")
    return condition(gmm, in_dims, out_dims).predict(x_in, covariance=covariance)
