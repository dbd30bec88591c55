"""Configuration types of the fused controller: parameter descriptors, registry record types,
and the frozen specs that a mission (or a preset) turns into a :class:`~navfusion.loop.FusedLoop`.

Everything is SI: m, s, rad, m/s, rad/s. A spec is plain data; :func:`validate_spec` checks it
against the registries (:data:`navfusion.laws.LAWS`, :data:`navfusion.controllers.CONTROLLERS`,
:data:`FUSION_METHODS`) and the field tables :data:`LIMIT_FIELDS` / :data:`FUSION_FIELDS`, and
returns :class:`Problem` s: the path of the value in the mission-file format (docs/missions.md)
and a message that states values and ranges in that key's own unit (deg/s for ``*_deg`` keys),
so a loader maps each one straight to ``file:line``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, NamedTuple

_EMPTY: Mapping[str, float] = MappingProxyType({})


def describe(value: Any) -> str:
    """``value`` as a message shows it: ``the text 'x'``, ``the boolean True``, ``int 5``..."""
    if isinstance(value, bool):
        return f"the boolean {value}"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, str):
        return f"the text {value!r}"
    return f"{type(value).__name__} {value!r}"


def closest(word: Any, options: Sequence[str]) -> str:
    """``"; did you mean 'x'?"`` for the option closest to ``word``, or ``""``."""
    w = str(word)
    m = difflib.get_close_matches(w, list(options), n=1, cutoff=0.6)
    if not m and len(w) >= 2:
        m = [o for o in options if o.startswith(w) or w.startswith(o)][:1]
    return f"; did you mean {m[0]!r}?" if m else ""


def problem_text(path: Sequence[Any], message: str) -> str:
    """``a.b.c must be ...`` or ``a.b.c: 5 m is outside ...``: a message about the value at
    ``path``, prefixed by its dotted path (nothing for the empty path)."""
    if not path:
        return message
    dotted = ".".join(str(p) for p in path)
    return f"{dotted} {message}" if message.startswith("must ") else f"{dotted}: {message}"


def _check_number(
    value: object, unit: str, lo: float, hi: float, *, lo_open: bool = False,
    finite: bool = False, integer: bool = False,
) -> str | None:
    """None if ``value`` is a number in [lo, hi] (``(lo, hi]`` with lo_open), else what is
    wrong, stated in ``unit``."""
    u = f" {unit}" if unit else ""
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
        return f"must be {kind}{f' ({unit})' if unit else ''}, got {describe(value)}"
    v = float(value)
    if math.isnan(v) or (finite and math.isinf(v)):
        return f"must be a finite number, got {value!r}"
    if v < lo or v > hi or (lo_open and v <= lo):
        if hi == math.inf:
            return f"{v:g}{u} must be {'>' if lo_open else '>='} {lo:g}{u}"
        return (
            f"{v:g}{u} is outside the valid range {'(' if lo_open else '['}{lo:g}, {hi:g}]{u}"
        )
    return None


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
        return _check_number(value, self.unit, self.min, self.max)


@dataclass(frozen=True, slots=True)
class Field:
    """A key of the mission file and the dataclass attribute it fills (one row of a field table).

    Attributes:
        key: the key in the file (``max_turn_rate_deg``).
        attr: the attribute it sets (``max_turn_rate_rad_s``); the default is the dataclass's.
        unit: the key's unit in the file ("" if none); ranges and messages use it.
        lo, hi: valid range in ``unit`` (inclusive; ``lo`` excluded when ``lo_open``).
        doc: one line for the reference table of docs/missions.md.
        kind: ``number`` (finite), ``int``, ``bool`` or ``text`` (non-empty).
        scale: attribute = file value x scale (``math.pi / 180`` for a ``_deg`` key kept in rad).
        choices: the only values accepted (empty = any in range).
        nullable: None (``null`` in the file) is accepted.
    """

    key: str
    attr: str
    unit: str = ""
    lo: float = -math.inf
    hi: float = math.inf
    doc: str = ""
    kind: str = "number"
    scale: float = 1.0
    lo_open: bool = False
    choices: tuple[Any, ...] = ()
    nullable: bool = False

    def check(self, value: Any) -> str | None:
        """None if ``value`` (in the file's unit) is valid, else what is wrong (no prefix)."""
        if value is None and self.nullable:
            return None
        if self.kind == "bool":
            return None if isinstance(value, bool) else (
                f"must be true or false, got {describe(value)}"
            )
        if self.kind == "text":
            return None if isinstance(value, str) and value.strip() else (
                f"must be text, got {describe(value)}"
            )
        if self.choices:
            if isinstance(value, bool) or value not in self.choices:
                return (
                    f"must be one of {', '.join(map(str, self.choices))}"
                    f"{f' ({self.unit})' if self.unit else ''}, got {describe(value)}"
                )
            return None
        return _check_number(
            value, self.unit, self.lo, self.hi, lo_open=self.lo_open, finite=True,
            integer=self.kind == "int",
        )

    def to_attr(self, value: Any) -> Any:
        """File value -> attribute value (scaled; anything but a number is kept as is, for
        :meth:`check` to report)."""
        if self.scale == 1.0 or isinstance(value, bool) or not isinstance(value, (int, float)):
            return value
        return value * self.scale

    def from_attr(self, value: Any) -> Any:
        """Attribute value -> file value (rounded to 1e-9 when scaled, so 100 deg stays 100)."""
        if self.scale == 1.0 or isinstance(value, bool) or not isinstance(value, (int, float)):
            return value
        return round(value / self.scale, 9)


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
)
"""The ``limits:`` keys of a mission file that fill :class:`LimitsSpec` (file units)."""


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


