"""Fusion of control signals: the information filter, the decentralized information filter (DIF)
and the Kalman form, over a control-signal state u = (v, omega) (m/s, rad/s).

Two representations, same mathematics:

* **per channel** (plain floats, the hot path): each channel c in {v, omega} is a scalar filter.
  A controller j is an "observation" z_j,c with information I_j,c = 1/sigma^2 (0 = no opinion).
* **joint** (numpy 2x2): information matrix Y and vector y; controllers may carry a full 2x2
  information matrix. Linear systems are solved with ``numpy.linalg.solve``, never ``inv``.

Equations (seed numbering, see docs/fusion.md for the corrections):

* prediction, random walk u_k = u_{k-1} + w, w ~ N(0, Q):
  Y^- = (P_{k-1} + Q)^-1, y^- = Y^- u_{k-1}                       (eqs. 14-15 with phi = I)
* local step of node j (eqs. 21-22): y_j = y^- + i_j, Y_j = Y^- + I_j with i_j = I_j z_j
  (eqs. 19-20 with H = I, R_j^-1 = I_j)
* global step (eqs. 23-24): y = sum_j y_j - (n-1) y^-, Y = sum_j Y_j - (n-1) Y^-
* estimate: u = Y^-1 y, P = Y^-1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

# ---------------------------------------------------------------------------------------------
# scalar (per-channel) forms


@dataclass(frozen=True, slots=True)
class Info:
    """Scalar information pair: ``Y`` = 1/variance, ``y`` = Y * mean. Y = 0: no information."""

    y: float
    Y: float

    @property
    def mean(self) -> float:
        """y / Y, or 0.0 when Y = 0 (no information)."""
        return self.y / self.Y if self.Y > 0.0 else 0.0


NO_INFO = Info(0.0, 0.0)


def predict_random_walk(u_prev: float, p_prev: float, q: float) -> Info:
    """Random-walk prediction of one channel: Y^- = 1/(P + q), y^- = Y^- u_prev.

    ``p_prev`` (variance of the previous estimate) may be ``inf`` (nothing known): Y^- = 0.
    ``q`` is the process-noise variance (e.g. (a_max dt)^2).
    """
    s = p_prev + q
    if math.isinf(s):
        return NO_INFO
    if s <= 0.0:
        raise ValueError("prior variance + process noise must be > 0")
    yy = 1.0 / s
    return Info(yy * u_prev, yy)


def local_step(prior: Info, z: float, info: float) -> Info:
    """Local filter of one node (seed eqs. 21-22): y_j = y^- + I z, Y_j = Y^- + I."""
    return Info(prior.y + info * z, prior.Y + info)


def global_step(prior: Info, locals_: Sequence[Info]) -> Info:
    """Global filter (seed eqs. 23-24): y = sum y_j - (n-1) y^-, Y = sum Y_j - (n-1) Y^-.

    With no node (n = 0) the result is the prior.
    """
    n = len(locals_)
    if n == 0:
        return prior
    sy = 0.0
    sY = 0.0
    for loc in locals_:
        sy += loc.y
        sY += loc.Y
    return Info(sy - (n - 1) * prior.y, sY - (n - 1) * prior.Y)


def dif_fuse(prior: Info, obs: Sequence[tuple[float, float]]) -> Info:
    """Decentralized information filter of one channel: local steps then the global step.

    ``obs`` is a sequence of (z_j, I_j). Nodes with I_j = 0 contribute nothing.
    """
    return global_step(prior, [local_step(prior, z, i) for z, i in obs])


def centralized_fuse(prior: Info, obs: Sequence[tuple[float, float]]) -> Info:
    """Centralized information filter (eqs. 16-17): y = y^- + sum I z, Y = Y^- + sum I."""
    y, Y = prior.y, prior.Y
    for z, i in obs:
        y += i * z
        Y += i
    return Info(y, Y)


def dif_channel(
    u_prev: float, p_prev: float, q: float, obs: Sequence[tuple[float, float]],
    use_prior: bool = True,
) -> tuple[float, float, float, float]:
    """One channel of the fused loop's DIF in plain floats: :func:`predict_random_walk` (or
    no prior), then :func:`dif_fuse`, with the same operations in the same order (so the same
    floats, bit for bit: tests/navfusion/test_nf_fusion_filter.py compares them) and no
    :class:`Info` built on the way (the loop runs it twice a cycle).

    Returns (prior mean, prior Y, posterior mean, posterior Y): means in the channel's unit
    (m/s or rad/s), Y its information (1/variance).
    """
    py = pY = 0.0
    if use_prior:
        s = p_prev + q
        if not math.isinf(s):
            if s <= 0.0:
                raise ValueError("prior variance + process noise must be > 0")
            pY = 1.0 / s
            py = pY * u_prev
    n = len(obs)
    if n == 0:
        y, Y = py, pY
    else:
        sy = 0.0
        sY = 0.0
        for z, i in obs:
            sy += py + i * z
            sY += pY + i
        y, Y = sy - (n - 1) * py, sY - (n - 1) * pY
    return (py / pY if pY > 0.0 else 0.0), pY, (y / Y if Y > 0.0 else 0.0), Y


def kf_fuse(mean: float, var: float, obs: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """Kalman filter (covariance form, eqs. 5-7 with H = 1) of one channel, observations applied
    sequentially. ``var`` may be inf (no prior). Returns (mean, variance); variance inf if no
    observation and no prior.
    """
    x, p = mean, var
    for z, i in obs:
        if i <= 0.0:
            continue
        r = 1.0 / i
        if math.isinf(p):
            x, p = z, r
            continue
        k = p / (p + r)
        x = x + k * (z - x)
        p = p * r / (p + r)
    return x, p


# ---------------------------------------------------------------------------------------------
# joint (2x2 matrix) forms


def _solve_psd(Y: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Solve Y u = y on the channels that carry information; channels with Y_cc = 0 get 0."""
    d = np.diag(Y)
    idx = np.flatnonzero(d > 0.0)
    u = np.zeros(Y.shape[0])
    if idx.size == Y.shape[0]:
        return np.linalg.solve(Y, y)
    if idx.size:
        u[idx] = np.linalg.solve(Y[np.ix_(idx, idx)], y[idx])
    return u


