"""Covariance laws that read the situation (:class:`~navfusion.context.LawContext`):
``goal_bearing`` (goal), ``goal_aware`` (corridor) and ``fuzzy`` (goal, corridor), registered in
:data:`navfusion.laws.LAWS` (docs/fusion.md §4.1, docs/fusion.md §4.2, docs/fusion.md §4.3).

Each is a pure function of ``(d, var_v, var_omega, ctx)``; without a context (``ctx`` None, e.g. a
loop built before contexts existed or a unit test) each behaves like the law it refines:
``goal_bearing`` like ``constant``, ``goal_aware`` like ``estimator``, ``fuzzy`` as its rules say
for "nothing known" (:func:`navfusion.context.context_inputs`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from navfusion.context import CONTEXT_INPUTS, LawContext, context_inputs
from navfusion.fields import Param
from navfusion.fuzzy import FuzzyError, compile_rule_base, parse_rule_base
from navfusion.registry import LawFn, LawInfo

VAR_MIN = 1e-12
"""Smallest variance (as :data:`navfusion.laws.VAR_MIN`)."""


def _info(sigma: float) -> float:
    if math.isinf(sigma):
        return 0.0
    return 1.0 / max(sigma * sigma, VAR_MIN)


def fade(x: float, x0: float, x1: float) -> float:
    """Smooth step in [0, 1]: 0 at and below ``x0``, 1 at and above ``x1`` (x0 < x1), a half
    cosine between, so a law's information has no kink for the fusion to pass on as a jerk."""
    if x <= x0:
        return 0.0
    if x >= x1:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * (x - x0) / (x1 - x0))


# --------------------------------------------------------------------------- goal_bearing


def bearing_share(alpha: float, alpha_full: float, alpha_zero: float, floor: float) -> float:
    """The share of the v information the goal keeps at bearing ``alpha`` (rad): 1 up to
    ``alpha_full``, ``floor`` from ``alpha_zero`` on, a half cosine between."""
    return floor + (1.0 - floor) * (1.0 - fade(abs(alpha), alpha_full, alpha_zero))


def _goal_bearing(p: Mapping[str, float]) -> LawFn:
    iv, iw = _info(p["sigma_v"]), _info(p["sigma_w"])
    a_full, a_zero, floor, near = p["alpha_full"], p["alpha_zero"], p["floor"], p["near"]

    def law(d, var_v, var_omega, ctx: LawContext | None = None):
        if ctx is None:
            return iv, iw
        share = bearing_share(ctx.goal_bearing_rad, a_full, a_zero, floor)
        # near the goal its v ~ 0 is real braking (tanh(rho/rho0) -> 0): keep it whole there
        share += (1.0 - share) * (1.0 - fade(ctx.goal_distance_m, near, 2.0 * near))
        return iv * share, iw

    return law


def _goal_bearing_check(p: Mapping[str, float]) -> tuple[str, str] | None:
    if p["alpha_full"] >= p["alpha_zero"]:
        return "alpha_full", (f"{p['alpha_full']:g} rad must be below alpha_zero "
                              f"{p['alpha_zero']:g} rad")
    return None


GOAL_BEARING = LawInfo(
    "goal_bearing",
    "Goal controller: I_w = 1/sigma_w^2 and I_v = share(abs(alpha))/sigma_v^2, alpha the goal's "
    "bearing (rad): share 1 up to alpha_full, `floor` from alpha_zero on, a half cosine "
    "between (docs/fusion.md §4.1). Far off the heading the goal law's v is max(0, ...cos "
    "alpha) ~ 0: not a speed it wants but one it has no opinion about, so it stops braking "
    "the others. Within `near` of the goal the v information stays whole (there v ~ 0 is "
    "braking). Without a context: `constant`.",
    (
        Param("sigma_v", 0.05, "m/s", 1e-4, math.inf, "standard deviation of v with the goal "
              "ahead; inf = no opinion on v"),
        Param("sigma_w", 0.3, "rad/s", 1e-4, math.inf, "standard deviation of omega"),
        Param("alpha_full", math.radians(30.0), "rad", 0.0, math.pi,
              "bearing up to which the v information is whole"),
        Param("alpha_zero", math.radians(75.0), "rad", 0.0, math.pi,
              "bearing from which only `floor` of the v information is left"),
        Param("floor", 0.0, "", 0.0, 1.0, "share of the v information kept far off the heading "
              "(0 = no opinion on v)"),
        Param("near", 1.0, "m", 0.0, 50.0, "within this goal distance the v information stays "
              "whole (the goal's v ~ 0 is braking there), fading to the bearing share by 2 x near"),
    ),
    factory=_goal_bearing,
    check=_goal_bearing_check,
    context=True,
)

