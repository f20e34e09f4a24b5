"""Kinematic rollouts of a stack of policies in one call (issue 10, item 4).

``evaluate_policies(policies, decoder, evaluator)`` returns, for B policies theta (B, P), the
``Rollout`` list that ``[evaluate_policy(theta, decoder, evaluator) for theta in policies]``
returns with a ``KinematicEvaluator``: the same chain (``pipeline.PolicyDecoder.cc``, then
``KinematicEvaluator.evaluate``) with a leading batch axis, the numbers equal to round-off
(tests: 1e-12; 1e-15 measured).  A rollout alone is a few hundred numpy calls on small
arrays; a stack shares the calls, and three steps are rearranged to do less work:

1. policy -> GMM (``policy.gmm_from_policy``): QR and covariances of all B x K components;
2. GMR of y given (t, s) (``gmr.condition``, ``ConditionalGMM.mean_on_grid``) on the fine
   t grid x s, as responsibilities h_i and the affine component means alpha_i + beta_i t +
   g_i s, with the log-sum-exp shift taken per t (the max over i of the t-only part, an upper
   bound) rather than per point (``_gmr_terms``);
3. eq. (4) (``dsgmr._integrate``), the cached linear map R, applied to h rather than to y
   (y itself is never formed): [R; R t] h in row blocks that skip R's zeros, then the
   coefficients at each of the n_t grid nodes rather than at the fine nodes (``_reproduce``);
4. retargeting (``retarget.to_modules_stack``: the module tangents by rotating a vector
   through the link rotations, not by 3 x 3 products) and the tip (``kinematics.tip_pose``);
   goals, distances and rewards as arrays.

Steps 1-3 take ``chunk`` policies at a time, step 4 a group of such chunks
(``_RETARGET_CHUNK``) as soon as it is decoded.  Failures are those
of the one-at-a-time path, by that path: a policy that is not finite, whose covariances or
input blocks do not factorise, whose numbers are not finite anywhere along the chain, or
where the batched arithmetic could part from the one-at-a-time one by more than round-off
(the guards below) is handed to ``evaluate_policy`` itself, which gives the rollout, the
failed rollout (``pipeline.DecodingError``) or raises what it raises.  Other evaluators
(physics, or a subclass) are evaluated one at a time.
"""

from __future__ import annotations

import numpy as np

from stiffflop_learning import retarget
from stiffflop_learning.dsgmr import DEFAULT_SUBSTEPS, _response, fine_nodes
from stiffflop_learning.experiment.rollouts.evaluators import (
    KinematicEvaluator,
    Rollout,
    evaluate_policy,
)
from stiffflop_learning.pipeline import GOAL_TIMES, PolicyDecoder
from stiffflop_learning.rwr_regression import reward_from_distances
from stiffflop_sim.kinematics import cc as kinematics

__all__ = ["DEFAULT_CHUNK", "evaluate_policies"]

# policies per batched pass: up to the surfaces (full-grid arrays of ~240 kB per policy, kept
# within a 2 MB cache; fastest of 2..32 here), and through retargeting and scoring, in groups of
# whole chunks (arrays of ~60 kB per policy, the loop over links shared by more; fastest of
# 8..48); the numbers do not depend on either (test: the same bits in any stack and chunk)
DEFAULT_CHUNK = 8
_RETARGET_CHUNK = 24
_LOG_2PI = np.log(2.0 * np.pi)
# Where the batched arithmetic could part from the one-at-a-time one by more than round-off,
# the policy is decoded one at a time instead (none of 37 policies up to 1 natural scale from
# the demonstration in tests/experiment/test_kinematic_stack.py, nor bench_learning's 500:
# decoded_alone):
# - the sum of the GMR weights shifted per t (``_gmr_terms``) below exp(-92) somewhere: the
#   log-weights are then < -92, whose round-off (1e-14) would reach the means;
# - a coefficient of the GMR mean beyond 1e3 (``_gmr_terms``: alpha_i, beta_i, g_i, in the scaled
#   channels, whose std is 3 over the demonstration): they are summed in another order than
#   there, so their round-off (1e-13 at 1e3) reaches the attractor;
# - a reproduced link angle beyond 100 rad (the demonstration's are < 1): round-off grows with
#   the size of the numbers (the rotation of a 1e11 rad angle is known to a few digits).
_SMALLEST_TOTAL = 1e-40
_LARGEST_COEFFICIENT = 1e3
_LARGEST_ANGLE = 100.0  # rad
_INTEGRATION_BLOCKS = 4  # row blocks of the eq. (4) map (``_reproduce``): 38 % fewer products


