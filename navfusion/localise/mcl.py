"""Monte Carlo localisation on a map with the sonar ring (docs/localisation.md).

A particle filter over (x, y m, theta rad) in the map frame: every cycle the odometry step moves
the particles (:func:`~navfusion.localise.models.sample_motion`); once the robot has moved
``update_min_m`` / ``update_min_rad`` since the last correction, the sonar ring weighs them
(:func:`~navfusion.localise.models.sonar_log_likelihood`), and the set is resampled (low
variance) only when the effective sample size falls below half the count. The mean likelihood
per reading is tracked with a fast and a slow average (augmented MCL): when the fast one
collapses below the slow one, or below what a well-placed cloud scores (``good_likelihood``:
a wrong start never had a high average to fall from), the robot is lost and that fraction of
the particles is replaced, half about the current estimate (a small error) and half anywhere
free on the map (kidnapped).

With ``MclConfig.kld`` the count adapts at each resampling (KLD sampling, Fox 2003): as many
draws as bound the Kullback-Leibler error of the histogram (bins of ``kld_bin_m`` x
``kld_bin_rad``) by ``kld_epsilon`` with probability 0.99, between ``min_particles`` and
``max_particles``: a few hundred on a converged cloud, the maximum when lost.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from navfusion.localise.field import LikelihoodField
from navfusion.localise.models import (
    BeamModel,
    MotionNoise,
    Mounts,
    odometry_step,
    sample_motion,
    sonar_log_likelihood,
)
from p2dx.params import SonarPose


@dataclass(frozen=True)
class Estimate:
    """The filter's pose (x, y m, theta rad), its 3 x 3 covariance (m², rad²) and whether
    the filter judges itself lost (re-localising)."""

    x: float
    y: float
    theta: float
    cov: np.ndarray
    lost: bool


@dataclass(frozen=True)
class MclConfig:
    """Filter settings: particle count, update thresholds (m, rad), augmented-MCL rates,
    the largest fraction replaced per resampling, the clearance (m) of a random particle,
    the spread (m, rad) of the particles injected about the estimate, and the mean likelihood
    per reading (0..1) of a well-localised cloud (measured on the office map: 0.8 to 0.97);
    ``kld`` and the four after it: the adaptive count (module doc); ``particles`` is then the
    initial count; ``cluster_m``: the radius (m) of the cloud the estimate is taken over
    (:meth:`MonteCarloLocaliser.estimate`)."""

    particles: int = 500
    update_min_m: float = 0.1
    update_min_rad: float = math.radians(5.0)
    alpha_slow: float = 0.01
    alpha_fast: float = 0.2
    max_inject: float = 0.3
    free_clearance_m: float = 0.25
    local_spread_m: float = 1.0
    local_spread_rad: float = math.radians(30.0)
    good_likelihood: float = 0.8
    kld: bool = False
    min_particles: int = 100
    max_particles: int = 2000
    kld_epsilon: float = 0.05
    kld_bin_m: float = 0.5
    kld_bin_rad: float = math.radians(10.0)
    cluster_m: float = 2.5


class MonteCarloLocaliser:
    """The particle filter. Feed it :meth:`update` once per SIP (odometry pose, sonar ranges).

    Args:
        field: the map's likelihood field.
        mounts: the ring's mounting poses (``ModelParams.sonar_poses``).
        start: initial pose guess (x, y m, theta rad) in the map frame.
        start_sigma: std of the initial cloud (x/y m, theta rad).
        motion, beam, config: the models and settings.
        seed: the RNG seed (same seed and inputs, same estimates).
    """

    def __init__(self, field: LikelihoodField, mounts: Sequence[SonarPose],
                 start: Sequence[float], start_sigma: tuple[float, float] = (0.2, 0.1), *,
                 motion: MotionNoise | None = None, beam: BeamModel | None = None,
                 config: MclConfig | None = None, seed: int | None = None) -> None:
        self.field = field
        self.mounts = Mounts.of(mounts)
        self.motion = motion or MotionNoise()
        self.beam = beam or BeamModel()
        self.config = config or MclConfig()
        self.rng = np.random.default_rng(seed)
        self._free = field.cell_centres(self.config.free_clearance_m)
        n = self.config.particles
        self.particles = self._around(start, start_sigma, n)
        self.weights = np.full(n, 1.0 / n)
        self._odom: tuple[float, float, float] | None = None
        self._moved = (math.inf, math.inf)  # since the last correction: first update corrects
        self._w_slow = self._w_fast = 0.0
        self.updates = 0
        """Sonar corrections applied."""

    # ------------------------------------------------------------------ the cycle
    def update(self, odom: Sequence[float], ranges: np.ndarray | Sequence[float]) -> Estimate:
        """One cycle: odometry pose (x, y m, theta rad, odometry frame) and the ring's ranges
        (m, NaN where a transducer has no new reading). Returns the estimate."""
        o = (float(odom[0]), float(odom[1]), float(odom[2]))
        if self._odom is not None:
            step = odometry_step(self._odom, o)
            if step[1] or step[0] or step[2]:
                self.particles = sample_motion(self.particles, step, self.motion, self.rng)
                self._moved = (self._moved[0] + abs(step[1]),
                               self._moved[1] + abs(step[0]) + abs(step[2]))
        self._odom = o
        cfg = self.config
        if self._moved[0] >= cfg.update_min_m or self._moved[1] >= cfg.update_min_rad:
            self._correct(np.asarray(ranges, float))
        return self.estimate()

    def _correct(self, ranges: np.ndarray) -> None:
        ll, used = sonar_log_likelihood(self.particles, ranges, self.mounts, self.field,
                                        self.beam)
        if used == 0:
            return
        self._moved = (0.0, 0.0)
        self.updates += 1
        cfg = self.config
        # mean likelihood per reading, weighted by the prior: the "is the map explaining the
        # readings" signal of augmented MCL
        w_avg = float(np.dot(self.weights, np.exp(ll / used)))
        if self._w_slow == 0.0:
            self._w_slow = self._w_fast = w_avg
        else:
            self._w_slow += cfg.alpha_slow * (w_avg - self._w_slow)
            self._w_fast += cfg.alpha_fast * (w_avg - self._w_fast)
        w = self.weights * np.exp(ll - ll.max())
        self.weights = w / w.sum()
        short = 1.0 - self._w_fast / self._w_slow
        if cfg.good_likelihood > 0.0:
            short = max(short, 1.0 - self._w_fast / cfg.good_likelihood)
        inject = min(cfg.max_inject, max(0.0, short))
        ess = 1.0 / float(np.dot(self.weights, self.weights))
        if ess < 0.5 * len(self.weights) or inject > 0.05:
            self._resample(inject)

    def _resample(self, inject: float) -> None:
        cfg = self.config
        n_old = len(self.weights)
        n = n_old
        if cfg.kld:
            draws = self._systematic(cfg.max_particles)
            draws = draws[self.rng.permutation(len(draws))]  # a prefix is then a fair sample
            n = kld_count(self.particles[draws], cfg)
        keep = n - int(round(inject * n))
        if cfg.kld:
            idx = draws[:keep]
        else:
            idx = self._systematic(keep)
        est = self.estimate()
        parts = [self.particles[idx]]
        if keep < n:
            m = n - keep
            local = m // 2
            parts.append(self._around((est.x, est.y, est.theta),
                                      (self.config.local_spread_m, self.config.local_spread_rad),
                                      local))
            parts.append(self._anywhere(m - local))
        self.particles = np.concatenate(parts)
        self.weights = np.full(n, 1.0 / n)

    def _systematic(self, k: int) -> np.ndarray:
        """``k`` particle indices by low-variance resampling: one random offset, evenly spaced
        pointers into the cumulative weights."""
        pos = (self.rng.random() + np.arange(k)) / k
        return np.minimum(np.searchsorted(np.cumsum(self.weights), pos), len(self.weights) - 1)

    # ------------------------------------------------------------------ poses
    def _around(self, pose: Sequence[float], sigma: tuple[float, float], n: int) -> np.ndarray:
        p = np.empty((n, 3))
        p[:, 0] = pose[0] + self.rng.normal(0.0, sigma[0], n)
        p[:, 1] = pose[1] + self.rng.normal(0.0, sigma[0], n)
        p[:, 2] = np.remainder(pose[2] + self.rng.normal(0.0, sigma[1], n) + math.pi,
                               math.tau) - math.pi
        return p

    def _anywhere(self, n: int) -> np.ndarray:
        cells = self._free[self.rng.integers(0, len(self._free), n)]
        jitter = self.rng.uniform(-0.5, 0.5, (n, 2)) * self.field.res_m
        th = self.rng.uniform(-math.pi, math.pi, n)
        return np.column_stack((cells + jitter, th))

    def relocalise(self) -> None:
        """Forget the pose: particles spread over all the free space (a global start)."""
        self.particles = self._anywhere(len(self.weights))
        self.weights = np.full(len(self.weights), 1.0 / len(self.weights))

    def estimate(self) -> Estimate:
        """Weighted mean pose (circular mean of theta) and the weighted covariance of the main
        cloud: the particles within ``cluster_m`` of the mean, the mean refined twice over
        them, when they hold at least half the weight. Particles injected anywhere on the map
        (re-localisation) would otherwise pull the mean off the cloud: 15 % of them spread
        over the office map moved it 0.44 m on a first correction."""
        w, p = self.weights, self.particles
        x, y, th = _mean(w, p)
        for _ in range(2):
            near = np.hypot(p[:, 0] - x, p[:, 1] - y) <= self.config.cluster_m
            mass = float(w[near].sum())
            if mass < 0.5 or near.all():
                break
            w, p = w[near] / mass, p[near]
            x, y, th = _mean(w, p)
        d = np.column_stack((p[:, 0] - x, p[:, 1] - y,
                             np.remainder(p[:, 2] - th + math.pi, math.tau) - math.pi))
        cov = (d * w[:, None]).T @ d
        lost = self._w_slow > 0.0 and (self._w_fast < 0.5 * self._w_slow
                                       or self._w_fast < 0.6 * self.config.good_likelihood)
        return Estimate(x, y, th, cov, lost)


def _mean(w: np.ndarray, p: np.ndarray) -> tuple[float, float, float]:
    """Weighted mean x, y (m) and circular mean theta (rad) of particles ``p`` (N, 3)."""
    return (float(w @ p[:, 0]), float(w @ p[:, 1]),
            math.atan2(float(w @ np.sin(p[:, 2])), float(w @ np.cos(p[:, 2]))))


KLD_Z = 2.326
"""Upper 0.99 quantile of the standard normal (KLD sampling's confidence)."""


def kld_count(samples: np.ndarray, cfg: MclConfig) -> int:
    """How many of ``samples`` (a random-order (N, 3) draw from the posterior) KLD sampling
    keeps: the first n at which n reaches the bound for the k bins the first n occupy."""
    keys = (np.floor(samples[:, 0] / cfg.kld_bin_m).astype(np.int64) * 1_000_003
            + np.floor(samples[:, 1] / cfg.kld_bin_m).astype(np.int64)) * 1_009 \
        + np.floor(samples[:, 2] / cfg.kld_bin_rad).astype(np.int64)
    _, first = np.unique(keys, return_index=True)
    new = np.zeros(len(samples), bool)
    new[first] = True
    km1 = np.maximum(np.cumsum(new) - 1, 1).astype(float)
    a = 2.0 / (9.0 * km1)
    need = km1 / (2.0 * cfg.kld_epsilon) * (1.0 - a + np.sqrt(a) * KLD_Z) ** 3
    n = np.arange(1, len(samples) + 1)
    ok = np.nonzero((n >= need) & (n >= cfg.min_particles))[0]
    return int(n[ok[0]]) if len(ok) else len(samples)
