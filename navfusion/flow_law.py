"""The flow controller's covariance law ``flow_quality`` (docs/flow.md, docs/fusion.md §3.4).

The flow controller computes var_w from the flow's own quality (each side's sigma_F from its
tracked points and residuals, :mod:`navfusion.flow`) and calls the law with the frame's age
(s) as the law's first argument (the distance argument of the range laws):

    var_w_total = scale * var_w + sigma_w_floor^2 + (sigma_w_age * age)^2     ((rad/s)^2)

so the information on omega falls with the frame's age: an old frame steers by where the robot
was. No information on v: the law is omega-only (H = [0 1]).
Silent (0, 0) when the controller has no estimate (var_w None).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from navfusion.fields import Param
from navfusion.registry import LawFn, LawInfo

_VAR_MIN = 1e-12


def _flow_quality(p: Mapping[str, float]) -> LawFn:
    floor2 = p["sigma_w_floor"] ** 2
    k_age, scale = p["sigma_w_age"], p["scale"]

    def law(age, var_v, var_omega, ctx=None):
        if var_omega is None or not math.isfinite(var_omega):
            return 0.0, 0.0
        a = age if age is not None and age > 0.0 else 0.0
        return 0.0, 1.0 / max(scale * var_omega + floor2 + (k_age * a) ** 2, _VAR_MIN)

    return law


FLOW_QUALITY = LawInfo(
    "flow_quality",
    "From the optical flow's own quality: var_w = scale * var_flow_w + sigma_w_floor^2 + "
    "(sigma_w_age * frame age)^2, I_v = 0 (omega only); var_flow_w propagates each side's "
    "flow sigma (tracked points, residuals) through the flow-balance law, so a blank wall "
    "(no points) or a late frame carries little information (docs/flow.md).",
    (
        Param("sigma_w_floor", 0.05, "rad/s", 0.0, 10.0, "standard deviation floor on omega"),
        Param("sigma_w_age", 1.0, "rad/s per s", 0.0, 100.0,
              "standard deviation added per second of frame age"),
        Param("scale", 1.0, "", 0.0, 1e6, "multiplies the flow's own variance"),
    ),
    factory=_flow_quality,
)
