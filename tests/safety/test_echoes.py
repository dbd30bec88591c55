"""navfusion.safety.echoes: every transducer, its cone, sensor limits, bounded memory."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navfusion.safety.echoes import EchoConfig, EchoMemory
from p2dx.params import model_params

POSES = model_params("p2dx").sonar_poses


def _ranges(**kw: float) -> list[float]:
    r = [5.0] * 16
    for k, v in kw.items():
        r[int(k[1:])] = v
    return r


def test_an_echo_becomes_an_arc_across_the_cone_around_the_transducer():
    mem = EchoMemory(POSES)
    n = mem.update(1.0, (0.0, 0.0, 0.0), (0.0, 0.0), _ranges(s0=1.0), [1.0] * 16)
    xy, slack, t, sonar = mem.points()
    assert n == len(xy) > 5
    assert set(sonar.tolist()) == {0}
    p = POSES[0]  # left side transducer, heading +90 deg
    r = np.hypot(xy[:, 0] - p.x_m, xy[:, 1] - p.y_m)
    cfg = mem.config
    assert np.all(np.abs(r - 1.0) <= cfg.cell_m)  # on the arc (snapped to the grid)
    bearing = np.arctan2(xy[:, 1] - p.y_m, xy[:, 0] - p.x_m)
    half = cfg.cone_half_angle_rad
    assert bearing.min() < math.pi / 2 - 0.8 * half  # spans the cone
    assert bearing.max() > math.pi / 2 + 0.8 * half
    assert np.all(slack == pytest.approx(cfg.base_slack_m))
    assert np.all(t == 1.0)


def test_rear_transducers_are_remembered_in_the_odometry_frame():
    mem = EchoMemory(POSES)
    # robot at (2, 1) facing +y: sonar 11 (rear, -170 deg) looks toward -y
    mem.update(0.5, (2.0, 1.0, math.pi / 2), (0.0, 0.0), _ranges(s11=0.5), [0.5] * 16)
    xy, *_ = mem.points()
    assert np.all(xy[:, 1] < 1.0 - 0.6)
    assert abs(float(np.mean(xy[:, 0])) - 2.0) < 0.15


def test_no_echo_adds_nothing_and_a_blanked_reading_is_within_min_range():
    mem = EchoMemory(POSES)
    assert mem.update(0.0, (0, 0, 0), (0, 0), _ranges(), [0.0] * 16) == 0  # all max range
    assert len(mem) == 0
    mem.update(0.1, (0, 0, 0), (0, 0), _ranges(s3=0.1), [0.1] * 16)  # the ringdown minimum
    xy, slack, _, _ = mem.points()
    p = POSES[3]
    d = np.hypot(xy[:, 0] - p.x_m, xy[:, 1] - p.y_m)
    # every possible obstacle point within 0.1 m of the transducer is within slack of a point
    assert np.all(d + slack >= 0.0)
    assert d.max() <= 0.05 + mem.config.cell_m
    assert slack.min() >= 0.05


def test_only_new_readings_are_added_and_old_or_far_ones_forgotten():
    cfg = EchoConfig(keep_s=2.0, keep_m=2.0)
    mem = EchoMemory(POSES, cfg)
    r = _ranges(s4=0.8)
    times = [0.0] * 16
    n1 = mem.update(0.0, (0, 0, 0), (0, 0), r, times)
    assert n1 > 0
    assert mem.update(0.1, (0, 0, 0), (0, 0), r, times) == 0  # same time stamps: not new
    mem.update(1.5, (0, 0, 0), (0, 0), r, times)
    assert len(mem) == n1  # younger than keep_s and near: kept
    mem.update(2.5, (0, 0, 0), (0, 0), r, times)
    assert len(mem) == 0  # older than keep_s
    mem.update(3.0, (0, 0, 0), (0, 0), r, [3.0] * 16)
    mem.update(3.1, (3.0, 0, 0), (0, 0), _ranges(), [3.1] * 16)
    assert len(mem) == 0  # farther than keep_m


def test_memory_is_bounded_and_counts_evictions():
    cfg = EchoConfig(capacity=64)
    mem = EchoMemory(POSES, cfg)
    for k in range(40):
        mem.update(0.1 * k, (0.05 * k, 0.0, 0.0), (0.5, 0.0), _ranges(s0=1.0, s7=1.0, s3=2.0),
                   [0.1 * k] * 16)
        assert len(mem) <= 64
    assert mem.evicted > 0


def test_turning_widens_the_cone_and_moving_grows_the_slack():
    still = EchoMemory(POSES)
    still.update(0.0, (0, 0, 0), (0.0, 0.0), _ranges(s3=1.5), [0.0] * 16)
    turning = EchoMemory(POSES)
    turning.update(0.0, (0, 0, 0), (0.4, 1.5), _ranges(s3=1.5), [0.0] * 16)
    a, sa, _, _ = still.points()
    b, sb, _, _ = turning.points()
    assert np.ptp(b[:, 1]) > np.ptp(a[:, 1]) + 0.2  # 1.5 rad/s x 0.1 s each side at 1.5 m
    assert sb.min() == pytest.approx(sa.min() + 0.4 * turning.config.lag_s)


def test_silent_transducers_are_reported():
    mem = EchoMemory(POSES)
    times = [0.0] * 16
    times[5] = None
    mem.update(0.0, (0, 0, 0), (0, 0), _ranges(), times)
    assert mem.silent(0.5, 1.0) == (5,)
    assert mem.silent(1.5, 1.0) == tuple(range(16))


def test_a_newer_reading_carves_the_phantom_edge_it_sees_through_and_nothing_else():
    mem = EchoMemory(POSES)
    # sonar 3 (+10 deg) echoes at 2.0 m: its arc spans -5..+25 deg
    mem.update(0.0, (0, 0, 0), (0, 0), _ranges(s3=2.0), [0.0] * 16)
    before, *_ = mem.points()
    # sonar 4 (-10 deg) then sees free space to 4 m: the part of sonar 3's arc inside sonar 4's
    # core (-17.5..-2.5 deg) cannot hold the obstacle
    times: list[float | None] = [0.0] * 16
    times[4] = 0.1
    mem.update(0.1, (0, 0, 0), (0, 0), _ranges(s3=2.0, s4=4.0), times)
    after, *_ = mem.points()
    assert 0 < len(after) < len(before)
    p4 = POSES[4]
    gone = {tuple(q) for q in before.round(6).tolist()} - {tuple(q) for q in after.round(6)
                                                            .tolist()}
    for qx, qy in gone:
        off = math.atan2(qy - p4.y_m, qx - p4.x_m) - p4.heading_rad
        assert abs(off) <= math.radians(7.5)
    # a reading at the same range as the echo (the echo itself) carves nothing
    mem2 = EchoMemory(POSES)
    mem2.update(0.0, (0, 0, 0), (0, 0), _ranges(s3=1.0), [0.0] * 16)
    n = len(mem2)
    mem2.update(0.1, (0, 0, 0), (0, 0), _ranges(s3=1.0), [0.1] * 16)
    assert len(mem2) >= n


def test_standing_still_keeps_near_echoes_and_travel_forgets_them():
    mem = EchoMemory(POSES)
    # sonar 0 (left side) sees a wall end 0.2 m away: within near_m of the axle
    mem.update(0.0, (0, 0, 0), (0, 0), _ranges(s0=0.2, s3=1.5), [0.0] * 16)
    _, _, _, sonar = mem.points()
    n_near = int(np.sum(sonar == 0))
    assert n_near > 0
    # a minute standing still with no new reading: the near echo stays, the far one (sonar 3
    # at 1.5 m, not seen again for keep_s) is forgotten
    mem.update(60.0, (0, 0, 0), (0, 0), _ranges(s0=0.2, s3=1.5), [0.0] * 16)
    _, _, _, sonar = mem.points()
    assert int(np.sum(sonar == 0)) == n_near
    assert int(np.sum(sonar == 3)) == 0
    # spinning in place counts as travel (0.3 m per rad): 20 rad = 6 m > keep_travel_m
    th = 0.0
    for k in range(1, 41):
        th = math.remainder(th + 0.5, math.tau)
        mem.update(60.0 + 0.1 * k, (0, 0, th), (0, 5.0), _ranges(s0=0.2), [0.0] * 16)
    assert len(mem) == 0


@pytest.mark.parametrize("compiled", [False, True])
def test_the_same_sip_folded_twice_is_folded_once(compiled, monkeypatch):
    # the planner and the safety filter share one memory and both fold each SIP into it
    if compiled:
        pytest.importorskip("numba")
    once, twice = EchoMemory(POSES, compiled=compiled), EchoMemory(POSES, compiled=compiled)
    calls = []
    if compiled:
        kernel = twice._kernel
        twice._kernel = lambda *a: (calls.append(1), kernel(*a))[1]
    else:
        insert = twice._insert
        monkeypatch.setattr(twice, "_insert", lambda *a: (calls.append(1), insert(*a))[1])
    rng = np.random.default_rng(3)
    for k in range(40):
        t, pose = 0.1 * k, (0.05 * k, 0.01 * k, 0.02 * k)
        ranges = list(rng.uniform(0.2, 3.0, 16))
        times = [t] * 16
        n = once.update(t, pose, (0.5, 0.2), ranges, times)
        assert twice.update(t, pose, (0.5, 0.2), ranges, times) == n
        before = len(calls)
        assert twice.update(t, pose, (0.5, 0.2), tuple(ranges), tuple(times)) == 0
        assert len(calls) == before  # nothing recomputed
        for a, b in zip(once.points(), twice.points(), strict=True):
            assert np.array_equal(a, b)
    # a different SIP (a later time, or new ranges at the same time) is folded
    assert twice.update(4.0, pose, (0.5, 0.2), _ranges(s0=1.0), [4.0] * 16) > 0
    assert twice.update(4.0, pose, (0.5, 0.2), _ranges(s1=1.0), [4.0] * 15 + [4.05]) >= 0
    assert twice._last_key[3] == tuple(_ranges(s1=1.0))
