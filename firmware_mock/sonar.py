"""The sonar ring: 16 transducers, a beam cone cast as rays, firing order and timing.

* Poses: the model's sonar table (ARIA p2dx.p, pioneer-protocol.md §5), robot frame.
* Beam: a 30 deg cone (the Polaroid 6500 ranging module's main lobe is about 30 deg wide at
  -6 dB; ARIA's ArSonarDevice and MobileSim's sonar model use a cone of about this width),
  cast as ``rays`` rays spread evenly over the cone; the reading is the nearest echo over
  the rays, like a real transducer whose first return wins.
* Range: 0.1 .. 5 m. Nothing within 5 m gives the max-range reading (5000 mm); anything
  nearer than 0.1 m reads 0.1 m (the ringdown blanks closer echoes).
* Timing (p2os profile): one transducer of each bank (0-7 and 8-15) fires every 40 ms, both
  banks at once, in order 0..7 / 8..15, so the whole ring takes 320 ms and each 100 ms SIP
  carries the 4-6 readings fired since the previous one. The mobilesim profile fires all 16
  every SIP cycle, as AMRISim does (see the captures).
* Noise: optional seeded Gaussian range noise (std in m) and a dropout probability (a
  missed, specular echo reads max range). Off by default.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from firmware_mock.world import World
from p2dx.params import SonarPose

BEAM_WIDTH_RAD = math.radians(30.0)
BEAM_RAYS = 5
SONAR_PERIOD_S = 0.040
"""Time between firings of one bank (s)."""
MAX_RANGE_M = 5.0
MIN_RANGE_M = 0.1


class SonarRing:
    """Geometry and noise of the ring; :meth:`measure` casts a batch of firings."""

    def __init__(
        self,
        poses: Sequence[SonarPose],
        beam_width_rad: float = BEAM_WIDTH_RAD,
        rays: int = BEAM_RAYS,
        max_range_m: float = MAX_RANGE_M,
        min_range_m: float = MIN_RANGE_M,
        noise_sigma_m: float = 0.0,
        dropout: float = 0.0,
        seed: int | None = None,
    ) -> None:
        self.poses = tuple(poses)
        self.count = len(self.poses)
        self.max_range_m = max_range_m
        self.min_range_m = min_range_m
        self.noise_sigma_m = noise_sigma_m
        self.dropout = dropout
        self.rng = np.random.default_rng(seed)
        self.beam_width_rad = beam_width_rad
        if rays <= 1:
            self._offsets = np.zeros(1)
        else:
            self._offsets = np.linspace(-beam_width_rad / 2, beam_width_rad / 2, rays)
        self._px = np.array([p.x_m for p in self.poses])
        self._py = np.array([p.y_m for p in self.poses])
        self._ph = np.array([p.heading_rad for p in self.poses])

    def banks(self) -> tuple[tuple[int, ...], ...]:
        """The firing banks: (0..7, 8..15) for 16 transducers, one bank otherwise."""
        if self.count == 16:
            return (tuple(range(8)), tuple(range(8, 16)))
        return (tuple(range(self.count)),)

    def measure(
        self,
        world: World | None,
        firings: Sequence[tuple[int, float, float, float]],
    ) -> list[float]:
        """Ranges (m) for ``firings`` = [(sonar number, robot x, y, theta)] in world frame.

        Every result is within [min_range, max_range]; max_range means "no echo".
        """
        n = len(firings)
        if n == 0:
            return []
        idx = np.fromiter((f[0] for f in firings), int, n)
        rx = np.fromiter((f[1] for f in firings), float, n)
        ry = np.fromiter((f[2] for f in firings), float, n)
        rt = np.fromiter((f[3] for f in firings), float, n)
        if world is None or (len(world.segments) == 0 and len(world.circles) == 0):
            d = np.full(n, math.inf)
        else:
            c, s = np.cos(rt), np.sin(rt)
            px, py = self._px[idx], self._py[idx]
            ox = rx + c * px - s * py
            oy = ry + s * px + c * py
            ang = (rt + self._ph[idx])[:, None] + self._offsets[None, :]
            k = self._offsets.size
            hits = world.raycast(
                np.repeat(ox, k), np.repeat(oy, k), ang.reshape(-1), self.max_range_m
            )
            d = hits.reshape(n, k).min(axis=1)
        if self.noise_sigma_m > 0:
            d = d + self.rng.normal(0.0, self.noise_sigma_m, n)
        if self.dropout > 0:
            d = np.where(self.rng.random(n) < self.dropout, math.inf, d)
        d = np.where(d > self.max_range_m, self.max_range_m, d)
        d = np.maximum(d, self.min_range_m)
        return d.tolist()
