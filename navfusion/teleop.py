"""Keyboard teleoperation, the pure part: key bytes -> key names -> the operator's command.

As in ARIA's demo and ROS's teleop_twist_keyboard, keys *step* the command rather than hold it:
up / ``w`` adds ``v_step`` (m/s), down / ``s`` subtracts it, left / ``a`` adds ``w_step``
(rad/s, counter-clockwise), right / ``d`` subtracts it, space stops, ``q`` quits. The command is
clamped to the caps (``v_max`` m/s, ``w_max`` rad/s; no reverse unless ``reverse``).

The dead-man: no key for ``deadman_s`` seconds (robot clock) and the command goes to (0, 0);
holding a key keeps it alive (the terminal's auto-repeat). The safety filter, the robot and the
screen are the CLI's job (``navfusion teleop``, docs/teleop.md); nothing here does I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

KEYS: dict[bytes, str] = {
    b"\x1b[A": "up", b"\x1bOA": "up", b"w": "up", b"W": "up",
    b"\x1b[B": "down", b"\x1bOB": "down", b"s": "down", b"S": "down",
    b"\x1b[D": "left", b"\x1bOD": "left", b"a": "left", b"A": "left",
    b"\x1b[C": "right", b"\x1bOC": "right", b"d": "right", b"D": "right",
    b" ": "stop", b"x": "stop", b"X": "stop",
    b"q": "quit", b"Q": "quit",
}
"""Byte sequences a terminal sends (arrows in both cursor modes, WASD) -> key names."""

_ESC = b"\x1b"
_PREFIXES = frozenset({_ESC, b"\x1b[", b"\x1bO"})


def decode_keys(buf: bytes) -> tuple[list[str], bytes]:
    """Split terminal input into key names; returns (keys, the unfinished tail to keep).

    An escape sequence cut between two reads is kept as the tail (it completes next read);
    bytes that name no key (other letters, unknown escapes, a lone ESC followed by something
    else) are dropped so a stray key can never drive the robot.
    """
    keys: list[str] = []
    i = 0
    while i < len(buf):
        if buf[i:i + 1] == _ESC:
            seq = buf[i:i + 3]
            if len(seq) < 3 and seq in _PREFIXES:
                return keys, buf[i:]  # the rest of the sequence is still on its way
            name = KEYS.get(seq)
            if name is not None:
                keys.append(name)
                i += 3
            else:
                i += 1  # an escape we do not know: skip the ESC, the rest is dropped below
            continue
        name = KEYS.get(buf[i:i + 1])
        if name is not None:
            keys.append(name)
        i += 1
    return keys, b""


@dataclass(frozen=True, slots=True)
class TeleopLimits:
    """Steps and caps: ``v_step``, ``v_max`` in m/s, ``w_step``, ``w_max`` in rad/s;
    ``reverse``: negative v allowed (the robot has rear sonar); ``deadman_s``: seconds."""

    v_step: float = 0.05
    w_step: float = math.radians(10.0)
    v_max: float = 0.4
    w_max: float = math.radians(60.0)
    reverse: bool = True
    deadman_s: float = 1.5

    def __post_init__(self) -> None:
        for name in ("v_step", "w_step", "v_max", "w_max", "deadman_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")


@dataclass(frozen=True, slots=True)
class TeleopState:
    """The operator's command (``v`` m/s, ``omega`` rad/s), the robot-clock time of the last
    key (s, None = no key yet), and ``quit``: the operator asked to leave."""

    v: float = 0.0
    omega: float = 0.0
    last_key_t: float | None = None
    quit: bool = False


def _clamp(x: float, lo: float, hi: float) -> float:
    return max(lo, min(hi, x))


def _round(x: float, step: float) -> float:
    # whole steps: ten presses of 0.05 give 0.5, not 0.49999999999999994
    return round(x / step) * step


def press(state: TeleopState, key: str, t: float, lim: TeleopLimits) -> TeleopState:
    """The state after ``key`` pressed at robot time ``t`` (s). Unknown key names: ValueError."""
    v, w = state.v, state.omega
    if key == "up":
        v = _round(v + lim.v_step, lim.v_step)
    elif key == "down":
        v = _round(v - lim.v_step, lim.v_step)
    elif key == "left":
        w = _round(w + lim.w_step, lim.w_step)
    elif key == "right":
        w = _round(w - lim.w_step, lim.w_step)
    elif key == "stop":
        v, w = 0.0, 0.0
    elif key == "quit":
        return replace(state, v=0.0, omega=0.0, last_key_t=t, quit=True)
    else:
        raise ValueError(f"unknown key {key!r} (known: {sorted(set(KEYS.values()))})")
    v = _clamp(v, -lim.v_max if lim.reverse else 0.0, lim.v_max)
    w = _clamp(w, -lim.w_max, lim.w_max)
    return TeleopState(v + 0.0, w + 0.0, t, False)  # + 0.0: never show "-0.000"


def command(state: TeleopState, t: float, lim: TeleopLimits) -> tuple[float, float]:
    """What to send at robot time ``t`` (s): the operator's (v m/s, omega rad/s), or (0, 0) once
    the dead-man has expired (no key for ``lim.deadman_s``) or before the first key."""
    if deadman_expired(state, t, lim):
        return 0.0, 0.0
    return state.v, state.omega


def deadman_expired(state: TeleopState, t: float, lim: TeleopLimits) -> bool:
    """True when no key came for ``lim.deadman_s`` seconds up to robot time ``t`` (or none yet)."""
    return state.last_key_t is None or t - state.last_key_t > lim.deadman_s
