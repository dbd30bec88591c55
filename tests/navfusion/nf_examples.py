"""The worked examples of docs/architecture.md ("Where to add ..."), one per kind: a
controller, a covariance law, a fusion method and an observation source. Each is what one new
module would hold; test_nf_extending.py registers them (the one registration line) and runs
them through the public loop."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from navfusion.controllers import Proposal
from navfusion.fields import Param
from navfusion.laws import make_law
from navfusion.observations import Observations, Pose2
from navfusion.records import FusedRecord
from navfusion.registry import (
    BuildContext,
    ControllerInfo,
    FusionMethodInfo,
    LawFn,
    LawInfo,
    Member,
)
from navfusion.spec import ControllerSpec, FusionSpec, resolved
from p2dx.state import RobotState

# -- a controller: drive straight ahead at a fixed speed --------------------------------------

CRUISE_GAINS = (Param("speed", 0.3, "m/s", 0.0, 2.2, "forward speed it proposes"),)


class CruiseController:
    """Proposes (speed, 0): forward at ``speed`` m/s, no turn; information from its law."""

    name = "cruise"

    def __init__(self, spec: ControllerSpec, ctx: BuildContext) -> None:
        self.speed = resolved(CRUISE_GAINS, spec.gains)["speed"]
        self.law = make_law(spec.law)

    def propose(self, state: RobotState, obs: Observations) -> Proposal:
        info_v, info_omega = self.law(None, None, None)
        return Proposal(self.speed, 0.0, info_v, info_omega)

    def reset(self) -> None:
        """Nothing to forget."""


CRUISE = ControllerInfo(
    "cruise", "straight ahead at a fixed speed (worked example)", CRUISE_GAINS,
    default_law="constant", allowed_laws=("constant", "flat"), default_priority=0,
    factory=CruiseController,
)

# -- a covariance law: the same information on both channels ----------------------------------


def _flat(p: Mapping[str, float]) -> LawFn:
    info = 1.0 / (p["sigma"] * p["sigma"])

    def law(d: float | None, var_v: float | None, var_omega: float | None):
        return info, info

    return law


FLAT = LawInfo(
    "flat", "I_v = I_omega = 1/sigma^2 whatever the state (worked example)",
    (Param("sigma", 0.1, "", 1e-4, 10.0, "standard deviation, same number on both channels"),),
    factory=_flat,
)

# -- a fusion method: per channel, the first controller (run order) with information wins -----


class FirstFuser:
    """Per channel, the first proposal with information > 0; 0 if none has any."""

    def __init__(self, spec: FusionSpec, members: tuple[Member, ...]) -> None:
        self.members = members

    def fuse(self, props: Sequence[Proposal], dt: float) -> tuple[FusedRecord, None]:
        v = next((p.v for p in props if p.info_v > 0.0), 0.0)
        omega = next((p.omega for p in props if p.info_omega > 0.0), 0.0)
        info = (sum(p.info_v for p in props), sum(p.info_omega for p in props))
        return FusedRecord((v, omega), info, (0.0, 0.0), (0.0, 0.0)), None

    def sent(self, u: tuple[float, float]) -> None:
        """Memoryless."""

    def reset(self) -> None:
        """Memoryless."""


FIRST = FusionMethodInfo("first", "first controller with an opinion wins (worked example)",
                         FirstFuser)

# -- an observation source: a range board that reports now and then ---------------------------


@dataclass(frozen=True, slots=True)
class RangeBoardObservation:
    """One range (m) from a board, captured at ``t`` (s) with the robot at ``pose``."""

    source: str
    t: float
    pose: Pose2 | None
    age_s: float
    stale: bool
    range_m: float


class RangeBoardSource:
    """A board (e.g. on CAN) that delivers ``(t, range_m)`` readings at its own pace; a reading
    older than ``max_age_s`` is marked stale, never passed off as fresh."""

    name = "range_board"

    def __init__(self, readings: Sequence[tuple[float, float]], max_age_s: float) -> None:
        self.readings = sorted(readings)
        self.max_age_s = max_age_s
        self.reset()

    def reset(self) -> None:
        """Forget the pose seen at each capture."""
        self._pose_at: dict[float, Pose2] = {}

    def observe(self, state: RobotState) -> RangeBoardObservation | None:
        past = [r for r in self.readings if r[0] <= state.t]
        if not past:
            return None
        t, r = past[-1]
        # the first cycle that sees a reading is the pose at capture (the board has no odometry)
        pose = self._pose_at.setdefault(t, (state.x, state.y, state.theta))
        age = state.t - t
        return RangeBoardObservation(self.name, t, pose, age, age > self.max_age_s, r)

