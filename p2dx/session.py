"""The sans-I/O session core: packets in, state out; commands in SI, bytes out; timers.

No threads, no transport and no clock of its own: the :class:`~p2dx.robot.Robot` pumps bytes
through :meth:`Session.on_packets`, calls :meth:`Session.tick` with the time, and writes
whatever :meth:`Session.take_outbox` returns. The same code runs under the real-time reader
thread and the single-threaded simulated-time pump.

Units: every public argument is SI (m, s, rad, m/s, rad/s, m/s², rad/s²); conversion to the
robot's mm, deg and VEL2 units happens here and nowhere else on the command path.

Over 400 lines on purpose: the held command, the dead-man, the keep-alive and the limits are
one state machine whose every command checks and changes the same fields; split, each part
would need the others' internals (the counters and events it reports, ``Event`` and
``LinkStats``, are the first ~100 lines).
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, fields

from p2dx.conventions import wrap_angle
from p2dx.convert import SipConverter, config_value_si, simstat_si, sip_cycle_s, watchdog_s
from p2dx.errors import CommandError
from p2dx.params import ModelParams
from p2dx.protocol.commands import INT_MAX, Cmd, encode_command, encode_vel2
from p2dx.protocol.packet import Packet
from p2dx.protocol.simstat import SIMSTAT_TYPE, decode_simstat
from p2dx.protocol.sip import SIP_TYPES, Config, Identity, decode_config, decode_sip
from p2dx.state import RobotState

log = logging.getLogger("p2dx.session")

PULSE = encode_command(Cmd.PULSE)
_UNSET = object()
"""No CONFIG looked at yet (``None`` is a CONFIG state: not received)."""


@dataclass(frozen=True, slots=True)
class Event:
    """Something the session noticed: ``kind`` is one of ``connected``, ``model_fallback``,
    ``link_lost``, ``reconnecting``, ``reconnected``, ``reconnect_failed``, ``deadman``,
    ``watchdog``, ``callback_stalled``, ``closed``; ``t`` the clock time (s); ``detail`` a
    sentence for logs."""

    kind: str
    t: float
    detail: str = ""


@dataclass
class LinkStats:
    """Counters of one Robot (cumulative across reconnects)."""

    sips: int = 0
    sips_missed: int = 0
    """SIP cycles with no SIP (estimated from arrival gaps > 1.5 cycles)."""
    checksum_errors: int = 0
    garbage_bytes: int = 0
    stale_partials: int = 0
    other_packets: int = 0
    bytes_in: int = 0
    bytes_out: int = 0
    commands_sent: int = 0
    link_use_in: float = 0.0
    """Fraction of the baud's budget (baud/10 bytes/s) used robot→host over the last second."""
    link_use_out: float = 0.0
    reconnects: int = 0
    deadman_stops: int = 0
    watchdog_gaps: int = 0
    callback_errors: int = 0
    """Exceptions raised by ``on_sip`` / ``on_event`` callbacks (logged, never fatal)."""
    callback_sips_dropped: int = 0
    """SIPs decoded but never given to the ``on_sip`` callbacks because they fell behind
    (the bounded queue drops its oldest SIP; ``wait_sip``, stats and timers still saw it)."""
    callback_events_dropped: int = 0
    """Events not given to ``on_event`` callbacks that fell behind (still in ``Robot.events``)."""
    callback_stalls: int = 0
    """Callback runs that took longer than the stall threshold (``callback_stalled`` events)."""

    def as_dict(self) -> dict[str, float]:
        """The counters as a plain dict (JSON), in field order: ``dataclasses.asdict`` for
        counters that are all numbers, without its recursive copy (the link watch asks for
        it every control cycle)."""
        return {name: getattr(self, name) for name in _LINK_STATS_FIELDS}


_LINK_STATS_FIELDS = tuple(f.name for f in fields(LinkStats))


class _Rate:
    """Bytes per second over a sliding window."""

    def __init__(self, window_s: float = 1.0) -> None:
        self.window_s = window_s
        self._q: deque[tuple[float, int]] = deque()
        self._sum = 0

    def add(self, t: float, n: int) -> None:
        if not n:
            return  # nothing to count (an empty read): rate() trims before it sums
        self._q.append((t, n))
        self._sum += n
        self.trim(t)

    def trim(self, t: float) -> None:
        while self._q and self._q[0][0] < t - self.window_s:
            self._sum -= self._q.popleft()[1]

    def rate(self, t: float) -> float:
        self.trim(t)
        return self._sum / self.window_s