def evaluate_policies(
    policies, decoder: PolicyDecoder, evaluator, *, chunk: int = DEFAULT_CHUNK
) -> list[Rollout]:
    """``[evaluate_policy(theta, decoder, evaluator) for theta in policies]``, batched for a
    ``KinematicEvaluator`` (module docstring)."""
    policies = np.asarray(policies, dtype=float)
    if policies.ndim != 2:
        raise ValueError(f"policies must be a (B, P) stack; got shape {policies.shape}")
    if isinstance(chunk, bool) or not isinstance(chunk, int | np.integer) or chunk < 1:
        raise ValueError(f"chunk={chunk!r}; must be an int >= 1")
    if type(evaluator) is not KinematicEvaluator or policies.shape[1] != decoder.policy_dim:
        return [evaluate_policy(theta, decoder, evaluator) for theta in policies]
    policies = policies.copy()  # a stack that does not change while it is evaluated
    index = np.flatnonzero(np.all(np.isfinite(policies), axis=1))
    rollouts: list[Rollout | None] = [None] * policies.shape[0]
    size = max(_RETARGET_CHUNK // int(chunk), 1) * int(chunk)  # whole chunks per group
    for group in (index[i : i + size] for i in range(0, index.size, size)):  # kept in cache
        surfaces, decoded = [], []
        with np.errstate(all="ignore"):  # a policy redone alone below warns as it does there
            for part in (group[i : i + int(chunk)] for i in range(0, group.size, int(chunk))):
                x, ok = _surfaces(policies[part], decoder)
                surfaces.append(x)
                decoded.append(part[ok])
        decoded = np.concatenate(decoded)
        if decoded.size == 0:
            continue
        cc = _cc(np.concatenate(surfaces), decoder)  # retargeting, tips, rewards of the group
        for i, rollout in zip(decoded, _score(cc, decoder.t, evaluator), strict=True):
            rollouts[i] = rollout
    for i, rollout in enumerate(rollouts):  # the others by the one-at-a-time path, in order
        if rollout is None:
            rollouts[i] = evaluate_policy(policies[i], decoder, evaluator)
    return rollouts


def _stack_cholesky(matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower Cholesky factors of (B, ...) stacks and a (B,) mask of those that factorise."""
    try:
        return np.linalg.cholesky(matrices), np.ones(matrices.shape[0], dtype=bool)
    except np.linalg.LinAlgError:
        pass
    ok = np.ones(matrices.shape[0], dtype=bool)
    out = np.zeros_like(matrices)
    for b, stack in enumerate(matrices):
        try:
            out[b] = np.linalg.cholesky(stack)
        except np.linalg.LinAlgError:
            ok[b] = False
            out[b] = np.eye(matrices.shape[-1])  # a placeholder; the policy is redone alone
    return out, ok


def _gmm_stack(policies: np.ndarray, template) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``gmm_from_policy`` of every policy: priors (K,), means (B, K, D), covs (B, K, D, D)."""
    n_comp, dim = template.n_components, template.dim
    pairs = policies.reshape(-1, n_comp, 2, dim)  # [mu_k, u_k] per component
    means, main_axes = pairs[:, :, 0], pairs[:, :, 1]
    lengths = np.sqrt(np.einsum("bkd,bkd->bk", main_axes, main_axes))  # |u_k|
    spare = np.stack(  # v_1 where u = 0: orthogonal to the template's trailing axes
        [np.linalg.qr(rest, mode="complete")[0][:, -1] for rest in template.eigvecs_rest]
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        first = np.where(lengths[..., None] > 0.0, main_axes / lengths[..., None], spare)
    rest = np.broadcast_to(template.eigvecs_rest, first.shape[:2] + template.eigvecs_rest.shape[1:])
    basis, upper = np.linalg.qr(np.concatenate([first[..., None], rest], -1))
    diagonal = np.diagonal(upper, axis1=-2, axis2=-1)
    basis = basis * np.where(diagonal < 0.0, -1.0, 1.0)[..., None, :]  # column 0 = +v_1
    basis[..., 0] = first
    rest_vals = np.broadcast_to(template.eigvals_rest, lengths.shape + (dim - 1,))
    eigvals = np.maximum(
        np.concatenate([lengths[..., None] ** 2, rest_vals], -1), template.eig_floor
    )
    cov = (basis * eigvals[..., None, :]) @ np.swapaxes(basis, -1, -2)
    cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
    cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))  # as GMM.from_parameters stores it
    return template.priors / template.priors.sum(), means, cov


def _gmr_terms(priors, means, covs, t_nodes, s):
    """The GMR attractor y of (t, s) on t_nodes x s (``condition(...).mean_on_grid``) as
    y(t, s) = sum_i h_i(t, s) (alpha_i + beta_i t + g_i s): responsibilities h (B, n_t, K, n_s),
    coefficients [alpha | beta | g] (B, Do, 3K), and a (B,) mask of the policies whose input
    blocks factorise and whose numbers stay within the guards."""
    s_ii, s_oi = covs[..., :2, :2], covs[..., 2:, :2]
    chol, ok = _stack_cholesky(s_ii)
    chol_inv = np.tril(np.linalg.inv(chol))  # L_i^-1
    chol_inv_t = np.swapaxes(chol_inv, -1, -2)
    gain_t = np.swapaxes((s_oi @ chol_inv_t) @ chol_inv, -1, -2)  # gain^T
    proj = np.concatenate([chol_inv_t, gain_t], axis=-1)  # (B, K, 2, 2 + Do)
    log_det = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=-2, axis2=-1)), axis=-1)
    with np.errstate(divide="ignore"):
        log_const = np.log(priors) - 0.5 * (2 * _LOG_2PI + log_det)  # (B, K)
    off_t = np.swapaxes(t_nodes - means[..., 0, None], 1, 2)[..., None]  # (B, n_t, K, 1)
    off_s = (s - means[..., 1, None])[:, None]  # (B, 1, K, n_s)
    proj = proj[:, None]  # (B, 1, K, 2, 2 + Do)
    z_t = off_t * proj[..., 0, 0, None]  # z_i0 = (L^-1)_00 (t - mu_it)
    partial = log_const[:, None, :, None] - 0.5 * z_t**2  # log pi_i N - z_i1^2 / 2 to come
    # shifted by its max over i at each t, an upper bound of log pi_i N(x | mu_i^I, S_i^II)
    # at every (t, s) (the log-sum-exp shift, taken per t rather than per point)
    partial -= np.max(partial, axis=2, keepdims=True)
    half = np.sqrt(0.5)  # z_i1^2 / 2 = (z_i1 / sqrt 2)^2
    weights = off_t * (half * proj[..., 0, 1, None]) + off_s * (half * proj[..., 1, 1, None])
    weights *= weights
    np.subtract(partial, weights, out=weights)  # log pi_i N(x | ...) - shift, (B, n_t, K, n_s)
    np.exp(weights, out=weights)
    total = np.sum(weights, axis=2, keepdims=True)
    # the shift is exact to round-off unless every component underflows at some point: such a
    # policy is left to the one-at-a-time path (per-point shift)
    ok = ok & (np.min(total, axis=(1, 2, 3)) > _SMALLEST_TOTAL)
    np.divide(weights, total, out=weights)  # h_i, (B, n_t, K, n_s)
    # m_i = mu_i^O + g_it (t - mu_it) + g_is (s - mu_is) = alpha_i + beta_i t + g_i s
    gain_t, gain_s = proj[:, 0, :, 0, 2:], proj[:, 0, :, 1, 2:]  # (B, K, Do) each
    alpha = means[..., 2:] - means[..., 0, None] * gain_t - means[..., 1, None] * gain_s
    coef = np.swapaxes(np.concatenate([alpha, gain_t, gain_s], axis=1), 1, 2)  # (B, Do, 3K)
    ok &= np.all(np.abs(coef) <= _LARGEST_COEFFICIENT, axis=(1, 2))  # False for NaN
    return weights, coef, ok