FUSION_FIELDS: tuple[Field, ...] = (
    Field("accel_v", "accel_v_m_s2", "m/s^2", 1e-3, 10.0,
          "process noise of the random-walk prior on v"),
    Field("accel_w_deg", "accel_w_rad_s2", "deg/s^2", math.degrees(1e-3), math.degrees(50.0),
          "process noise of the random-walk prior on omega", scale=_DEG),
    Field("stale_sonar_s", "stale_sonar_s", "s", 0.05, 10.0, "older sonar readings are not used"),
)
"""The numeric ``fusion:`` keys of a mission file that fill :class:`FusionSpec` (file units)."""

_SPEC_ONLY_FIELDS: tuple[Field, ...] = (  # not in the file format; located at ``fusion:``
    Field("cycle_s", "cycle_s", "s", 0.01, 1.0),
    Field("overrun_budget_s", "overrun_budget_s", "s", 1e-4, 10.0),
)


class Problem(NamedTuple):
    """What :func:`validate_spec` finds wrong: ``path`` of the value in the mission-file format
    (e.g. ``("fusion", "controllers", "avoid", "covariance", "activation")``) and ``message``
    (no location prefix; ``str()`` adds the dotted path)."""

    path: tuple[Any, ...]
    message: str

    def __str__(self) -> str:
        return problem_text(self.path, self.message)


_CONTROLLER_KEYS = ("enabled", "priority", "weight", "strength", "covariance")
"""Keys of a controller entry that are not gains (for "did you mean" hints on typos)."""


def _unknown(
    what: str, name: Any, known: Sequence[str], label: str = "known", of: str = "",
    hint_from: Sequence[str] = (),
) -> str:
    listed = ", ".join(known) or "(none)"
    hint = closest(name, [*known, *hint_from])
    return f"unknown {what} {name!r}{of}{hint} ({label}: {listed})"


