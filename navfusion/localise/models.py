"""The particle filter's two models, as pure vectorised functions over (P, 3) particle arrays
x, y (m), theta (rad): odometry motion sampling and the sonar beam likelihood.

Motion: the odometry step between two updates is split into rotate, translate, rotate (the
odometry motion model, docs/localisation.md) and each part is perturbed with a std tied to the
mock's odometry error model (the same four keys, ``distance_scale`` ... ``rotation_sigma``):
a scale error of unknown sign is a std proportional to the step, a random walk a std growing
with its square root.

Sonar: a likelihood field. An echo at range r is likely where some ray of the cone (a few rays
across its width) ends near an obstacle of the map; a mixture with a uniform term keeps random
returns (people, cross-talk) from killing a particle. A no-echo reading is likely where the
cone's axis is clear to the maximum range, and still possible (``p_specular``) where the map has
a wall on it: sonar misses walls it meets at a glancing angle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from navfusion.localise.field import LikelihoodField
from p2dx.params import SonarPose


@dataclass(frozen=True)
class MotionNoise:
    """Std of the odometry error the filter assumes (same meanings as the mock's model).

    ``distance_scale``, ``rotation_scale``: relative std per step (a systematic error of
    unknown sign); ``distance_sigma``: m after 1 m; ``rotation_sigma``: rad after 1 rad;
    ``heading_per_m``: rad of heading std per sqrt(m) driven straight (wheel mismatch);
    the floors keep a still robot's cloud from collapsing to one point.
    """

    distance_scale: float = 0.03
    rotation_scale: float = 0.05
    distance_sigma: float = 0.02
    rotation_sigma: float = 0.05
    heading_per_m: float = 0.02
    floor_m: float = 0.002
    floor_rad: float = 0.002

    @classmethod
    def for_error(cls, error: Mapping[str, float], margin: float = 1.5) -> MotionNoise:
        """The noise for a known error model (a world's ``odometry_error``): ``margin`` times
        its terms, never below the defaults' floors or a 1 % scale."""
        d = cls()
        return cls(
            distance_scale=max(0.01, margin * abs(error.get("distance_scale", 0.0))),
            rotation_scale=max(0.01, margin * abs(error.get("rotation_scale", 0.0))),
            distance_sigma=max(0.005, margin * error.get("distance_sigma", 0.0)),
            rotation_sigma=max(0.01, margin * error.get("rotation_sigma", 0.0)),
            heading_per_m=d.heading_per_m, floor_m=d.floor_m, floor_rad=d.floor_rad)


def odometry_step(prev: Sequence[float], cur: Sequence[float]) -> tuple[float, float, float]:
    """(rot1 rad, trans m, rot2 rad) taking odometry pose ``prev`` to ``cur`` (x, y m,
    theta rad); a backward step has a negative ``trans``."""
    dx, dy = cur[0] - prev[0], cur[1] - prev[1]
    trans = math.hypot(dx, dy)
    dth = math.remainder(cur[2] - prev[2], math.tau)
    if trans < 1e-6:
        return 0.0, 0.0, dth
    rot1 = math.remainder(math.atan2(dy, dx) - prev[2], math.tau)
    if abs(rot1) > math.pi / 2:  # driving backwards
        rot1 = math.remainder(rot1 - math.pi, math.tau)
        trans = -trans
    return rot1, trans, math.remainder(dth - rot1, math.tau)


def sample_motion(particles: np.ndarray, step: tuple[float, float, float], noise: MotionNoise,
                  rng: np.random.Generator) -> np.ndarray:
    """Each particle moved by the odometry ``step`` (rot1, trans, rot2) with sampled error."""
    rot1, trans, rot2 = step
    n = len(particles)
    at = abs(trans)

    def sd_rot(r: float) -> float:
        return (noise.rotation_scale * abs(r) + noise.rotation_sigma * math.sqrt(abs(r))
                + noise.heading_per_m * math.sqrt(at) / 2.0 + noise.floor_rad)

    sd_t = noise.distance_scale * at + noise.distance_sigma * math.sqrt(at) + noise.floor_m
    r1 = rot1 + rng.normal(0.0, sd_rot(rot1), n)
    t = trans + rng.normal(0.0, sd_t, n)
    r2 = rot2 + rng.normal(0.0, sd_rot(rot2), n)
    out = np.empty_like(particles)
    h = particles[:, 2] + r1
    out[:, 0] = particles[:, 0] + t * np.cos(h)
    out[:, 1] = particles[:, 1] + t * np.sin(h)
    out[:, 2] = np.remainder(h + r2 + math.pi, math.tau) - math.pi
    return out


@dataclass(frozen=True)
class BeamModel:
    """The sonar likelihood's parameters.

    ``sigma_m``: std (m) of an echo's end point about the nearest obstacle; ``p_random``:
    weight of the uniform term against the hit term (a best hit scores 1); ``p_specular``:
    likelihood of a no-echo reading whose axis meets the map; ``half_width_rad``, ``rays``:
    the cone; ``min_range_m``, ``max_range_m``: readings below are ignored, at or above are
    no-echo; ``free_step_m``: spacing of the points checked along a no-echo axis.
    """

    sigma_m: float = 0.2
    p_random: float = 0.1
    p_specular: float = 0.3
    half_width_rad: float = math.radians(15.0)
    rays: int = 3
    min_range_m: float = 0.1
    max_range_m: float = 5.0
    free_step_m: float = 0.2


@dataclass(frozen=True)
class Mounts:
    """Transducer mounting poses as arrays: x, y (m, robot frame), heading (rad)."""

    x: np.ndarray
    y: np.ndarray
    h: np.ndarray

    @classmethod
    def of(cls, poses: Sequence[SonarPose]) -> Mounts:
        """From the robot model's sonar poses (``ModelParams.sonar_poses``)."""
        return cls(np.array([p.x_m for p in poses]), np.array([p.y_m for p in poses]),
                   np.array([p.heading_rad for p in poses]))


def sonar_log_likelihood(particles: np.ndarray, ranges: np.ndarray, mounts: Mounts,
                         fld: LikelihoodField, model: BeamModel) -> tuple[np.ndarray, int]:
    """Per-particle log likelihood of one ring reading, and the number of readings used.

    ``ranges``: (S,) m per transducer, NaN for one without a new reading this cycle.
    """
    r = np.asarray(ranges, float)
    ok = np.isfinite(r) & (r >= model.min_range_m)
    echo = ok & (r < model.max_range_m - 1e-6)
    free = ok & ~echo
    px, py, pt = particles[:, 0:1], particles[:, 1:2], particles[:, 2:3]
    c, s = np.cos(pt), np.sin(pt)
    ll = np.zeros(len(particles))
    if echo.any():
        mx, my, mh, rr = mounts.x[echo], mounts.y[echo], mounts.h[echo], r[echo]
        ox = px + c * mx - s * my  # (P, E) transducer positions
        oy = py + s * mx + c * my
        k = model.rays
        offs = np.linspace(-model.half_width_rad, model.half_width_rad, k) if k > 1 else [0.0]
        dmin = None
        for off in offs:
            # the ray's world direction by angle addition: no trig per particle
            ca, sa = np.cos(mh + off) * rr, np.sin(mh + off) * rr
            d = fld.distance(ox + c * ca - s * sa, oy + s * ca + c * sa)
            dmin = d if dmin is None else np.minimum(dmin, d)
        best = np.exp((-0.5 / model.sigma_m ** 2) * dmin * dmin)  # the best ray of the cone
        ll += np.log((best + model.p_random) / (1.0 + model.p_random)).sum(axis=1)
    if free.any():
        mx, my, mh = mounts.x[free], mounts.y[free], mounts.h[free]
        ox = px + c * mx - s * my
        oy = py + s * mx + c * my
        cm, sm = np.cos(mh), np.sin(mh)
        ca, sa = (c * cm - s * sm)[..., None], (s * cm + c * sm)[..., None]
        steps = np.arange(model.free_step_m, model.max_range_m, model.free_step_m)
        d = fld.distance(ox[..., None] + steps * ca, oy[..., None] + steps * sa)
        hit = (d < model.free_step_m * 0.6).any(axis=2)
        ll += np.where(hit, math.log(model.p_specular), 0.0).sum(axis=1)
    return ll, int(echo.sum() + free.sum())
