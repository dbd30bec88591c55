"""The information filter, the DIF and the Kalman form agree; fusion properties of the seed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from navfusion.fusion import (
    NO_INFO,
    Info,
    centralized_fuse,
    centralized_fuse_matrix,
    dif_channel,
    dif_fuse,
    dif_fuse_matrix,
    global_step,
    kf_fuse,
    kf_fuse_matrix,
    local_step,
    predict_random_walk,
    predict_random_walk_matrix,
)

values = st.floats(-3.0, 3.0, allow_nan=False)
# information from variances 1e-8 .. 1e8, or exactly 0 (no opinion)
infos = st.one_of(
    st.just(0.0), st.floats(-8.0, 8.0).map(lambda e: 10.0**e)
)
obs_lists = st.lists(st.tuples(values, infos), min_size=0, max_size=8)
priors = st.one_of(
    st.just((0.0, math.inf)),
    st.tuples(values, st.floats(-6.0, 2.0).map(lambda e: 10.0**e)),
)


def _close(a: float, b: float, scale: float) -> bool:
    return abs(a - b) <= 1e-9 * max(1.0, scale)


@pytest.mark.slow
@settings(max_examples=400, deadline=None)
@given(obs=obs_lists, prior=priors, q=st.floats(1e-6, 1.0))
def test_dif_equals_centralized_and_kalman(obs, prior, q):
    u_prev, p_prev = prior
    pr = predict_random_walk(u_prev, p_prev, q)
    dec = dif_fuse(pr, obs)
    cen = centralized_fuse(pr, obs)
    scale = max([abs(z) for z, _ in obs] + [abs(u_prev)])
    assert _close(dec.Y, cen.Y, cen.Y)
    assert _close(dec.mean, cen.mean, scale)
    var0 = 1.0 / pr.Y if pr.Y > 0 else math.inf
    x, p = kf_fuse(pr.mean, var0, obs)
    if cen.Y > 0:
        assert _close(x, cen.mean, scale)
        assert _close(1.0 / p, cen.Y, cen.Y)
    else:
        assert math.isinf(p)


@settings(max_examples=200, deadline=None)
@given(
    obs=st.lists(
        st.tuples(values, values, infos, infos, st.floats(-0.9, 0.9)), min_size=1, max_size=6
    ),
    pu=st.tuples(values, values),
    pv=st.tuples(st.floats(1e-4, 1.0), st.floats(1e-4, 1.0)),
)
# found by hypothesis: 1e-6 on v, 1e7 on w, correlated 0.75: the forms differ by 1.6e-9
@example(obs=[(0.0, 1.5, 1e-6, 1e7, 0.75)], pu=(0.0, 0.0), pv=(1.0, 1.0))
@pytest.mark.slow
def test_matrix_dif_equals_centralized_and_kalman(obs, pu, pv):
    """Full 2x2 information (with correlation) : DIF == centralized IF == KF (matrix forms)."""
    Q = np.diag([1e-3, 1e-2])
    P0 = np.diag(pv)
    y_pr, Y_pr = predict_random_walk_matrix(np.array(pu), P0, Q)
    mobs = []
    for zv, zw, iv, iw, rho in obs:
        off = rho * math.sqrt(iv * iw)
        mobs.append((np.array([zv, zw]), np.array([[iv, off], [off, iw]])))
    u_d, Y_d, _ = dif_fuse_matrix(y_pr, Y_pr, mobs)
    u_c, Y_c, _ = centralized_fuse_matrix(y_pr, Y_pr, mobs)
    x_k, P_k = kf_fuse_matrix(np.array(pu), P0 + Q, mobs)
    np.testing.assert_allclose(Y_d, Y_c, rtol=1e-9, atol=1e-9)
    # Solving Y u = y loses digits in proportion to Y's condition number (an information of
    # 1e-6 on v correlated with 1e7 on w gives ~1e13): the forward-error bound eps * cond,
    # not a fixed 1e-9, is what two exact-in-theory forms can be asked to agree to.
    scale = max([1.0] + [abs(z) for z, *_ in obs] + [abs(p) for p in pu])
    tol = 1e-9 + np.finfo(float).eps * np.linalg.cond(Y_c) * scale
    np.testing.assert_allclose(u_d, u_c, rtol=1e-9, atol=tol)
    # the KF's covariance form loses more digits when one observation dominates by 1e16
    np.testing.assert_allclose(x_k, u_c, rtol=1e-6, atol=1e-6)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(obs=st.lists(st.tuples(values, values, infos, infos), min_size=0, max_size=6))
def test_matrix_diagonal_equals_per_channel(obs):
    """Joint 2x2 with diagonal information == two independent scalar filters."""
    pr_v = predict_random_walk(0.2, 1e-3, 9e-4)
    pr_w = predict_random_walk(-0.1, 1e-2, 0.03)
    y = np.array([pr_v.y, pr_w.y])
    Y = np.diag([pr_v.Y, pr_w.Y])
    mobs = [(np.array([zv, zw]), np.diag([iv, iw])) for zv, zw, iv, iw in obs]
    u, _, _ = dif_fuse_matrix(y, Y, mobs)
    sv = dif_fuse(pr_v, [(zv, iv) for zv, _, iv, _ in obs])
    sw = dif_fuse(pr_w, [(zw, iw) for _, zw, _, iw in obs])
    assert u[0] == pytest.approx(sv.mean, rel=1e-9, abs=1e-9)
    assert u[1] == pytest.approx(sw.mean, rel=1e-9, abs=1e-9)


@given(
    z1=values, z2=values,
    s1=st.floats(1e-3, 1e3), s2=st.floats(1e-3, 1e3),
)
def test_two_estimates_fuse_below_each_variance(z1, z2, s1, s2):
    """Seed Figure 1: the fused variance is below each sensor's; the mean is not."""
    post = dif_fuse(NO_INFO, [(z1, 1.0 / s1), (z2, 1.0 / s2)])
    var = 1.0 / post.Y
    assert var < s1
    assert var < s2
    lo, hi = min(z1, z2), max(z1, z2)
    assert lo - 1e-12 <= post.mean <= hi + 1e-12
    # the plain mean's variance (s1 + s2)/4 is not below the better sensor when they differ
    if s2 > 3 * s1:
        assert (s1 + s2) / 4 > s1 > var


