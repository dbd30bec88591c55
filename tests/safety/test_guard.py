"""navfusion.safety.guard in the fused loop: latency, memory across cycles, flags, records."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from sf_helpers import state

from firmware_mock.physics import Drive
from firmware_mock.world import Pose, World
from navfusion.loop import build_loop
from navfusion.mission_loader import MissionError, load_mission
from navfusion.presets import preset
from navfusion.safety.guard import SafetyGuard, cycle_latency
from p2dx.footprint import distance_to_world
from p2dx.params import model_params

PARAMS = model_params("p2dx")
SPEC = preset("default")


def _guard(**limits) -> SafetyGuard:
    return SafetyGuard(replace(SPEC, limits=replace(SPEC.limits, **limits)), PARAMS)


def test_latency_counts_both_wire_times_a_firmware_cycle_and_the_host_allowance():
    # 9600 baud, a SIP with 6 readings (40 + 18 bytes) and VEL + RVEL (18 bytes), 10 bits each
    assert cycle_latency(9600, 6, 0.05) == pytest.approx(76 * 10 / 9600 + 0.1 + 0.05)
    assert cycle_latency(38400, 6, 0.0) == pytest.approx(76 * 10 / 38400 + 0.1)
    g = _guard(safety_latency_s=0.02)
    rec = g.filter(state(new=range(4)), (0.0, 0.0), (1.0, 1.0), (0.0, 0.0))
    assert rec.latency_s == pytest.approx(cycle_latency(9600, 4, 0.02), abs=1e-4)


def _spin_in_place(memory: bool) -> tuple[Drive, list]:
    """A wall piece x in [-0.10, 0.0] m at y = 0.30 m lies in the gap between the cones of
    sonars 15 and 0 while the robot stands at the origin; sonar 0 saw it 0.5 s earlier from
    0.12 m back. The fused command then spins clockwise, swinging the rear-left corner (swing
    radius 0.324 m) through it; every later reading is free space (it stays unseen)."""
    piece = np.array([[-0.10, 0.30, 0.0, 0.30]])
    g = _guard()
    first = [5.0] * 16
    first[0] = 0.30 - 0.136
    g.filter(state(t=-0.5, x=-0.12, ranges=first, new=range(16)), (0.0, 0.0), (1.0, 1.0),
             (0.0, 0.0))
    d = Drive(world=World("piece", piece), footprint=g.fp, start=Pose(0.0, 0.0, 0.0))
    prev = (0.0, 0.0)
    pending: list = []
    recs = []
    t = 0.0
    for k in range(30):
        if not memory:
            g.memory.reset()
        st_k = state(t=t, x=d.x, y=d.y, theta=d.theta, v=d.v / 1000.0, w=math.radians(d.w),
                     ranges=[5.0] * 16, times=[t] * 16, new=range(16))
        rec = g.filter(st_k, (0.0, -1.5), (1.0, 1.0), prev)
        recs.append(rec)
        prev = rec.cmd
        pending.append((t + g.params.latency_s, rec.cmd))
        for _ in range(10):
            while pending and pending[0][0] <= t + 1e-9:
                cmd = pending.pop(0)[1]
                d.set_vel(cmd[0] * 1000.0)
                d.set_rvel(math.degrees(cmd[1]))
            d.step(0.01, enabled=True)
            t += 0.01
        del k
    return d, recs


def test_a_wall_piece_seen_before_stays_guarded_while_it_sits_in_a_cone_gap():
    forgetful, _ = _spin_in_place(memory=False)
    assert forgetful.collisions > 0  # nothing vetoes the spin: the rear corner hits it
    d, recs = _spin_in_place(memory=True)
    assert d.collisions == 0
    clear = distance_to_world(d.footprint, d.x, d.y, d.theta, np.array([[-0.10, 0.30, 0.0,
                                                                          0.30]]),
                              np.zeros((0, 3)))
    assert clear > 0.0
    bound = [r for r in recs if r.changed and r.binding is not None]
    assert bound
    assert all(r.binding["sonar"] == 0 for r in bound)
    assert bound[0].binding["age_s"] > 0.4


def test_silent_cones_bumpers_and_stalls_are_flagged_and_slow_the_robot():
    g = _guard(safety_silent_s=1.0, blind_speed_m_s=0.1)
    times = [0.0] * 16
    times[9] = None
    rec = g.filter(state(t=0.5, times=times), (0.4, 1.0), (1.0, 1.0), (0.0, 0.0))
    assert "blind:9" in rec.flags
    assert rec.cmd[0] <= 0.1
    assert abs(rec.cmd[1]) <= 0.1 / g.fp.r_max + 1e-12
    bump = g.filter(state(t=0.6, bumpers_front=1), (0.3, 0.0), (1.0, 1.0), (0.0, 0.0))
    assert "bumper" in bump.flags
    assert bump.cmd[0] <= 0.0
    stall = g.filter(state(t=0.7, stall=True), (0.3, 0.0), (1.0, 1.0), (0.0, 0.0))
    assert "stall" in stall.flags
    assert stall.cmd[0] <= 0.1
    clear = g.filter(state(t=0.8), (0.3, 0.2), (1.0, 1.0), (0.0, 0.0))
    assert clear.flags == ()
    assert clear.cmd == (0.3, 0.2)


def test_the_loop_records_the_filter_and_names_it_among_the_limits():
    spec = SPEC
    loop = build_loop(spec, PARAMS, (5.0, 0.0), 0.2)
    ranges = [5.0] * 16
    ranges[3] = ranges[4] = 0.45  # a wall ahead, inside the braking distance at speed
    rec = None
    for k in range(3):
        rec = loop.step(state(t=0.1 * k, v=0.5, ranges=ranges, times=[0.1 * k] * 16,
                              new=range(16)))
    assert rec is not None
    j = rec.to_json()
    assert j["safety"]["changed"]
    assert "safety" in j["limits"]
    assert j["cmd"] == j["safety"]["cmd"]
    assert j["safety"]["binding"]["sonar"] in (2, 3, 4, 5)
    off = build_loop(replace(spec, limits=replace(spec.limits, safety=False)), PARAMS,
                     (5.0, 0.0), 0.2)
    r2 = off.step(state(v=0.5, ranges=ranges, new=range(16)))
    assert r2.safety is None
    assert r2.to_json()["safety"] is None


def test_mission_limits_for_the_filter_are_validated_with_file_and_line(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text("mission: m\ngoal: {x: 1, y: 0}\nlimits:\n  safety_margin: -0.1\n"
                 "  safety: 3\n")
    with pytest.raises(MissionError) as e:
        load_mission(p)
    text = "\n".join(e.value.errors)
    assert f"{p}:4:" in text
    assert "safety_margin" in text
    assert f"{p}:5:" in text
    p.write_text("mission: m\ngoal: {x: 1, y: 0}\nlimits: {safety: false, safety_margin: 0.1}\n")
    m = load_mission(p)
    assert m.fusion.limits.safety is False
    assert m.fusion.limits.safety_margin_m == 0.1



@pytest.mark.parametrize("stopped", [True, False])
def test_the_stop_distance_holding_the_robot_starts_the_escape_like_a_refusal(stopped):
    # in front of a wall the hard limits zero v (fused (0, 0) reaches the filter, which has
    # nothing to change): only the loop's word that it stopped the robot starts the escape
    g = _guard(recovery=True, allow_reverse=True)
    events = [g.filter(state(t=0.1 * k), (0.0, 0.0), (1.0, 1.0), (0.0, 0.0), aim=(0.0, 1.0),
                       stopped=stopped).recovery_event for k in range(45)]
    if stopped:
        assert "recovery" in events
        assert g.recovery.state != "idle"
    else:
        assert "recovery" not in events
        assert g.recovery.state == "idle"


def test_the_loop_tells_the_filter_when_the_stop_distance_holds_the_robot():
    # a wall 0.3 m ahead (every front sonar): the limits stop the goal's forward command
    loop = build_loop(SPEC, PARAMS, (5.0, 0.0), 0.3)
    seen = []
    real = loop.safety.filter

    def spy(*a, **k):
        seen.append(a[6] if len(a) > 6 else k.get("stopped", False))
        return real(*a, **k)

    loop.safety.filter = spy
    ranges = [5.0] * 16
    for i in range(2, 6):
        ranges[i] = 0.3
    for k in range(3):
        rec = loop.step(state(t=0.1 * k, ranges=ranges, new=range(16)))
        assert "stop" in rec.limits
    assert seen
    assert all(seen)


@pytest.mark.parametrize("compiled", [False, True])
def test_the_commands_in_flight_are_the_last_ones_sent_newest_first(monkeypatch, compiled):
    """The guard's command history (a view of a buffer that slides back once in
    HISTORY_SLACK cycles) is, every cycle, the last HISTORY commands sent, newest first,
    across several slides and a reset."""
    import navfusion.safety.guard as guard_mod

    seen: list[list[list[float]]] = []
    real = guard_mod.admit

    def spy(fused, info, vel, prev, *a, **kw):
        seen.append(np.asarray(prev).tolist())
        return real(fused, info, vel, prev, *a, **kw)

    monkeypatch.setattr(guard_mod, "admit", spy)
    g = SafetyGuard(SPEC, PARAMS, compiled=compiled)
    sent: list[list[float]] = []
    n = 3 * (guard_mod.HISTORY + guard_mod.HISTORY_SLACK) + 5
    for k in range(n):
        if k == n - 20:  # a reset forgets what was sent
            g.reset()
            sent.clear()
        prev = (0.001 * k, -0.002 * k)
        seen.clear()
        g.filter(state(t=0.1 * k, ranges=[5.0] * 16, times=[0.1 * k] * 16, new=range(16)),
                 (0.1, 0.0), (1.0, 1.0), prev)
        sent.insert(0, [prev[0], prev[1]])
        assert seen, "admit was called"
        assert seen[-1] == sent[:guard_mod.HISTORY], k
