"""Monte Carlo localisation (issue 16 item 2): the field, the models, the filter's mechanics,
and the office-map runs with drifting odometry (tests/localise/run.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navfusion.localise import (
    BeamModel,
    LikelihoodField,
    MclConfig,
    MonteCarloLocaliser,
    MotionNoise,
    odometry_step,
    sample_motion,
)
from navfusion.localise.models import Mounts, sonar_log_likelihood
from p2dx.params import SonarPose, model_params
from tests.localise.run import drive, localiser, office

SEG = np.array([[0.0, 0.0, 4.0, 0.0]])
ZERO = MotionNoise(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_field_is_the_distance_to_the_nearest_obstacle_capped():
    f = LikelihoodField.build(SEG, np.array([[2.0, 3.0, 0.5]]), res_m=0.05, cap_m=1.0)
    d = f.distance(np.array([1.0, 1.0, 2.0, 2.0, -0.6, 30.0]),
                   np.array([0.4, 0.8, 2.2, 1.5, 0.0, 0.0]))
    # below the wall, at it, under the disc's rim, off the grid (cap)
    assert d[:5] == pytest.approx([0.4, 0.8, 0.3, 1.0, 0.6], abs=0.05)
    assert d[5] == 1.0
    with pytest.raises(ValueError, match="obstacle"):
        LikelihoodField.build(np.zeros((0, 4)), np.zeros((0, 3)))


@pytest.mark.parametrize(("prev", "cur", "want"), [
    ((0, 0, 0), (1, 0, 0), (0.0, 1.0, 0.0)),
    ((0, 0, 0), (-1, 0, 0), (0.0, -1.0, 0.0)),  # backwards: no half turn
    ((1, 1, math.pi / 2), (1, 2, math.pi), (0.0, 1.0, math.pi / 2)),
    ((0, 0, 0), (0, 0, 0.3), (0.0, 0.0, 0.3)),
])
def test_odometry_step_splits_rotate_translate_rotate(prev, cur, want):
    assert odometry_step(prev, cur) == pytest.approx(want, abs=1e-12)


def test_motion_without_noise_applies_the_step_and_noise_spreads_it():
    rng = np.random.default_rng(0)
    p = np.array([[1.0, 2.0, math.pi / 2]])
    out = sample_motion(p, odometry_step((0, 0, 0), (1.0, 0.0, 0.2)), ZERO, rng)
    assert out[0] == pytest.approx([1.0, 3.0, math.pi / 2 + 0.2])
    many = sample_motion(np.zeros((4000, 3)), (0.0, 1.0, 0.0),
                         MotionNoise(0.03, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0), rng)
    assert many[:, 0].std() == pytest.approx(0.05, rel=0.1)  # 0.03 * 1 + 0.02 * sqrt(1)


def _one_sonar(heading: float) -> Mounts:
    return Mounts.of([SonarPose(0.0, 0.0, heading)])


def test_beam_prefers_the_pose_that_explains_the_echo():
    f = LikelihoodField.build(SEG, np.zeros((0, 3)))
    parts = np.array([[2.0, 1.0, 0.0], [2.0, 1.5, 0.0], [2.0, 0.5, 0.0]])
    ll, used = sonar_log_likelihood(parts, np.array([1.0]), _one_sonar(-math.pi / 2), f,
                                    BeamModel())
    assert used == 1
    assert ll[0] == pytest.approx(0.0, abs=0.01)  # a perfect hit scores 1
    assert ll[0] > ll[1] + 1.0
    assert ll[0] > ll[2] + 1.0


def test_no_echo_is_unlikely_only_where_the_map_has_a_wall_on_the_axis():
    f = LikelihoodField.build(SEG, np.zeros((0, 3)))
    m = BeamModel()
    parts = np.array([[2.0, 1.0, 0.0], [2.0, 1.0, math.pi]])  # facing the wall / away from it
    ll, _ = sonar_log_likelihood(parts, np.array([m.max_range_m]), _one_sonar(-math.pi / 2),
                                 f, m)
    assert ll[0] == pytest.approx(math.log(m.p_specular))
    assert ll[1] == 0.0
    # stale (NaN) and too-short readings are not used
    ll, used = sonar_log_likelihood(parts, np.array([np.nan]), _one_sonar(0.0), f, m)
    assert used == 0
    assert not ll.any()


def _mcl(**kw) -> MonteCarloLocaliser:
    f = LikelihoodField.build(np.array([[0, 0, 6, 0], [6, 0, 6, 4], [6, 4, 0, 4], [0, 4, 0, 0.]]),
                              np.zeros((0, 3)))
    return MonteCarloLocaliser(f, model_params("p2dx").sonar_poses, (3.0, 2.0, 0.0), (0.3, 0.2),
                               motion=ZERO, seed=1, **kw)


def test_resamples_only_when_the_effective_sample_size_falls_below_half():
    m = _mcl()
    before = m.particles.copy()
    m.update((0, 0, 0), np.full(16, np.nan))  # nothing to weigh with: no correction
    assert m.updates == 0
    assert np.array_equal(m.particles, before)
    ranges = np.full(16, 1.0)  # readings a 0.3 m cloud explains very unequally
    m.update((0, 0, 0), ranges)
    assert m.updates == 1
    assert len(np.unique(m.particles[:, 0])) < len(before)  # duplicated: resampled
    assert np.all(m.weights == m.weights[0])
    # two nearly equal halves: the weights differ a little, ESS stays above half: kept as is
    m2 = _mcl(config=MclConfig(good_likelihood=0.0))
    m2.particles[:250] = (3.0, 2.0, 0.0)
    m2.particles[250:] = (3.0, 2.03, 0.0)
    same = m2.particles.copy()
    m2.update((0, 0, 0), np.full(16, 1.0))
    assert m2.updates == 1
    assert np.array_equal(m2.particles, same)
    assert m2.weights[0] != m2.weights[-1]
    assert 1.0 / np.dot(m2.weights, m2.weights) > 250


def test_estimate_is_the_weighted_mean_and_covariance():
    m = _mcl()
    rng = np.random.default_rng(3)
    m.particles = np.column_stack((rng.normal(3, 0.2, 500), rng.normal(2, 0.1, 500),
                                   rng.normal(math.pi, 0.05, 500)))  # theta wraps at pi
    m.particles[:, 2] = np.remainder(m.particles[:, 2] + math.pi, math.tau) - math.pi
    e = m.estimate()
    assert (e.x, e.y) == pytest.approx((3.0, 2.0), abs=0.03)
    assert abs(math.remainder(e.theta - math.pi, math.tau)) < 0.01
    assert np.sqrt(np.diag(e.cov)) == pytest.approx([0.2, 0.1, 0.05], rel=0.1)


# ---------------------------------------------------------------------- office-map runs
def test_tracks_within_0_3_m_and_10_deg_while_odometry_drifts_past():
    w = office()
    mcl = localiser(w, (2.0, 7.0, 0.0))
    tr = drive(w, mcl)
    assert tr.travelled[-1] > 20.0  # the whole route: corridor, door, lab
    pos, ang = tr.est_error()
    assert pos.max() < 0.3
    assert np.degrees(ang.max()) < 10.0
    opos, oang = tr.odom_error()
    assert opos.max() > 0.6  # odometry alone is well past the bound
    assert pos.mean() < 0.1
    cov = mcl.estimate().cov  # the cloud's spread matches the error it has
    assert np.all(np.linalg.eigvalsh(cov) >= -1e-12)
    assert math.sqrt(cov[0, 0] + cov[1, 1]) < 0.3
    assert not any(tr.lost)


def test_same_seed_same_estimates():
    w = office()
    a = drive(w, localiser(w, (2.0, 7.0, 0.0), seed=4), max_cycles=60)
    b = drive(w, localiser(w, (2.0, 7.0, 0.0), seed=4), max_cycles=60)
    assert a.est == b.est


@pytest.mark.parametrize("guess", [(3.0, 7.3, 0.3), (1.0, 6.6, -0.4)])
def test_a_wrong_initial_pose_recovers_within_3_m(guess):
    w = office()
    tr = drive(w, localiser(w, guess, sigma=(0.1, 0.05)))
    pos, ang = tr.est_error()  # the guess is 1.0 m / 17 deg and 1.1 m / 23 deg off
    ok = (pos < 0.3) & (ang < math.radians(10.0))
    first_good_for_good = int(np.nonzero(~ok)[0].max()) + 1
    assert first_good_for_good < len(pos)
    assert tr.travelled[first_good_for_good] < 3.0


def test_kld_keeps_few_particles_on_a_tight_cloud_and_many_on_a_spread_one():
    from navfusion.localise.mcl import kld_count

    cfg = MclConfig(kld=True)
    rng = np.random.default_rng(0)
    tight = np.column_stack((rng.normal(3.25, 0.02, 2000), rng.normal(2.25, 0.02, 2000),
                             rng.normal(0.26, 0.01, 2000)))  # inside one bin
    spread = np.column_stack((rng.uniform(0, 30, 2000), rng.uniform(0, 30, 2000),
                              rng.uniform(-math.pi, math.pi, 2000)))
    assert kld_count(tight, cfg) == cfg.min_particles
    assert kld_count(spread, cfg) == cfg.max_particles
    mid = np.column_stack((rng.normal(3, 0.2, 2000), rng.normal(2, 0.2, 2000),
                           rng.normal(0.3, 0.05, 2000)))
    assert cfg.min_particles < kld_count(mid, cfg) < cfg.max_particles


def test_kld_tracking_stays_within_bounds_with_fewer_particles():
    w = office()
    counts = []
    mcl = localiser(w, (2.0, 7.0, 0.0), config=MclConfig(kld=True))

    def cycle(m, odom, ranges):
        e = m.update(odom, ranges)
        counts.append(len(m.weights))
        return e

    tr = drive(w, mcl, on_cycle=cycle)
    pos, ang = tr.est_error()
    assert pos.max() < 0.3
    assert np.degrees(ang.max()) < 10.0
    assert np.mean(counts) < 500  # the fixed count's default
    assert min(counts) >= MclConfig().min_particles