def validate_spec(spec: FusionSpec) -> list[Problem]:
    """Check ``spec`` against the registries and field tables; return every :class:`Problem`
    (empty = valid). Disabled controllers are checked too, except for availability."""
    from navfusion.controllers import CONTROLLERS
    from navfusion.laws import LAWS

    out: list[Problem] = []

    def bad(path: tuple[Any, ...], message: str | None) -> None:
        if message:
            out.append(Problem(path, message))

    def fields(obj: Any, table: tuple[Field, ...], section: str) -> None:
        for f in table:
            bad((section, f.key), f.check(f.from_attr(getattr(obj, f.attr))))

    for key, value, known, what in (
        ("method", spec.method, FUSION_METHODS, "fusion method"),
        ("prior", spec.prior, PRIOR_KINDS, "prior"),
        ("channels", spec.channels, CHANNEL_MODES, "channel mode"),
    ):
        if value not in known:
            bad(("fusion", key), _unknown(what, value, known))
    fields(spec, FUSION_FIELDS + _SPEC_ONLY_FIELDS, "fusion")

    seen: set[Any] = set()
    n_enabled = 0
    for c in spec.controllers:
        where = ("fusion", "controllers", c.name)
        info = CONTROLLERS.get(c.name)
        if info is None:
            bad(where, _unknown("controller", c.name, list(CONTROLLERS)))
            continue
        if c.name in seen:
            bad(where, "controller listed twice")
        seen.add(c.name)
        if not isinstance(c.enabled, bool):
            bad((*where, "enabled"), f"must be true or false, got {describe(c.enabled)}")
        elif c.enabled:
            n_enabled += 1
            if not info.available:
                bad(where, info.unavailable_reason)
                continue
        gains = {g.name: g for g in info.gains}
        for k, v in c.gains.items():
            g = gains.get(k)
            bad((*where, k), g.check(v) if g else _unknown(
                "gain", k, list(gains), "gains", f" of controller {c.name!r}", _CONTROLLER_KEYS
            ))
        cov = (*where, "covariance")
        law = LAWS.get(c.law.name) if isinstance(c.law.name, str) else None
        if law is None:
            bad((*cov, "law"), _unknown("covariance law", c.law.name, list(LAWS)))
        elif law.name not in info.allowed_laws:
            bad((*cov, "law"), f"law {law.name!r} does not apply to controller {c.name!r}; "
                f"allowed: {', '.join(info.allowed_laws)}")
        else:
            known = {p.name: p for p in law.params}
            n_before = len(out)
            for k, v in c.law.params.items():
                p = known.get(k)
                bad((*cov, k), p.check(v) if p else _unknown(
                    "parameter", k, list(known), "parameters", f" of law {law.name!r}"
                ))
            if law.name == "inverse_distance" and len(out) == n_before:
                act = float(c.law.params.get("activation", law.param("activation").default))
                dmin = float(c.law.params.get("d_min", law.param("d_min").default))
                if dmin >= act:
                    bad((*cov, "d_min"), f"{dmin:g} m must be below activation {act:g} m")
        bad((*where, "weight"), _check_number(c.weight, "", 0.0, 1e6))
        bad((*where, "strength"), _check_number(c.strength, "", 0.0, 1.0))
        if c.priority is not None:
            bad((*where, "priority"), _check_number(c.priority, "", -math.inf, math.inf,
                                                    integer=True))
    if not spec.controllers:
        bad(("fusion", "controllers"), "no controller given")
    elif n_enabled == 0:
        bad(("fusion", "controllers"), "no controller is enabled")

    lim = spec.limits
    n_before = len(out)
    fields(lim, LIMIT_FIELDS, "limits")
    distances_ok = not any(p.path[1].endswith("_distance") for p in out[n_before:])
    if distances_ok and lim.slow_distance_m <= lim.stop_distance_m:
        bad(("limits", "slow_distance"), f"{lim.slow_distance_m:g} m must be above "
            f"stop_distance {lim.stop_distance_m:g} m")
    return out


def check_spec(spec: FusionSpec) -> FusionSpec:
    """Return ``spec`` if valid, else raise ValueError listing every problem (one per line)."""
    problems = validate_spec(spec)
    if problems:
        raise ValueError("invalid fusion spec:\n" + "\n".join(map(str, problems)))
    return spec


def resolved(params: tuple[Param, ...], values: Mapping[str, float]) -> dict[str, float]:
    """Defaults of ``params`` overridden by ``values`` (unknown keys are ignored here)."""
    out = {p.name: p.default for p in params}
    for k, v in values.items():
        if k in out:
            out[k] = float(v)
    return out
