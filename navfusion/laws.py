"""Covariance laws: named, parameterised pure functions from a controller's evidence to the
information (1/variance) of its proposal on each channel (v in m/s, omega in rad/s).

A law is chosen by name from :data:`LAWS` (never by eval) and bound to its parameter values with
:func:`make_law`, which returns a plain function
``law(distance_m, var_v, var_omega, ctx=None) -> (Iv, Iw)``:

* ``distance_m``: the distance the controller reacts to (m), e.g. one sonar's range; None if the
  controller has none.
* ``var_v``, ``var_omega``: the controller's own estimate of its output variance ((m/s)^2,
  (rad/s)^2), e.g. propagated from the corridor estimator; None if it has none.
* ``ctx``: the cycle's :class:`~navfusion.context.LawContext` (goal distance and bearing, sector
  ranges, corridor confidence, progress) for the laws that read it (``LawInfo.context``), None
  otherwise. A law written with three arguments is wrapped by :func:`make_law`, so every
  controller may pass the fourth.

The context-aware laws (``goal_bearing``, ``goal_aware``, ``fuzzy``) are in
:mod:`navfusion.context_laws`; they register here like the others.

Information is in (m/s)^-2 and (rad/s)^-2. Information 0 means "no opinion" on that channel.
Variances are floored at :data:`VAR_MIN` so that information is always finite.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from typing import Any

from navfusion.fields import Param
from navfusion.registry import LawFn, LawInfo, Registry, describe_params
from navfusion.spec import LawSpec, resolved

VAR_MIN = 1e-12
"""Smallest variance any law returns (its information is then 1e12)."""

_SIGMA_V = Param(
    "sigma_v", 0.05, "m/s", 1e-4, math.inf,
    "standard deviation of the v proposal; inf = no opinion on v",
)
_SIGMA_W = Param(
    "sigma_w", 0.3, "rad/s", 1e-4, math.inf,
    "standard deviation of the omega proposal; inf = no opinion on omega",
)



def _info(sigma: float) -> float:
    """1/sigma^2 with sigma = inf -> 0 (no opinion)."""
    if math.isinf(sigma):
        return 0.0
    return 1.0 / max(sigma * sigma, VAR_MIN)


def make_law(spec: LawSpec, controller: str | None = None) -> LawFn:
    """Bind a law to its parameters (and its data, for a law with ``data_keys``; ``controller``
    names the controller it serves, for a law whose defaults depend on it, as the fuzzy
    law's rule base does); raise ValueError naming the law if it is unknown."""
    info = LAWS.get(spec.name)
    if info is None:
        raise ValueError(f"unknown covariance law {spec.name!r}; known: {', '.join(LAWS)}")
    assert info.factory is not None, info.name
    values: dict[str, Any] = resolved(info.params, spec.params)
    if info.data_keys:
        values["controller"] = controller
        for k in info.data_keys:
            if k in spec.data:
                values[k] = spec.data[k]
    return _four_args(info.factory(values))


def _four_args(fn: LawFn) -> LawFn:
    """``fn`` itself if it takes the optional context argument, else a wrapper that drops it
    (a law written for ``law(d, var_v, var_omega)`` keeps working)."""
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return fn
    if any(p.kind is p.VAR_POSITIONAL for p in params) or len(params) >= 4:
        return fn

    def law(d, var_v, var_omega, ctx=None):
        return fn(d, var_v, var_omega)

    return law


def _constant(p: Mapping[str, float]) -> LawFn:
    iv, iw = _info(p["sigma_v"]), _info(p["sigma_w"])

    def law(d, var_v, var_omega, ctx=None):
        return iv, iw

    return law


def _distance(p: Mapping[str, float]) -> LawFn:
    d_unit, d_min, scale = p["d_unit"], p["d_min"], p["scale"]
    kv = scale * p["v_unit"] ** 2 / d_unit
    kw = scale * p["w_unit"] ** 2 / d_unit

    def law(d, var_v, var_omega, ctx=None):
        if d is None:
            return 0.0, 0.0
        dd = d if d > d_min else d_min
        return 1.0 / max(kv * dd, VAR_MIN), 1.0 / max(kw * dd, VAR_MIN)

    return law


def _inverse_distance(p: Mapping[str, float]) -> LawFn:
    iv, iw = _info(p["sigma_v"]), _info(p["sigma_w"])
    ell, d_min = p["length"], p["d_min"]
    off = ell / p["activation"]

    def law(d, var_v, var_omega, ctx=None):
        if d is None:
            return 0.0, 0.0
        g = ell / (d if d > d_min else d_min) - off
        if g <= 0.0:
            return 0.0, 0.0
        return g * iv, g * iw

    return law


def _inverse_distance_check(p: Mapping[str, float]) -> tuple[str, str] | None:
    """d_min must lie below the activation distance (else the ramp is empty)."""
    if p["d_min"] >= p["activation"]:
        return "d_min", f"{p['d_min']:g} m must be below activation {p['activation']:g} m"
    return None


def _estimator(p: Mapping[str, float]) -> LawFn:
    iv = _info(p["sigma_v"])
    floor2 = p["sigma_w_floor"] ** 2
    scale = p["scale"]

    def law(d, var_v, var_omega, ctx=None):
        if var_omega is None:
            return 0.0, 0.0
        return iv, 1.0 / max(scale * var_omega + floor2, VAR_MIN)

    return law




LAWS: Registry[LawInfo] = Registry("covariance law")
"""Every covariance law by name: one ``LAWS.register(...)`` per law."""

LAWS.register(LawInfo(
        "constant",
        "Fixed standard deviations: Iv = 1/sigma_v^2, Iw = 1/sigma_w^2, whatever the state. "
        "Default for the goal controller (docs/fusion.md §12).",
        (_SIGMA_V, _SIGMA_W),

        factory=_constant,
))

LAWS.register(LawInfo(
        "distance",
        "The seed's law (docs/paper.md §4.2): variance = measured distance, in the seed's units. "
        "var_v = scale * (d/d_unit) * v_unit^2 and var_w = scale * (d/d_unit) * w_unit^2, i.e. "
        "with the defaults, variance = d in mm on (mm/s)^2 and (deg/s)^2, converted to SI. "
        "Always on (no activation distance): far sonars keep pulling (docs/fusion.md §2.12).",
        (
            Param("d_unit", 0.001, "m", 1e-6, 10.0, "unit of distance of the law (seed: mm)"),
            Param("v_unit", 0.001, "m/s", 1e-6, 10.0, "unit of v of the law (seed: mm/s)"),
            Param(
                "w_unit", math.radians(1.0), "rad/s", 1e-6, 10.0,
                "unit of omega of the law (seed: deg/s)",
            ),
            Param("scale", 1.0, "", 1e-9, 1e9, "dimensionless multiplier on both variances"),
            Param(
                "d_min", 0.05, "m", 1e-3, 5.0,
                "distances are clamped to >= d_min; only a guard against d -> 0, below the "
                "sonar's 0.1 m minimum range, so the seed's variance = distance holds for every "
                "reading (unlike inverse_distance's 0.15 m, which caps the information)",
            ),
        ),

        factory=_distance,
))

LAWS.register(LawInfo(
        "inverse_distance",
        "Information ramp (docs/fusion.md §4): I = g(d) * (1/sigma_v^2, 1/sigma_w^2) with "
        "g(d) = max(0, length/max(d, d_min) - length/activation) (dimensionless). Zero at and "
        "beyond the activation distance, growing as the obstacle gets closer.",
        (
            _SIGMA_V,
            _SIGMA_W,
            Param("activation", 1.5, "m", 0.2, 10.0, "distance at which the information is 0"),
            Param(
                "d_min", 0.15, "m", 0.01, 5.0,
                "distances are clamped to >= d_min: caps the information at g(d_min) "
                "(6x 1/sigma^2 with the defaults, docs/fusion.md §4), so readings of "
                "0.1-0.15 m (the hard limiter's stop zone) add no more",
            ),
            Param("length", 1.0, "m", 1e-3, 100.0, "length scale l of g(d)"),
        ),

        factory=_inverse_distance,
        check=_inverse_distance_check,
))

LAWS.register(LawInfo(
        "estimator",
        "From the controller's own estimator: var_w = scale * var_est_w + sigma_w_floor^2 "
        "(the corridor estimator propagates sonar noise through its law, docs/fusion.md §3.3); "
        "var_v = sigma_v^2. The controller is silent (I = 0) when it has no estimate.",
        (
            Param("sigma_v", 0.2, "m/s", 1e-4, math.inf, "standard deviation of the v proposal"),
            Param(
                "sigma_w_floor", 0.05, "rad/s", 0.0, 10.0,
                "standard deviation of the model error, independent of the estimator's and "
                "added in quadrature: var_w = scale * var_est_w + sigma_w_floor^2",
            ),
            Param("scale", 1.0, "", 1e-6, 1e6, "multiplier on the estimator's variance"),
        ),

        factory=_estimator,
))


from navfusion.context_laws import FUZZY, GOAL_AWARE, GOAL_BEARING  # noqa: E402 (after LAWS)

LAWS.register(GOAL_BEARING)
LAWS.register(GOAL_AWARE)
LAWS.register(FUZZY)

from navfusion.flow_law import FLOW_QUALITY  # noqa: E402 (after LAWS)

LAWS.register(FLOW_QUALITY)


def describe_laws() -> str:
    """Human-readable table of every law and its parameters (for ``navfusion laws``)."""
    lines: list[str] = []
    for law in LAWS.values():
        lines.append(f"{law.name}: {law.doc}")
        lines.extend(describe_params(law.params))
        if law.context:
            lines.append("    (reads the cycle's context: docs/fusion.md §4.1)")
        for k in law.data_keys:
            lines.append(f"    {k}: mission-file data (docs/fusion.md §4.3)")
    return "\n".join(lines)
