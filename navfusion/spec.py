"""Plain configuration data of the fused controller: the frozen specs that a mission (or a
preset) turns into a :class:`~navfusion.loop.FusedLoop`, and the field tables of their mission-file
keys. SI everywhere: m, s, rad, m/s, rad/s. No validation here (that is :mod:`navfusion.validate`,
which checks a spec against the registries); nothing here imports a registry.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from navfusion.fields import Field, Param

_EMPTY: Mapping[str, float] = MappingProxyType({})


@dataclass(frozen=True, slots=True)
class LawSpec:
    """Which covariance law a controller uses, its parameter values (missing = default) and,
    for a law that has some (``LawInfo.data_keys``), its non-numeric settings as plain YAML
    data (the fuzzy law's ``rules`` and ``terms``; never executed)."""

    name: str
    params: Mapping[str, float] = field(default_factory=lambda: _EMPTY)
    data: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)


@dataclass(frozen=True, slots=True)
class ControllerSpec:
    """One controller of the fused loop.

    Attributes:
        name: registry name (``goal``, ``avoid``, ``corridor``, ``flow``).
        law: its covariance law.
        gains: gain values (missing = the registry default), SI units.
        enabled: False leaves it out of the loop entirely.
        priority: for ``switching`` and ``priority`` (higher wins); None = registry default.
        weight: fixed weight for ``average`` (dimensionless, >= 0).
        strength: ARIA-style strength cap in [0, 1] for ``priority``: the controller enters
            the resolver with ``strength`` x its own per-cycle strength (avoid: activation ramp,
            corridor: estimator confidence, goal: 1), see docs/fusion.md §5.
    """

    name: str
    law: LawSpec
    gains: Mapping[str, float] = field(default_factory=lambda: _EMPTY)
    enabled: bool = True
    priority: int | None = None
    weight: float = 1.0
    strength: float = 1.0


@dataclass(frozen=True, slots=True)
class LimitsSpec:
    """Hard limits applied after fusion (docs/fusion.md §6).

    Attributes:
        max_speed_m_s: cap on abs(v) (m/s); also capped by the robot model's maximum.
        max_turn_rate_rad_s: cap on abs(omega) (rad/s).
        stop_distance_m: v is forced to 0 when the nearest fresh front sonar (2..5) range,
            measured from the transducer, is at or below this (m).
        slow_distance_m: v is scaled down linearly from ``slow_distance_m`` to
            ``stop_distance_m`` (m).
        allow_reverse: permit v < 0 (only with rear sensing; default False).
        blind_speed_m_s: cap on v while no fresh front sonar reading exists (m/s).
        bumper_stop: if True, a pressed front bumper forbids v > 0.
        safety: run the admissible-command filter (:mod:`navfusion.safety`, docs/safety.md);
            False only explicitly (a warning in the output and the log header).
        safety_margin_m: clearance (m) the filter keeps between the footprint's braking sweep
            and every remembered echo (beyond the echo's own uncertainty).
        safety_latency_s: host allowance (s) added to the computed latency (SIP and command
            wire time at the baud, one firmware cycle): decode-to-send time and jitter.
        safety_decel_m_s2, safety_rot_decel_rad_s2: the firmware's deceleration limits the
            filter assumes for braking (m/s^2, rad/s^2); must not exceed the robot's.
        safety_silent_s: a transducer without a reading for this long (s) leaves its cone
            unguarded: the filter says so and slows to ``blind_speed_m_s``.
        recovery: the escape (:mod:`navfusion.safety.recovery`, docs/safety.md "Escape"):
            held by the filter for ``recovery_after_s`` (s), the robot backs off
            ``recovery_backoff_m`` (m) along its path at ``recovery_speed_m_s`` (m/s; only with
            ``allow_reverse``), then turns toward the plan; every command still filtered.
    """

    max_speed_m_s: float = 0.5
    max_turn_rate_rad_s: float = math.radians(100.0)
    stop_distance_m: float = 0.3
    slow_distance_m: float = 1.0
    allow_reverse: bool = False
    blind_speed_m_s: float = 0.1
    bumper_stop: bool = True
    safety: bool = True
    safety_margin_m: float = 0.05
    safety_latency_s: float = 0.05
    safety_decel_m_s2: float = 0.3
    safety_rot_decel_rad_s2: float = math.radians(100.0)
    safety_silent_s: float = 1.0
    recovery: bool = False
    recovery_after_s: float = 3.0
    recovery_backoff_m: float = 0.3
    recovery_speed_m_s: float = 0.15


_DEG = math.pi / 180.0

