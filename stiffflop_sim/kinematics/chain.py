"""The constant-curvature chain in bending-vector form, batched: the numerical core behind
``kinematics`` (tip pose, module frames, tip Jacobian) and ``reference.prepare``.

No input checks here: callers pass finite float arrays (``kinematics`` validates user input).

Notation (``kinematics``'s): a module's bending vector is ``v = [L, bx, by] = [L, beta cos
alpha, beta sin alpha]``, ``b = beta = |(bx, by)|``.  With the even, smooth functions
``f(b) = (1 - cos b) / b^2`` and ``g(b) = sin(b) / b``, the module's tip and rotation are
polynomials in ``(bx, by)``, with no ``alpha`` and nothing singular at ``b = 0``:

- ``Q = L [f bx, f by, g]``                                   (= [rho (1 - cos b) cos alpha, ...])
- ``R = I + g W + f W^2``, ``W = [(-by, bx, 0)]x``, i.e.
  ``R = [[1 - f bx^2, -f bx by, g bx], [-f bx by, 1 - f by^2, g by], [-g bx, -g by, cos b]]``
  (``Rz(alpha) Ry(beta) Rz(-alpha)``, Rodrigues' formula for the rotation by ``b`` about
  ``(-sin alpha, cos alpha, 0)``).

Layout: every quantity is component-major with the modules next and the batch last, so that
each operation is one numpy call over the whole batch: a bending array (..., K, 3) becomes
components (3, K, N), N = prod(...); a module's 3x3 matrices are (3, 3, K, N).  Products of
3x3 stacks are single ``einsum`` calls over that layout (measured 3x faster than ``matmul``
on (N, 3, 3) stacks, N = 806, and 13x faster than ``einsum`` over (N, 3, 3)).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "bending_of",
    "chain_end",
    "chain_frames",
    "components",
    "module_poses",
    "module_terms",
    "poses_from_cc",
    "tip_and_jacobian",
]

# below this |beta| the derivative helpers use their Taylor series (the direct forms lose
# digits to cancellation as beta^2; at 0.1 both agree to ~1e-14)
SERIES_BELOW = 0.1
# below this |beta|, sin(b/2)/b = 1/2 to double precision (the error is b^2/48); guards the
# division at b = 0 (and at subnormal b, where b/2 loses digits)
TINY_BETA = 1e-150


def components(bending: np.ndarray) -> np.ndarray:
    """Bending vectors (..., K, 3) as contiguous components (3, K, N), N = prod(...)."""
    k = bending.shape[-2]
    return np.ascontiguousarray(np.reshape(bending, (-1, k, 3)).transpose(2, 1, 0))


def bending_of(cc: np.ndarray) -> np.ndarray:
    """Bending vectors [L, beta cos alpha, beta sin alpha] (..., 3) of cc (..., 3)."""
    out = np.empty(cc.shape)
    out[..., 0] = cc[..., 0]
    np.multiply(cc[..., 2], np.cos(cc[..., 1]), out=out[..., 1])
    np.multiply(cc[..., 2], np.sin(cc[..., 1]), out=out[..., 2])
    return out


def from_cc(cc: np.ndarray):
    """(L, bx, by, |beta|), each (K, N), of chains cc (..., K, 3)."""
    length, alpha, beta = components(cc)
    return length, beta * np.cos(alpha), beta * np.sin(alpha), np.abs(beta)


def poses_from_cc(cc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Module tips Q (3, K, N) and rotations R (3, 3, K, N) of chains cc (..., K, 3)."""
    length, bx, by, beta = from_cc(cc)
    f, g = module_terms(beta)
    return module_poses(length, bx, by, f, g, np.cos(beta))[1:]


