"""Hard limits applied after fusion (docs/fusion.md §6), in order:

1. ``slowdown`` / ``stop``: v <= v_max * clip((d_front - d_stop)/(d_slow - d_stop), 0, 1) with
   d_front = min of the fresh ranges of the ring's ``limit_front`` sonars (2..5 on a Pioneer,
   :mod:`navfusion.sonar`; m, from the transducer, not the body); ``blind`` when none of them
   has a fresh reading (v <= blind_speed).
2. ``bumper``: a pressed front bumper forbids v > 0.
3. ``reverse``: v >= 0 unless reversing is allowed (no rear sensing is assumed).
4. ``max_speed`` / ``max_turn_rate``: abs(v) <= max speed, abs(omega) <= max turn rate (each also
   capped by the robot model's maximum).

Each name is reported only when the limit actually changed the command.
"""

from __future__ import annotations

from collections.abc import Sequence

from navfusion.observations import Observations
from navfusion.spec import LimitsSpec


def front_distance(ranges: Sequence[float | None], front: Sequence[int]) -> float | None:
    """Minimum range (m) over the sonars ``front`` of ``ranges`` (fresh ones, None = no
    reading), or None if none has a reading."""
    best: float | None = None
    for i in front:
        if i < len(ranges):
            r = ranges[i]
            if r is not None and (best is None or r < best):
                best = r
    return best


def apply_limits(
    v: float,
    omega: float,
    obs: Observations,
    limits: LimitsSpec,
    model_max_v: float = float("inf"),
    model_max_omega: float = float("inf"),
    bumpers_front: int = 0,
) -> tuple[float, float, tuple[str, ...]]:
    """Limit a fused command (v m/s, omega rad/s) given this cycle's observations (a bundle
    without a sonar observation counts as blind). Returns (v, omega, names of the limits that
    acted)."""
    active: list[str] = []
    vmax = min(limits.max_speed_m_s, model_max_v)
    omega_max = min(limits.max_turn_rate_rad_s, model_max_omega)
    sonar = obs.sonar
    d = front_distance(sonar.fresh, sonar.ring.limit_front) if sonar is not None else None
    if d is None:
        if v > limits.blind_speed_m_s:
            v = limits.blind_speed_m_s
            active.append("blind")
    else:
        span = limits.slow_distance_m - limits.stop_distance_m
        f = (d - limits.stop_distance_m) / span if span > 0.0 else (
            1.0 if d > limits.stop_distance_m else 0.0
        )
        if f < 1.0:
            f = max(f, 0.0)
            cap = vmax * f
            if v > cap:
                v = cap
                active.append("stop" if f == 0.0 else "slowdown")
    if limits.bumper_stop and bumpers_front and v > 0.0:
        v = 0.0
        active.append("bumper")
    if not limits.allow_reverse and v < 0.0:
        v = 0.0
        active.append("reverse")
    if v > vmax:
        v = vmax
        active.append("max_speed")
    elif v < -vmax:
        v = -vmax
        active.append("max_speed")
    if omega > omega_max:
        omega = omega_max
        active.append("max_turn_rate")
    elif omega < -omega_max:
        omega = -omega_max
        active.append("max_turn_rate")
    return v, omega, tuple(active)