def predict_random_walk_matrix(
    u_prev: np.ndarray, P_prev: np.ndarray | None, Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Matrix random-walk prediction: Y^- = (P + Q)^-1 (by solve), y^- = Y^- u_prev.

    ``P_prev`` None means nothing is known (Y^- = 0).
    """
    n = len(u_prev)
    if P_prev is None:
        return np.zeros(n), np.zeros((n, n))
    Yp = np.linalg.solve(P_prev + Q, np.eye(n))
    Yp = 0.5 * (Yp + Yp.T)
    return Yp @ u_prev, Yp


def dif_fuse_matrix(
    y_prior: np.ndarray,
    Y_prior: np.ndarray,
    obs: Sequence[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matrix DIF. ``obs``: (z_j, I_j) with z_j shape (2,) and I_j a 2x2 information matrix
    (H_j^T R_j^-1 H_j; zero rows/cols for "no opinion"). Returns (u, Y, y), u by solve."""
    n = len(obs)
    if n == 0:
        return _solve_psd(Y_prior, y_prior), Y_prior, y_prior
    sy = np.zeros_like(y_prior)
    sY = np.zeros_like(Y_prior)
    for z, i_mat in obs:
        sy = sy + (y_prior + i_mat @ z)  # local step, eq. 21
        sY = sY + (Y_prior + i_mat)  # eq. 22
    y = sy - (n - 1) * y_prior  # global step, eq. 23
    Y = sY - (n - 1) * Y_prior  # eq. 24
    Y = 0.5 * (Y + Y.T)
    return _solve_psd(Y, y), Y, y


def centralized_fuse_matrix(
    y_prior: np.ndarray,
    Y_prior: np.ndarray,
    obs: Sequence[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matrix centralized information filter: Y = Y^- + sum I_j, y = y^- + sum I_j z_j."""
    y = y_prior.copy()
    Y = Y_prior.copy()
    for z, i_mat in obs:
        y = y + i_mat @ z
        Y = Y + i_mat
    return _solve_psd(Y, y), Y, y


def kf_fuse_matrix(
    x: np.ndarray, P: np.ndarray, obs: Sequence[tuple[np.ndarray, np.ndarray]]
) -> tuple[np.ndarray, np.ndarray]:
    """Matrix Kalman filter (eqs. 5-7), observations applied sequentially.

    Each observation is given by its information matrix I_j; it is turned into H_j (rows of
    the channels it has an opinion on) and R_j = (H I_j H^T)^-1, so "no opinion" channels are
    simply not observed. Requires a finite prior covariance ``P``.
    """
    x = x.astype(float).copy()
    P = P.astype(float).copy()
    n = len(x)
    for z, i_mat in obs:
        idx = np.flatnonzero(np.diag(i_mat) > 0.0)
        if idx.size == 0:
            continue
        H = np.eye(n)[idx]
        Ir = i_mat[np.ix_(idx, idx)]
        R = np.linalg.solve(Ir, np.eye(idx.size))
        S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T  # K = P H^T S^-1 (S, P symmetric)
        x = x + K @ (H @ z - H @ x)
        P = (np.eye(n) - K @ H) @ P
        P = 0.5 * (P + P.T)
    return x, P
