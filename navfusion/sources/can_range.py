"""The CAN range-sensor board as an observation source: frames in, readings and fault events out.

:class:`CanRangeSource` (name ``can``) opens any python-can bus (``can.Bus(interface=...,
channel=..., bitrate=...)`` from the mission's ``can:`` section), and at every control cycle
reads what has arrived (non-blocking, at most ``max_frames`` frames), decodes it with the DBC
layout (:class:`p2dx.can_range.RangeLayout`) and hands the loop one
:class:`CanRangeObservation`: per sensor its last range (m), status, capture time and the robot
pose at capture, its mounting pose, and whether it is stale.

Time stamps come from the bus and are mapped onto the robot clock by
:class:`navfusion.sources.can_clock.BusClock`.

Faults are facts, not crashes. Each is counted (:class:`CanCounters`), reported as an event
(:meth:`CanRangeSource.events`; the runner logs them) when it starts and when it ends, and
makes the affected readings unusable and the sensors *blind*, which the safety guard answers
by capping the speed (docs/safety.md, docs/can.md):

* ``can_sensor_silent`` / ``can_sensor_back``: no frame of a sensor for ``silent_s``, or the
  heartbeat's alive mask drops it; ``can_heartbeat_missed`` / ``can_heartbeat_back``: no
  heartbeat for ``silent_s`` (every sensor blind);
* ``can_reading_fault``: a reading whose status is not valid (saturated: treated as an
  obstacle at the minimum range; sigma / signal / hardware fail) or whose range lies outside
  the sensor's; ``can_frame_error``: a bad checksum or a short payload (frame dropped; that
  sensor, or every one for a heartbeat, is suspect for ``silent_s``);
* ``can_error_frame``: the controller's error frames (frames are being lost: every sensor is
  suspect for ``silent_s`` after the last one); ``can_bus_off`` / ``can_bus_restarted``;
* ``can_bus_lost`` / ``can_bus_back``: the bus raised (adapter unplugged) or could not be
  opened; it is retried every ``reconnect_s`` of robot time.

"Out of range" (no target within the sensor's range) is not a fault: free space, as a sonar
that hears no echo.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from navfusion.observations import Pose2
from navfusion.safety.echoes import EchoConfig
from navfusion.safety.guard import RangeEchoes
from navfusion.sources.can_clock import BusClock, pose_between
from navfusion.sources.can_config import CanSensor, CanSettings
from navfusion.sources.can_records import (
    CAN,
    CanCounters,
    CanEvent,
    CanRangeObservation,
    CanReading,
    reading_fault,
    status_name,
)
from p2dx.can_range import (
    ERR_BUSOFF,
    ERR_RESTARTED,
    NMT_OPERATIONAL,
    HeartbeatFrame,
    RangeFrame,
    RangeLayout,
    Status,
    error_classes,
)
from p2dx.params import SonarPose
from p2dx.state import RobotState

EVENT_REPEAT_S = 1.0
"""A fault that repeats (error frames, bad frames) is logged at most once per this (s)."""

CAN_KEEP_S = 3.0
"""How long (s) the safety filter remembers a CAN echo, near the robot or not. A few narrow
cones cannot carve their own arcs' phantom ends (the sonar ring's many cones do), so a point
kept while near (the sonar's rule) pinned the robot beside an obstacle for good in the
``obstacles`` world; 3 s covers passing a low obstacle at 0.3 m/s with a body length to spare.
Points older than a quarter of it are carved by a sensor's whole cone, not its lobe's core."""

BusFactory = Callable[[CanSettings], Any]


def open_bus(settings: CanSettings) -> Any:
    """``can.Bus`` for the settings (raises ``can.CanError`` / ``OSError`` if it cannot)."""
    import can

    return can.Bus(**settings.bus_kwargs())


@dataclass
class _Last:
    frame: RangeFrame | None = None
    t: float | None = None
    pose: Pose2 | None = None
    counter: int | None = None
    silent: bool = False
    faulty: str | None = None  # the fault of the last reading, None if good


class CanRangeSource:
    """The board (see the module doc).

    Args:
        settings: the mission's ``can:`` section.
        layout: the DBC layout (default: ``settings.dbc``, or the shipped one).
        bus_factory: opens the bus (default :func:`open_bus`); tests inject failures here.
        max_frames: frames read per cycle at most (bounds the cycle's work).
    """

    name = CAN

    def __init__(self, settings: CanSettings, layout: RangeLayout | None = None,
                 bus_factory: BusFactory | None = None, max_frames: int = 2000) -> None:
        self.settings = settings
        self.layout = layout if layout is not None else RangeLayout(settings.dbc)
        self.bus_factory = bus_factory if bus_factory is not None else open_bus
        self.max_frames = int(max_frames)
        self.sensors = settings.sensors
        for s in self.sensors:
            self.layout.range_id(s.id)  # a sensor the layout has no message for: KeyError now
        self.mounts = tuple(SonarPose(s.x_m, s.y_m, s.heading_rad) for s in self.sensors)
        self.echo_config = EchoConfig(
            cone_half_angle_rad=max(s.fov_rad for s in self.sensors) / 2.0,
            min_range_m=min(s.min_range_m for s in self.sensors),
            max_range_m=max(s.max_range_m for s in self.sensors),
            lag_s=settings.stale_s,
            keep_s=CAN_KEEP_S, near_m=0.0, stale_carve_s=CAN_KEEP_S / 4.0,
        ) if self.sensors else EchoConfig()
        self.bus: Any = None
        self.counters = CanCounters()
        self._events: list[CanEvent] = []
        self.reset()

    # -- lifecycle --------------------------------------------------------------------------

    def reset(self) -> None:
        """Forget readings, clock offset and fault episodes (the bus stays as it is)."""
        self._last = {s.id: _Last() for s in self.sensors}
        self._bus_clock = BusClock()
        self._t_start: float | None = None
        self._hb_t: float | None = None
        self._hb_missed = False
        self._hb_alive: int | None = None
        self._bus_off = False
        self._lost = False
        self._retry_at: float | None = None
        self._prev: tuple[float, Pose2] | None = None
        self._said: dict[str, float] = {}
        self._suspect: dict[int | None, float] = {}  # sensor (None: all) -> suspect until (s)

    def close(self) -> None:
        """Shut the bus down (idempotent)."""
        bus, self.bus = self.bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception:  # noqa: BLE001 - an adapter that is gone may fail to close
                pass

    def events(self) -> list[CanEvent]:
        """The events since the last call (oldest first)."""
        out, self._events = self._events, []
        return out

    # -- one cycle ----------------------------------------------------------------------------

    def observe(self, state: RobotState) -> CanRangeObservation:
        """Read what arrived, update the fault episodes, and report the board at ``state.t``."""
        now = state.t
        pose = (state.x, state.y, state.theta)
        if self._t_start is None:
            self._t_start = now
        if self.bus is None:
            self._try_open(now)
        if self.bus is not None:
            self._poll(now, pose)
        self._prev = (now, pose)
        self._episodes(now)
        return self._observation(now)

    def _try_open(self, now: float) -> None:
        if self._retry_at is not None and now < self._retry_at:
            return
        try:
            self.bus = self.bus_factory(self.settings)
        except Exception as exc:  # noqa: BLE001 - python-can raises many kinds; all mean "not now"
            self._retry_at = now + self.settings.reconnect_s
            if not self._lost:
                self._lost = True
                self.counters.bus_lost += 1
                self._event("can_bus_lost", now, f"cannot open the CAN bus "
                            f"{self.settings.interface}:{self.settings.channel}: {exc}; retrying "
                            f"every {self.settings.reconnect_s:g} s", error=str(exc))
            return
        self._bus_clock.reset()
        self._retry_at = None
        # silence is counted from the (re)opening: what was missed while the bus was gone
        # is the bus's fault, already reported
        self._t_start = now
        self._hb_t = None
        if self._lost:
            self._lost = False
            self.counters.reconnects += 1
            self._event("can_bus_back", now, f"CAN bus {self.settings.interface}:"
                        f"{self.settings.channel} open again")

    def _poll(self, now: float, pose: Pose2) -> None:
        for _ in range(self.max_frames):
            try:
                msg = self.bus.recv(timeout=0.0)
            except Exception as exc:  # noqa: BLE001 - the adapter vanished mid-read
                self.close()
                self._lost = True
                self._bus_off = False
                self.counters.bus_lost += 1
                self._retry_at = now + self.settings.reconnect_s
                self._event("can_bus_lost", now, f"the CAN bus failed: {exc}; every CAN "
                            f"sensor is blind; retrying every {self.settings.reconnect_s:g} s",
                            error=str(exc))
                return
            if msg is None:
                return
            self.counters.frames += 1
            self._frame(msg, now, pose)

    def _frame(self, msg: Any, now: float, pose: Pose2) -> None:
        t = self._bus_clock.robot_time(getattr(msg, "timestamp", None), now)
        if msg.is_error_frame:
            self._error_frame(int(msg.arbitration_id), t)
            return
        cid = int(msg.arbitration_id)
        if not self.layout.knows(cid):
            self.counters.unknown_ids += 1
            return
        try:
            f = self.layout.decode(cid, bytes(msg.data))
        except ValueError as exc:
            self._frame_error(t, cid, f"frame 0x{cid:03X} does not decode: {exc}")
            return
        if f is None:
            return
        if not f.checksum_ok:
            self._frame_error(t, cid, f"frame 0x{cid:03X}: bad checksum (dropped)")
            return
        if isinstance(f, HeartbeatFrame):
            self.counters.heartbeats += 1
            self._hb_t = t
            self._hb_alive = f.alive_mask if f.state == NMT_OPERATIONAL else 0
            return
        last = self._last.get(f.sensor)
        if last is None:
            self.counters.unknown_ids += 1  # a sensor the mission does not mount
            return
        self.counters.range_frames += 1
        if f.counter is not None and last.counter is not None:
            gap = (f.counter - last.counter - 1) % 256
            self.counters.lost_frames += gap
        last.counter = f.counter
        if last.t is not None and t < last.t:
            return  # older than what we have (a delayed frame overtaken)
        last.frame, last.t, last.pose = f, t, pose_between(self._prev, t, now, pose)
        fault = reading_fault(f, self._mount(f.sensor))
        if fault != last.faulty:
            if fault is not None:
                self.counters.reading_faults += 1
                self._event("can_reading_fault", t, f"CAN sensor {f.sensor}: {fault} reading "
                            f"({f.range_mm} mm, signal {f.signal_kcps} kcps): not used, sensor "
                            "blind", sensor=f.sensor, status=fault, range_mm=f.range_mm)
            else:
                self._event("can_reading_good", t, f"CAN sensor {f.sensor}: valid readings "
                            "again", sensor=f.sensor)
            last.faulty = fault

    def _mount(self, sensor: int) -> CanSensor:
        return next(s for s in self.sensors if s.id == sensor)

    def _error_frame(self, cid: int, t: float) -> None:
        self.counters.error_frames += 1
        self._suspect[None] = t + self.settings.silent_s
        classes = error_classes(cid)
        if cid & ERR_BUSOFF and not self._bus_off:
            self._bus_off = True
            self.counters.bus_off += 1
            self._event("can_bus_off", t, "the CAN controller is bus-off: every CAN sensor is "
                        "blind until it restarts", classes=list(classes))
        elif cid & ERR_RESTARTED and self._bus_off:
            self._bus_off = False
            self._event("can_bus_restarted", t, "the CAN controller restarted after bus-off",
                        classes=list(classes))
        elif self._due("error_frame", t):
            self._event("can_error_frame", t, "CAN error frame: " + (", ".join(classes) or
                        f"class 0x{cid:X}"), classes=list(classes),
                        total=self.counters.error_frames)

    def _frame_error(self, t: float, cid: int, detail: str) -> None:
        self.counters.frame_errors += 1
        sensor = next((s.id for s in self.sensors if self.layout.range_id(s.id) == cid), None)
        self._suspect[sensor] = t + self.settings.silent_s
        if self._due("frame_error", t):
            self._event("can_frame_error", t, detail, total=self.counters.frame_errors)

    def _due(self, key: str, t: float) -> bool:
        last = self._said.get(key)
        if last is not None and t - last < EVENT_REPEAT_S:
            return False
        self._said[key] = t
        return True

    def _episodes(self, now: float) -> None:
        """Start or end the silent-sensor and missed-heartbeat episodes."""
        silent_s = self.settings.silent_s
        assert self._t_start is not None
        hb_ref = self._hb_t if self._hb_t is not None else self._t_start
        missed = self._lost or now - hb_ref > silent_s
        if missed != self._hb_missed and not self._lost:
            self._hb_missed = missed
            if missed:
                self.counters.heartbeat_missed += 1
                self._event("can_heartbeat_missed", now, f"no CAN board heartbeat for "
                            f"{now - hb_ref:.2f} s: every CAN sensor is blind")
            else:
                self._event("can_heartbeat_back", now, "CAN board heartbeat again")
        for s in self.sensors:
            last = self._last[s.id]
            ref = max(last.t, self._t_start) if last.t is not None else self._t_start
            dropped = self._hb_alive is not None and not self._hb_alive >> s.id & 1
            silent = now - ref > silent_s or dropped
            if silent != last.silent and not self._lost:
                last.silent = silent
                if silent:
                    self.counters.silent += 1
                    why = ("the board's heartbeat says it does not answer" if dropped else
                           f"no frame for {now - ref:.2f} s")
                    self._event("can_sensor_silent", now, f"CAN sensor {s.id} silent: {why}",
                                sensor=s.id)
                else:
                    self._event("can_sensor_back", now, f"CAN sensor {s.id} heard again",
                                sensor=s.id)

    def _observation(self, now: float) -> CanRangeObservation:
        cfg = self.settings
        sus = self._suspect
        all_blind = (self.bus is None or self._bus_off or self._hb_missed
                     or sus.get(None, -math.inf) > now)
        readings = []
        blind: list[str] = []
        ranges: list[float | None] = []
        times: list[float | None] = []
        newest: tuple[float, Pose2 | None] | None = None
        any_fresh = False
        for s in self.sensors:
            last = self._last[s.id]
            f = last.frame
            age = now - last.t if last.t is not None else math.inf
            bad = (all_blind or last.silent or last.faulty is not None or age > cfg.stale_s
                   or sus.get(s.id, -math.inf) > now)
            if bad:
                blind.append(str(s.id))
            rng: float | None = None
            status = "none"
            if f is not None:
                status = last.faulty or status_name(f.status)
                if f.status == Status.VALID and last.faulty is None:
                    rng = f.range_mm / 1000.0
                elif f.status == Status.SATURATED:
                    rng = s.min_range_m  # something is nearer than the sensor can measure
            stale = bad and not (f is not None and f.status == Status.SATURATED and
                                 age <= cfg.stale_s and not all_blind)
            readings.append(CanReading(s.id, s, rng, status, f.signal_kcps if f else 0,
                                       last.t, last.pose, age, stale))
            use = None
            if not stale and f is not None:
                # no target = free space to the sensor's range (carves the memory, adds nothing)
                use = rng if rng is not None else (s.max_range_m if status == "out_of_range"
                                                   else None)
            ranges.append(use)
            times.append(last.t if use is not None else None)
            any_fresh |= not stale
            if last.t is not None and (newest is None or last.t > newest[0]):
                newest = (last.t, last.pose)
        t, pose = newest if newest is not None else (now, None)
        feed = RangeEchoes(CAN, self.mounts, self.echo_config, tuple(ranges), tuple(times),
                           tuple(blind))
        return CanRangeObservation(
            CAN, t, pose, now - t, not any_fresh, now, tuple(readings), tuple(blind),
            self.bus is not None and not self._bus_off, cfg.law, feed,
        )

    def _event(self, kind: str, t: float, detail: str, **fields: Any) -> None:
        self._events.append(CanEvent(kind, t, detail, fields))
