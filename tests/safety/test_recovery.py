"""navfusion.safety.recovery: the escape's state machine (pure), transition by transition."""

from __future__ import annotations

import math

import pytest

from navfusion.safety.recovery import (
    BACK_OFF,
    IDLE,
    ROTATE,
    RecoveryInput,
    RecoveryMemory,
    RecoveryParams,
    back_target,
    record_trail,
    reverse_command,
    step,
)

P = RecoveryParams(after_s=1.0, backoff_m=0.3, refused_s=0.5, phase_s=5.0, escalate_s=10.0)
AIM = (0.0, 3.0)  # 90 deg to the left of a robot at the origin heading +x


def _inp(t, x=0.0, y=0.0, th=0.0, v=0.0, w=0.0, held=True, fwd=False, aim=AIM):
    return RecoveryInput(t, (x, y, th), (v, w), held, fwd, aim)


def _held_for(mem, seconds, p=P, t0=0.0, **kw):
    """Feed held, standing cycles every 0.1 s from t0 for ``seconds``; the last step's
    result."""
    out = (mem, None, None)
    n = int(round(seconds / 0.1))
    for k in range(n + 1):
        out = step(out[0], _inp(t0 + 0.1 * k, **kw), p)
        if out[2] is not None:
            return out, t0 + 0.1 * k
    return out, t0 + 0.1 * n


def _trail_along_x(mem: RecoveryMemory, to_x: float = 1.0) -> RecoveryMemory:
    """Drive (not held) along the x axis up to ``to_x``: the trail records it."""
    t = -20.0
    for k in range(int(round(to_x / 0.05)) + 1):
        mem, prop, ev = step(mem, _inp(t, x=0.05 * k, v=0.3, held=False), P)
        assert prop is None
        assert ev is None
        t += 0.1
    return mem


def test_idle_without_a_hold_never_proposes():
    mem = RecoveryMemory()
    for k in range(100):
        mem, prop, ev = step(mem, _inp(0.1 * k, held=False), P)
        assert (mem.state, prop, ev) == (IDLE, None, None)


def test_a_moving_robot_the_filter_bends_is_not_held():
    mem = RecoveryMemory()
    for k in range(100):  # the filter changes every command, but the robot drives on
        mem, prop, ev = step(mem, _inp(0.1 * k, v=0.2), P)
        assert (mem.state, prop) == (IDLE, None)


def test_a_hold_shorter_than_after_s_does_not_start_it():
    (mem, prop, ev), _ = _held_for(RecoveryMemory(), 0.8)
    assert (mem.state, prop, ev) == (IDLE, None, None)
    mem, prop, ev = step(mem, _inp(0.9, held=False), P)  # the hold ends: it starts over
    assert mem.hold_since is None
    (mem, prop, ev), _ = _held_for(mem, 0.8, t0=1.0)
    assert mem.state == IDLE


def test_a_hold_of_after_s_backs_off_along_the_recorded_path():
    mem = _trail_along_x(RecoveryMemory())
    (mem, prop, ev), t = _held_for(mem, 2.0, x=1.0)
    assert ev == "recovery"
    assert mem.state == BACK_OFF
    assert mem.count == 1
    assert t == pytest.approx(1.0)
    assert prop[0] < 0.0
    assert prop[1] == pytest.approx(0.0, abs=1e-9)
    assert back_target(mem.trail, mem.start, mem.backoff) == pytest.approx((0.7, 0.0))


def test_back_off_ends_after_its_distance_and_turns_toward_the_aim():
    mem = _trail_along_x(RecoveryMemory())
    (mem, _, _), t = _held_for(mem, 2.0, x=1.0)
    mem, prop, ev = step(mem, _inp(t + 0.1, x=0.85, v=-0.15, held=False), P)
    assert mem.state == BACK_OFF
    assert prop[0] < 0.0
    mem, prop, ev = step(mem, _inp(t + 0.2, x=0.69, v=-0.15, held=False), P)
    assert mem.state == ROTATE
    assert ev is None
    assert prop == (0.0, pytest.approx(P.turn_rate))  # the aim is to the left: CCW
    mem, prop, ev = step(mem, _inp(t + 0.3, x=0.69, th=-1.0, w=-0.5, held=False,
                                   aim=(0.69, -3.0)), P)
    assert prop[1] < 0.0  # the aim to the right: clockwise


def test_back_off_the_filter_refuses_gives_way_to_rotate_after_refused_s():
    mem = _trail_along_x(RecoveryMemory())
    (mem, _, _), t = _held_for(mem, 2.0, x=1.0)
    for k in range(1, 5):  # refused (held, standing) for 0.4 s < 0.5 s
        mem, prop, ev = step(mem, _inp(t + 0.1 * k, x=1.0), P)
        assert mem.state == BACK_OFF
    mem, prop, ev = step(mem, _inp(t + 0.6, x=1.0), P)
    assert mem.state == ROTATE
    assert prop[0] == 0.0


