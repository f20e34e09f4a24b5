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
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import cho_solve

from learning.gmm import GMM, log_gaussian_densities, logsumexp

_COVARIANCE_MODES = ("total", "paper")


def _check_dims(dims: Sequence[int], name: str, dim: int) -> np.ndarray:
    arr = np.asarray(dims)
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name}={dims!r} must be a non-empty sequence of ints")
    if np.any(arr < 0) or np.any(arr >= dim):
        raise ValueError(f"{name}={arr.tolist()} out of range; allowed dims are 0..{dim - 1}")
    if np.unique(arr).size != arr.size:
        raise ValueError(f"{name}={arr.tolist()} repeats a dimension")
    return arr.astype(int)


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
    mean (N, Do), cov (N, Do, Do).
    """
    if covariance not in _COVARIANCE_MODES:
        raise ValueError(f"covariance={covariance!r}; allowed: {_COVARIANCE_MODES}")
    if gmm.means is None:
        raise ValueError("GMM is not fitted; call fit(X) or use GMM.from_parameters")
    dim = gmm.dim
    in_idx = _check_dims(in_dims, "in_dims", dim)
    out_idx = _check_dims(out_dims, "out_dims", dim)
    overlap = np.intersect1d(in_idx, out_idx)
    if overlap.size:
        raise ValueError(
            f"in_dims and out_dims overlap on {overlap.tolist()}; they must be disjoint"
        )
    x_in = np.asarray(x_in, dtype=float)
    if x_in.ndim != 2 or x_in.shape[1] != in_idx.size:
        raise ValueError(
            f"x_in must be (N, {in_idx.size}) to match in_dims={in_idx.tolist()}; got {x_in.shape}"
        )
    if not np.all(np.isfinite(x_in)):
        raise ValueError("x_in has non-finite entries; only finite inputs allowed")

    n_comp = gmm.n_components_
    n_points, n_out = x_in.shape[0], out_idx.size
    log_weighted = np.empty((n_points, n_comp))
    cond_means = np.empty((n_comp, n_points, n_out))  # m_i(x)
    cond_covs = np.empty((n_comp, n_out, n_out))  # C_i
    with np.errstate(divide="ignore"):
        log_priors = np.log(gmm.priors)
    for i in range(n_comp):
        mu_in, mu_out = gmm.means[i, in_idx], gmm.means[i, out_idx]
        s_ii = gmm.covariances[i][np.ix_(in_idx, in_idx)]
        s_oi = gmm.covariances[i][np.ix_(out_idx, in_idx)]
        s_oo = gmm.covariances[i][np.ix_(out_idx, out_idx)]
        try:
            chol = np.linalg.cholesky(s_ii)
        except np.linalg.LinAlgError:
            raise ValueError(
                f"input block S^II of component {i} is not positive-definite"
            ) from None
        log_weighted[:, i] = (
            log_priors[i] + log_gaussian_densities(x_in, mu_in[None], chol[None])[:, 0]
        )  # log pi_i + log N(x | mu_i^I, S_i^II)
        gain = cho_solve((chol, True), s_oi.T).T  # S^OI (S^II)^-1
        cond_means[i] = mu_out + (x_in - mu_in) @ gain.T  # m_i = mu^O + S^OI S^II^-1 (x - mu^I)
        cov_i = s_oo - gain @ s_oi.T  # C_i = S^OO - S^OI S^II^-1 S^IO
        cond_covs[i] = 0.5 * (cov_i + cov_i.T)
    h = np.exp(log_weighted - logsumexp(log_weighted, axis=1, keepdims=True))  # h_i(x), (N, K)

    mean = np.einsum("nk,kno->no", h, cond_means)  # sum_i h_i m_i
    if covariance == "total":
        dev = cond_means - mean[None]  # m_i - mean
        cov = np.einsum("nk,kab->nab", h, cond_covs) + np.einsum(
            "nk,kna,knb->nab", h, dev, dev
        )  # sum_i h_i (C_i + (m_i - mean)(m_i - mean)^T)
    else:
        cov = np.einsum("nk,kab->nab", h * h, cond_covs)  # sum_i h_i^2 C_i
    return mean, cov
