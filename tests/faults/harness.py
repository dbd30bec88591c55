"""The fault-injection harness: `run`'s loop on the mock in simulated time, with one fault.

A case is a mission (the paper world with the default preset, a goal a few metres ahead) run by
:func:`navfusion.runner.run_loop` on the unmodified :class:`p2dx.robot.Robot` over
:class:`firmware_mock.SimLink` on a :class:`~p2dx.clock.SimClock`, with reconnection on (each
reopen is a new SimLink to the same mock: the robot stays where it is, as a real one would).
The fault comes from the mock's own hook (:class:`firmware_mock.link.Faults`: drops, byte noise,
floods) or from :class:`FaultLink` around the link (a mock restart, an echo). So a 10 s stall
costs a fraction of a second of wall time. :func:`run_case` returns what the assertions and the
table (docs/reliability.md) need: the outcome and its exit code, the log read back from its
file, the true speed of the robot over time, the time to stop after the fault began and the
time to recover after it ended.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from firmware_mock import Faults, MockRobot, SimLink
from navfusion.mission_loader import load_mission, parse_goal
from navfusion.runner import RunResult, run_loop, simulation_fields
from navfusion.telemetry import Log, TelemetryWriter, read_log
from p2dx.clock import SimClock
from p2dx.errors import P2dxError
from p2dx.robot import Robot

FAULT_AT_S = 3.0
"""Mission time (s after the first SIP) at which every fault starts: the robot is driving."""

SAMPLE_S = 0.02
"""Resolution (s) of the true-speed trace."""

STOPPED_M_S = 0.01
"""True speed (m/s) below which the robot counts as stopped."""

EXIT_FOR = {"goal_reached": 0, "interrupted": 130, "connect": 3}
"""`navfusion run`'s exit code per outcome (cli.mission_cmds): every other outcome is 5."""


class ByteNoise:
    """A :class:`Faults` hook: flips one random bit of each byte with probability ``rate`` in
    the given directions (``r2c``, ``c2r``) while ``t`` is in [start, end) (firmware s)."""

    def __init__(self, rate: float, directions: tuple[str, ...], start: float, end: float,
                 seed: int = 1) -> None:
        self.rate, self.directions, self.start, self.end = rate, directions, start, end
        self.rng = random.Random(seed)
        self.flipped = 0

    def __call__(self, direction: str, t: float, data: bytes) -> bytes | None:
        if direction not in self.directions or not self.start <= t < self.end:
            return data
        b = bytearray(data)
        for i in range(len(b)):
            if self.rng.random() < self.rate:
                b[i] ^= 1 << self.rng.randrange(8)
                self.flipped += 1
        return bytes(b)


class Flood:
    """A :class:`Faults` hook: a babbling robot; every packet it sends in [start, end) is
    followed by ``extra`` bytes of noise (headers included)."""

    def __init__(self, extra: int, start: float, end: float, seed: int = 2) -> None:
        self.extra, self.start, self.end = extra, start, end
        self.rng = random.Random(seed)
        self.bytes = 0

    def __call__(self, direction: str, t: float, data: bytes) -> bytes | None:
        if direction != "r2c" or not self.start <= t < self.end:
            return data
        junk = bytearray(self.rng.getrandbits(8) for _ in range(self.extra))
        for i in range(0, len(junk) - 3, 40):
            junk[i:i + 3] = b"\xfa\xfb" + bytes((self.rng.randrange(3, 200),))
        self.bytes += len(junk)
        return data + bytes(junk)


