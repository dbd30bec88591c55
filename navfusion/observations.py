"""What the robot perceives, handed to the loop's stages once per control cycle.

An :class:`ObservationSource` reports what one sensor perceives, with its own capture time and
the robot pose at capture, in the manner of ARIA's ``ArRangeDevice`` (readings stamped with the
robot pose, a maximum range, the current readings separate from any memory of older ones). The
loop asks every source once per SIP and hands the controllers, the limits stage and the
telemetry one :class:`Observations` bundle: each observation carries its age, and a reading
older than its source's stale age is *marked* stale (kept for the log, never used as fresh),
not silently reused.

The sonar ring (:class:`navfusion.sonar.SonarSource`) is the one source today. A camera, a CAN
range board or a laser is another class with ``name``, ``observe(state)`` and ``reset()``
returning its own observation type (any object with the :class:`Observation` attributes);
controllers that need it look it up by name in the bundle. Cumulative memory (echo maps, a
local map) is a consumer of these observations, not part of a source.

Units: s for times and ages; m and rad for poses (odometry frame, robot frame x forward, y left).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, NamedTuple, Protocol, runtime_checkable

from p2dx.state import RobotState

if TYPE_CHECKING:
    from navfusion.context import LawContext
    from navfusion.sonar import SonarObservation

Pose2 = tuple[float, float, float]
"""A robot pose (x m, y m, theta rad) in the odometry frame."""


@runtime_checkable
class Observation(Protocol):
    """What every observation carries (a source adds its own payload).

    Attributes:
        source: the name of the source that produced it.
        t: capture time (s, the robot clock) of its newest reading.
        pose: robot odometry pose at capture (m, m, rad), or None if not known.
        age_s: cycle time minus ``t`` (s).
        stale: True if nothing in it is fresh enough to use.
    """

    source: str
    t: float
    pose: Pose2 | None
    age_s: float
    stale: bool


class ObservationSource(Protocol):
    """Something that reports what the robot perceives.

    ``observe`` is called once per control cycle with the cycle's state; it returns the
    source's current observation (its age and staleness at ``state.t``), or None if the source
    has never produced one. It may keep memory across calls (e.g. the pose at which each
    reading was captured); ``reset`` forgets it.
    """

    name: str

    def observe(self, state: RobotState) -> Observation | None:
        """The current observation at ``state.t``, or None if there is none yet."""
        ...

    def reset(self) -> None:
        """Forget any memory."""
        ...


_NONE: Mapping[str, Observation] = MappingProxyType({})


class Observations(NamedTuple):
    """One control cycle's observations, by source name (build it with :func:`collect`).

    Attributes:
        t: the cycle's time (s, the SIP's clock time).
        items: source name -> its observation (a source with none yet is absent).
        sonar: ``items["sonar"]``, the sonar ring's observation, or None (every controller
            and the limiter read it: kept at hand).
        context: the situation context-aware covariance laws read
            (:class:`navfusion.context.LawContext`), built by the loop from this bundle and the
            goal; None when no law of the loop asks for it.
    """

    t: float
    items: Mapping[str, Observation] = _NONE
    sonar: SonarObservation | None = None
    context: LawContext | None = None

    def get(self, source: str) -> Observation | None:
        """The observation of ``source``, or None."""
        return self.items.get(source)

    @property
    def stale_sources(self) -> tuple[str, ...]:
        """Names of the sources whose observation is stale this cycle."""
        return tuple(n for n, o in self.items.items() if o.stale)


def collect(sources: tuple[ObservationSource, ...], state: RobotState) -> Observations:
    """Ask every source once for ``state``; the bundle of what they report."""
    items: dict[str, Observation] = {}
    for s in sources:
        o = s.observe(state)
        if o is not None:
            items[s.name] = o
    return Observations(state.t, items, items.get("sonar"))  # type: ignore[arg-type]
