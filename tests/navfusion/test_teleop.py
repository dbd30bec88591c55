"""The pure teleop logic: terminal bytes -> keys -> the operator's command and its dead-man."""

from __future__ import annotations

import math

import pytest

from navfusion.teleop import (
    TeleopLimits,
    TeleopState,
    command,
    deadman_expired,
    decode_keys,
    press,
)

LIM = TeleopLimits(v_step=0.05, w_step=math.radians(10), v_max=0.2, w_max=math.radians(30),
                   reverse=True, deadman_s=1.0)


def test_arrows_in_both_cursor_modes_and_wasd_name_the_same_keys():
    keys, tail = decode_keys(b"\x1b[A\x1bOBw s\x1b[D\x1b[CadqQ")
    assert keys == ["up", "down", "up", "stop", "down", "left", "right", "left", "right",
                    "quit", "quit"]
    assert tail == b""


def test_an_escape_sequence_split_between_reads_is_kept_for_the_next_read():
    keys, tail = decode_keys(b"w\x1b[")
    assert (keys, tail) == (["up"], b"\x1b[")
    keys, tail = decode_keys(tail + b"A")
    assert (keys, tail) == (["up"], b"")


def test_unknown_bytes_and_escapes_drive_nothing():
    assert decode_keys(b"zk1\x1b[5~\x1b[H") == ([], b"")  # page-up, home, letters


def test_keys_step_and_clamp_the_command():
    st = TeleopState()
    for _ in range(7):
        st = press(st, "up", 1.0, LIM)
    assert st.v == pytest.approx(0.2)  # clamped at v_max, whole steps on the way
    st = press(st, "left", 1.1, LIM)
    st = press(st, "left", 1.2, LIM)
    assert st.omega == pytest.approx(math.radians(20))
    for _ in range(5):
        st = press(st, "right", 1.3, LIM)
    assert st.omega == pytest.approx(-math.radians(30))
    for _ in range(10):
        st = press(st, "down", 1.4, LIM)
    assert st.v == pytest.approx(-0.2)
    st = press(st, "stop", 1.5, LIM)
    assert (st.v, st.omega, st.quit) == (0.0, 0.0, False)


def test_steps_do_not_accumulate_rounding():
    lim = TeleopLimits(v_step=0.05, v_max=0.5)
    st = TeleopState()
    for _ in range(10):
        st = press(st, "up", 0.0, lim)
    assert st.v == 0.5  # exactly, so the cap and the screen agree


def test_no_reverse_without_rear_sensing():
    lim = TeleopLimits(reverse=False)
    st = press(TeleopState(), "down", 0.0, lim)
    assert st.v == 0.0
    assert math.copysign(1.0, st.v) == 1.0  # never a "-0.000" on the screen


def test_quit_zeroes_the_command():
    st = press(press(TeleopState(), "up", 0.0, LIM), "quit", 0.1, LIM)
    assert st.quit
    assert (st.v, st.omega) == (0.0, 0.0)


def test_the_dead_man_zeroes_what_is_sent_after_deadman_s_without_a_key():
    st = press(TeleopState(), "up", 10.0, LIM)
    assert command(st, 10.9, LIM) == (pytest.approx(0.05), 0.0)
    assert not deadman_expired(st, 11.0, LIM)
    assert command(st, 11.01, LIM) == (0.0, 0.0)
    st = press(st, "up", 11.5, LIM)  # a new key revives it, the asked command kept
    assert command(st, 11.6, LIM) == (pytest.approx(0.1), 0.0)


def test_nothing_is_sent_before_the_first_key():
    assert command(TeleopState(v=0.3), 0.0, LIM) == (0.0, 0.0)


def test_bad_limits_and_keys_are_refused():
    with pytest.raises(ValueError, match="deadman_s"):
        TeleopLimits(deadman_s=0.0)
    with pytest.raises(ValueError, match="v_step"):
        TeleopLimits(v_step=math.nan)
    with pytest.raises(ValueError, match="unknown key"):
        press(TeleopState(), "jump", 0.0, LIM)