# --------------------------------------------------------------------------- goal_aware


def corridor_share(ctx: LawContext, p: Mapping[str, float]) -> float:
    """The share of its information the corridor keeps in ``ctx``: h_near * h_off, with
    h_near = fade(goal distance; near_zero, near_full) and h_off = 1 - fade(y; offset_free,
    offset_zero), y = abs(goal offset from the centre line) * (1 - fade(goal distance;
    horizon, 2 horizon)) (m): the offset counts fully within ``horizon`` and not at all beyond
    twice it, where a heading error of a degree already moves a goal's apparent offset by
    more than 0.1 m."""
    rho = ctx.goal_distance_m
    h = fade(rho, p["near_zero"], p["near_full"])
    off = ctx.goal_offset_m
    if h > 0.0 and not math.isnan(off):
        horizon = p["horizon"]
        y = abs(off) * (1.0 - fade(rho, horizon, 2.0 * horizon))
        h *= 1.0 - fade(y, p["offset_free"], p["offset_zero"])
    return h


def _goal_aware(p: Mapping[str, float]) -> LawFn:
    iv = _info(p["sigma_v"])
    floor2 = p["sigma_w_floor"] ** 2
    scale = p["scale"]
    pp = dict(p)

    def law(d, var_v, var_omega, ctx: LawContext | None = None):
        if var_omega is None:
            return 0.0, 0.0
        iw = 1.0 / max(scale * var_omega + floor2, VAR_MIN)
        if ctx is None:
            return iv, iw
        h = corridor_share(ctx, pp)
        return h * iv, h * iw

    return law


def _goal_aware_check(p: Mapping[str, float]) -> tuple[str, str] | None:
    if p["near_zero"] >= p["near_full"]:
        return "near_zero", f"{p['near_zero']:g} m must be below near_full {p['near_full']:g} m"
    if p["offset_free"] >= p["offset_zero"]:
        return "offset_free", (f"{p['offset_free']:g} m must be below offset_zero "
                               f"{p['offset_zero']:g} m")
    return None


GOAL_AWARE = LawInfo(
    "goal_aware",
    "Corridor controller: the `estimator` law times a share h in [0, 1] that fades as the goal "
    "comes near (0 within near_zero, 1 beyond near_full) and when the goal lies off the centre "
    "line (1 up to offset_free, 0 from offset_zero; the offset counts fully within `horizon` "
    "and not at all beyond twice it) (docs/fusion.md §4.2). Without a context: `estimator`.",
    (
        Param("sigma_v", 0.2, "m/s", 1e-4, math.inf, "standard deviation of the v proposal"),
        Param("sigma_w_floor", 0.05, "rad/s", 0.0, 10.0,
              "model-error standard deviation added in quadrature, as in `estimator`"),
        Param("scale", 1.0, "", 1e-6, 1e6, "multiplier on the estimator's variance"),
        Param("near_zero", 0.5, "m", 0.0, 50.0, "goal distance within which the corridor is "
              "silent"),
        Param("near_full", 1.5, "m", 0.01, 50.0, "goal distance beyond which nearness does not "
              "fade it"),
        Param("offset_free", 0.15, "m", 0.0, 10.0, "goal offset from the centre line that "
              "does not fade it"),
        Param("offset_zero", 0.4, "m", 0.01, 10.0, "goal offset from the centre line at which "
              "it is silent"),
        Param("horizon", 4.0, "m", 0.1, 100.0, "goal distance within which the goal's offset "
              "counts fully (beyond 2 x horizon not at all)"),
    ),
    factory=_goal_aware,
    check=_goal_aware_check,
    context=True,
)

# --------------------------------------------------------------------------- fuzzy

