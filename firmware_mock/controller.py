"""The mock microcontroller: a sans-I/O state machine that speaks the Pioneer bytes.

Feed it the client's bytes with :meth:`MockRobot.receive`, move its clock with
:meth:`MockRobot.advance_to`, and take the bytes its UART has finished sending with
:meth:`MockRobot.read_output`. Nothing here does I/O or reads a clock: endpoints
(:mod:`firmware_mock.endpoints`) and :class:`firmware_mock.simlink.SimLink` drive it.

Firmware time runs in 10 ms ticks: each tick steps the physics; every 4th tick (40 ms) one
transducer of each sonar bank fires; every 10th tick (100 ms) the SIP cycle sends a SIP
while the connection is open. Profiles (:mod:`firmware_mock.profiles`): ``p2os`` (a Pioneer
2 DX running P2OS) and ``mobilesim`` (what MobileSim / AMRISim send); the packets it sends are
built in :mod:`firmware_mock.replies`. See docs/mock.md.

Over 400 lines on purpose: this is one state machine (connection, command handlers, the tick
loop and the watchdog share the same firmware state); splitting the handlers from the loop
would scatter it without making any part simpler.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from firmware_mock import replies
from firmware_mock.link import Faults, Uart
from firmware_mock.physics import Drive, MotionLimits, OdometryNoise, odometry_error
from firmware_mock.plain_ticks import plain, run_plain_ticks
from firmware_mock.profiles import PROFILES, Profile, get_profile
from firmware_mock.sonar import SONAR_PERIOD_S, SonarRing
from firmware_mock.world import Pose, World, load_world
from p2dx.conventions import FIRMWARE_WATCHDOG_S
from p2dx.convert import deg_to_rad, mm_to_m
from p2dx.footprint import footprint
from p2dx.params import ModelParams, params_for_subclass
from p2dx.protocol.commands import BAUD_BY_CODE, Cmd, CommandPacket, parse_command
from p2dx.protocol.framer import Framer
from p2dx.protocol.frozen import frozen_builder
from p2dx.protocol.packet import frame
from p2dx.protocol.sip import (
    Sip,
    encode_identity,
)

TICK_S = 0.010
_TICKS_PER_SIP = 10
_TICKS_PER_SONAR = round(SONAR_PERIOD_S / TICK_S)

_ACCEPTED_NOOP = {
    Cmd.SAY, Cmd.BATTERYINFO, Cmd.GRIPPER, Cmd.ADSEL, Cmd.GRIPPERVAL,
    Cmd.GRIPREQUEST, Cmd.PTUPOS, Cmd.TTY2, Cmd.GETAUX, Cmd.TCM2, Cmd.DOCK, Cmd.JOYDRIVE,
    Cmd.JOYINFO, Cmd.GYRO, Cmd.SOUNDTOG, Cmd.ESTALL, Cmd.SETRVDIR,
}


@dataclass
class Counters:
    """What the firmware saw and did, for tests and logs."""

    bad_packets: int = 0
    """Checksum errors and impossible counts in the client's stream."""
    garbage_bytes: int = 0
    """Bytes outside any valid packet (the WMS2 preamble, line noise, corrupt packets)."""
    unknown_commands: int = 0
    bad_arguments: int = 0
    ignored_not_open: int = 0
    """Valid packets that mean nothing before the connection is open."""
    sync_out_of_order: int = 0
    """SYNC1 / SYNC2 not preceded by SYNC0 / SYNC1 (p2os profile: ignored, sequence reset)."""
    commands: int = 0
    sips_sent: int = 0
    tx_dropped: int = 0
    """Packets dropped because the UART buffer was full (baud budget)."""
    watchdog_trips: int = 0
    watchdog_warnings: int = 0
    collisions: int = 0


@dataclass(frozen=True, slots=True)
class LoggedCommand:
    """One command the firmware acted on: time (s), number, name and parsed argument."""

    t: float
    cmd: int
    name: str
    value: int | None
    data: bytes | None


_logged = frozen_builder(LoggedCommand)  # a LoggedCommand from all five fields


@dataclass
class _Requests:
    encoder: int = 0
    io: int = 0
    simstat: bool = False
    pending: list[bytes] = field(default_factory=list)


def _world_noise(world: World | None) -> OdometryNoise:
    """The world file's odometry error model, or none."""
    if world is None or not world.odometry_error:
        return OdometryNoise()
    return odometry_error(world.odometry_error)


