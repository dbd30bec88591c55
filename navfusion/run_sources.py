"""The extra range sources of a run: the CAN range board next to the sonar ring (docs/can.md).

:func:`extra_sources` builds the loop's sources when the mission has a ``can:`` section;
:meth:`CanStage.cycle` hands the board's events to the log and gives the cycle record's ``can``
field (per sensor: the fresh range in m, or None). :class:`CameraStage` is the camera's
(docs/flow.md): its source, its ``camera_failed`` event to the log, and the cycle record's
``camera`` field (the frame used: number, age in s, frames dropped so far).
:func:`loop_sources` joins them to the sonar ring.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from navfusion.mission import Mission
from navfusion.sonar import SonarRing, SonarSource


class CanStage:
    """The CAN range board's source of a run, or nothing (``source`` None)."""

    def __init__(self, mission: Mission, params: Any) -> None:
        self.source: Any = None
        self.sources: tuple[Any, ...] | None = None
        """The loop's sources (None: the loop's default, the sonar ring alone)."""
        if mission.can is not None:
            from navfusion.sources.can_range import CanRangeSource

            self.source = CanRangeSource(mission.can)
            self.sources = (SonarSource(SonarRing.from_params(params),
                                        mission.fusion.stale_sonar_s), self.source)

    def cycle(self, rec: Any, log_event: Callable[..., None],
              rel: Callable[[float], float]) -> dict[str, Any]:
        """Log the board's new events (times through ``rel``: clock s -> run s) and return the
        cycle record's extra fields (``can``: fresh range in m or None per sensor)."""
        if self.source is None:
            return {}
        for e in self.source.events():
            log_event(e.kind, rel(e.t), e.detail, **e.fields)
        co = rec.observations.get("can")
        if co is None:
            return {}
        return {"can": [None if r.stale else r.range_m for r in co.readings]}

    def close(self) -> None:
        """Close the board's bus (nothing without a board)."""
        if self.source is not None:
            self.source.close()


class CameraStage:
    """The camera's source of a run (``source`` None without a ``camera:`` section); frames are
    stamped on ``clock`` (the robot's). Opening the device may raise
    :class:`~navfusion.sources.camera.CameraError`."""

    def __init__(self, mission: Mission, clock: Any) -> None:
        self.source: Any = None
        if mission.camera is not None:
            from navfusion.sources.camera import CameraSource, open_feed

            self.source = CameraSource(mission.camera, open_feed(mission.camera, clock.now),
                                       mission.robot.baud)

    def cycle(self, rec: Any, log_event: Callable[..., None],
              rel: Callable[[float], float]) -> dict[str, Any]:
        """Log the camera's new events (``camera_failed``; times through ``rel``: clock s ->
        run s) and return the cycle record's ``camera`` field: the frame used (number, age s,
        drops so far)."""
        if self.source is None:
            return {}
        for e in self.source.events():
            log_event(e.kind, rel(e.t), e.detail, **e.fields)
        o = rec.observations.get("camera")
        if o is None:
            return {}
        return {"camera": {"seq": o.seq, "age_s": round(o.age_s, 3), "dropped": o.dropped}}

    def close(self) -> None:
        """Release the camera (nothing without one)."""
        if self.source is not None:
            self.source.close()


def loop_sources(mission: Mission, params: Any, *stages: Any) -> tuple[Any, ...] | None:
    """The loop's sources: the sonar ring and every stage's source, or None (the loop's
    default, the sonar ring alone) when no stage has one."""
    extra = [s.source for s in stages if s.source is not None]
    if not extra:
        return None
    return (SonarSource(SonarRing.from_params(params), mission.fusion.stale_sonar_s), *extra)