MOTION_V_M_S = 0.01
"""|v| above this (m/s) in a SIP counts as the robot moving (dead-man, position commands)."""
MOTION_OMEGA_RAD_S = 0.02
"""|ω| above this (rad/s) in a SIP counts as the robot moving."""


def _shows_motion(st: RobotState) -> bool:
    return abs(st.v) > MOTION_V_M_S or abs(st.omega) > MOTION_OMEGA_RAD_S


def _finite(name: str, v: float) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise CommandError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(f):
        raise CommandError(f"{name} must be finite, got {v!r}")
    return f


class Session:
    """State and command logic of one open connection (sans-I/O).

    Args:
        identity, params, config: from the handshake.
        now: the time (s) the connection opened.
        baud: line speed (bits/s; 0 for TCP), for the link-use figure.
        deadman_s: the dead-man period (s; None disables): VEL 0 + RVEL 0 when a held
            velocity was not renewed (:meth:`velocity` / :meth:`keepalive`) for this long, or
            when the application made no call at all (:meth:`touch`) for this long while a
            position command (MOVE, HEAD, DHEAD) runs or the SIPs show the robot moving.
        link_timeout_s: declare the link lost after this long without a SIP.
        keepalive_s: send PULSE when nothing was sent for this long.
        refresh_s: re-send the current VEL/RVEL (or VEL2) this often, as ARIA does.
        vel2: drive with VEL2 (wheel speeds) instead of VEL + RVEL.
    """

    def __init__(
        self,
        identity: Identity,
        params: ModelParams,
        config: Config | None,
        now: float,
        *,
        baud: int = 9600,
        deadman_s: float | None = 0.5,
        link_timeout_s: float = 2.0,
        keepalive_s: float = 0.5,
        refresh_s: float = 0.5,
        vel2: bool = False,
        stats: LinkStats | None = None,
    ) -> None:
        self.identity = identity
        self.params = params
        self.config = config
        self.baud = baud
        self.deadman_s = deadman_s
        self.link_timeout_s = link_timeout_s
        self.keepalive_s = keepalive_s
        self.refresh_s = refresh_s
        self.vel2 = vel2
        self.stats = stats if stats is not None else LinkStats()
        self.converter = SipConverter(params)
        self.state: RobotState | None = None
        self.sim_truth: dict | None = None
        """The last SIMSTAT (simulators only) in SI, with its clock time ``t``; see
        :func:`p2dx.convert.simstat_si`."""
        self.link_up = True
        self.motors_requested = False
        """True after enable_motors() (False after connect, reconnect and disable)."""
        self.last_sip_t = now
        self._outbox: list[bytes] = []
        self._trans: int | None = None  # VEL mm/s being held (refreshed)
        self._rot: int | None = None  # RVEL deg/s being held
        self._wheels: tuple[int, int] | None = None  # VEL2 units being held
        self._last_app_cmd = now
        """Last velocity()/stop()/keepalive(): renews a held velocity."""
        self._last_app_call = now
        """Last application call of any kind (touch())."""
        self._position_active = False
        """A MOVE/HEAD/DHEAD was sent and has not visibly finished."""
        self._position_seen_motion = False
        self._deadman_latched = False
        """The dead-man fired; it stays quiet until the application calls again."""
        self._last_motion_tx = now
        self._watchdog_flag = False
        self._rx = _Rate()
        self._tx = _Rate()
        self.user_max_v: float | None = None
        self.user_max_w: float | None = None

    # ------------------------------------------------------------------ limits (SI)
    _cfg_key: object = _UNSET
    _cfg_values: tuple[float, float, float | None, float | None]

    def _cfg(self) -> tuple[float, float, float | None, float | None]:
        """(SIP cycle s, watchdog s, TRANSVELTOP m/s, ROTVELTOP rad/s) of :attr:`config`,
        worked out again only when ``config`` is another object (a Config is frozen): the
        pump asks for the watchdog and every SIP for the cycle, every velocity for both tops."""
        c = self.config
        if c is not self._cfg_key:
            self._cfg_values = (sip_cycle_s(c), watchdog_s(c), config_value_si(c, "trans_vel_top"),
                                config_value_si(c, "rot_vel_top"))
            self._cfg_key = c  # kept alive with the values: no other object can take its id
        return self._cfg_values

    @property
    def sip_cycle_s(self) -> float:
        """SIP period (s), from CONFIG when known."""
        return self._cfg()[0]

    @property
    def watchdog_s(self) -> float:
        """Firmware watchdog (s), from CONFIG when known (2 s default)."""
        return self._cfg()[1]

    def max_speed(self) -> tuple[float, str]:
        """Translational limit (m/s) and where it comes from."""
        lim, src = self.params.max_velocity_m_s, f"{self.params.name} MaxVelocity"
        top = self._cfg()[2]
        if top is not None and top < lim:
            lim, src = top, "the robot's CONFIG TRANSVELTOP"
        if self.user_max_v is not None and self.user_max_v < lim:
            lim, src = self.user_max_v, "set_max_speed()"
        return lim, src

    def max_turn_rate(self) -> tuple[float, str]:
        """Rotational limit (rad/s) and where it comes from."""
        lim, src = self.params.max_rot_velocity_rad_s, f"{self.params.name} MaxRVelocity"
        top = self._cfg()[3]
        if top is not None and top < lim:
            lim, src = top, "the robot's CONFIG ROTVELTOP"
        if self.user_max_w is not None and self.user_max_w < lim:
            lim, src = self.user_max_w, "set_max_speed()"
        return lim, src

    # ------------------------------------------------------------------ input
    def on_packets(self, pkts: list[Packet], now: float) -> list[RobotState]:
        """Consume packets; return the new states (one per SIP) in order."""
        out: list[RobotState] = []
        for p in pkts:
            if p.type in SIP_TYPES:
                sip = decode_sip(p)
                if not hasattr(sip, "xpos"):
                    self.stats.other_packets += 1
                    continue
                t = p.t if p.t is not None else now
                gap = t - self.last_sip_t
                cyc = self.sip_cycle_s
                if self.state is not None and gap > 1.5 * cyc:
                    self.stats.sips_missed += max(0, round(gap / cyc) - 1)
                self.last_sip_t = t
                st = self.state = self.converter.update(sip, t)  # type: ignore[arg-type]
                if self._position_active:
                    if _shows_motion(st):
                        self._position_seen_motion = True
                    elif self._position_seen_motion:
                        self._position_active = False  # moved, now stopped: it finished
                self.stats.sips += 1
                out.append(self.state)
            elif p.type == 0x20:
                self.config = decode_config(p)
            elif p.type == SIMSTAT_TYPE:
                self.sim_truth = {"t": p.t if p.t is not None else now,
                                  **simstat_si(decode_simstat(p))}
                self.stats.other_packets += 1
            else:
                self.stats.other_packets += 1
        return out

    def note_rx(self, n: int, now: float) -> None:
        """Count ``n`` bytes received at ``now``."""
        self.stats.bytes_in += n
        self._rx.add(now, n)

    def note_tx(self, n: int, now: float) -> None:
        """Count ``n`` bytes sent at ``now``."""
        self.stats.bytes_out += n
        self._tx.add(now, n)

    def update_link_use(self, now: float) -> None:
        """Refresh the link-use figures (fraction of baud/10 bytes/s)."""
        if self.baud:
            budget = self.baud / 10.0
            self.stats.link_use_in = self._rx.rate(now) / budget
            self.stats.link_use_out = self._tx.rate(now) / budget

    # ------------------------------------------------------------------ timers
    def tick(self, now: float, last_tx: float | None) -> list[Event]:
        """Run the timers: dead-man, motion refresh, keep-alive, watchdog gap, link loss."""
        if not self.link_up:
            return []
        ev = self.check_deadman(now)
        has_motion = self._trans is not None or self._rot is not None or self._wheels is not None
        if has_motion and now - self._last_motion_tx >= self.refresh_s:
            self._queue_motion(now)
        if last_tx is not None and now - last_tx > self.watchdog_s and not self._watchdog_flag:
            self._watchdog_flag = True
            self.stats.watchdog_gaps += 1
            ev.append(
                Event(
                    "watchdog",
                    now,
                    f"host sent nothing for {now - last_tx:.2f} s "
                    f"(> firmware watchdog {self.watchdog_s:.1f} s)",
                )
            )
        if not self._outbox and (last_tx is None or now - last_tx >= self.keepalive_s):
            self._outbox.append(PULSE)
        if now - self.last_sip_t > self.link_timeout_s:
            self.link_up = False
            ev.append(
                Event(
                    "link_lost",
                    now,
                    f"no SIP for {now - self.last_sip_t:.2f} s "
                    f"(link timeout {self.link_timeout_s:.1f} s)",
                )
            )
        return ev

    @property
    def moving(self) -> bool:
        """True while a non-zero velocity (VEL/RVEL or VEL2) is held."""
        return bool(self._trans) or bool(self._rot) or bool(self._wheels and any(self._wheels))

    @property
    def position_active(self) -> bool:
        """True from a MOVE/HEAD/DHEAD until the SIPs show it finished (moved, then stopped),
        a velocity command replaces it, or the dead-man stops it."""
        return self._position_active

    def touch(self, now: float) -> None:
        """The application made a call (a command, ``wait_sip``, ``keepalive``) at ``now``."""
        if now > self._last_app_call:
            self._last_app_call = now
        self._deadman_latched = False

    def keepalive(self, now: float) -> None:
        """The application is alive and wants the current motion to go on: renews a held
        velocity and a running position command for another ``deadman_s``."""
        self.touch(now)
        self._last_app_cmd = now

    def _deadman_reason(self) -> tuple[float, str] | None:
        """(due time (s), what it waits for) of the dead-man, or None if it cannot fire."""
        if self.deadman_s is None or not self.link_up or self._deadman_latched:
            return None
        if self.moving:
            return self._last_app_cmd + self.deadman_s, "set_velocity() or keepalive()"
        st = self.state
        # Motion the SIPs show counts unless a stop is what the client holds (then the robot
        # is braking on our own VEL 0 + RVEL 0 and re-sending it would change nothing).
        stopping = (self._trans == 0 and self._rot == 0) or self._wheels == (0, 0)
        if self._position_active or (not stopping and st is not None and _shows_motion(st)):
            what = "MOVE/HEAD running" if self._position_active else "the robot moving"
            return self._last_app_call + self.deadman_s, f"application call ({what})"
        return None

    def deadman_due(self) -> float | None:
        """Clock time (s) after which the dead-man stops the robot, or None if it cannot fire
        (disabled, link down, already fired since the last call, or nothing moving: no
        non-zero velocity held, no position command running, SIPs showing no motion)."""
        r = self._deadman_reason()
        return None if r is None else r[0]

    def check_deadman(self, now: float) -> list[Event]:
        """The dead-man alone: queue VEL 0 + RVEL 0 (or VEL2 0 0) when it is due (see
        ``deadman_s``). Fires once, then waits for the next application call; called by
        :meth:`tick` and by the Robot's safety timer, whichever runs first."""
        r = self._deadman_reason()
        if r is None or now <= r[0]:
            return []
        assert self.deadman_s is not None
        age = now - (r[0] - self.deadman_s)
        self._zero_motion()
        self._position_active = False
        self._deadman_latched = True
        self._last_motion_tx = now
        self.stats.deadman_stops += 1
        log.warning("dead-man: no %s for %.2f s; commanding zero velocity", r[1], age)
        return [
            Event(
                "deadman",
                now,
                f"no {r[1]} for {age:.2f} s (dead-man {self.deadman_s:.2f} s): robot stopped",
            )
        ]

    def sent(self) -> None:
        """The outbox was written (clears the watchdog-gap flag)."""
        self._watchdog_flag = False

    def requeue(self, packets: list[bytes]) -> None:
        """Put packets that could not be written back at the front of the outbox (in order)."""
        self._outbox[:0] = packets

    def take_outbox(self) -> list[bytes]:
        """Packets to write now, in order (the outbox is emptied)."""
        out, self._outbox = self._outbox, []
        return out

    # ------------------------------------------------------------------ commands (SI in)
    def _zero_motion(self) -> None:
        if self.vel2:
            self._wheels = (0, 0)
            self._outbox.append(encode_vel2(0, 0))
        else:
            self._trans, self._rot = 0, 0
            self._outbox += [encode_command(Cmd.VEL, 0), encode_command(Cmd.RVEL, 0)]

    def _queue_motion(self, now: float) -> None:
        if self._wheels is not None:
            self._outbox.append(encode_vel2(*self._wheels))
        if self._trans is not None:
            self._outbox.append(encode_command(Cmd.VEL, self._trans))
        if self._rot is not None:
            self._outbox.append(encode_command(Cmd.RVEL, self._rot))
        self._last_motion_tx = now

    def check_velocity(self, v_m_s: float, omega_rad_s: float) -> tuple[float, float]:
        """Check (v m/s, ω rad/s) against the speed limits; return them as floats."""
        v = _finite("speed", v_m_s)
        w = _finite("turn rate", omega_rad_s)
        vmax, vsrc = self.max_speed()
        wmax, wsrc = self.max_turn_rate()
        if abs(v) > vmax + 1e-9:
            raise CommandError(f"speed {v:+.3f} m/s exceeds {vmax:.3f} m/s ({vsrc})")
        if abs(w) > wmax + 1e-9:
            raise CommandError(
                f"turn rate {math.degrees(w):+.1f} deg/s exceeds {math.degrees(wmax):.1f} deg/s "
                f"({wsrc})"
            )
        return v, w

    def velocity(self, v_m_s: float, omega_rad_s: float, now: float) -> None:
        """Hold translational ``v_m_s`` (m/s) and rotational ``omega_rad_s`` (rad/s, CCW +)."""
        v, w = self.check_velocity(v_m_s, omega_rad_s)
        if (v or w) and not self.motors_requested:
            raise CommandError(
                "motors are disabled (after connect or reconnect they stay off): "
                "call enable_motors() first"
            )
        if self.vel2:
            half = w / self.params.diff_conv_factor  # mm/s difference per wheel
            k = self.params.vel2_divisor
            left = round((v * 1000.0 - half) / k)
            right = round((v * 1000.0 + half) / k)
            for side, u in (("left", left), ("right", right)):
                if not -127 <= u <= 127:
                    raise CommandError(
                        f"VEL2 {side} wheel {u * k / 1000.0:+.3f} m/s does not fit "
                        f"±127 × {k:g} mm/s"
                    )
            self._wheels = (left, right)
            self._trans = self._rot = None
        else:
            self._trans = round(v * 1000.0)
            self._rot = round(math.degrees(w))
            self._wheels = None
        self._position_active = False
        self._last_app_cmd = now
        self._queue_motion(now)

    def stop(self, now: float) -> None:
        """VEL 0 + RVEL 0 (ARIA's stop); the motors stay enabled."""
        self._wheels = None
        self._trans, self._rot = 0, 0
        self._position_active = False
        self._last_app_cmd = now
        self._queue_motion(now)

    def e_stop(self, now: float) -> None:
        """E_STOP (no argument, §6.1): stop at once, overriding deceleration."""
        self._outbox.append(encode_command(Cmd.ESTOP))
        self._wheels = None
        self._trans, self._rot = 0, 0
        self._position_active = False
        self._last_motion_tx = now

    def enable(self, on: bool) -> None:
        """ENABLE 1 / ENABLE 0; disabling forgets any held motion."""
        self._outbox.append(encode_command(Cmd.ENABLE, 1 if on else 0))
        self.motors_requested = on
        if not on:
            self._trans = self._rot = None
            self._wheels = None
            self._position_active = False

    def heading(self, theta_rad: float, *, relative: bool = False) -> None:
        """HEAD (absolute, odometry frame) or DHEAD (relative), in rad (sent in whole deg)."""
        th = _finite("heading", theta_rad)
        self._need_motors("heading")
        if relative:
            deg = round(math.degrees(th))
            if abs(deg) > 32767:
                raise CommandError(f"relative heading {deg} deg is out of range")
            self._outbox.append(encode_command(Cmd.DHEAD, deg))
        else:
            deg = round(math.degrees(wrap_angle(th)))
            self._outbox.append(encode_command(Cmd.HEAD, deg))
        self._rot = None
        self._wheels = None
        self._start_position()

    def move(self, distance_m: float) -> None:
        """MOVE: translate ``distance_m`` (m, + forward) at the SETV speed."""
        d = _finite("distance", distance_m)
        self._need_motors("move")
        mm = round(d * 1000.0)
        if abs(mm) > INT_MAX:
            raise CommandError(f"move distance {d:+.3f} m exceeds ±{INT_MAX / 1000:.3f} m")
        self._outbox.append(encode_command(Cmd.MOVE, mm))
        self._trans = None
        self._wheels = None
        self._start_position()

    def _start_position(self) -> None:
        self._position_active = True
        self._position_seen_motion = False

    def _need_motors(self, what: str) -> None:
        if not self.motors_requested:
            raise CommandError(f"motors are disabled: call enable_motors() before {what}")

    def accel(self, linear_m_s2: float | None, angular_rad_s2: float | None, decel: bool) -> None:
        """SETA / SETRA: acceleration (decel=False) or deceleration (True), SI magnitudes."""
        word = "deceleration" if decel else "acceleration"
        c = self.config
        sign = -1 if decel else 1
        if linear_m_s2 is not None:
            a = _finite(f"linear {word}", linear_m_s2)
            if a <= 0:
                raise CommandError(f"linear {word} must be > 0 m/s², got {a}")
            mm = round(a * 1000.0)
            top = c.trans_acc_top if c and c.trans_acc_top else INT_MAX
            if mm > top:
                raise CommandError(
                    f"linear {word} {a:.3f} m/s² exceeds {top / 1000:.3f} m/s² "
                    "(the robot's CONFIG TRANSACCTOP)"
                )
            self._outbox.append(encode_command(Cmd.SETA, sign * mm))
        if angular_rad_s2 is not None:
            a = _finite(f"angular {word}", angular_rad_s2)
            if a <= 0:
                raise CommandError(f"angular {word} must be > 0 rad/s², got {a}")
            deg = round(math.degrees(a))
            top = c.rot_acc_top if c and c.rot_acc_top else INT_MAX
            if deg > top or deg < 1:
                raise CommandError(
                    f"angular {word} {math.degrees(a):.1f} deg/s² is outside "
                    f"1..{top} deg/s² (the robot's CONFIG ROTACCTOP)"
                )
            self._outbox.append(encode_command(Cmd.SETRA, sign * deg))

    def max_speeds(self, v_m_s: float | None, omega_rad_s: float | None) -> None:
        """SETV / SETRV: the robot's maximum speeds (also MOVE / HEAD speeds)."""
        if v_m_s is not None:
            v = _finite("max speed", v_m_s)
            self.user_max_v = None
            lim, src = self.max_speed()
            if not 0 <= v <= lim + 1e-9:
                raise CommandError(f"max speed {v:.3f} m/s is outside 0..{lim:.3f} m/s ({src})")
            self._outbox.append(encode_command(Cmd.SETV, round(v * 1000.0)))
            self.user_max_v = v
        if omega_rad_s is not None:
            w = _finite("max turn rate", omega_rad_s)
            self.user_max_w = None
            lim, src = self.max_turn_rate()
            if not 0 <= w <= lim + 1e-9:
                raise CommandError(
                    f"max turn rate {math.degrees(w):.1f} deg/s is outside "
                    f"0..{math.degrees(lim):.1f} deg/s ({src})"
                )
            self._outbox.append(encode_command(Cmd.SETRV, round(math.degrees(w))))
            self.user_max_w = w

    def reset_odometry(self) -> None:
        """SETO (bare): the robot's odometry origin and the client's accumulators to zero.

        The client re-origins at the first SIP that shows the reset (SIPs already on the wire
        still carry the old counters): see :class:`~p2dx.convert.SipConverter`."""
        self._outbox.append(encode_command(Cmd.SETO))
        self.converter.reset_odometry()

    def sim_command(self, packet: bytes) -> None:
        """Queue a simulator command (SIM_STAT, SIM_SET_POSE, SIM_RESET) as encoded."""
        self._outbox.append(packet)

    def sonar(self, on: bool) -> None:
        """SONAR 1 / SONAR 0."""
        self._outbox.append(encode_command(Cmd.SONAR, 1 if on else 0))

    def shutdown_packets(self) -> list[bytes]:
        """What to send on close: VEL 0, RVEL 0, ENABLE 0, CLOSE int 1."""
        return shutdown_packets()


_SHUTDOWN = (
    encode_command(Cmd.VEL, 0),
    encode_command(Cmd.RVEL, 0),
    encode_command(Cmd.ENABLE, 0),
    encode_command(Cmd.CLOSE, 1),
)


def shutdown_packets() -> list[bytes]:
    """The closing sequence, the one definition: VEL 0, RVEL 0, ENABLE 0, CLOSE int 1."""
    return list(_SHUTDOWN)
