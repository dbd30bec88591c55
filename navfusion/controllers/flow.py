"""Optical-flow corridor following (docs/paper.md §4.4; docs/fusion.md §3.4) — FUTURE WORK.

The seed itself did not use this controller in its experiment (image processing too slow).
RobotState carries no camera or flow input, so the controller is registered in
:data:`navfusion.controllers.CONTROLLERS` with ``available=False``:
:func:`~navfusion.validate.validate_spec` refuses a spec that enables it, with
:data:`UNAVAILABLE`, and :class:`FlowController` raises
the same message. The pure law is here so a future flow source only needs to feed it:

    w_of = -k_of * (F_L - F_R) / (F_L + F_R)        (rad/s; ω-only, H = [0 1])

with F_L, F_R the de-rotated lateral flow magnitudes (rad/s) at bearings +-beta. Its variance
(docs/fusion.md §3.4):
sigma_w = 2 k_of sigma_F sqrt(F_L^2 + F_R^2)/(F_L + F_R)^2 + 0.05 rad/s; silent when
v < 0.05 m/s or F_L + F_R < F_min. To enable it: add a flow observation source
(:mod:`navfusion.observations`), make FlowController.propose read it from the bundle, and give
:data:`INFO` a factory with ``available=True``.
"""

from __future__ import annotations

import math

from navfusion.fields import Param
from navfusion.registry import ControllerInfo

UNAVAILABLE = (
    "the optical-flow corridor controller is future work: RobotState has no camera/flow "
    "input (docs/paper.md §4.4 did not use it either); disable it or remove it from the mission"
)

GAINS: tuple[Param, ...] = (
    Param("k_of", 1.0, "rad/s", 0.0, 10.0, "flow-balance gain"),
    Param("sigma_f", 0.02, "rad/s", 0.0, 1.0, "flow measurement noise"),
    Param("f_min", 0.05, "rad/s", 0.0, 10.0, "silent below this total flow"),
    Param("v_min", 0.05, "m/s", 0.0, 1.0, "silent below this speed"),
)


def flow_law(
    f_left: float, f_right: float, v: float, k_of: float = 1.0, sigma_f: float = 0.02,
    f_min: float = 0.05, v_min: float = 0.05,
) -> tuple[float, float]:
    """(w rad/s, information on w (rad/s)^-2) of the flow-balance law; (0, 0) when silent."""
    s = f_left + f_right
    if v < v_min or s < f_min:
        return 0.0, 0.0
    w = -k_of * (f_left - f_right) / s
    sig = 2.0 * k_of * sigma_f * math.hypot(f_left, f_right) / (s * s) + 0.05
    return w, 1.0 / (sig * sig)


class FlowController:
    """Placeholder: constructing it raises NotImplementedError with :data:`UNAVAILABLE`."""

    name = "flow"

    def __init__(self, *args: object, **kwargs: object):
        raise NotImplementedError(UNAVAILABLE)


INFO = ControllerInfo(
    "flow",
    "optical-flow corridor following (docs/paper.md §4.4): future work, not runnable",
    GAINS,
    default_law="estimator",
    allowed_laws=("estimator", "constant"),
    default_priority=2,
    available=False,
    unavailable_reason=UNAVAILABLE,
)
