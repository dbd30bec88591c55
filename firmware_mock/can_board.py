"""A simulated CAN range-sensor board: the mock world's rays, published as the board's frames.

The board carries time-of-flight sensors mounted low on the body (:class:`SensorMount`; the
pose on the body in m and rad, x forward, y left). Every ``period_s`` it casts each sensor's
rays (``rays`` across its field of view, below the sonar plane: low obstacles are seen, see
:mod:`firmware_mock.world`), takes the nearest hit, and sends one ``RANGE_S<n>`` frame per
sensor; every ``heartbeat_s`` one ``HEARTBEAT``. Frames are encoded by the layout of
:mod:`p2dx.can_range` (the same DBC the driver decodes with) and sent on any python-can bus,
normally the in-process ``virtual`` one, stamped with the firmware's time (s): open the
sending bus with ``preserve_timestamps=True``.

:class:`MockRobot` drives the board: append it to ``robot.peripherals`` and every firmware tick
calls :meth:`SimCanBoard.tick` with the time and the true pose. Faults (:class:`CanFault`),
in a time window like the serial link's (:mod:`firmware_mock.link`): ``drop`` (frames lost),
``corrupt`` (a payload bit flipped: the checksum no longer matches), ``delay`` (frames sent
``delay_s`` late), ``silence`` (the listed sensors, or the whole board with its heartbeat,
send nothing; a silent sensor's bit leaves the heartbeat's alive mask), ``error_frame``
(protocol error frames on the bus) and ``bus_off`` (an error frame saying bus-off, silence for
the window, then one saying restarted).
"""

from __future__ import annotations

import heapq
import math
import random
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from firmware_mock.world import World
from p2dx.can_range import (
    ERR_BUSOFF,
    ERR_RESTARTED,
    NMT_OPERATIONAL,
    RangeLayout,
    Status,
)

FAULT_KINDS = ("drop", "corrupt", "delay", "silence", "error_frame", "bus_off")
ERR_PROTOCOL = 0x008
"""SocketCAN's protocol-violation error class (what ``error_frame`` faults send)."""


@dataclass(frozen=True, slots=True)
class SensorMount:
    """One range sensor on the body: number ``sensor`` (its ``RANGE_S<n>``), position
    (``x_m``, ``y_m``), ``heading_rad`` (CCW from forward), field of view ``fov_rad``, and the
    ranges it measures, ``min_range_m`` .. ``max_range_m`` (VL53L1X-class: 27 deg, 0.04-4 m)."""

    sensor: int
    x_m: float
    y_m: float
    heading_rad: float
    fov_rad: float = math.radians(27.0)
    min_range_m: float = 0.04
    max_range_m: float = 4.0


@dataclass
class CanFault:
    """One injected fault, active from ``at_s`` for ``duration_s`` (0 = one frame only), on
    ``sensors`` (None = every frame, heartbeat included); ``delay_s`` for ``delay``; ``count``
    caps how many frames it hits."""

    kind: str
    at_s: float
    duration_s: float = 0.0
    sensors: tuple[int, ...] | None = None
    delay_s: float = 0.0
    count: int | None = None
    hits: int = 0

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"unknown CAN fault kind {self.kind!r}; known: {FAULT_KINDS}")

    def active(self, t: float, sensor: int | None = None) -> bool:
        """True if the fault applies at ``t`` (s) to ``sensor`` (None: the heartbeat)."""
        if self.count is not None and self.hits >= self.count:
            return False
        if self.sensors is not None and sensor not in self.sensors:
            return False
        if t < self.at_s:
            return False
        if self.duration_s <= 0.0:
            return self.hits == 0
        return t < self.at_s + self.duration_s


@dataclass
class BoardCounters:
    """What the board did (frames)."""

    range_frames: int = 0
    heartbeats: int = 0
    dropped: int = 0
    corrupted: int = 0
    delayed: int = 0
    silenced: int = 0
    error_frames: int = 0
    send_errors: int = 0