class FaultLink:
    """A Transport around a :class:`SimLink` that samples the robot's true speed at every read
    and plays link-level faults: ``restart_at`` (the firmware reboots: connection state,
    odometry and motion reset, the pose kept) and ``echo`` (every byte written also comes
    back, as from an echoing radio modem)."""

    def __init__(self, harness: Harness) -> None:
        self.h = harness
        self.inner = SimLink(harness.mock, harness.clock)
        self.description = self.inner.description
        self.echo = bytearray()

    def _tick(self) -> None:
        h = self.h
        now = h.clock.now()
        if h.restart_at is not None and not h.restarted and now >= h.restart_at:
            h.restarted = True
            h.mock.new_session()  # a reboot: robot closed, motors off, stopped
        v, w = h.mock.velocity
        if not h.speeds or h.speeds[-1][1:] != (v, w):
            h.speeds.append((now, v, w))

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        self._tick()
        if self.echo:
            out, self.echo = bytes(self.echo[:max_bytes]), self.echo[max_bytes:]
            return out
        if self.h.plug:  # nothing behind the plug: time passes, nothing arrives
            self.h.clock.advance(max(0.0, timeout_s))
            return b""
        # in slices of at most SAMPLE_S, so the speed trace has that resolution
        end = self.h.clock.now() + max(0.0, timeout_s)
        while True:
            left = end - self.h.clock.now()
            data = self.inner.read(max_bytes, max(0.0, min(left, SAMPLE_S)))
            self._tick()
            if data or left <= SAMPLE_S:
                return data

    def write(self, data: bytes) -> None:
        self._tick()
        if self.h.echo or self.h.plug:
            self.echo += data
        if not self.h.plug:
            self.inner.write(data)

    def set_baud(self, baud: int) -> None:
        self.inner.set_baud(baud)

    @property
    def baud(self) -> int:
        return self.inner.baud

    @property
    def is_serial(self) -> bool:
        return self.inner.is_serial

    def close(self) -> None:
        self.inner.close()

    def ground_truth(self) -> dict[str, Any]:
        return self.inner.ground_truth()

    def simulation_info(self) -> dict[str, Any]:
        return self.inner.simulation_info()


@dataclass
class Harness:
    """One mock, one clock, the fault settings the links read."""

    mock: MockRobot
    clock: SimClock
    restart_at: float | None = None
    restarted: bool = False
    echo: bool = False
    plug: bool = False
    """A loopback plug instead of the robot: the client hears only itself."""
    speeds: list[tuple[float, float, float]] = field(default_factory=list)
    """(clock s, v m/s, omega rad/s) whenever the true speed changed."""
    links: int = 0

    def open(self) -> FaultLink:
        self.links += 1
        return FaultLink(self)


@dataclass
class Case:
    """A fault: its name in the table, how to set it up (``setup(harness, t0, t1)`` with the
    fault's firmware start and end times), its length (s; 0 for one that does not end), the
    event that must name it in the log ("" for none), the outcomes it may end with, and whether
    the robot must stop (``must_stop``: a link loss) and within how long after the fault began
    (``stop_within_s``)."""

    name: str
    setup: Callable[[Harness, float, float], None]
    duration_s: float
    event: str
    outcomes: tuple[str, ...]
    slow: bool = False
    goal: str = "8,0"
    stop_within_s: float | None = None
    before_connect: bool = False
    """Set the fault up before the connection (then ``setup`` gets t0 = t1 = 0)."""