def _reproduce(h, coef, t_nodes, s, response, substeps) -> np.ndarray:
    """x (B, n_t, Do, n_s) of eq. (4), x_j = R_j0 y(t_0) + sum_n R_jn y(t_n) (``dsgmr._integrate``,
    x0 = y(t_0), xd0 = 0), without forming y: sum_n R_jn h_i(t_n) (alpha_i + beta_i t_n + g_i s)
    is alpha_i P_i + beta_i Q_i + g_i s P_i with P = R h and Q = (R t) h, one product per policy
    for [P; Q], in row blocks that skip the map's zeros (x_j depends on the fine nodes up to
    j * substeps only), then [alpha | beta | g] @ [P; Q; s P] at each grid node."""
    n_batch, n_nodes, n_comp, n_s = h.shape
    n_t = response.shape[0]
    flat = h.reshape(n_batch, n_nodes, n_comp * n_s)
    terms = np.empty((n_batch, n_t, 3 * n_comp, n_s))  # [P; Q; s P] at each grid node
    p_and_q = terms[:, :, : 2 * n_comp].reshape(n_batch, n_t, 2, n_comp * n_s)
    edges = np.linspace(0, n_t, _INTEGRATION_BLOCKS + 1).round().astype(int)
    for first, end in zip(edges[:-1], edges[1:], strict=True):
        used = (end - 1) * substeps + 1  # fine nodes that rows first..end-1 depend on
        rows = response[first:end, 2 : 2 + used]
        both = np.concatenate([rows, rows * t_nodes[:used]])  # [R; R t], (2m, used)
        block = np.matmul(both, flat[:, :used])  # (B, 2m, K n_s)
        p_and_q[:, first:end, 0] = block[:, : end - first]
        p_and_q[:, first:end, 1] = block[:, end - first :]
    np.multiply(terms[:, :, :n_comp], s, out=terms[:, :, 2 * n_comp :])
    x = np.matmul(coef[:, None], terms)  # (B, n_t, Do, n_s)
    start = np.concatenate([h[:, 0], t_nodes[0] * h[:, 0], s * h[:, 0]], axis=1)  # (B, 3K, n_s)
    x += response[:, 0, None, None] * np.matmul(coef, start)[:, None]  # R_j0 y(t_0)
    return x