def module_terms(beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``f = (1 - cos b)/b^2 = 2 (sin(b/2)/b)^2`` and ``g = sin(b)/b`` of bending angles
    ``beta >= 0`` (no cancellation for small b); f = 1/2 and g = 1 at b = 0."""
    big = beta > TINY_BETA
    if big.all():
        ratio, g = np.sin(0.5 * beta) / beta, np.sin(beta) / beta
    else:
        ratio = np.divide(np.sin(0.5 * beta), beta, out=np.full(beta.shape, 0.5), where=big)
        g = np.divide(np.sin(beta), beta, out=np.ones(beta.shape), where=big)
    return 2.0 * ratio * ratio, g


# Taylor coefficients in b^2 of f'(b)/b and g'(b)/b, stacked: (2, 4, 1, 1)
_SERIES = np.array(
    [
        [-1.0 / 12.0, 1.0 / 180.0, -1.0 / 6720.0, 1.0 / 453600.0],
        [-1.0 / 3.0, 1.0 / 30.0, -1.0 / 840.0, 1.0 / 45360.0],
    ]
)[:, :, None, None]


def derivative_terms(beta, f, g, cos_beta) -> np.ndarray:
    """``[f'(b)/b, g'(b)/b] = [(g - 2 f)/b^2, (cos b - g)/b^2]`` (2, ...), by their Taylor
    series below ``SERIES_BELOW``."""
    b2 = beta * beta
    small = beta < SERIES_BELOW
    direct = np.empty((2,) + beta.shape)
    np.subtract(g, 2.0 * f, out=direct[0])
    np.subtract(cos_beta, g, out=direct[1])
    if not small.any():
        direct /= b2
        return direct
    c = _SERIES
    series = c[:, 0] + b2 * (c[:, 1] + b2 * (c[:, 2] + b2 * c[:, 3]))
    return np.where(small, series, direct / np.where(small, 1.0, b2))


def module_poses(length, bx, by, f, g, cos_beta):
    """Modules' ``u = Q / L = [f bx, f by, g]`` and tips ``Q = L u`` (3, ...), and rotations
    ``R`` (3, 3, ...) (module docstring)."""
    u = np.empty((3,) + np.shape(bx))
    np.multiply(f, bx, out=u[0])
    np.multiply(f, by, out=u[1])
    u[2] = g
    rot = np.empty((3, 3) + np.shape(bx))
    np.subtract(1.0, u[0] * bx, out=rot[0, 0])
    np.multiply(u[0], -by, out=rot[0, 1])
    rot[1, 0] = rot[0, 1]
    np.subtract(1.0, u[1] * by, out=rot[1, 1])
    np.multiply(g, bx, out=rot[0, 2])
    np.multiply(g, by, out=rot[1, 2])
    np.negative(rot[0, 2], out=rot[2, 0])
    np.negative(rot[1, 2], out=rot[2, 1])
    rot[2, 2] = cos_beta
    return u, length * u, rot


def chain_end(tips: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip position (3, N) and rotation (3, 3, N) of chains of module tips (3, K, N) and
    rotations (3, 3, K, N): ``y = sum_i R_0(i-1) Q_i``, ``R_0K = prod_i R_(i-1)i``."""
    position, rotation = tips[:, 0], rotations[:, :, 0]
    for i in range(1, tips.shape[1]):
        position = position + np.einsum("ijn,jn->in", rotation, tips[:, i])
        rotation = np.einsum("ijn,jkn->ikn", rotation, rotations[:, :, i])
    return position, rotation


def chain_frames(tips: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frame origins (3, K+1, N) and rotations (3, 3, K+1, N): the base, then each module's
    tip; the last entries are ``chain_end``'s, by the same operations."""
    k, n = tips.shape[1], tips.shape[2]
    positions = np.zeros((3, k + 1, n))
    frames = np.zeros((3, 3, k + 1, n))
    for i in range(3):
        frames[i, i, 0] = 1.0
    positions[:, 1], frames[:, :, 1] = tips[:, 0], rotations[:, :, 0]
    position, rotation = tips[:, 0], rotations[:, :, 0]
    for i in range(1, k):
        position = position + np.einsum("ijn,jn->in", rotation, tips[:, i])
        rotation = np.einsum("ijn,jkn->ikn", rotation, rotations[:, :, i])
        positions[:, i + 1], frames[:, :, i + 1] = position, rotation
    return positions, frames


def tip_and_jacobian(bending: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip position (3, N) and Jacobian (3, 3, K, N) [tip row, coordinate, module, batch] of
    chains of bending vectors in components ``bending`` (3, K, N), ``beta = hypot(bx, by)``.

    The columns of module j are ``dy/d[L, bx, by]_j = R_0(j-1) (dQ_j/dv_j + dR_j/dv_j w_j)``
    with ``w_j`` the rest of the chain seen from the tip of module j, found backwards:
    ``w_(K-1) = 0``, ``w_j = Q_(j+1) + R_(j+1) w_(j+1)``.  With ``R = I + g W + f W^2`` and
    ``f', g'`` the derivatives over b, ``d = bx w0 + by w1``, ``l = L - d``:

    - d/dL = ``u = [f bx, f by, g]`` (= Q / L),
    - d/db_c = ``b_c D + s e_c - w_c u`` for c = x, y, where ``s = g w2 + f l`` and
      ``D = [bx e, by e, g' l - f' b^2 w2 - 2 f w2]``, ``e = g' w2 + f' l``.
    """
    length, bx, by = bending
    k = length.shape[0]
    f, g = module_terms(beta)
    cos_beta = np.cos(beta)
    fp, gp = derivative_terms(beta, f, g, cos_beta)
    u, tips, rotations = module_poses(length, bx, by, f, g, cos_beta)
    rest = np.zeros(tips.shape)  # w_j, (3, K, N)
    if k > 1:
        rest[:, k - 2] = tips[:, k - 1]
    for j in range(k - 3, -1, -1):
        turned = np.einsum("ijn,jn->in", rotations[:, :, j + 1], rest[:, j + 1])
        rest[:, j] = tips[:, j + 1] + turned
    w2 = rest[2]
    lever = length - (bx * rest[0] + by * rest[1])  # l = L - d
    e = gp * w2 + fp * lever
    big_d = np.empty_like(tips)
    np.multiply(bending[1:], e, out=big_d[:2])
    big_d[2] = gp * lever - (fp * (beta * beta) + 2.0 * f) * w2
    local = np.empty((3, 3) + length.shape)  # [component, coordinate, K, N]
    local[:, 0] = u
    local[:, 1:] = big_d[:, None] * bending[None, 1:] - u[:, None] * rest[None, :2]
    s = g * w2 + f * lever
    local[0, 1] += s
    local[1, 2] += s
    # R_0(j-1) local_j: module 0 sits on the base (identity)
    position, rotation = tips[:, 0], rotations[:, :, 0]
    jac = local
    for j in range(1, k):
        jac[:, :, j] = np.einsum("ijn,jcn->icn", rotation, local[:, :, j])
        position = position + np.einsum("ijn,jn->in", rotation, tips[:, j])
        if j < k - 1:
            rotation = np.einsum("ijn,jkn->ikn", rotation, rotations[:, :, j])
    return position, jac
