"""GMM <-> policy vector for self-refinement (Malekzadeh, Calinon et al. 2014, Sec. STIFF-FLOP).

Notation
--------
K, D     components and dimension of the GMM (the paper: K = 3 over xi = [t, s, y], D = 6).
mu_k     centre of component k.
S_k      covariance, eigendecomposition S_k = V_k diag(lambda_k) V_k^T, lambda sorted descending.
u_k      first eigencomponent sqrt(lambda_k1) v_k1: direction of the main axis scaled by the
         square root of its eigenvalue (|u_k|^2 = lambda_k1).
theta    policy vector [mu_1, u_1, mu_2, u_2, ..., mu_K, u_K], length K * 2D (36 for K=3, D=6).

Sign convention: v_k1 is defined up to sign, so u_k is flipped to make its entry of largest
magnitude positive (first such entry on ties).  Covariances do not depend on the sign.

Rebuilding (gmm_from_policy): lambda_1 = |u|^2, v_1 = u / |u|; the template's remaining
eigenvectors are re-orthogonalised against v_1 by QR of [v_1, v_2, ..., v_D] (Householder, so
the result is orthonormal even when v_1 falls in their span), first column kept as v_1; all
eigenvalues are floored at ``eig_floor`` (default 1e-6) so every S_k = V diag(lambda) V^T is
symmetric positive-definite.  Priors and the trailing eigenpairs come from the template.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stiffflop_learning.gmm import GMM

DEFAULT_EIG_FLOOR = 1e-6  # below the GMM's reg (1e-4), so fitted covariances round-trip exactly


@dataclass(frozen=True)
class PolicyTemplate:
    """What the policy vector does not hold: priors and the trailing eigenpairs.

    priors (K,), eigvecs_rest (K, D, D-1) (columns 2..D of V_k), eigvals_rest (K, D-1),
    eig_floor: lower bound applied to every eigenvalue when rebuilding.
    """

    priors: np.ndarray
    eigvecs_rest: np.ndarray
    eigvals_rest: np.ndarray
    eig_floor: float = DEFAULT_EIG_FLOOR

    @property
    def n_components(self) -> int:
        return self.priors.shape[0]

    @property
    def dim(self) -> int:
        return self.eigvecs_rest.shape[1]

    @property
    def policy_dim(self) -> int:
        return self.n_components * 2 * self.dim


def policy_slices(n_components: int, dim: int, k: int) -> tuple[slice, slice]:
    """Slices of theta holding mu_k and u_k."""
    if not 0 <= k < n_components:
        raise ValueError(f"component k={k} out of range 0..{n_components - 1}")
    start = 2 * dim * k
    return slice(start, start + dim), slice(start + dim, start + 2 * dim)


def _fix_sign(vec: np.ndarray) -> np.ndarray:
    return vec if vec[np.argmax(np.abs(vec))] >= 0.0 else -vec


def policy_from_gmm(
    gmm: GMM, *, eig_floor: float = DEFAULT_EIG_FLOOR
) -> tuple[np.ndarray, PolicyTemplate]:
    """theta (K * 2D,) = [mu_k, sqrt(lambda_k1) v_k1 for each k] and the template to rebuild."""
    if gmm.means is None:
        raise ValueError("gmm is not fitted")
    if not (np.isfinite(eig_floor) and eig_floor > 0.0):
        raise ValueError(f"eig_floor={eig_floor!r}; must be finite and > 0")
    n_comp, dim = gmm.means.shape
    theta = np.empty(n_comp * 2 * dim)
    eigvecs_rest = np.empty((n_comp, dim, dim - 1))
    eigvals_rest = np.empty((n_comp, dim - 1))
    for k in range(n_comp):
        vals, vecs = np.linalg.eigh(gmm.covariances[k])  # ascending
        vals, vecs = vals[::-1], vecs[:, ::-1]  # lambda_1 >= lambda_2 >= ...
        main_axis = _fix_sign(vecs[:, 0]) * np.sqrt(max(vals[0], 0.0))  # u = sqrt(lambda_1) v_1
        mu_slice, u_slice = policy_slices(n_comp, dim, k)
        theta[mu_slice] = gmm.means[k]
        theta[u_slice] = main_axis
        eigvecs_rest[k] = vecs[:, 1:]
        eigvals_rest[k] = vals[1:]
    template = PolicyTemplate(
        priors=gmm.priors.copy(),
        eigvecs_rest=eigvecs_rest,
        eigvals_rest=eigvals_rest,
        eig_floor=float(eig_floor),
    )
    return theta, template


def gmm_from_policy(theta: np.ndarray, template: PolicyTemplate) -> GMM:
    """Rebuild a valid GMM (SPD covariances) from a policy vector and its template."""
    theta = np.asarray(theta, dtype=float)
    n_comp, dim = template.n_components, template.dim
    if theta.shape != (template.policy_dim,):
        raise ValueError(
            f"theta must have shape ({template.policy_dim},) = K*2D for K={n_comp}, D={dim}; "
            f"got {theta.shape}"
        )
    if not np.all(np.isfinite(theta)):
        raise ValueError("theta has non-finite entries")
    pairs = theta.reshape(n_comp, 2, dim)  # [mu_k, u_k] per component (policy_slices)
    means, main_axes = pairs[:, 0], pairs[:, 1]
    lengths = np.array([np.linalg.norm(axis) for axis in main_axes])  # |u_k|
    first = np.empty((n_comp, dim))
    for k in range(n_comp):
        if lengths[k] > 0.0:
            first[k] = main_axes[k] / lengths[k]  # v_1 = u / |u|
        else:  # no direction given: keep one orthogonal to the template's trailing axes
            first[k] = np.linalg.qr(template.eigvecs_rest[k], mode="complete")[0][:, -1]
    # QR of [v_1, v_2, ..., v_D] for all components at once (LAPACK runs per matrix)
    basis, upper = np.linalg.qr(np.concatenate([first[:, :, None], template.eigvecs_rest], 2))
    diagonal = np.diagonal(upper, axis1=1, axis2=2)
    basis = basis * np.where(diagonal < 0.0, -1.0, 1.0)[:, None, :]  # keep column 0 = +v_1
    basis[:, :, 0] = first
    eigvals = np.concatenate([lengths[:, None] ** 2, template.eigvals_rest], 1)  # lambda_1 = |u|^2
    eigvals = np.maximum(eigvals, template.eig_floor)
    cov = (basis * eigvals[:, None, :]) @ basis.transpose(0, 2, 1)  # S = V diag(lambda) V^T
    covariances = 0.5 * (cov + cov.transpose(0, 2, 1))
    return GMM.from_parameters(template.priors, means, covariances)