@given(obs=obs_lists, z=values)
def test_silent_controller_changes_nothing(obs, z):
    pr = predict_random_walk(0.3, 1e-3, 1e-3)
    a = dif_fuse(pr, obs)
    b = dif_fuse(pr, [*obs, (z, 0.0)])
    assert b.Y == pytest.approx(a.Y, rel=1e-12)
    assert b.mean == pytest.approx(a.mean, rel=1e-12, abs=1e-12)


def test_all_silent_gives_the_prior_and_no_information():
    pr = predict_random_walk(0.3, 1e-3, 1e-3)
    post = dif_fuse(pr, [(1.0, 0.0), (-2.0, 0.0)])
    assert post.Y == pytest.approx(pr.Y)
    assert dif_fuse(NO_INFO, [(1.0, 0.0)]).Y == 0.0
    assert dif_fuse(NO_INFO, []).mean == 0.0


def test_prior_counted_once_whatever_the_number_of_nodes():
    """The (n-1) prior subtraction of eqs. 23-24: the prior's weight does not grow with n."""
    pr = Info(5.0, 10.0)  # mean 0.5, Y 10
    locs = [local_step(pr, 1.0, 0.0) for _ in range(7)]
    g = global_step(pr, locs)
    assert g.Y == pytest.approx(10.0)
    assert g.mean == pytest.approx(0.5)
    # the naive sum (seed text without the subtraction) would count the prior 7 times
    naive = sum(loc.Y for loc in locs)
    assert naive == pytest.approx(70.0)


def test_extreme_variances_stay_finite():
    obs = [(0.4, 1e12), (-0.2, 1e-12), (0.1, 0.0)]
    post = dif_fuse(NO_INFO, obs)
    assert math.isfinite(post.mean)
    assert post.mean == pytest.approx(0.4, abs=1e-9)
    x, p = kf_fuse(0.0, math.inf, obs)
    assert x == pytest.approx(0.4, abs=1e-9)


def test_random_walk_prior_grows_with_process_noise():
    a = predict_random_walk(0.2, 1e-3, 1e-4)
    b = predict_random_walk(0.2, 1e-3, 1e-2)
    assert a.mean == pytest.approx(0.2)
    assert b.mean == pytest.approx(0.2)
    assert b.Y < a.Y
    assert predict_random_walk(0.2, math.inf, 1e-2) == NO_INFO


def test_matrix_handles_a_channel_without_information():
    obs = [(np.array([0.3, 9.0]), np.diag([100.0, 0.0]))]
    u, Y, _ = dif_fuse_matrix(np.zeros(2), np.zeros((2, 2)), obs)
    assert u[0] == pytest.approx(0.3)
    assert u[1] == 0.0


def _same(a: float, b: float) -> bool:
    """Bit for bit (the sign of a zero included)."""
    return math.copysign(1.0, a) == math.copysign(1.0, b) and (a == b or a != a and b != b)


@settings(max_examples=300, deadline=None)
@given(obs=obs_lists, prior=priors, q=st.floats(1e-6, 1.0), use_prior=st.booleans())
@example(obs=[(0.3, 2.0), (-0.0, 0.0)], prior=(-0.0, 1e-3), q=1e-3, use_prior=True)
def test_dif_channel_is_the_info_path_bit_for_bit(obs, prior, q, use_prior):
    """The fuser's float path gives the Info path's numbers exactly (rows stay the same)."""
    u_prev, p_prev = prior
    pr = predict_random_walk(u_prev, p_prev, q) if use_prior else NO_INFO
    post = dif_fuse(pr, obs)
    got = dif_channel(u_prev, p_prev, q, obs, use_prior)
    want = (pr.mean, pr.Y, post.mean, post.Y)
    assert all(_same(a, b) for a, b in zip(got, want, strict=True)), (got, want)


def test_dif_channel_rejects_a_non_positive_prior_variance():
    with pytest.raises(ValueError, match="must be > 0"):
        dif_channel(0.0, -1.0, 0.5, [(0.1, 1.0)])