LIMIT_FIELDS: tuple[Field, ...] = (
    Field("max_speed", "max_speed_m_s", "m/s", 0.0, 2.2, "cap on abs(v); also the model's max"),
    Field("max_turn_rate_deg", "max_turn_rate_rad_s", "deg/s", 0.0, math.degrees(8.8),
          "cap on abs(omega)", scale=_DEG),
    Field("stop_distance", "stop_distance_m", "m", 0.0, 5.0,
          "no forward motion with a front sonar range at or below this"),
    Field("slow_distance", "slow_distance_m", "m", 0.0, 5.0,
          "forward speed ramps down from here to `stop_distance`"),
    Field("blind_speed", "blind_speed_m_s", "m/s", 0.0, 2.2,
          "speed cap while no fresh front sonar reading exists"),
    Field("allow_reverse", "allow_reverse", doc="permit reversing (needs rear sensing)",
          kind="bool"),
    Field("bumper_stop", "bumper_stop", doc="a pressed front bumper forbids forward motion",
          kind="bool"),
    Field("safety", "safety", kind="bool",
          doc="admissible-command filter on (docs/safety.md); false only with a warning"),
    Field("safety_margin", "safety_margin_m", "m", 0.0, 1.0,
          "clearance the filter keeps between the braking sweep and every remembered echo"),
    Field("safety_latency", "safety_latency_s", "s", 0.0, 2.0,
          "host allowance added to the wire and firmware latency the filter computes"),
    Field("safety_decel", "safety_decel_m_s2", "m/s^2", 0.01, 5.0,
          "deceleration the filter assumes for braking (not above the robot's)", lo_open=False),
    Field("safety_rot_decel_deg", "safety_rot_decel_rad_s2", "deg/s^2", 1.0, 2000.0,
          "rotational deceleration the filter assumes for braking", scale=_DEG),
    Field("safety_silent", "safety_silent_s", "s", 0.05, 60.0,
          "a sonar silent this long leaves its cone unguarded: the filter slows down"),
    Field("recovery", "recovery", kind="bool",
          doc="escape when the safety filter holds the robot: back off, turn to the plan"),
    Field("recovery_after", "recovery_after_s", "s", 0.1, 60.0,
          "time held by the safety filter (standing) that starts the escape"),
    Field("recovery_backoff", "recovery_backoff_m", "m", 0.05, 2.0,
          "path the escape backs off along (with allow_reverse)"),
    Field("recovery_speed", "recovery_speed_m_s", "m/s", 0.01, 0.5,
          "the escape's reverse speed", lo_open=False),
)
"""The ``limits:`` keys of a mission file that fill :class:`LimitsSpec` (file units)."""


PRIOR_KINDS: tuple[str, ...] = ("random_walk", "none")
CHANNEL_MODES: tuple[str, ...] = ("independent", "joint")


@dataclass(frozen=True, slots=True)
class FusionSpec:
    """Everything the fused loop needs besides the robot model and the goal.

    Attributes:
        method: a fusion method registered in :data:`navfusion.fusers.FUSION_METHODS`.
        controllers: the controllers, in the order they are run and logged.
        limits: post-fusion hard limits.
        prior: ``random_walk`` (prior = previous command, variance grown by the process noise)
            or ``none`` (memoryless inverse-variance mean, the simplest reading of the seed).
        accel_v_m_s2: translational acceleration a_max (m/s^2); process noise
            Q_v = (a_max dt)^2.
        accel_w_rad_s2: rotational acceleration alpha_max (rad/s^2); Q_w = (alpha_max dt)^2.
        slew_w_rad_s2: with the random-walk prior (``dif``, ``kf``), the fused omega moves at
            most this far (rad/s^2 x dt) from the last command sent; None = no bound
            (docs/fusion.md §1).
        channels: ``independent`` (two scalar filters, plain floats) or ``joint`` (one 2x2
            information filter, numpy, solve not inv). Identical results for diagonal
            information.
        cycle_s: nominal SIP period (s); missing-SIP detection uses 1.5 x this.
        stale_sonar_s: a sonar reading older than this (s) is not used.
        overrun_budget_s: a step() that takes longer than this (s) counts as an overrun.
    """

    method: str = "dif"
    controllers: tuple[ControllerSpec, ...] = ()
    limits: LimitsSpec = field(default_factory=LimitsSpec)
    prior: str = "random_walk"
    accel_v_m_s2: float = 0.3
    accel_w_rad_s2: float = math.radians(100.0)
    slew_w_rad_s2: float | None = None
    channels: str = "independent"
    cycle_s: float = 0.1
    stale_sonar_s: float = 1.0
    overrun_budget_s: float = 0.02


FUSION_FIELDS: tuple[Field, ...] = (
    Field("accel_v", "accel_v_m_s2", "m/s^2", 1e-3, 10.0,
          "process noise of the random-walk prior on v"),
    Field("accel_w_deg", "accel_w_rad_s2", "deg/s^2", math.degrees(1e-3), math.degrees(50.0),
          "process noise of the random-walk prior on omega", scale=_DEG),
    Field("slew_w_deg", "slew_w_rad_s2", "deg/s^2", 1.0, 2000.0,
          "the fused omega changes at most this fast (dif, kf with the prior); null = no bound",
          scale=_DEG, nullable=True),
    Field("stale_sonar_s", "stale_sonar_s", "s", 0.05, 10.0, "older sonar readings are not used"),
)
"""The numeric ``fusion:`` keys of a mission file that fill :class:`FusionSpec` (file units)."""

SPEC_ONLY_FIELDS: tuple[Field, ...] = (  # not in the file format; located at ``fusion:``
    Field("cycle_s", "cycle_s", "s", 0.01, 1.0),
    Field("overrun_budget_s", "overrun_budget_s", "s", 1e-4, 10.0),
)


def resolved(params: tuple[Param, ...], values: Mapping[str, float]) -> dict[str, float]:
    """Defaults of ``params`` overridden by ``values`` (unknown keys are ignored here)."""
    out = {p.name: p.default for p in params}
    for k, v in values.items():
        if k in out:
            out[k] = float(v)
    return out