@dataclass
class CaseRun:
    """What a case did (times in s of mission time, from the first SIP)."""

    case: Case
    result: RunResult | None
    exit_code: int
    log: Log | None
    harness: Harness
    fault_t: float
    """Mission time the fault started."""
    t_origin: float
    """Clock time (s) the fault's start is counted from (the end of the connection)."""
    error: str | None = None

    @property
    def outcome(self) -> str:
        return self.result.outcome if self.result is not None else "connect"

    def time_to_stop(self) -> float | None:
        """From the fault's start until the robot's true speed first fell below
        :data:`STOPPED_M_S`, if that happened before the fault ended (+ 2 s for the brakes);
        None if the robot did not have to stop (it drove through the fault)."""
        t0 = self.t_origin + self.fault_t
        until = t0 + self.case.duration_s + 2.0 if self.case.duration_s else t0 + 5.0
        if self.log is not None:  # a stop at the goal is the mission's, not the fault's
            goal = [e for e in self.log.events if e["kind"] == "goal_reached" and e.get("final")]
            if goal:
                until = min(until, self.t_origin + goal[0]["t"])
        for t, v, w in self.harness.speeds:
            if t < t0:
                continue
            if t > until:
                return None
            if abs(v) < STOPPED_M_S and abs(w) < 0.05:
                return t - t0
        return None

    def time_to_recover(self) -> float | None:
        """From the fault's end until the loop commanded motion again (a cycle with a non-zero
        command after it), None if it never did (the mission ended)."""
        if self.log is None or not self.case.duration_s:
            return None
        t_end = self.t_origin + self.fault_t + self.case.duration_s  # clock s
        for c in self.log.cycles:
            cmd = c.get("cmd") or [0.0, 0.0]
            if c["clock_t"] >= t_end and (abs(cmd[0]) > 0.0 or abs(cmd[1]) > 0.0):
                return max(0.0, c["clock_t"] - t_end)
        return None

    def time_to_reconnect(self) -> float | None:
        """From the fault's end (its start for one without a length) until the ``reconnected``
        event (negative: it reconnected while the fault went on), None if there was none."""
        if self.log is None:
            return None
        t_end = self.fault_t + self.case.duration_s  # mission s, as the events are
        for e in self.log.events:
            if e["kind"] == "reconnected":
                return e["t"] - t_end
        return None

    def max_pose_slip(self) -> float:
        """The largest difference (m) between how far the logged pose and the true pose moved
        from one cycle to the next: a teleport shows up here, real motion does not."""
        if self.log is None:
            return 0.0
        cs = self.log.cycles
        worst = 0.0
        for a, b in zip(cs, cs[1:], strict=False):
            dp = (b["pose"][0] - a["pose"][0], b["pose"][1] - a["pose"][1])
            dt = (b["true_pose"][0] - a["true_pose"][0], b["true_pose"][1] - a["true_pose"][1])
            worst = max(worst, math.hypot(dp[0] - dt[0], dp[1] - dt[1]))
        return worst


def run_case(case: Case, tmp: Path, *, seed: int = 3) -> CaseRun:
    """Run ``case`` once (simulated time) and read its log back."""
    mission = load_mission("paper", goals=[parse_goal(case.goal)], seed=seed, preset="default",
                           log=str(tmp / f"{_slug(case.name)}.jsonl"))
    faults = Faults(seed=seed)
    mock = MockRobot(mission.world, profile="p2os", seed=seed, faults=faults,
                     start=None, sonar_noise_m=0.01)
    clock = SimClock(mock.now)
    h = Harness(mock, clock)
    # the fault's times in firmware time: the first SIP comes ~0.5 s after the link opens
    if case.before_connect:
        case.setup(h, 0.0, 0.0)
    first = link = h.open()
    try:
        robot = Robot.connect(link, clock=clock, reopen=h.open, handle_sigterm=False,
                              link_timeout_s=2.0)
    except P2dxError as exc:
        return CaseRun(case, None, EXIT_FOR["connect"], None, h, FAULT_AT_S, clock.now(),
                       error=str(exc))
    del first
    t_origin = clock.now()
    t0 = t_origin + FAULT_AT_S
    if not case.before_connect:
        case.setup(h, t0, t0 + case.duration_s)
    writer = TelemetryWriter(Path(mission.log))
    truth, extra = simulation_fields(robot)
    result = run_loop(mission, robot, clock, writer, header_extra=extra, truth=truth)
    # let the mock brake to rest, so the speed trace ends where the robot does
    end = clock.now() + 3.0
    while clock.now() < end:
        clock.advance(0.05)
        mock.advance_to(clock.now())
        v, w = mock.velocity
        if not h.speeds or h.speeds[-1][1:] != (v, w):
            h.speeds.append((clock.now(), v, w))
    log = read_log(mission.log)
    # mission time 0 is the first SIP the loop used (its clock time is in the cycle record)
    fault_t = t0 - (log.cycles[0]["clock_t"] if log.cycles else t_origin)
    return CaseRun(case, result, EXIT_FOR.get(result.outcome, 5), log, h, fault_t, t0 - fault_t)


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name).strip("_")


