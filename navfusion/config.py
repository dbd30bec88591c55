"""Configuration types of the fused controller: parameter descriptors, registry record types,
and the frozen specs that a mission (or a preset) turns into a :class:`~navfusion.loop.FusedLoop`.

Everything is SI: m, s, rad, m/s, rad/s. A spec is plain data; :func:`validate_spec` checks it
against the registries (:data:`navfusion.laws.LAWS`, :data:`navfusion.controllers.CONTROLLERS`,
:data:`FUSION_METHODS`) and returns human messages that name the controller, law and parameter,
so the mission loader can re-locate each one to ``file:line``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

_EMPTY: Mapping[str, float] = MappingProxyType({})


@dataclass(frozen=True, slots=True)
class Param:
    """A named numeric parameter: default, unit, inclusive valid range [min, max] and a doc line.

    ``max`` may be ``math.inf`` (e.g. a standard deviation of ``inf`` means "no opinion").
    """

    name: str
    default: float
    unit: str
    min: float
    max: float
    doc: str

    def check(self, value: object) -> str | None:
        """Return None if ``value`` is valid for this parameter, else what is wrong (no prefix)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"must be a number ({self.unit}), got {value!r}"
        v = float(value)
        if math.isnan(v):
            return "must be a number, got NaN"
        if v < self.min or v > self.max:
            return (
                f"{v:g} {self.unit} is outside the valid range "
                f"[{self.min:g}, {self.max:g}] {self.unit}"
            )
        return None


@dataclass(frozen=True, slots=True)
class LawInfo:
    """A covariance law in the registry: its name, a doc paragraph and its parameters."""

    name: str
    doc: str
    params: tuple[Param, ...]

    def param(self, name: str) -> Param:
        """The parameter called ``name`` (KeyError if unknown)."""
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)


@dataclass(frozen=True, slots=True)
class ControllerInfo:
    """A controller in the registry.

    ``available`` is False for a controller that is documented but cannot run yet (the optical-
    flow corridor controller: no camera input); :func:`validate_spec` refuses it when enabled,
    with ``unavailable_reason`` as the message.
    """

    name: str
    doc: str
    gains: tuple[Param, ...]
    default_law: str
    allowed_laws: tuple[str, ...]
    default_priority: int = 0
    available: bool = True
    unavailable_reason: str = ""

    def gain(self, name: str) -> Param:
        """The gain called ``name`` (KeyError if unknown)."""
        for p in self.gains:
            if p.name == name:
                return p
        raise KeyError(name)


@dataclass(frozen=True, slots=True)
class LawSpec:
    """Which covariance law a controller uses, and its parameter values (missing = default)."""

    name: str
    params: Mapping[str, float] = field(default_factory=lambda: _EMPTY)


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
    """Hard limits applied after fusion (navigation-fusion.md §7, post-fusion constraints).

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
    """

    max_speed_m_s: float = 0.5
    max_turn_rate_rad_s: float = math.radians(100.0)
    stop_distance_m: float = 0.3
    slow_distance_m: float = 1.0
    allow_reverse: bool = False
    blind_speed_m_s: float = 0.1
    bumper_stop: bool = True


FUSION_METHODS: tuple[str, ...] = ("dif", "kf", "switching", "priority", "average")
"""Names accepted by :attr:`FusionSpec.method`; see :data:`FUSION_METHOD_DOCS`."""

FUSION_METHOD_DOCS: Mapping[str, str] = MappingProxyType(
    {
        "dif": "decentralized information filter (seed eqs. 21-24), random-walk prior; the main "
        "method",
        "kf": "the same fusion in Kalman (covariance) form; gives the same command as dif",
        "switching": "per channel, the highest-priority controller with information > 0 wins "
        "(behaviour-based switching)",
        "priority": "ARIA ArPriorityResolver: strength-weighted mean per priority level, higher "
        "levels use up strength first; strengths from the avoid ramp, the corridor estimator's "
        "confidence and the goal's configured strength",
        "average": "fixed-weight mean of the controllers that have an opinion on the channel",
    }
)

PRIOR_KINDS: tuple[str, ...] = ("random_walk", "none")
CHANNEL_MODES: tuple[str, ...] = ("independent", "joint")


