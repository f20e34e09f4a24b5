"""Gaussian mixture model fitted by EM (Malekzadeh, Calinon et al. 2014, eq. 2).

Notation
--------
X      data, shape (N, D): N points xi_j in D dimensions.
K      number of Gaussian components.
pi_k   prior (mixing weight) of component k; ``priors`` (K,), sum to 1.
mu_k   centre of component k; ``means`` (K, D).
S_k    covariance of component k; ``covariances`` (K, D, D), symmetric positive-definite.
h_jk   responsibility P(k | xi_j) of component k for point j (E-step), shape (N, K).

The mixture density is P(xi) = sum_k pi_k N(xi | mu_k, S_k).  EM alternates the E-step
h_jk = pi_k N(xi_j | mu_k, S_k) / sum_i pi_i N(xi_j | mu_i, S_i) (evaluated in log space with
log-sum-exp, log densities from Cholesky factors) and the M-step of eq. (2).

Constants follow PbDlib (the original authors' library): ``reg`` * I is added to every
covariance after every M-step and to the k-means initial covariances; EM stops when the mean
log-likelihood per point rises by less than ``tol`` after at least ``min_iter`` EM steps, and
after ``max_iter`` steps at most.

Data-size rule: a fit needs N >= K * (D + 1) points, the number that lets each component's full
covariance be estimated from its own points (D + 1 points span D dimensions).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import get_lapack_funcs

_LOG_2PI = np.log(2.0 * np.pi)


def logsumexp(values: np.ndarray, axis: int = -1, keepdims: bool = False) -> np.ndarray:
    """log sum exp along an axis, shifted by the maximum: m + log sum exp(v - m)."""
    peak = np.max(values, axis=axis, keepdims=True)
    peak = np.where(np.isfinite(peak), peak, 0.0)  # rows of -inf stay -inf
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(values - peak), axis=axis, keepdims=True)) + peak
    return out if keepdims else np.squeeze(out, axis=axis)


def _as_data(X: np.ndarray, name: str = "X") -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim != 2:
        raise ValueError(f"{name} must be 2-D (N, D); got shape {X.shape}")
    if X.shape[0] == 0 or X.shape[1] == 0:
        raise ValueError(f"{name} must have at least one point and one dimension; got {X.shape}")
    if not np.all(np.isfinite(X)):
        n_bad = int(np.sum(~np.isfinite(X)))
        raise ValueError(f"{name} has {n_bad} non-finite entries (NaN or inf); only finite data")
    return X


def _cholesky(covariances: np.ndarray, reg: float | None = None) -> np.ndarray:
    """Lower Cholesky factors (K, D, D); ValueError naming the failing component."""
    try:
        return np.linalg.cholesky(covariances)  # LAPACK per matrix, as one by one
    except np.linalg.LinAlgError:
        pass
    for k, cov in enumerate(covariances):  # find the failing component
        try:
            np.linalg.cholesky(cov)
        except np.linalg.LinAlgError:
            eigmin = float(np.linalg.eigvalsh(cov)[0])
            extra = "" if reg is None else f" even after adding reg={reg:g} * I"
            raise ValueError(
                f"covariance of component {k} is not positive-definite{extra} (smallest "
                f"eigenvalue {eigmin:.3g}); the data are degenerate in some direction, use reg > 0"
            ) from None
    raise RuntimeError("the batched Cholesky failed but every component factorises alone")


def log_gaussian_densities(X: np.ndarray, means: np.ndarray, chol: np.ndarray) -> np.ndarray:
    """log N(x_j | mu_k, S_k) for all points and components, shape (N, K).

    ``chol`` holds the lower Cholesky factors L_k with S_k = L_k L_k^T.  z = L_k^-1 (x - mu_k)
    comes from LAPACK's ``trtrs`` called as ``scipy.linalg.solve_triangular(L_k, x - mu_k,
    lower=True)`` calls it, without that function's per-call validation (about 60 us, which
    made it half of an E-step): the same routine on the same arrays, so the same numbers to
    the bit (``tests/experiment/test_driver_costs.py``).
    """
    n_points, dim = X.shape
    out = np.empty((n_points, means.shape[0]))
    (trtrs,) = get_lapack_funcs(("trtrs",), (chol, X))
    for k in range(means.shape[0]):
        factor, rhs = chol[k], (X - means[k]).T
        if factor.flags.f_contiguous:  # solve_triangular's two cases, as it calls trtrs
            z, info = trtrs(factor, rhs, lower=True, overwrite_b=True)
        else:  # C order: the transposed (upper) factor, transposed system
            z, info = trtrs(factor.T, rhs, lower=False, trans=1, overwrite_b=True)
        if info != 0:
            raise np.linalg.LinAlgError(f"trtrs failed on component {k} (info {info})")
        log_det = 2.0 * np.sum(np.log(np.diag(factor)))  # log|S| = 2 sum log diag L
        out[:, k] = -0.5 * (dim * _LOG_2PI + log_det + np.sum(z * z, axis=0))
    return out


def _kmeans_plus_plus(X: np.ndarray, n_clusters: int, rng: np.random.Generator) -> np.ndarray:
    """k-means++ seeding: first centre uniform, next ones with probability ~ D(x)^2."""
    centres = np.empty((n_clusters, X.shape[1]))
    centres[0] = X[rng.integers(X.shape[0])]
    dist2 = np.sum((X - centres[0]) ** 2, axis=1)
    for k in range(1, n_clusters):
        total = dist2.sum()
        if total <= 0.0:  # all remaining points coincide with chosen centres
            idx = rng.integers(X.shape[0])
        else:
            idx = rng.choice(X.shape[0], p=dist2 / total)
        centres[k] = X[idx]
        dist2 = np.minimum(dist2, np.sum((X - centres[k]) ** 2, axis=1))
    return centres


def kmeans(
    X: np.ndarray, n_clusters: int, rng: np.random.Generator, max_iter: int = 100
) -> tuple[np.ndarray, np.ndarray]:
    """Lloyd's k-means with k-means++ seeding. Returns (centres (K, D), labels (N,))."""
    centres = _kmeans_plus_plus(X, n_clusters, rng)
    labels = np.full(X.shape[0], -1)
    for _ in range(max_iter):
        dist2 = np.sum((X[:, None, :] - centres[None, :, :]) ** 2, axis=2)  # (N, K)
        new_labels = np.argmin(dist2, axis=1)
        if np.array_equal(new_labels, labels):
            break
        labels = new_labels
        counts = np.bincount(labels, minlength=n_clusters)
        for k in np.flatnonzero(counts == 0):  # empty cluster: move it to the worst-fit point
            far = int(np.argmax(dist2[np.arange(X.shape[0]), labels]))
            labels[far] = k
            dist2[far] = 0.0
        counts = np.bincount(labels, minlength=n_clusters)
        sums = np.zeros_like(centres)
        np.add.at(sums, labels, X)
        centres = sums / counts[:, None]
    return centres, labels


