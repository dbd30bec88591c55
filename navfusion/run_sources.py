"""The extra range sources of a run: the CAN range board next to the sonar ring (docs/can.md).

:func:`extra_sources` builds the loop's sources when the mission has a ``can:`` section;
:meth:`CanStage.cycle` hands the board's events to the log and gives the cycle record's ``can``
field (per sensor: the fresh range in m, or None).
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
