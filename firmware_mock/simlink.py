"""In-process links to a :class:`MockRobot` implementing :class:`p2dx.transport_base.Transport`.

* :class:`SimLink`: simulated time. A client ``read`` advances the shared
  :class:`~p2dx.clock.SimClock` until the robot's UART has delivered bytes or the timeout
  passes, so a mission runs far faster than real time with the same bytes.
* :class:`ThreadLink`: real time. The robot runs on a background thread paced by
  :func:`time.monotonic`; used for ``--port mock``.

Both emulate a serial line: if the client's baud (``set_baud``) differs from the baud the
firmware expects (9600, or what HOSTBAUD set), bytes in both directions are garbled, as a
real UART at the wrong speed would read them.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

from firmware_mock.controller import MockRobot
from firmware_mock.world import world_geometry
from p2dx.clock import SimClock
from p2dx.errors import LinkClosed


def garble(data: bytes) -> bytes:
    """What a UART at the wrong baud makes of ``data`` (deterministic nonsense)."""
    return bytes(((b * 37) ^ 0x5A) & 0xFF for b in data)


class _HostPort:
    """What both links share: the client's side of the robot's HOST serial port, and the
    truth about the robot behind it (:class:`p2dx.transport_base.SimulatedTransport`)."""

    _baud: int
    robot: MockRobot
    _clock_kind = "simulated"

    def ground_truth(self) -> dict[str, Any]:
        """True pose [x m, y m, theta rad] (world frame), collision count, stalled flag."""
        r = self.robot
        p = r.true_pose
        return {"true_pose": [p.x, p.y, p.theta], "collisions": r.counters.collisions,
                "stalled": r.stalled}

    def simulation_info(self) -> dict[str, Any]:
        """Clock kind, seed, profile, sonar noise (std, m) and the world's obstacles (m)."""
        r = self.robot
        return {"clock": self._clock_kind, "seed": r.seed, "profile": r.profile.name,
                "sonar_noise_m": r.sonar.noise_sigma_m, "world_geometry": world_geometry(r.world)}

    @property
    def baud(self) -> int:
        """The client's line speed (bits/s)."""
        return self._baud

    @property
    def is_serial(self) -> bool:
        """Always True: the mock emulates the robot's HOST serial port."""
        return True


class SimLink(_HostPort):
    """A Transport to ``robot`` on simulated time ``clock`` (shared with the client).

    Args:
        robot: the mock (its firmware time follows ``clock``).
        clock: the simulated clock; ``read`` advances it.
        baud: the client's initial line speed (bits/s).
    """

    def __init__(self, robot: MockRobot, clock: SimClock | None = None, baud: int = 9600) -> None:
        self.robot = robot
        self.clock = clock if clock is not None else SimClock(robot.now)
        wname = robot.world.name if robot.world else "empty"
        self.description = f"mock:sim ({robot.profile.name}, world {wname})"
        if robot.session_ended:
            # MobileSim: a CLOSE ended the previous connection; a new link is a new session.
            robot.new_session()
        self._baud = baud
        self._rx = bytearray()
        self._closed = False

    def _sync(self) -> None:
        r = self.robot
        now = self.clock.now()
        r.advance_to(now)
        out = r.read_output(now)
        if out:
            self._rx += garble(out) if self._baud != r.baud else out  # _mismatch()
        if r.link_down or r.session_ended:
            self._closed = True

    def _closed_reason(self) -> str:
        if self.robot.session_ended:
            return f"{self.description}: session ended by CLOSE (MobileSim closes the socket)"
        return f"{self.description}: disconnected (fault injection)"

    def _mismatch(self) -> bool:
        return self._baud != self.robot.baud

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        """Return up to ``max_bytes`` bytes, advancing simulated time by at most ``timeout_s``."""
        self._check()
        clock, robot = self.clock, self.robot
        deadline = clock.now() + max(0.0, timeout_s)
        self._sync()
        while not self._rx:
            if self._closed:
                raise LinkClosed(self._closed_reason())
            now = clock.now()  # only advance_to below moves it
            if now >= deadline:
                return b""
            want = max(1, max_bytes)  # nothing received yet
            t_next = robot.next_output_time(min(want, max(1, robot.output_queued)))
            t = min(deadline, t_next if math.isfinite(t_next) else deadline)
            # step at least one firmware tick so time always moves
            if t <= now:
                t = min(deadline, now + 1e-3)
            clock.advance_to(t)
            self._sync()
        n = min(max_bytes, len(self._rx))
        out = bytes(self._rx[:n])
        del self._rx[:n]
        return out

    def write(self, data: bytes) -> None:
        """Deliver ``data`` to the robot at the current simulated time."""
        self._check()
        self._sync()
        if self._closed:
            raise LinkClosed(self._closed_reason())
        self.robot.receive(garble(data) if self._mismatch() else bytes(data))

    def _check(self) -> None:
        if self._closed and not self._rx:
            raise LinkClosed(f"{self.description}: closed")

    def set_baud(self, baud: int) -> None:
        """Change the client's line speed (bits/s)."""
        self._sync()
        self._baud = int(baud)

    def close(self) -> None:
        """Close the link (idempotent); the robot stays as it is, like a pulled cable."""
        self._closed = True


class ThreadLink(_HostPort):
    """A Transport to ``robot`` running in real time on a background thread."""

    _clock_kind = "real time"

    def __init__(self, robot: MockRobot, baud: int = 9600) -> None:
        self.robot = robot
        self.description = f"mock ({robot.profile.name})"
        self._baud = baud
        self._rx = bytearray()
        self._cv = threading.Condition()
        self._wake = threading.Event()
        self._closed = False
        self._t0 = time.monotonic() - robot.now
        self._thread = threading.Thread(target=self._run, name="mock-robot", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        """True while the robot's thread runs (until close() or the link goes down)."""
        return self._thread.is_alive()

    def _now(self) -> float:
        return time.monotonic() - self._t0

    def _run(self) -> None:
        r = self.robot
        while True:
            with self._cv:
                if self._closed:
                    return
                r.advance_to(self._now())
                out = r.read_output()
                if out:
                    self._rx += garble(out) if self._baud != r.baud else out
                    self._cv.notify_all()
                if r.link_down or r.session_ended:
                    self._closed = True
                    self._cv.notify_all()
                    return
                t_next = min(r.next_output_time(), r.now + 0.010)
            self._wake.wait(max(0.0005, t_next - self._now()))
            self._wake.clear()

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        """Return up to ``max_bytes`` bytes, waiting at most ``timeout_s`` seconds."""
        end = time.monotonic() + max(0.0, timeout_s)
        with self._cv:
            while not self._rx:
                if self._closed:
                    raise LinkClosed(f"{self.description}: closed")
                left = end - time.monotonic()
                if left <= 0:
                    return b""
                self._cv.wait(left)
            n = min(max_bytes, len(self._rx))
            out = bytes(self._rx[:n])
            del self._rx[:n]
            return out

    def write(self, data: bytes) -> None:
        """Deliver ``data`` to the robot now."""
        with self._cv:
            if self._closed:
                raise LinkClosed(f"{self.description}: closed")
            self.robot.advance_to(self._now())
            self.robot.receive(garble(data) if self._baud != self.robot.baud else bytes(data))
        self._wake.set()

    def set_baud(self, baud: int) -> None:
        """Change the client's line speed (bits/s)."""
        with self._cv:
            self._baud = int(baud)

    def close(self) -> None:
        """Stop the robot thread (idempotent)."""
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        self._wake.set()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