class GMM:
    """Gaussian mixture model with full covariances, fitted by EM with k-means initialisation.

    Parameters
    ----------
    n_components : int >= 1, or "bic" to pick K in 1..max_components by the Bayesian
        information criterion BIC = -2 log L + n_params log N (lowest wins, scores in ``bic_``).
    max_components : upper bound on K when ``n_components="bic"``.
    reg : added to the diagonal of every covariance after each M-step (PbDlib: 1e-4).
    tol : EM stops once the mean log-likelihood per point rises by less than ``tol``.
    min_iter, max_iter : bounds on the number of EM steps.
    seed : seed of the k-means++ initialisation (numpy.random.default_rng).

    Fitted attributes: ``priors`` (K,), ``means`` (K, D), ``covariances`` (K, D, D),
    ``n_iter_``, ``converged_``, ``log_likelihood_history_`` (n_iter_ + 1,) with entry 0 the
    mean log-likelihood of the k-means initialisation and entry i that after EM step i.
    """

    def __init__(
        self,
        n_components: int | str,
        *,
        max_components: int = 8,
        reg: float = 1e-4,
        tol: float = 1e-4,
        min_iter: int = 5,
        max_iter: int = 100,
        n_init: int = 1,
        seed: int | None = None,
    ) -> None:
        if not (isinstance(n_init, (int, np.integer)) and n_init >= 1):
            raise ValueError(f"n_init={n_init!r}; must be an int >= 1 (EM restarts)")
        if isinstance(n_components, str):
            if n_components != "bic":
                raise ValueError(f"n_components={n_components!r}; allowed: a positive int or 'bic'")
            if not (isinstance(max_components, (int, np.integer)) and max_components >= 1):
                raise ValueError(f"max_components={max_components!r}; must be an int >= 1")
        elif not (isinstance(n_components, (int, np.integer)) and n_components >= 1):
            raise ValueError(f"n_components={n_components!r}; allowed: a positive int or 'bic'")
        if not (np.isfinite(reg) and reg >= 0.0):
            raise ValueError(f"reg={reg!r}; must be finite and >= 0")
        if not (np.isfinite(tol) and tol >= 0.0):
            raise ValueError(f"tol={tol!r}; must be finite and >= 0")
        if not (0 <= min_iter <= max_iter and max_iter >= 1):
            raise ValueError(
                f"min_iter={min_iter}, max_iter={max_iter}; need 0 <= min <= max, max>=1"
            )
        self.n_components = n_components
        self.max_components = int(max_components)
        self.reg = float(reg)
        self.tol = float(tol)
        self.min_iter = int(min_iter)
        self.max_iter = int(max_iter)
        self.n_init = int(n_init)
        self.seed = seed
        self.priors: np.ndarray | None = None
        self.means: np.ndarray | None = None
        self.covariances: np.ndarray | None = None
        self.bic_: np.ndarray | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_parameters(
        cls,
        priors: np.ndarray,
        means: np.ndarray,
        covariances: np.ndarray,
        *,
        atol: float = 1e-8,
    ) -> GMM:
        """A GMM with given parameters (no fit). Priors must be >= 0 and sum to 1 (within atol);
        covariances must be symmetric (within atol, relative to their scale) and positive-definite.
        """
        priors = np.asarray(priors, dtype=float)
        means = np.asarray(means, dtype=float)
        covariances = np.asarray(covariances, dtype=float)
        if means.ndim != 2:
            raise ValueError(f"means must be (K, D); got shape {means.shape}")
        n_comp, dim = means.shape
        if priors.shape != (n_comp,):
            raise ValueError(f"priors must have shape ({n_comp},); got {priors.shape}")
        if covariances.shape != (n_comp, dim, dim):
            raise ValueError(
                f"covariances must have shape ({n_comp}, {dim}, {dim}); got {covariances.shape}"
            )
        for name, arr in (("priors", priors), ("means", means), ("covariances", covariances)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} has non-finite entries; only finite values allowed")
        if np.any(priors < 0.0) or abs(priors.sum() - 1.0) > atol:
            raise ValueError(
                f"priors must be >= 0 and sum to 1 (within {atol:g}); got sum {priors.sum():.12g}"
                f" and min {priors.min():.3g}"
            )
        asym = np.max(np.abs(covariances - covariances.transpose(0, 2, 1)))
        scale = max(1.0, float(np.max(np.abs(covariances))))
        if asym > atol * scale:
            raise ValueError(f"covariances must be symmetric; max |S - S^T| = {asym:.3g}")
        covariances = 0.5 * (covariances + covariances.transpose(0, 2, 1))
        _cholesky(covariances)  # raises ValueError if not positive-definite
        model = cls(n_comp)
        model.priors = priors / priors.sum()
        model.means = means.copy()
        model.covariances = covariances
        model.n_iter_ = 0
        model.converged_ = False
        model.log_likelihood_history_ = np.empty(0)
        return model

    # ------------------------------------------------------------------ properties
    @property
    def n_components_(self) -> int:
        """Number of components of the fitted model (the BIC choice when n_components='bic')."""
        self._check_fitted()
        return self.means.shape[0]

    @property
    def dim(self) -> int:
        """Dimension D of the data space."""
        self._check_fitted()
        return self.means.shape[1]

    def n_parameters(self) -> int:
        """Free parameters: (K - 1) priors + K D means + K D (D + 1) / 2 covariances."""
        k, d = self.n_components_, self.dim
        return (k - 1) + k * d + k * d * (d + 1) // 2

    def _check_fitted(self) -> None:
        if self.means is None:
            raise ValueError("GMM is not fitted; call fit(X) or use GMM.from_parameters")

    # ------------------------------------------------------------------ fitting
    def fit(self, X: np.ndarray) -> GMM:
        """Fit the mixture to data X (N, D) by k-means initialisation and EM; returns self."""
        X = _as_data(X)
        n_points, dim = X.shape
        if self.n_components == "bic":
            k_max = self.max_components
            if n_points < k_max * (dim + 1):
                raise ValueError(
                    f"max_components={k_max} needs N >= K*(D+1) = {k_max * (dim + 1)} points in "
                    f"D={dim}; got N={n_points}. Allowed: max_components <= {n_points // (dim + 1)}"
                )
            scores = np.empty(k_max)
            fits = []
            for k in range(1, k_max + 1):
                model = self._fit_k(X, k)
                scores[k - 1] = model.bic(X)
                fits.append(model)
            best = fits[int(np.argmin(scores))]
            self.priors, self.means, self.covariances = best.priors, best.means, best.covariances
            self.n_iter_, self.converged_ = best.n_iter_, best.converged_
            self.log_likelihood_history_ = best.log_likelihood_history_
            self.bic_ = scores
            return self
        fitted = self._fit_k(X, int(self.n_components))
        self.priors, self.means, self.covariances = fitted.priors, fitted.means, fitted.covariances
        self.n_iter_, self.converged_ = fitted.n_iter_, fitted.converged_
        self.log_likelihood_history_ = fitted.log_likelihood_history_
        return self

    def _fit_k(self, X: np.ndarray, n_comp: int) -> GMM:
        n_points, dim = X.shape
        if n_points < n_comp * (dim + 1):
            raise ValueError(
                f"N={n_points} points are too few for K={n_comp} components in D={dim}; "
                f"the rule is N >= K*(D+1) = {n_comp * (dim + 1)}"
            )
        rng = np.random.default_rng(self.seed)
        # n_init restarts (k-means++ seeds drawn in turn from one rng): keep the best
        # final log-likelihood. EM only finds a local optimum; restarts make it less
        # dependent on the seed. n_init = 1 is the plain algorithm.
        best = None
        for _ in range(self.n_init):
            model = self._fit_once(X, n_comp, rng)
            if best is None or model.log_likelihood_history_[-1] > best.log_likelihood_history_[-1]:
                best = model
        return best

    def _fit_once(self, X: np.ndarray, n_comp: int, rng: np.random.Generator) -> GMM:
        n_points, dim = X.shape
        eye = np.eye(dim)
        # k-means initialisation (+ reg I, as PbDlib)
        centres, labels = kmeans(X, n_comp, rng)
        covs = np.empty((n_comp, dim, dim))
        priors = np.empty(n_comp)
        for k in range(n_comp):
            members = X[labels == k]
            diff = members - centres[k]
            covs[k] = diff.T @ diff / members.shape[0] + self.reg * eye
            priors[k] = members.shape[0] / n_points
        model = GMM(
            n_comp,
            reg=self.reg,
            tol=self.tol,
            min_iter=self.min_iter,
            max_iter=self.max_iter,
            seed=self.seed,
        )
        model.priors, model.means, model.covariances = priors, centres, covs

        log_resp, mean_ll = model._e_step(X)
        history = [mean_ll]
        converged = False
        n_iter = 0
        for n_iter in range(1, self.max_iter + 1):  # noqa: B007 - n_iter used after the loop
            model._m_step(X, log_resp)
            log_resp, mean_ll = model._e_step(X)
            history.append(mean_ll)
            if n_iter >= self.min_iter and history[-1] - history[-2] < self.tol:
                converged = True
                break
        model.n_iter_ = n_iter
        model.converged_ = converged
        model.log_likelihood_history_ = np.asarray(history)
        return model

    def _e_step(self, X: np.ndarray) -> tuple[np.ndarray, float]:
        """log h_jk (N, K) and the mean log-likelihood per point."""
        weighted = self._log_weighted_densities(X)  # log pi_k + log N(x_j | mu_k, S_k)
        log_norm = logsumexp(weighted, axis=1)  # log P(x_j)
        return weighted - log_norm[:, None], float(np.mean(log_norm))

    def _m_step(self, X: np.ndarray, log_resp: np.ndarray) -> None:
        resp = np.exp(log_resp)  # h_jk
        n_k = resp.sum(axis=0) + 10.0 * np.finfo(float).eps  # sum_j h_jk (guard empty)
        self.priors = n_k / n_k.sum()  # pi_k = sum_j h_jk / N
        self.means = resp.T @ X / n_k[:, None]  # mu_k = sum_j h_jk xi_j / sum_j h_jk
        reg = self.reg * np.eye(X.shape[1])
        for k in range(self.means.shape[0]):
            diff = X - self.means[k]
            cov = (resp[:, k, None] * diff).T @ diff / n_k[k]  # sum h (xi-mu)(xi-mu)^T / sum h
            self.covariances[k] = 0.5 * (cov + cov.T) + reg

    def _log_weighted_densities(self, X: np.ndarray) -> np.ndarray:
        chol = _cholesky(self.covariances, self.reg)
        with np.errstate(divide="ignore"):  # a prior of 0 gives log 0 = -inf, which is fine
            log_priors = np.log(self.priors)
        return log_gaussian_densities(X, self.means, chol) + log_priors

    # ------------------------------------------------------------------ inference
    def _check_query(self, X: np.ndarray) -> np.ndarray:
        self._check_fitted()
        X = _as_data(X)
        if X.shape[1] != self.dim:
            raise ValueError(f"X has {X.shape[1]} columns; the model has D={self.dim}")
        return X

    def score_samples(self, X: np.ndarray) -> np.ndarray:
        """log P(x_j) for every point, shape (N,)."""
        X = self._check_query(X)
        return logsumexp(self._log_weighted_densities(X), axis=1)

    def log_likelihood(self, X: np.ndarray) -> float:
        """Mean log-likelihood per point, (1/N) sum_j log P(x_j)."""
        return float(np.mean(self.score_samples(X)))

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """Responsibilities h_jk = P(k | x_j), shape (N, K); rows sum to 1."""
        X = self._check_query(X)
        weighted = self._log_weighted_densities(X)
        return np.exp(weighted - logsumexp(weighted, axis=1, keepdims=True))

    def bic(self, X: np.ndarray) -> float:
        """Bayesian information criterion -2 sum_j log P(x_j) + n_params log N (lower is better)."""
        X = self._check_query(X)
        return float(-2.0 * np.sum(self.score_samples(X)) + self.n_parameters() * np.log(len(X)))

    def sample(self, n: int, seed: int | None = None) -> np.ndarray:
        """Draw n points (n, D): component by the priors, then mu_k + L_k z with z ~ N(0, I)."""
        self._check_fitted()
        if not (isinstance(n, (int, np.integer)) and n >= 0):
            raise ValueError(f"n={n!r}; must be an int >= 0")
        rng = np.random.default_rng(seed)
        chol = _cholesky(self.covariances)
        labels = rng.choice(self.n_components_, size=n, p=self.priors)
        z = rng.standard_normal((n, self.dim))
        return self.means[labels] + np.einsum("nij,nj->ni", chol[labels], z)

    def __repr__(self) -> str:
        if self.means is None:
            return f"GMM(n_components={self.n_components!r}, unfitted)"
        return f"GMM(K={self.n_components_}, D={self.dim})"
