"""What the CAN range board source hands out: its readings, its per-cycle observation, its
counters and fault events, and the pure rule for an unusable reading (docs/can.md).

Ranges in m, times in s on the robot clock. :mod:`navfusion.sources.can_range` fills them.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from navfusion.observations import Pose2
from navfusion.safety.guard import RangeEchoes
from navfusion.sources.can_config import CanSensor
from navfusion.spec import LawSpec
from p2dx.can_range import RangeFrame, Status

CAN = "can"
"""The board's source name in an :class:`~navfusion.observations.Observations` bundle."""


@dataclass(frozen=True, slots=True)
class CanReading:
    """One sensor's last reading at a cycle.

    Attributes:
        sensor: its number; mount: its pose on the body and ranges.
        range_m: the range (m) if it measured one (a saturated reading: the minimum range),
            None if no target or no usable reading.
        status: ``valid``, ``out_of_range`` (no target), ``saturated``, ``sigma_fail``,
            ``signal_fail``, ``hardware_fail``, ``implausible`` (valid status, range outside
            the sensor's) or ``none`` (never heard).
        signal_kcps: the return's signal rate (kcps).
        t: capture time (s, robot clock), None if never heard; robot_pose: odometry at capture.
        age_s: cycle time minus ``t``; stale: older than ``stale_s`` or the sensor is blind.
    """

    sensor: int
    mount: CanSensor
    range_m: float | None
    status: str
    signal_kcps: int
    t: float | None
    robot_pose: Pose2 | None
    age_s: float
    stale: bool


class CanRangeObservation(NamedTuple):
    """The board at one control cycle (an :class:`~navfusion.observations.Observation`).

    Attributes:
        source, t, pose, age_s, stale: as for every observation (newest reading; stale: no
            sensor has a fresh usable reading).
        now: the cycle time (s).
        readings: one per configured sensor, in the mission's order.
        blind: sensors the board cannot vouch for now (``"0"``, ``"1"``...; all when the bus
            or the heartbeat is gone).
        bus_ok: the bus is open and not bus-off.
        law: the group's covariance law (the avoid controller binds it).
        echoes: the cycle's feed for the safety guard.
    """

    source: str
    t: float
    pose: Pose2 | None
    age_s: float
    stale: bool
    now: float
    readings: tuple[CanReading, ...]
    blind: tuple[str, ...]
    bus_ok: bool
    law: LawSpec
    echoes: RangeEchoes

    def fresh_ranges(self) -> Iterator[tuple[CanSensor, float]]:
        """(mount, range m) of every fresh reading that measured a range."""
        for r in self.readings:
            if not r.stale and r.range_m is not None:
                yield r.mount, r.range_m


@dataclass
class CanCounters:
    """Everything the source saw (frames and fault episodes)."""

    frames: int = 0
    range_frames: int = 0
    heartbeats: int = 0
    unknown_ids: int = 0
    frame_errors: int = 0
    lost_frames: int = 0
    error_frames: int = 0
    bus_off: int = 0
    reading_faults: int = 0
    silent: int = 0
    heartbeat_missed: int = 0
    bus_lost: int = 0
    reconnects: int = 0


@dataclass(frozen=True, slots=True)
class CanEvent:
    """A fault or recovery: ``kind``, robot time ``t`` (s), a sentence, and fields."""

    kind: str
    t: float
    detail: str
    fields: dict[str, Any] = field(default_factory=dict)


def status_name(st: Status | int) -> str:
    """A reading status as the log spells it (``valid``, ``sigma_fail``, ``status_9``)."""
    return st.name.lower() if isinstance(st, Status) else f"status_{int(st)}"


def reading_fault(f: RangeFrame, s: CanSensor) -> str | None:
    """Why a reading of sensor ``s`` is not usable as it stands (a fault's name), or None (valid,
    or no target: free space)."""
    if f.status == Status.OUT_OF_RANGE:
        return None
    if f.status != Status.VALID:
        return status_name(f.status)
    r = f.range_mm / 1000.0
    if r < s.min_range_m or r > s.max_range_m:
        return "implausible"
    return None