# ------------------------------------------------------------------ the cases


def _stall(h: Harness, t0: float, t1: float) -> None:
    """Nothing gets through, either way (a radio fade, a cable pulled and put back)."""
    for d in ("r2c", "c2r"):
        h.mock.faults.add("drop", t0, duration_s=t1 - t0, direction=d)


def _drop_r2c(h: Harness, t0: float, t1: float) -> None:
    """The robot's packets are lost, the client's still arrive (a one-way fault)."""
    h.mock.faults.add("drop", t0, duration_s=t1 - t0, direction="r2c")


def _noise(rate: float) -> Callable[[Harness, float, float], None]:
    def setup(h: Harness, t0: float, t1: float) -> None:
        h.mock.faults.hook = ByteNoise(rate, ("r2c", "c2r"), t0, t1)

    return setup


def _restart(h: Harness, t0: float, t1: float) -> None:
    h.restart_at = t0


def _echo(h: Harness, t0: float, t1: float) -> None:
    h.echo = True


def _plug(h: Harness, t0: float, t1: float) -> None:
    h.plug = True


def _flood(h: Harness, t0: float, t1: float) -> None:
    h.mock.faults.hook = Flood(400, t0, t1)


_STALL_OUT = ("goal_reached", "link_lost")
_BRAKE_S = 0.5 / 0.3 + 0.4
"""Braking from the mission's top speed (0.5 m/s) at the mock's deceleration (0.3 m/s²), s."""
_BOTH_WAYS_S = 2.0 + _BRAKE_S
"""Nothing gets through: the firmware watchdog (2 s) stops the robot, then it brakes."""
_ONE_WAY_S = 0.5 + 0.1 + _BRAKE_S
"""The client's commands still arrive: its dead-man (0.5 s after the last SIP's command)."""

def _none(h: Harness, t0: float, t1: float) -> None:
    """No fault: the reference run (no fault event may appear in its log)."""


CASES: tuple[Case, ...] = (
    Case("no fault", _none, 0.0, "", ("goal_reached",)),
    Case("stall 0.3 s", _stall, 0.3, "link_errors", ("goal_reached",)),
    Case("stall 1 s", _stall, 1.0, "deadman", ("goal_reached",)),
    Case("stall 3 s", _stall, 3.0, "link_lost", _STALL_OUT, stop_within_s=_BOTH_WAYS_S),
    Case("stall 10 s", _stall, 10.0, "link_lost", ("link_lost",), stop_within_s=_BOTH_WAYS_S),
    Case("robot->host drop 3 s", _drop_r2c, 3.0, "link_lost", _STALL_OUT,
         stop_within_s=_ONE_WAY_S),
    Case("mock restart", _restart, 0.0, "link_lost", _STALL_OUT, stop_within_s=_BRAKE_S),
    Case("corruption 0.1 % both ways", _noise(0.001), 20.0, "link_errors", ("goal_reached",)),
    Case("corruption 1 % both ways", _noise(0.01), 20.0, "link_errors", ("goal_reached",)),
    Case("corruption 5 % both ways", _noise(0.05), 20.0, "link_errors",
         ("goal_reached", "link_lost", "blind", "timeout"), slow=True),
    Case("loopback plug (only our echo)", _plug, 0.0, "", ("connect",), before_connect=True),
    Case("echoing modem", _echo, 0.0, "link_errors", ("goal_reached",)),
    Case("flooding robot", _flood, 20.0, "link_errors", ("goal_reached",)),
)
"""Every case of the suite (the short form is every case not marked slow)."""