@dataclass(frozen=True, slots=True)
class FusionSpec:
    """Everything the fused loop needs besides the robot model and the goal.

    Attributes:
        method: one of :data:`FUSION_METHODS`.
        controllers: the controllers, in the order they are run and logged.
        limits: post-fusion hard limits.
        prior: ``random_walk`` (prior = previous command, variance grown by the process noise)
            or ``none`` (memoryless inverse-variance mean, the simplest reading of the seed).
        accel_v_m_s2: translational acceleration a_max (m/s^2); process noise
            Q_v = (a_max dt)^2.
        accel_w_rad_s2: rotational acceleration alpha_max (rad/s^2); Q_w = (alpha_max dt)^2.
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
    channels: str = "independent"
    cycle_s: float = 0.1
    stale_sonar_s: float = 1.0
    overrun_budget_s: float = 0.02


def _check_num(msgs: list[str], where: str, value: object, lo: float, hi: float, unit: str):
    p = Param(where, 0.0, unit, lo, hi, "")
    err = p.check(value)
    if err:
        msgs.append(f"{where}: {err}")


def validate_spec(spec: FusionSpec) -> list[str]:
    """Check ``spec`` against the registries; return a list of human messages (empty = valid).

    Each message starts with a dotted location such as
    ``fusion.controllers.avoid.covariance.activation`` so a loader can map it to file:line.
    """
    from navfusion.controllers import CONTROLLERS
    from navfusion.laws import LAWS

    msgs: list[str] = []
    if spec.method not in FUSION_METHODS:
        msgs.append(
            f"fusion.method: unknown method {spec.method!r}; known: {', '.join(FUSION_METHODS)}"
        )
    if spec.prior not in PRIOR_KINDS:
        msgs.append(f"fusion.prior: unknown prior {spec.prior!r}; known: {', '.join(PRIOR_KINDS)}")
    if spec.channels not in CHANNEL_MODES:
        msgs.append(
            f"fusion.channels: unknown mode {spec.channels!r}; known: {', '.join(CHANNEL_MODES)}"
        )
    _check_num(msgs, "fusion.accel_v_m_s2", spec.accel_v_m_s2, 1e-3, 10.0, "m/s^2")
    _check_num(msgs, "fusion.accel_w_rad_s2", spec.accel_w_rad_s2, 1e-3, 50.0, "rad/s^2")
    _check_num(msgs, "fusion.cycle_s", spec.cycle_s, 0.01, 1.0, "s")
    _check_num(msgs, "fusion.stale_sonar_s", spec.stale_sonar_s, 0.05, 10.0, "s")
    _check_num(msgs, "fusion.overrun_budget_s", spec.overrun_budget_s, 1e-4, 10.0, "s")

    seen: set[str] = set()
    n_enabled = 0
    for c in spec.controllers:
        where = f"fusion.controllers.{c.name}"
        info = CONTROLLERS.get(c.name)
        if info is None:
            msgs.append(f"{where}: unknown controller; known: {', '.join(CONTROLLERS)}")
            continue
        if c.name in seen:
            msgs.append(f"{where}: controller listed twice")
        seen.add(c.name)
        if not c.enabled:
            continue
        n_enabled += 1
        if not info.available:
            msgs.append(f"{where}: {info.unavailable_reason}")
            continue
        known_gains = {g.name: g for g in info.gains}
        for k, v in c.gains.items():
            g = known_gains.get(k)
            if g is None:
                msgs.append(
                    f"{where}.{k}: unknown gain; known: {', '.join(known_gains) or '(none)'}"
                )
                continue
            err = g.check(v)
            if err:
                msgs.append(f"{where}.{k}: {err}")
        law = LAWS.get(c.law.name)
        lwhere = f"{where}.covariance"
        if law is None:
            msgs.append(f"{lwhere}.law: unknown law {c.law.name!r}; known: {', '.join(LAWS)}")
        elif c.law.name not in info.allowed_laws:
            msgs.append(
                f"{lwhere}.law: law {c.law.name!r} does not apply to controller {c.name!r}; "
                f"allowed: {', '.join(info.allowed_laws)}"
            )
        else:
            known = {p.name: p for p in law.params}
            n_before = len(msgs)
            for k, v in c.law.params.items():
                p = known.get(k)
                if p is None:
                    msgs.append(
                        f"{lwhere}.{k}: unknown parameter of law {law.name!r}; "
                        f"known: {', '.join(known) or '(none)'}"
                    )
                    continue
                err = p.check(v)
                if err:
                    msgs.append(f"{lwhere}.{k}: {err}")
            if law.name == "inverse_distance" and len(msgs) == n_before:
                act = float(c.law.params.get("activation", law.param("activation").default))
                dmin = float(c.law.params.get("d_min", law.param("d_min").default))
                if dmin >= act:
                    msgs.append(
                        f"{lwhere}.d_min: {dmin:g} m must be below activation {act:g} m"
                    )
        _check_num(msgs, f"{where}.weight", c.weight, 0.0, 1e6, "")
        _check_num(msgs, f"{where}.strength", c.strength, 0.0, 1.0, "")
        if c.priority is not None and (isinstance(c.priority, bool) or not isinstance(
            c.priority, int
        )):
            msgs.append(f"{where}.priority: must be an integer, got {c.priority!r}")
    if spec.controllers and n_enabled == 0:
        msgs.append("fusion.controllers: no controller is enabled")
    if not spec.controllers:
        msgs.append("fusion.controllers: no controller given")

    lim = spec.limits
    _check_num(msgs, "limits.max_speed", lim.max_speed_m_s, 0.0, 2.2, "m/s")
    _check_num(msgs, "limits.max_turn_rate", lim.max_turn_rate_rad_s, 0.0, 8.8, "rad/s")
    _check_num(msgs, "limits.stop_distance", lim.stop_distance_m, 0.0, 5.0, "m")
    _check_num(msgs, "limits.slow_distance", lim.slow_distance_m, 0.0, 5.0, "m")
    _check_num(msgs, "limits.blind_speed", lim.blind_speed_m_s, 0.0, 2.2, "m/s")
    if (
        isinstance(lim.stop_distance_m, (int, float))
        and isinstance(lim.slow_distance_m, (int, float))
        and lim.slow_distance_m <= lim.stop_distance_m
    ):
        msgs.append(
            f"limits.slow_distance: {lim.slow_distance_m:g} m must be above stop_distance "
            f"{lim.stop_distance_m:g} m"
        )
    return msgs


def check_spec(spec: FusionSpec) -> FusionSpec:
    """Return ``spec`` if valid, else raise ValueError listing every problem (one per line)."""
    msgs = validate_spec(spec)
    if msgs:
        raise ValueError("invalid fusion spec:\n" + "\n".join(msgs))
    return spec


def resolved(params: tuple[Param, ...], values: Mapping[str, float]) -> dict[str, float]:
    """Defaults of ``params`` overridden by ``values`` (unknown keys are ignored here)."""
    out = {p.name: p.default for p in params}
    for k, v in values.items():
        if k in out:
            out[k] = float(v)
    return out
