"""``navfusion teleop``: drive the robot from the keyboard, the safety filter on every command.

The key -> command logic is :mod:`navfusion.teleop` (pure); this module is the terminal (cbreak
mode, so Ctrl-C stays a signal), the screen (plain ANSI: home, clear, a few lines) and the loop:
one SIP, the keys that came, the dead-man, :class:`navfusion.safety.guard.SafetyGuard`, one
command. Every way out restores the terminal (``finally``) and stops the robot (the ``with
Robot`` block): ``q``, Ctrl-C, SIGTERM, a lost link, an exception.
"""

from __future__ import annotations

import contextlib
import math
import os
import select
import shutil
import sys
from collections.abc import Iterator
from dataclasses import replace
from typing import Any, TextIO

import click

from cli.common import exit_interrupted, handle_errors, stop_on_signals
from cli.params import finite
from cli.robot_cmds import _check_capture, _connect, _port_options

_HIDE, _SHOW, _HOME_CLEAR = "\x1b[?25l", "\x1b[?25h", "\x1b[H\x1b[J"
SAFETY_INFO = (1.0 / 0.2**2, 1.0 / 0.05**2)
"""The operator's command as information ((m/s)^-2, (rad/s)^-2) for the safety filter's
metric: the turn rate is held firmer than the speed, so near an echo the filter slows the
robot down before it steers it somewhere the operator did not ask for."""


@contextlib.contextmanager
def keyboard(fd: int, out: TextIO) -> Iterator[None]:
    """Put the terminal ``fd`` in cbreak mode (keys one by one, no echo; Ctrl-C still a
    signal) and hide the cursor; restore both on any exit."""
    import termios
    import tty

    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        out.write(_HIDE)
        out.flush()
        yield
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        out.write(_SHOW + "\n")
        out.flush()


def read_keys(fd: int) -> bytes:
    """The bytes waiting on ``fd`` now (b"" if none); never blocks."""
    data = b""
    while select.select([fd], [], [], 0.0)[0]:
        chunk = os.read(fd, 256)
        if not chunk:  # the terminal went away: as good as 'q'
            return data + b"q"
        data += chunk
    return data


def _m(r: float | None) -> str:
    return "  -  " if r is None else f"{r:5.2f}"


def panel(st: Any, sent: tuple[float, float], rec: Any, op: Any, lim: Any,
          robot: str, expired: bool) -> list[str]:
    """The screen, one string per line (under 80 columns): the robot, keys, the command asked
    and sent (m/s, deg/s), the measured velocity, battery (V), pose, sonar ranges (m)."""
    sonar = list(st.sonar_range)
    front, rear = sonar[:8], sonar[8:16]
    safety = "admitted"
    if rec is not None and rec.changed:
        safety = "slowed/bent" if rec.admissible else "braking: no safe command"
    if rec is not None and rec.flags:
        safety += " (" + ", ".join(rec.flags)[:40] + ")"
    lines = [
        f"navfusion teleop: {robot}",
        "keys: arrows/WASD step v and turn, space stops, q quits (Ctrl-C too)",
        "",
        f"asked  v {op.v:+.3f} m/s  turn {math.degrees(op.omega):+6.1f} deg/s"
        + ("   dead-man: stopped (press a key)" if expired else ""),
        f"sent   v {sent[0]:+.3f} m/s  turn {math.degrees(sent[1]):+6.1f} deg/s   safety {safety}",
        f"robot  v {st.v:+.3f} m/s  turn {math.degrees(st.omega):+6.1f} deg/s   "
        f"battery {st.battery_v:.1f} V",
        f"pose   x {st.x:+.2f} m  y {st.y:+.2f} m  heading {math.degrees(st.theta):+6.1f} deg"
        + ("   BUMPER" if (st.bumpers_front or st.bumpers_rear) else "")
        + ("   STALL" if st.stalled else ""),
        "sonar m front " + " ".join(_m(r) for r in front),
    ]
    if rear:
        lines.append("sonar m rear  " + " ".join(_m(r) for r in rear))
    lines.append(f"steps {lim.v_step:.2f} m/s, {math.degrees(lim.w_step):.0f} deg/s; "
                 f"dead-man {lim.deadman_s:.1f} s")
    return lines


@click.command()
@_port_options
@click.option("--speed-step", type=finite(0.01, 0.5), default=0.05, show_default=True,
              metavar="M_S", help="Speed change per up/down key, m/s.")
