"""Named configurations: ``default`` (tuned, docs/fusion.md §12) and ``seed`` (as close to
the seed paper as its text allows; see docs/fusion.md for what had to be assumed); ``flow``
(``default`` with the camera's flow controller instead of the sonar corridor controller) and
``flow_corridor`` (``default`` plus the flow controller), which need a ``camera:`` section
(docs/flow.md)."""

from __future__ import annotations

import math
from dataclasses import replace

from navfusion.spec import ControllerSpec, FusionSpec, LawSpec, LimitsSpec

PRESETS: tuple[str, ...] = ("default", "seed", "flow", "flow_corridor")

SEED_GOAL_VARIANCE = 1000.0
"""Goal controller variance in the seed's units, (mm/s)^2 and (deg/s)^2. NOT stated in the seed
(docs/fusion.md §13, §2.11): an assumption that puts the goal on the same scale as an
obstacle 1 m away under the seed's variance = distance (mm) law."""


GOAL_STRENGTH = 0.5
"""ARIA strength of the goal controller for the ``priority`` method (both presets): below 1 so
that a partially active higher level (avoid, corridor) keeps a share (docs/fusion.md §5)."""


def _default() -> FusionSpec:
    return FusionSpec(
        method="dif",
        controllers=(
            ControllerSpec("goal", LawSpec("goal_bearing", {"sigma_v": 0.1, "sigma_w": 0.3}),
                           strength=GOAL_STRENGTH),
            ControllerSpec(
                "avoid",
                LawSpec(
                    "inverse_distance",
                    {"sigma_v": 0.1, "sigma_w": 0.5, "activation": 0.8, "d_min": 0.15,
                     "length": 1.0},
                ),
                {"tie_break": 1.0, "hysteresis": 0.3},
            ),
            ControllerSpec("corridor", LawSpec("goal_aware", {"sigma_v": 0.2,
                                                              "sigma_w_floor": 0.05})),
            ControllerSpec("planner", LawSpec("plan", {})),
        ),
        # reversing out of a spot the safety filter holds it in (docs/safety.md "Escape")
        limits=LimitsSpec(allow_reverse=True, recovery=True),
        prior="random_walk",
        accel_w_rad_s2=0.8,  # a stiffer prior on omega: the planner's carrot moves in steps
    )


def _seed() -> FusionSpec:
    sd_v = math.sqrt(SEED_GOAL_VARIANCE) * 0.001  # mm/s -> m/s
    sd_w = math.radians(math.sqrt(SEED_GOAL_VARIANCE))  # deg/s -> rad/s
    return FusionSpec(
        method="dif",
        controllers=(
            ControllerSpec("goal", LawSpec("constant", {"sigma_v": sd_v, "sigma_w": sd_w}),
                           strength=GOAL_STRENGTH),
            ControllerSpec(
                "avoid",
                LawSpec("distance", {"d_unit": 0.001, "v_unit": 0.001,
                                     "w_unit": math.radians(1.0), "scale": 1.0}),
                {"tie_break": 0.0},
            ),
            ControllerSpec("corridor", LawSpec("estimator", {})),
        ),
        limits=LimitsSpec(),
        prior="none",
    )


def _flow(with_corridor: bool) -> FusionSpec:
    base = _default()
    flow = ControllerSpec("flow", LawSpec("flow_quality", {}))
    ctrls = tuple(c for c in base.controllers if with_corridor or c.name != "corridor")
    return replace(base, controllers=(*ctrls, flow))


def preset(name: str) -> FusionSpec:
    """The named preset (one of :data:`PRESETS`); ValueError for any other name."""
    if name == "default":
        return _default()
    if name == "seed":
        return _seed()
    if name in ("flow", "flow_corridor"):
        return _flow(name == "flow_corridor")
    raise ValueError(f"unknown fusion preset {name!r}; known: {', '.join(PRESETS)}")