def _surfaces(policies: np.ndarray, decoder: PolicyDecoder) -> tuple[np.ndarray, np.ndarray]:
    """Surfaces x (B', n_t, n_s, 4) of the finite policies (B, P) that decode here, and the
    (B,) mask of those (``PolicyDecoder.surfaces``, batched)."""
    priors, means, covs = _gmm_stack(policies, decoder.template)
    ok = np.all(np.isfinite(covs), axis=(1, 2, 3))
    _, factorises = _stack_cholesky(np.where(ok[:, None, None, None], covs, np.eye(covs.shape[-1])))
    ok &= factorises
    t_nodes = fine_nodes(decoder.t, DEFAULT_SUBSTEPS)
    h, coef, conditioned = _gmr_terms(priors, means, covs, t_nodes, decoder.s)
    ok &= conditioned
    response = _response(t_nodes.tobytes(), DEFAULT_SUBSTEPS, decoder.kp, decoder.kv)
    x = _reproduce(h, coef, t_nodes, decoder.s, response, DEFAULT_SUBSTEPS)  # eq. (4)
    x = np.swapaxes(x, -1, -2) * decoder.channel_scale  # (B, n_t, n_s, 4)
    ok &= np.all(np.isfinite(x), axis=(1, 2, 3))
    ok &= np.all(np.abs(x[..., :3]) <= _LARGEST_ANGLE, axis=(1, 2, 3))
    return x[ok], ok


def _cc(x: np.ndarray, decoder: PolicyDecoder) -> np.ndarray:
    """cc (B, n_t, K, 3) of surfaces x (B, n_t, n_s, 4): ``PolicyDecoder.cc``, batched."""
    offsets = np.maximum(x[..., 3], 0.0)  # a link length cannot be negative
    robot = decoder.robot
    return retarget.to_modules_stack(x[..., :3], offsets, robot.n_modules, **robot.clip_options())


def _decode(policies: np.ndarray, decoder: PolicyDecoder) -> tuple[np.ndarray, np.ndarray]:
    """cc (B', n_t, K, 3) of the finite policies (B, P) decoded here, and the (B,) mask."""
    with np.errstate(all="ignore"):
        x, ok = _surfaces(policies, decoder)
    return _cc(x, decoder), ok


def _score(cc: np.ndarray, t: np.ndarray, evaluator: KinematicEvaluator) -> list[Rollout]:
    """``KinematicEvaluator.evaluate`` of every cc (B, n_t, K, 3), batched."""
    tips = kinematics.tip_pose(cc)[0]  # (B, n_t, 3)
    finite = np.all(np.isfinite(tips), axis=(1, 2))
    j = np.clip(np.searchsorted(t, GOAL_TIMES, side="right") - 1, 0, t.size - 2)
    slope = (tips[:, j + 1] - tips[:, j]) / (t[j + 1] - t[j])[:, None]  # np.interp's
    goals = slope * (np.asarray(GOAL_TIMES) - t[j])[:, None] + tips[:, j]  # (B, 3 times, 3)
    goals = np.where((np.asarray(GOAL_TIMES) == t[-1])[:, None], tips[:, -1:], goals)
    distances = np.linalg.norm(goals - evaluator.desired_goal.reshape(-1, 3), axis=-1)
    rewards = np.zeros(cc.shape[0])
    if np.any(finite):
        rewards[finite] = reward_from_distances(distances[finite], evaluator.config.delta)
    goals = goals.reshape(cc.shape[0], 9)
    out = []
    for b in range(cc.shape[0]):
        if not finite[b]:
            out.append(evaluator.evaluate(cc[b], t))  # the failed rollout, as one at a time
            continue
        out.append(
            Rollout(True, float(rewards[b]), goals[b].copy(), distances[b].copy(), tips[b].copy())
        )
    return out