class MockRobot:
    """A software Pioneer microcontroller in a simulated world.

    Args:
        world: a :class:`World`, a built-in world name / file path, or None (empty).
        profile: ``p2os`` (default) or ``mobilesim``.
        seed: seeds odometry and sonar noise (only used when noise is on).
        name, robot_class, subclass: the SYNC2 identity (defaults per profile: p2os
            ``navfusion-mock`` / ``Pioneer`` / ``p2dx``; mobilesim ``MobileSim`` / ``Pioneer`` /
            ``p3dx``). The subclass also selects the model parameters (conversion factors,
            sonar poses, radius).
        start: true start pose (default: the world's start).
        baud: initial HOST-port baud (bits/s); ``paced`` False sends output unpaced (TCP).
        limits: firmware motion limits (CONFIG values); defaults in docs/mock.md.
        odometry_noise: odometry error model (default: the world's ``odometry_error``, else off).
        sonar_noise_m, sonar_dropout: sonar noise (off by default).
        faults: fault injection (see :class:`firmware_mock.link.Faults`).
        watchdog_s: firmware watchdog (s).
        battery_v: reported battery voltage (V).
        t0: initial firmware time (s).
    """

    def __init__(
        self,
        world: World | str | None = None,
        profile: str | Profile = "p2os",
        *,
        seed: int | None = None,
        name: str | None = None,
        robot_class: str = "Pioneer",
        subclass: str | None = None,
        start: Pose | None = None,
        baud: int = 9600,
        paced: bool = True,
        limits: MotionLimits | None = None,
        odometry_noise: OdometryNoise | None = None,
        sonar_noise_m: float = 0.0,
        sonar_dropout: float = 0.0,
        faults: Faults | None = None,
        watchdog_s: float = FIRMWARE_WATCHDOG_S,
        battery_v: float = 13.0,
        t0: float = 0.0,
    ) -> None:
        self.profile = get_profile(profile)
        self.world = world if isinstance(world, World) or world is None else load_world(world)
        self.name = name if name is not None else self.profile.robot_name
        self.robot_class = robot_class
        self.subclass = subclass if subclass is not None else self.profile.subclass
        self.params: ModelParams = params_for_subclass(self.subclass)
        self.limits = limits if limits is not None else MotionLimits()
        self.watchdog_s = watchdog_s
        self.battery_v = battery_v
        self.faults = faults if faults is not None else Faults()
        self.seed = seed
        self.drive = Drive(
            world=self.world,
            footprint=footprint(self.params),
            track_mm=2.0 / self.params.diff_conv_factor,
            start=start if start is not None else (self.world.start if self.world else Pose()),
            limits=self.limits,
            noise=odometry_noise if odometry_noise is not None else _world_noise(self.world),
            seed=seed,
        )
        self.sonar = SonarRing(
            self.params.sonar_poses, noise_sigma_m=sonar_noise_m, dropout=sonar_dropout,
            seed=None if seed is None else seed + 1,
        )
        self._banks = self.sonar.banks()
        self._ring_fires = not self.profile.all_sonar_each_cycle and self.sonar.count > 0
        self._ring = tuple(range(self.sonar.count))
        self._set_polling(self._banks)
        self.paced = paced
        self.uart = Uart(baud if paced else 0)
        self.baud = baud
        """The HOST-port baud the firmware expects (bits/s), also when unpaced."""
        self.power_on_baud = baud
        """The rate a new session starts at (bits/s), where CLOSE ends the session."""
        self.framer = Framer(stale_after_s=0.5)
        self.counters = Counters()
        self.commands: deque[LoggedCommand] = deque(maxlen=10000)
        self._tick = 0
        self._t0 = float(t0)
        self._delayed: list[tuple[float, int, bytes]] = []
        self._seq = 0
        self.link_down = False
        """Set when a ``disconnect`` fault fires; endpoints then drop the client."""
        self.session_ended = False
        """Set when a mobilesim CLOSE ends the session; endpoints close the connection."""
        self.peripherals: list[Any] = []
        """Devices on the robot's own clock (e.g. :class:`firmware_mock.can_board.SimCanBoard`):
        each tick calls ``p.tick(t, x, y, theta)`` with the time (s) and the true pose."""
        self._reset_connection()

    # ------------------------------------------------------------------ state
    def _reset_connection(self) -> None:
        self.state = "wait"  # wait | ready (after SYNC2) | open
        self._sync_step = 0  # syncs answered in order so far (see _sync_in_order)
        self.motors_enabled = False
        self.sonar_on = True
        self.watchdog_tripped = False
        self._watch_warned = False
        self._last_cmd_t = self.now
        self._fired: list[tuple[tuple[int, ...], float, float, float]] = []
        """Transducers fired since the last SIP, grouped by firing: (numbers, x, y, th)."""
        self._slot = 0
        self._set_polling(self._banks)
        self._req = _Requests()
        self.digout = self.profile.digout
        self.bumpstall = 0
        self.estopped = False
        self.drive.stop()

    @property
    def now(self) -> float:
        """Firmware time (s)."""
        return self._t0 + self._tick * TICK_S

    @property
    def compiled(self) -> bool:
        """Run the compiled kernels (numba, the ``fast`` extra): the sonar cast
        (:attr:`SonarRing.compiled`), the plain ticks (:mod:`firmware_mock.ticks_compiled`)
        and the drive's collision test (:attr:`Drive.compiled`); the same bytes either way
        but for the sonar's last-bit differences (firmware_mock/sonar_compiled.py). The
        simulator switches them from ``navfusion.kernels.use_compiled``."""
        return self.sonar.compiled

    @compiled.setter
    def compiled(self, on: bool) -> None:
        self.sonar.compiled = on
        self.drive.compiled = on

    @property
    def is_open(self) -> bool:
        """True between OPEN and CLOSE (SIPs are being sent)."""
        return self.state == "open"

    @property
    def true_pose(self) -> Pose:
        """The robot's real pose in the world (m, rad)."""
        d = self.drive
        return Pose(d.x, d.y, d.theta)

    @property
    def odometry(self) -> Pose:
        """The firmware's dead-reckoned pose since OPEN / SETO (m, rad)."""
        d = self.drive
        return Pose(mm_to_m(d.odo_x), mm_to_m(d.odo_y), d.odo_th)

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """Current (left, right) wheel speeds (m/s)."""
        left, right = self.drive.wheel_speeds
        return mm_to_m(left), mm_to_m(right)

    @property
    def velocity(self) -> tuple[float, float]:
        """Current (v m/s, omega rad/s)."""
        return mm_to_m(self.drive.v), deg_to_rad(self.drive.w)

    @property
    def stalled(self) -> bool:
        """True while a wheel is stalled (pushing into an obstacle)."""
        return self.drive.stall_left or self.drive.stall_right

    def new_session(self) -> None:
        """Start over as for a new connection (mobilesim: each TCP client is one session)."""
        self.uart.discard(self.now)  # bytes meant for the old socket never reach the new one
        self._reset_connection()
        self.session_ended = False
        self.new_parser()

    def new_parser(self) -> None:
        """Forget the partial packet the last client left in the command parser.

        A new connection (a TCP client, a pty reopened after a silence) starts its byte stream
        afresh; without this a client that left ``FA FB`` pairs behind would hold the next
        client's handshake inside a bogus 250-byte candidate for many stale-partial timeouts.
        The robot's state (open, pose) is kept, as a serial-to-TCP bridge keeps it."""
        self.framer = Framer(stale_after_s=0.5)

    # ------------------------------------------------------------------ input
    def receive(self, data: bytes) -> None:
        """Bytes from the client, arriving at the current firmware time."""
        if not data:
            return
        f = self.faults
        if f.faults or f.hook is not None:
            data2, _ = f.apply("c2r", self.now, bytes(data))
            if data2 is None:
                return
        else:
            data2 = data  # nothing to inject: what apply() would return
        st = self.framer.stats
        b0, c0 = st.garbage_bytes, st.checksum_errors + st.bad_counts
        pkts = self.framer.feed(data2, self.now)
        self.counters.garbage_bytes += st.garbage_bytes - b0
        self.counters.bad_packets += st.checksum_errors + st.bad_counts - c0
        for p in pkts:
            self._handle(parse_command(p))

    def _log(self, cp: CommandPacket) -> None:
        self.commands.append(_logged(self.now, cp.cmd, cp.name, cp.value, cp.data))

    def _handle(self, cp: CommandPacket) -> None:
        c = cp.cmd
        bare = cp.arg_type is None
        if self.state != "open":
            if c in (0, 1, 2) and bare:
                if c == 1 and self.state == "ready":
                    self._log(cp)
                    self._open()
                elif self.profile.strict_sync and not self._sync_in_order(c):
                    # P2OS profile: SYNC0 -> SYNC1 -> SYNC2 (a repeat of the last one is
                    # answered again); anything else is ignored and the sequence starts over
                    self.counters.sync_out_of_order += 1
                    self.state = "wait"
                    self._sync_step = 0
                else:
                    self._log(cp)
                    if c == 2:
                        self._emit(encode_identity(self.name, self.robot_class, self.subclass))
                        self.state = "ready"
                    else:
                        self._emit(frame(bytes((c,))))  # echo SYNC0 / SYNC1
                        self.state = "wait"
                    self._sync_step = c + 1
            elif c == Cmd.OPEN:  # OPEN with an argument (ARIA's "dislodge", or after SYNC2)
                self._log(cp)
                self._open()
            elif c == Cmd.CLOSE:
                self._log(cp)  # CLOSE int 1 to a closed robot: nothing to do
            else:
                self.counters.ignored_not_open += 1
            return
        self.counters.commands += 1
        self._last_cmd_t = self.now
        if self.watchdog_tripped:
            self.watchdog_tripped = False
        self._watch_warned = False
        handler = _HANDLERS.get(c)
        if handler is None:
            if c in _ACCEPTED_NOOP:
                self._log(cp)
            else:
                self.counters.unknown_commands += 1
            return
        if cp.problem is not None and c != Cmd.SIM_SET_POSE:  # its type byte is ignored
            self.counters.bad_arguments += 1
        self._log(cp)
        handler(self, cp)

    def _sync_in_order(self, c: int) -> bool:
        """True if bare command ``c`` (0, 1, 2) is the next sync or a repeat of the last one.

        ``_sync_step``: 0 nothing yet, 1 after SYNC0, 2 after SYNC1, 3 after SYNC2. SYNC0
        always (re)starts the sequence; SYNC1 needs SYNC0 before; SYNC2 needs SYNC1.
        """
        return c == 0 or self._sync_step in (c, c + 1)

    def _open(self) -> None:
        self.state = "open"
        self.motors_enabled = False
        self.sonar_on = True
        self._last_cmd_t = self.now
        self.watchdog_tripped = False
        self.drive.stop()
        self.drive.v = self.drive.w = 0.0
        self.drive.reset_odometry()
        self._fired = []

    def _close(self) -> None:
        self.drive.stop()
        self.drive.v = self.drive.w = 0.0
        self._reset_connection()
        if self.profile.close_ends_session:
            self.session_ended = True
            # a new session starts afresh, at the power-on rate: else after one autobaud
            # client (HOSTBAUD 2) every later one, syncing at 9600, met silence on a pty.
            # P2OS keeps its state across connections, HOSTBAUD included (tests/robot)
            if self.baud != self.power_on_baud:
                self.baud = self.power_on_baud
                if self.paced:
                    self.uart.set_baud(self.baud, self.now)

    # ------------------------------------------------------------------ commands
    def _arg(self, cp: CommandPacket, default: int | None = None) -> int | None:
        return cp.value if cp.value is not None else default

    def _c_pulse(self, cp: CommandPacket) -> None:
        pass

    def _c_close(self, cp: CommandPacket) -> None:
        self._close()

    def _c_enable(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is None:
            return
        self.motors_enabled = v != 0
        self.estopped = False
        self.drive.stop()

    def _c_seta(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is None or v == 0:
            return
        lim = self.limits
        if v > 0:
            lim.trans_accel = min(v, lim.trans_acc_top)
        else:
            lim.trans_decel = min(-v, lim.trans_acc_top)

    def _c_setra(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is None or v == 0:
            return
        lim = self.limits
        if v > 0:
            lim.rot_accel = min(v, lim.rot_acc_top)
        else:
            lim.rot_decel = min(-v, lim.rot_acc_top)

    def _c_setv(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is not None and v >= 0:
            self.limits.trans_vel_max = min(v, self.limits.trans_vel_top)

    def _c_setrv(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is not None and v >= 0:
            self.limits.rot_vel_max = min(v, self.limits.rot_vel_top)

    def _c_seto(self, cp: CommandPacket) -> None:
        self.drive.reset_odometry()
        pose = cp.pose_args if self.profile.seto_with_pose else None
        if pose is None:
            return  # P2OS: SETO has no argument (p2os sends a bare 07 3B); origin (0, 0, 0)
        x, y, th = pose  # MobileSim form: x, y (mm), th (deg)
        d = self.drive
        d.odo_x, d.odo_y = float(x), float(y)
        d.odo_th = math.remainder(math.radians(th), math.tau)

    def _c_polling(self, cp: CommandPacket) -> None:
        if self.profile.all_sonar_each_cycle:
            return  # MobileSim ignores POLLING
        seq = cp.data
        if cp.problem is not None or seq is None:
            return
        if not seq:
            self._set_polling(self._banks)  # empty sequence: back to the default order
        elif any(b >= self.sonar.count for b in seq):
            self.counters.bad_arguments += 1
        else:
            # sonar numbers 0-based, as in the SIP (the base is unverified, see docs/mock.md);
            # each bank keeps firing at once with the other, in the order the sequence gives
            self._set_polling(
                tuple(tuple(n for n in seq if n in bank) for bank in self._banks)
            )
        self._slot = 0

    def _set_polling(self, seqs: tuple[tuple[int, ...], ...]) -> None:
        """Firing order: per bank, the transducers in order; one of each bank per 40 ms slot."""
        seqs = tuple(q for q in seqs if q)
        self.polling = seqs
        """The ring's firing sequence per bank (sonar numbers, 0-based)."""
        n = math.lcm(*(len(q) for q in seqs)) if seqs else 0
        self._slots = [tuple(q[k % len(q)] for q in seqs) for k in range(n)]

    def _motion_ok(self) -> bool:
        return self.motors_enabled

    def _c_vel(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is not None and self._motion_ok():
            self.drive.set_vel(v)

    def _c_rvel(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is not None and self._motion_ok():
            self.drive.set_rvel(v)

    def _c_move(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is not None and self._motion_ok():
            self.drive.set_move(v)

    def _c_head(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is not None and self._motion_ok():
            self.drive.set_head(v)

    def _c_dhead(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is not None and self._motion_ok():
            self.drive.set_dhead(v)

    def _c_dchead(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is None or not self._motion_ok():
            return
        d = self.drive
        base = d.head_target if d.rot_mode == "head" else math.degrees(d.odo_th)
        d.set_head(base + v)

    def _c_vel2(self, cp: CommandPacket) -> None:
        hl = cp.high_low
        if hl is None or not self._motion_ok():
            return
        left, right = hl
        k = self.params.vel2_divisor
        self.drive.set_wheels(left * k, right * k)

    def _c_stop(self, cp: CommandPacket) -> None:
        self.drive.stop()

    def _c_estop(self, cp: CommandPacket) -> None:
        self.drive.estop()
        self.estopped = True

    def _c_sonar(self, cp: CommandPacket) -> None:
        v = self._arg(cp, 1)
        self.sonar_on = v != 0
        if not self.sonar_on:
            self._fired = []

    def _c_digout(self, cp: CommandPacket) -> None:
        r = cp.raw16
        if r is None:
            return
        mask, val = r >> 8, r & 0xFF
        self.digout = (self.digout & ~mask & 0xFF) | (val & mask)

    def _c_sim_stat(self, cp: CommandPacket) -> None:
        if not self.profile.sim_commands:
            self.counters.unknown_commands += 1
            return
        v = self._arg(cp, 0)  # AMRISim reads a missing argument as 0: stop
        if v == 1:
            self._emit(replies.simstat_packet(self))
        elif v in (0, 2):
            self._req.simstat = v == 2
        else:
            self.counters.bad_arguments += 1

    def _c_sim_set_pose(self, cp: CommandPacket) -> None:
        if not self.profile.sim_commands:
            self.counters.unknown_commands += 1
            return
        pose = cp.sim_pose_args
        if pose is None:
            self.counters.bad_arguments += 1
            return
        x, y, th = pose
        self.drive.place(Pose(x / 1000.0, y / 1000.0, math.radians(th)))

    def _c_sim_reset(self, cp: CommandPacket) -> None:
        if not self.profile.sim_commands:
            self.counters.unknown_commands += 1
            return
        self.drive.reset_odometry()
        self.drive.place(self.drive.start)

    def _c_config(self, cp: CommandPacket) -> None:
        self._emit(self.config_packet())

    def _c_encoder(self, cp: CommandPacket) -> None:
        v = self._arg(cp, 1)
        self._req.encoder = v if v >= 2 else 0
        if v == 1:
            self._emit(replies.encoder_packet(self))

    def _c_ioreq(self, cp: CommandPacket) -> None:
        v = self._arg(cp, 1)
        self._req.io = v if v >= 2 else 0
        if v == 1:
            self._emit(replies.io_packet(self))

    def _c_bumpstall(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is not None:
            self.bumpstall = v

    def _c_hostbaud(self, cp: CommandPacket) -> None:
        v = self._arg(cp)
        if v is None or v not in BAUD_BY_CODE:
            self.counters.bad_arguments += 1
            return
        self.baud = BAUD_BY_CODE[v]
        if self.paced:
            self.uart.set_baud(self.baud, self.now)

    # ------------------------------------------------------------------ packets out
    def config_packet(self) -> bytes:
        """The CONFIG (0x20) reply as a wire packet."""
        return replies.config_packet(self)

    def sip(self, sonar: tuple[tuple[int, int], ...] = ()) -> Sip:
        """The SIP the firmware would send now with these (number, raw range) sonar readings
        (without consuming any)."""
        return replies.build_sip(self, sonar)

    def sip_packet(self, sonar: tuple[tuple[int, int], ...] = ()) -> bytes:
        """``encode_sip(self.sip(sonar))``, byte for byte, without the dataclass (fast path)."""
        return replies.sip_packet(self, sonar)

    def _emit(self, packet: bytes) -> None:
        now = self.now
        f = self.faults
        if f.faults or f.hook is not None:
            data, delay = f.apply("r2c", now, packet)
            if data is None:
                return
            if delay > 0:
                self._seq += 1
                heapq.heappush(self._delayed, (now + delay, self._seq, data))
                return
        else:
            data = packet  # nothing to inject: what apply() would return (as in receive)
        if not self.uart.write(data, now):
            self.counters.tx_dropped += 1

    # ------------------------------------------------------------------ time
    fast_ticks = True
    """Run the common ticks in :func:`firmware_mock.plain_ticks.run_plain_ticks` (the same
    floats and bytes as the general path; False forces the general path, for tests)."""

    def advance_to(self, t_s: float) -> None:
        """Run the firmware up to time ``t_s`` (s): physics, sonar, SIP cycle, watchdog."""
        n = math.floor((t_s - self._t0) / TICK_S + 1e-9)  # an int (t_s is a float)
        while self._tick < n:
            if plain(self):
                run_plain_ticks(self, n, TICK_S, _TICKS_PER_SONAR, _TICKS_PER_SIP)
                if self._tick >= n:
                    return
            self._tick += 1
            self._run_tick()

    def _run_tick(self) -> None:
        tick = self._tick
        t = self._t0 + tick * TICK_S  # self.now
        if self._delayed:
            while self._delayed and self._delayed[0][0] <= t:
                _, _, data = heapq.heappop(self._delayed)
                if not self.uart.write(data, t):
                    self.counters.tx_dropped += 1
        if self.faults.faults and self.faults.disconnect_due(t):
            self.link_down = True
        d = self.drive
        if self.state == "open":
            if t - self._last_cmd_t > self.watchdog_s:
                if self.profile.watchdog_stops:
                    if not self.watchdog_tripped:
                        self.watchdog_tripped = True
                        self.counters.watchdog_trips += 1
                elif not self._watch_warned:
                    self._watch_warned = True
                    self.counters.watchdog_warnings += 1
            c0 = d.collisions
            d.step(TICK_S, self.motors_enabled and not self.estopped, self.watchdog_tripped)
            if d.collisions != c0:
                self.counters.collisions += d.collisions - c0
            if self.sonar_on and tick % _TICKS_PER_SONAR == 0 and self._ring_fires and self._slots:
                k = self._slot
                self._slot += 1
                self._fired.append((self._slots[k % len(self._slots)], d.x, d.y, d.theta))
            if tick % _TICKS_PER_SIP == 0:
                self._sip_cycle()
        elif d.v != 0.0 or d.w != 0.0:  # d.moving
            d.step(TICK_S, False)
        for p in self.peripherals:
            p.tick(t, d.x, d.y, d.theta)

    def _sip_cycle(self) -> None:
        d = self.drive
        if not self.sonar_on:
            firings: list[tuple[tuple[int, ...], float, float, float]] = []
        elif self.profile.all_sonar_each_cycle:
            firings = [(self._ring, d.x, d.y, d.theta)]
        else:
            firings, self._fired = self._fired, []
        readings: tuple[tuple[int, int], ...] = ()
        if firings:
            # raw units: round(m * 1000 / RangeConvFactor), half to even
            raw = self.sonar.raw_ranges(self.world, firings, self.params.range_conv_factor)
            nums = [n for f in firings for n in f[0]]
            readings = tuple(zip(nums, raw, strict=True))
        if self._req.simstat:  # before the SIP, as AMRISim sends it
            self._emit(replies.simstat_packet(self))
        self._emit(replies.sip_packet(self, readings))
        self.counters.sips_sent += 1
        if self._req.encoder:
            self._emit(replies.encoder_packet(self))
        if self._req.io:
            self._emit(replies.io_packet(self))

    # ------------------------------------------------------------------ output
    def read_output(self, t_s: float | None = None) -> bytes:
        """Bytes the UART has finished transmitting by the current firmware time.

        ``t_s`` (s): read at this time instead, if later (a link whose clock runs between
        firmware ticks: the UART transmits continuously, the firmware acts on ticks).
        """
        now = self.now
        return self.uart.pump(now if t_s is None or t_s < now else t_s)

    @property
    def output_queued(self) -> int:
        """Bytes waiting in the UART (not yet transmitted)."""
        return self.uart.queued

    def next_output_time(self, nbytes: int = 1) -> float:
        """Earliest firmware time at which ``nbytes`` more output bytes can be read.

        Without queued bytes this is the next tick that may produce output (the next SIP
        cycle when open, a delayed packet, or +inf when the robot is waiting and silent).
        """
        if self.uart.queued:
            return max(self.now, self.uart.last_t + self.uart.time_until(nbytes))
        cands = []
        if self.state == "open":
            nxt = (self._tick // _TICKS_PER_SIP + 1) * _TICKS_PER_SIP
            cands.append(self._t0 + nxt * TICK_S)
        if self._delayed:
            cands.append(self._delayed[0][0])
        if self.faults.faults:
            cands.append(self.now + TICK_S)
        return min(cands) if cands else math.inf


_HANDLERS = {
    Cmd.PULSE: MockRobot._c_pulse,
    Cmd.OPEN: MockRobot._c_pulse,
    Cmd.CLOSE: MockRobot._c_close,
    Cmd.ENABLE: MockRobot._c_enable,
    Cmd.SETA: MockRobot._c_seta,
    Cmd.SETV: MockRobot._c_setv,
    Cmd.SETO: MockRobot._c_seto,
    Cmd.POLLING: MockRobot._c_polling,
    Cmd.MOVE: MockRobot._c_move,
    Cmd.ROTATE: MockRobot._c_rvel,
    Cmd.SETRV: MockRobot._c_setrv,
    Cmd.VEL: MockRobot._c_vel,
    Cmd.HEAD: MockRobot._c_head,
    Cmd.DHEAD: MockRobot._c_dhead,
    Cmd.RVEL: MockRobot._c_rvel,
    Cmd.DCHEAD: MockRobot._c_dchead,
    Cmd.SETRA: MockRobot._c_setra,
    Cmd.SONAR: MockRobot._c_sonar,
    Cmd.STOP: MockRobot._c_stop,
    Cmd.ESTOP: MockRobot._c_estop,
    Cmd.DIGOUT: MockRobot._c_digout,
    Cmd.VEL2: MockRobot._c_vel2,
    Cmd.CONFIG: MockRobot._c_config,
    Cmd.ENCODER: MockRobot._c_encoder,
    Cmd.IOREQUEST: MockRobot._c_ioreq,
    Cmd.BUMPSTALL: MockRobot._c_bumpstall,
    Cmd.HOSTBAUD: MockRobot._c_hostbaud,
    Cmd.SIM_STAT: MockRobot._c_sim_stat,
    Cmd.SIM_SET_POSE: MockRobot._c_sim_set_pose,
    Cmd.SIM_RESET: MockRobot._c_sim_reset,
}


__all__ = ["PROFILES", "TICK_S", "Counters", "LoggedCommand", "MockRobot", "Profile"]