@dataclass
class SimCanBoard:
    """The board (see the module doc). ``bus`` is any python-can bus (None: frames are only
    counted); ``layout`` the DBC (default the shipped one)."""

    world: World | None
    mounts: tuple[SensorMount, ...]
    bus: Any = None
    layout: RangeLayout | None = None
    period_s: float = 0.02
    heartbeat_s: float = 0.1
    rays: int = 5
    noise_sigma_m: float = 0.0
    seed: int | None = None
    faults: list[CanFault] = field(default_factory=list)
    counters: BoardCounters = field(default_factory=BoardCounters)

    def __post_init__(self) -> None:
        if self.layout is None:
            self.layout = RangeLayout()
        for m in self.mounts:
            self.layout.range_id(m.sensor)  # KeyError now, not at the first frame
        self._rng = random.Random(self.seed)
        self._next_range: float | None = None
        self._next_hb: float | None = None
        self._counter = {m.sensor: 0 for m in self.mounts}
        self._hb_counter = 0
        self._late: list[tuple[float, int, Any]] = []
        self._seq = 0
        self._bus_off = False
        off = np.linspace(-0.5, 0.5, max(1, self.rays)) if self.rays > 1 else np.zeros(1)
        self._ray_offsets = off  # fraction of the field of view
        self._mount_arrays = tuple(np.array([getattr(m, k) for m in self.mounts], float) for k in
                                   ("x_m", "y_m", "heading_rad", "fov_rad", "max_range_m"))

    def add_fault(self, kind: str, at_s: float, **kw: Any) -> CanFault:
        """Add a :class:`CanFault`; returns it."""
        f = CanFault(kind, at_s, **kw)
        self.faults.append(f)
        return f

    # -- the board's clock ---------------------------------------------------------------

    def tick(self, t: float, x: float, y: float, theta: float) -> None:
        """Called every firmware tick with the time (s) and the true pose (m, m, rad)."""
        while self._late and self._late[0][0] <= t:
            _, _, msg = heapq.heappop(self._late)
            msg.timestamp = t
            self._send(msg)
        if self._next_range is None:
            self._next_range = t
            self._next_hb = t
        self._bus_state(t)
        if self._bus_off:
            return
        for f in self.faults:
            if f.kind == "error_frame" and f.active(t):
                f.hits += 1
                self._error_frame(t, ERR_PROTOCOL)
        if t + 1e-9 >= self._next_range:
            self._next_range += self.period_s
            if self._next_range <= t:  # a late start: no burst of catch-up frames
                self._next_range = t + self.period_s
            for m, r in zip(self.mounts, self.ranges(x, y, theta), strict=True):
                self._range_frame(t, m, r)
        assert self._next_hb is not None
        if t + 1e-9 >= self._next_hb:
            self._next_hb = max(self._next_hb + self.heartbeat_s, t)
            self._heartbeat(t)

    def ranges(self, x: float, y: float, theta: float) -> list[float]:
        """Each sensor's nearest hit (m; inf if none within its range), noise included."""
        if self.world is None:
            return [math.inf] * len(self.mounts)
        c, s = math.cos(theta), math.sin(theta)
        mx, my, mh, fov, top = self._mount_arrays
        ox = (x + c * mx - s * my)[:, None]
        oy = (y + s * mx + c * my)[:, None]
        ang = theta + mh[:, None] + fov[:, None] * self._ray_offsets[None, :]
        # one cast for every ray of every sensor, below the sonar plane
        hits = self.world.raycast(ox, oy, ang, float(top.max()), low=True).min(axis=1)
        hits[hits > top] = math.inf
        out = hits.tolist()
        if self.noise_sigma_m > 0.0:
            g = self._rng.gauss
            out = [max(0.0, r + g(0.0, self.noise_sigma_m)) if math.isfinite(r) else r
                   for r in out]
        return out

    # -- frames -----------------------------------------------------------------------------

    def _range_frame(self, t: float, m: SensorMount, r: float) -> None:
        if not math.isfinite(r) or r > m.max_range_m:
            mm, status, signal = 0, Status.OUT_OF_RANGE, 0
        elif r < m.min_range_m:
            mm, status, signal = round(m.min_range_m * 1000.0), Status.SATURATED, 65535
        else:
            mm, status = round(r * 1000.0), Status.VALID
            signal = min(65535, round(400.0 / max(r, 0.05) ** 2))
        n = self._counter[m.sensor]
        self._counter[m.sensor] = (n + 1) % 256
        assert self.layout is not None
        cid, data = self.layout.encode_range(m.sensor, mm, signal, status, n)
        if self._queue(t, cid, data, m.sensor):
            self.counters.range_frames += 1

    def _heartbeat(self, t: float) -> None:
        alive = 0
        for m in self.mounts:
            if not any(f.kind == "silence" and f.sensors is not None and f.active(t, m.sensor)
                       for f in self.faults):
                alive |= 1 << m.sensor
        assert self.layout is not None
        cid, data = self.layout.encode_heartbeat(NMT_OPERATIONAL, alive, self._hb_counter)
        self._hb_counter = (self._hb_counter + 1) % 256
        if self._queue(t, cid, data, None):
            self.counters.heartbeats += 1

    def _queue(self, t: float, cid: int, data: bytes, sensor: int | None) -> bool:
        """Apply the faults to one frame and send it (now or later); False if it is lost."""
        import can

        delay = 0.0
        for f in self.faults:
            if f.kind in ("error_frame", "bus_off") or not f.active(t, sensor):
                continue
            f.hits += 1
            if f.kind in ("drop", "silence"):
                if f.kind == "drop":
                    self.counters.dropped += 1
                else:
                    self.counters.silenced += 1
                return False
            if f.kind == "corrupt":
                b = bytearray(data)
                b[self._rng.randrange(len(b) - 1)] ^= 1 << self._rng.randrange(8)
                data = bytes(b)
                self.counters.corrupted += 1
            elif f.kind == "delay":
                delay += f.delay_s
                self.counters.delayed += 1
        msg = can.Message(arbitration_id=cid, data=data, is_extended_id=False, timestamp=t)
        if delay > 0.0:
            self._seq += 1
            heapq.heappush(self._late, (t + delay, self._seq, msg))
        else:
            self._send(msg)
        return True

    def _bus_state(self, t: float) -> None:
        off = False
        for f in self.faults:
            if f.kind == "bus_off" and t >= f.at_s and t < f.at_s + max(f.duration_s, 1e-9):
                off = True
        if off and not self._bus_off:
            self._error_frame(t, ERR_BUSOFF)
            self._bus_off = True
        elif not off and self._bus_off:
            self._bus_off = False
            self._error_frame(t, ERR_RESTARTED)

    def _error_frame(self, t: float, classes: int) -> None:
        import can

        self.counters.error_frames += 1
        self._send(can.Message(arbitration_id=classes, is_error_frame=True, data=bytes(8),
                               is_extended_id=False, timestamp=t))

    def _send(self, msg: Any) -> None:
        if self.bus is None:
            return
        import can

        try:
            self.bus.send(msg)
        except can.CanError:
            self.counters.send_errors += 1  # nobody listening, or a full queue: a lost frame