@click.option("--turn-step", type=finite(1.0, 45.0), default=10.0, show_default=True,
              metavar="DEG_S", help="Turn-rate change per left/right key, deg/s.")
@click.option("--max-speed", type=finite(0.05, 2.0), default=0.4, show_default=True,
              metavar="M_S", help="Speed cap, m/s (also the robot model's).")
@click.option("--max-turn-rate", type=finite(5.0, 300.0), default=60.0, show_default=True,
              metavar="DEG_S", help="Turn-rate cap, deg/s (also the robot model's).")
@click.option("--deadman", type=finite(0.2, 60.0), default=1.5, show_default=True,
              metavar="SECONDS", help="No key for this long: the robot stops (hold a key to "
              "keep going; the terminal repeats it).")
@handle_errors
def teleop(port: str, baud: str, model: str | None, capture: str | None, force: bool,
           speed_step: float, turn_step: float, max_speed: float, max_turn_rate: float,
           deadman: float) -> None:
    """Drive the robot with the arrow keys or WASD, its sonar and battery on screen.

    Up/down (w/s) step the speed, left/right (a/d) the turn rate, space stops, q quits. Every
    command passes the safety filter (docs/safety.md): it slows or stops the robot before any
    remembered sonar echo. No key for --deadman seconds stops the robot. q, Ctrl-C, a lost link
    or an error: the robot is stopped and the terminal restored (exit 0, 130, 5, 1).

    \b
    Examples:
      navfusion teleop --port /dev/ttyUSB0
      navfusion teleop --port mock:mobilesim
      navfusion teleop --port socket://127.0.0.1:8101 --max-speed 0.3
    """
    from navfusion.teleop import TeleopLimits

    fd = sys.stdin.fileno()
    if not os.isatty(fd):
        raise click.UsageError("teleop reads keys from a terminal; stdin is not a tty")
    _check_capture(capture, force)
    lim = TeleopLimits(v_step=speed_step, w_step=math.radians(turn_step), v_max=max_speed,
                       w_max=math.radians(max_turn_rate), deadman_s=deadman)
    try:
        with stop_on_signals():
            end = _drive(port, baud, model, capture, lim, fd)
    except KeyboardInterrupt as exc:
        exit_interrupted(exc)
        return
    click.echo(end)


def _drive(port: str, baud: str, model: str | None, capture: str | None, lim: Any,
           fd: int) -> str:
    from navfusion.safety.guard import SafetyGuard
    from navfusion.spec import FusionSpec, LimitsSpec
    from navfusion.teleop import TeleopState, command, deadman_expired, decode_keys, press

    out = sys.stdout
    with _connect(port, baud, model, capture, deadman_s=0.5, reconnect=False) as robot:
        p = robot.params
        # reverse only with a sonar looking backwards: the filter sees nothing it cannot hear
        rear = any(abs(s.heading_rad) > math.pi / 2 for s in p.sonar_poses)
        lim = replace(lim, v_max=min(lim.v_max, p.max_velocity_m_s),
                      w_max=min(lim.w_max, p.max_rot_velocity_rad_s), reverse=rear)
        spec = FusionSpec(limits=replace(LimitsSpec(), max_speed_m_s=lim.v_max,
                                         max_turn_rate_rad_s=lim.w_max, allow_reverse=rear))
        guard = SafetyGuard(spec, p, robot.baud or 9600)
        ident = robot.identity
        name = f"{ident.name} ({ident.subclass}), {p.name} parameters, {robot.description}"
        op, tail, sent = TeleopState(), b"", (0.0, 0.0)
        with keyboard(fd, out):
            robot.enable_motors()
            while True:
                st = robot.wait_sip(2.0)
                keys, tail = decode_keys(tail + read_keys(fd))
                for k in keys:
                    op = press(op, k, st.t, lim)
                if op.quit:
                    break
                rec = guard.filter(st, command(op, st.t, lim), SAFETY_INFO, sent)
                sent = rec.cmd
                robot.set_velocity(*sent)
                lines = panel(st, sent, rec, op, lim, name, deadman_expired(op, st.t, lim))
                cols = max(20, shutil.get_terminal_size().columns - 1)  # a wrapped line scrolls
                out.write(_HOME_CLEAR + "\n".join(ln[:cols] for ln in lines) + "\n")
                out.flush()
            robot.stop()
    return (f"teleop ended: robot stopped at x {st.x:+.2f} m, y {st.y:+.2f} m, heading "
            f"{math.degrees(st.theta):+.1f} deg (odometry)")
