"""The situation a context-aware covariance law reads: :class:`LawContext`, one per cycle.

The loop builds it once per cycle (:class:`navfusion.context_tracker.ContextTracker`), only
when some controller's law asks for it (``LawInfo.context``), and hands it to the controllers
in the observation bundle (``obs.context``); a controller passes it to its law as the fourth
argument, ``law(d, var_v, var_omega, ctx)``. Laws that do not read it ignore it, so every
three-argument law keeps working (docs/fusion.md §4.1).

Plain data, no imports from the rest of navfusion: the laws, the loop and the tests all use it.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class LawContext(NamedTuple):
    """What the robot's situation is this cycle, in SI units (angles in rad).

    Attributes:
        goal_distance_m: distance from the robot centre to the current goal (m).
        goal_bearing_rad: the goal's bearing in the robot frame, wrapped to (-pi, pi] (rad,
            CCW +; 0 = straight ahead).
        front_m, left_m, right_m: nearest fresh sonar range (m) in each sector: the limiter's
            forward cone (on a Pioneer sonars 2..5), the transducers looking 35..100 deg to the
            left (0, 1) and to the right (6, 7); inf when the sector has no fresh reading.
        corridor: corridor confidence in [0, 1]: the share of the last ~1 s in which the side
            sonars saw two parallel walls (an exponential average of "a corridor estimate
            exists", time constant :data:`~navfusion.context_tracker.CORRIDOR_TAU_S`).
        goal_offset_m: the goal's lateral distance from the corridor's centre line (m, + left),
            from the current corridor estimate and the goal's distance and bearing; nan when no
            corridor is seen this cycle.
        progress_m_s: how fast the goal distance shrank over the last
            :data:`~navfusion.context_tracker.PROGRESS_WINDOW_S` (m/s; negative = moving away;
            nan until the window has filled, and after every goal change).
    """

    goal_distance_m: float
    goal_bearing_rad: float
    front_m: float = math.inf
    left_m: float = math.inf
    right_m: float = math.inf
    corridor: float = 0.0
    goal_offset_m: float = math.nan
    progress_m_s: float = math.nan


CONTEXT_INPUTS: dict[str, str] = {
    "d": "m, the distance the controller passes its law (goal: distance to the goal; corridor: "
         "nearer wall; inf when it passes none)",
    "goal_distance": "m, LawContext.goal_distance_m",
    "goal_bearing_deg": "deg, abs(LawContext.goal_bearing_rad) in degrees, 0..180",
    "front": "m, LawContext.front_m",
    "left": "m, LawContext.left_m",
    "right": "m, LawContext.right_m",
    "corridor": "0..1, LawContext.corridor",
    "goal_offset": "m, abs(LawContext.goal_offset_m) (inf without a corridor)",
    "progress": "m/s, LawContext.progress_m_s (0 until known)",
}
"""The fuzzy law's input variables (:mod:`navfusion.fuzzy`), each with its unit and source."""


def context_inputs(d: float | None, ctx: LawContext | None) -> dict[str, float]:
    """The fuzzy law's inputs (:data:`CONTEXT_INPUTS`) from a law call's distance ``d`` (m) and
    context. Without a context every context input is its "nothing known" value: distances
    inf, bearing 0, corridor 0, progress 0."""
    dd = math.inf if d is None else float(d)
    if ctx is None:
        return {"d": dd, "goal_distance": dd, "goal_bearing_deg": 0.0, "front": math.inf,
                "left": math.inf, "right": math.inf, "corridor": 0.0, "goal_offset": math.inf,
                "progress": 0.0}
    off = ctx.goal_offset_m
    prog = ctx.progress_m_s
    return {
        "d": dd,
        "goal_distance": ctx.goal_distance_m,
        "goal_bearing_deg": math.degrees(abs(ctx.goal_bearing_rad)),
        "front": ctx.front_m,
        "left": ctx.left_m,
        "right": ctx.right_m,
        "corridor": ctx.corridor,
        "goal_offset": math.inf if math.isnan(off) else abs(off),
        "progress": 0.0 if math.isnan(prog) else prog,
    }