def test_rotate_ends_when_the_plans_way_is_open():
    mem = _trail_along_x(RecoveryMemory())
    (mem, _, _), t = _held_for(mem, 2.0, x=1.0)
    mem, _, _ = step(mem, _inp(t + 0.1, x=0.65, v=-0.1, held=False), P)
    assert mem.state == ROTATE
    mem, prop, ev = step(mem, _inp(t + 0.2, x=0.65, w=0.6, held=False), P)
    assert mem.state == ROTATE
    assert prop is not None
    mem, prop, ev = step(mem, _inp(t + 0.3, x=0.65, w=0.6, held=False, fwd=True), P)
    assert (mem.state, prop, ev) == (IDLE, None, "recovered")
    assert mem.last_end == pytest.approx(t + 0.3)


def test_rotate_ends_when_the_heading_is_aligned_with_the_aim():
    mem = _trail_along_x(RecoveryMemory())
    (mem, _, _), t = _held_for(mem, 2.0, x=1.0)
    mem, _, _ = step(mem, _inp(t + 0.1, x=0.65, v=-0.1, held=False), P)
    th = math.atan2(AIM[1], AIM[0] - 0.65) - math.radians(10.0)
    mem, prop, ev = step(mem, _inp(t + 0.2, x=0.65, th=th, w=0.6, held=False), P)
    assert (mem.state, prop, ev) == (IDLE, None, "recovered")


def test_rotate_the_filter_refuses_ends_it_so_that_the_fusion_drives():
    mem = RecoveryMemory(state=ROTATE, since=0.0)
    mem, prop, ev = step(mem, _inp(0.1), P)
    assert mem.state == ROTATE
    assert prop is not None
    mem, prop, ev = step(mem, _inp(0.7), P)
    assert (mem.state, prop, ev) == (IDLE, None, "recovered")


def test_a_phase_never_outlasts_phase_s():
    mem = RecoveryMemory(state=BACK_OFF, since=0.0, start=(0.0, 0.0), backoff=0.3)
    mem, _, _ = step(mem, _inp(5.0, v=-0.1, held=False), P)  # moving but never far enough
    assert mem.state == ROTATE
    mem, _, ev = step(mem, _inp(10.1, w=0.6, held=False), P)
    assert mem.state == IDLE
    assert ev == "recovered"


def test_without_reverse_it_turns_in_place_at_once():
    p = RecoveryParams(allow_reverse=False, after_s=1.0)
    (mem, prop, ev), _ = _held_for(RecoveryMemory(), 2.0, p=p)
    assert ev == "recovery"
    assert mem.state == ROTATE
    assert prop[0] == 0.0


def test_disabled_never_leaves_idle():
    p = RecoveryParams(enabled=False, after_s=1.0)
    (mem, prop, ev), _ = _held_for(RecoveryMemory(), 5.0, p=p)
    assert (mem.state, prop, ev) == (IDLE, None, None)


def test_held_again_soon_after_an_escape_backs_off_further():
    mem = RecoveryMemory(last_end=0.0, backoff=0.3, count=1)
    (mem, _, ev), _ = _held_for(mem, 2.0, t0=1.0)
    assert ev == "recovery"
    assert mem.backoff == pytest.approx(0.6)
    assert mem.count == 2
    mem = RecoveryMemory(last_end=0.0, backoff=P.max_backoff_m, count=3)
    (mem, _, _), _ = _held_for(mem, 2.0, t0=1.0)
    assert mem.backoff == pytest.approx(P.max_backoff_m)
    mem = RecoveryMemory(last_end=0.0, backoff=0.6, count=2)
    (mem, _, _), _ = _held_for(mem, 2.0, t0=20.0)  # long after: a fresh start
    assert mem.backoff == pytest.approx(P.backoff_m)


def test_the_trail_is_spaced_and_bounded():
    p = RecoveryParams(trail_step=0.05, trail_len=5)
    tr: tuple = ()
    for k in range(100):
        tr = record_trail(tr, (0.01 * k, 0.0), p)
    assert len(tr) == 5
    assert all(b[0] - a[0] >= 0.05 - 1e-9 for a, b in zip(tr, tr[1:], strict=False))


@pytest.mark.parametrize("target", [(-1.0, 0.5), (-1.0, -0.5), (-0.3, 1.0), (0.5, -1.0)])
def test_reversing_steers_the_rear_toward_the_target(target):
    # integrate the unicycle under the command: the rear's bearing error to the target shrinks
    x, y, th = 0.0, 0.0, 0.0

    def err(x, y, th):
        return abs(math.remainder(math.atan2(target[1] - y, target[0] - x) - th - math.pi,
                                  2 * math.pi))

    e0 = err(x, y, th)
    for _ in range(5):
        v, w = reverse_command((x, y, th), target, P)
        assert v <= 0.0
        x += v * math.cos(th) * 0.1
        y += v * math.sin(th) * 0.1
        th += w * 0.1
    assert err(x, y, th) < e0