DEFAULT_RULES: dict[str, list[dict[str, Any]]] = {
    "goal": [
        {"if": {"goal_distance": "near"}, "then": {"v": 1.0, "w": 1.0}},
        {"if": {"goal_bearing_deg": "ahead"}, "then": {"v": 1.0, "w": 1.0}},
        {"if": {"goal_distance": ["mid", "far"], "goal_bearing_deg": "aside"},
         "then": {"v": 0.3, "w": 1.0}},
        {"if": {"goal_distance": ["mid", "far"], "goal_bearing_deg": "behind"},
         "then": {"v": 0.0, "w": 1.0}},
        {"if": {"front": "near", "progress": "stalled"}, "then": {"w": 0.3}, "weight": 0.5},
    ],
    "corridor": [
        {"if": {"goal_offset": "centred", "goal_distance": ["mid", "far"]},
         "then": {"v": 1.0, "w": 1.0}},
        {"if": {"goal_offset": "beside", "goal_distance": ["near", "mid"]},
         "then": {"v": 0.0, "w": 0.0}},
        {"if": {"goal_offset": "beside", "goal_distance": "far"}, "then": {"v": 1.0, "w": 1.0}},
        {"if": {"goal_distance": "near"}, "then": {"v": 0.0, "w": 0.0}},
    ],
}
"""The rule base a controller's ``fuzzy`` law uses when the mission gives none (by controller
name; any other controller gets the goal's). Shown in docs/fusion.md §4.3."""


def _fuzzy(p: Mapping[str, Any]) -> LawFn:
    rules = p.get("rules")
    if rules is None:
        rules = DEFAULT_RULES.get(str(p.get("controller")), DEFAULT_RULES["goal"])
    rb = parse_rule_base(rules, p.get("terms"), tuple(CONTEXT_INPUTS))
    f = compile_rule_base(rb, {"v": p["else_v"], "w": p["else_w"]})
    iv0, iw0 = _info(p["sigma_v"]), _info(p["sigma_w"])
    floor2 = p["sigma_w_floor"] ** 2

    def law(d, var_v, var_omega, ctx: LawContext | None = None):
        s_v, s_w = f(context_inputs(d, ctx))
        iw = iw0 if var_omega is None else 1.0 / max(var_omega + floor2, VAR_MIN)
        return s_v * iv0, s_w * iw

    return law


def _fuzzy_data(data: Mapping[str, Any]) -> list[tuple[tuple[Any, ...], str]]:
    if "rules" not in data and "terms" not in data:
        return []
    try:
        parse_rule_base(data.get("rules", DEFAULT_RULES["goal"]), data.get("terms"),
                        tuple(CONTEXT_INPUTS))
    except FuzzyError as exc:
        return exc.problems
    return []


FUZZY = LawInfo(
    "fuzzy",
    "Zero-order Sugeno rule base over the context (docs/fusion.md §4.3): I_v = s_v/sigma_v^2, "
    "I_w = s_w/sigma_w^2 (or s_w/(var_est + sigma_w_floor^2) for a controller with an "
    "estimator, the corridor), s_v and s_w the weighted mean of the fired rules' `then` "
    "constants (`else_v`, `else_w` when none fires). `rules` and `terms` are mission-file "
    "data (never executed); without them the controller's built-in rule base is used. "
    f"Inputs: {', '.join(CONTEXT_INPUTS)}.",
    (
        Param("sigma_v", 0.05, "m/s", 1e-4, math.inf, "base standard deviation of v "
              "(corridor: 0.2 as in its estimator law)"),
        Param("sigma_w", 0.3, "rad/s", 1e-4, math.inf,
              "base standard deviation of omega (controllers without an estimator)"),
        Param("sigma_w_floor", 0.05, "rad/s", 0.0, 10.0,
              "model error added in quadrature to an estimator's omega variance"),
        Param("else_v", 1.0, "", 0.0, 100.0, "scale on v when no rule about v fires"),
        Param("else_w", 1.0, "", 0.0, 100.0, "scale on omega when no rule about w fires"),
    ),
    factory=_fuzzy,
    context=True,
    data_keys=("rules", "terms"),
    check_data=_fuzzy_data,
)
