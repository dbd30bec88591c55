"""The CAN source on python-can's virtual bus against the simulated board: readings with bus
time stamps, and every fault counted, reported as an event and answered by a slow-down."""

from __future__ import annotations

import math

import can
import pytest

from navfusion.presets import preset
from navfusion.safety.guard import SafetyGuard
from navfusion.sources.can_records import CanRangeObservation
from p2dx.can_range import RangeLayout, Status
from p2dx.params import model_params
from tests.can.can_rig import Rig, state

SPEC = preset("default")
BLIND_V = SPEC.limits.blind_speed_m_s


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def guard_cmd(obs: CanRangeObservation, t: float) -> tuple[tuple[float, float], tuple[str, ...]]:
    """What the safety guard lets through of a brisk (0.4 m/s, 0) with this observation."""
    g = SafetyGuard(SPEC, model_params("p2dx"))
    rec = g.filter(state(t), (0.4, 0.0), (400.0, 10.0), (0.0, 0.0), (obs.echoes,))
    return rec.cmd, rec.flags


def assert_slowed(obs: CanRangeObservation, t: float) -> None:
    cmd, flags = guard_cmd(obs, t)
    assert any(f.startswith("blind:can:") for f in flags), flags
    assert 0.0 <= cmd[0] <= BLIND_V + 1e-9


def test_readings_match_the_geometry_and_carry_bus_time(rig):
    obs = rig.run(1.0)
    r0 = obs.readings[0]
    # the low box's face at x = 1.35 m, the sensor at x = 0.26 m
    assert r0.status == "valid"
    assert r0.range_m == pytest.approx(1.09, abs=0.005)
    assert not r0.stale
    assert 0.0 <= r0.age_s <= 0.02 + 1e-9
    assert obs.blind == ()
    assert obs.bus_ok
    cmd, flags = guard_cmd(obs, 1.0)
    assert not any(f.startswith("blind") for f in flags)
    # the bus opened at the first cycle (0.1 s): 0.9 s of 2 sensors at 50 frames/s since
    assert rig.source.counters.range_frames == round(0.9 * 50 * 2)
    assert rig.source.counters.frame_errors == 0
    assert rig.source.counters.lost_frames == 0


def test_the_board_is_below_the_sonar_plane(rig):
    world = rig.world
    assert math.isinf(float(world.raycast(0.26, 0.0, 0.0)))  # the sonars' view
    assert float(world.raycast(0.26, 0.0, 0.0, low=True)) == pytest.approx(1.09)


def test_a_silent_sensor_is_an_event_a_blind_sensor_and_a_slow_down(rig):
    rig.run(1.0)
    rig.board.add_fault("silence", 1.0, duration_s=1.0, sensors=(1,))
    obs = rig.run(1.8)
    assert "can_sensor_silent" in rig.kinds()
    assert obs.blind == ("1",)
    assert obs.readings[1].stale
    assert not obs.readings[0].stale
    assert_slowed(obs, 1.8)
    obs = rig.run(2.5)
    assert "can_sensor_back" in rig.kinds()
    assert obs.blind == ()
    assert rig.source.counters.silent == 1


def test_a_missed_heartbeat_blinds_the_whole_board(rig):
    rig.run(1.0)
    rig.board.add_fault("silence", 1.0, duration_s=1.0)
    obs = rig.run(1.8)
    assert "can_heartbeat_missed" in rig.kinds()
    assert obs.blind == ("0", "1")
    assert obs.stale
    assert_slowed(obs, 1.8)
    rig.run(2.6)
    assert "can_heartbeat_back" in rig.kinds()


def test_corrupt_frames_are_dropped_counted_reported_and_slow_the_robot(rig):
    rig.run(0.5)
    rig.board.add_fault("corrupt", 0.5, duration_s=0.5)
    obs = rig.run(1.0)
    assert rig.source.counters.frame_errors > 10
    assert "can_frame_error" in rig.kinds()
    assert obs.blind  # within silent_s of the last bad frame: its sensor is suspect
    assert_slowed(obs, 1.0)
    obs = rig.run(1.5)
    assert obs.blind == ()
    assert obs.readings[0].range_m == pytest.approx(1.09, abs=0.005)  # no corrupt value kept


def test_dropped_frames_show_as_counter_gaps_then_silence(rig):
    rig.run(0.5)
    rig.board.add_fault("drop", 0.5, duration_s=0.6, sensors=(0,))
    obs = rig.run(1.0)
    assert "can_sensor_silent" in rig.kinds()
    assert "0" in obs.blind
    assert_slowed(obs, 1.0)
    rig.run(1.5)
    assert rig.source.counters.lost_frames >= 25


def test_delayed_frames_go_stale(rig):
    rig.run(0.5)
    rig.board.add_fault("delay", 0.5, duration_s=2.0, delay_s=0.5)
    obs = rig.run(0.9)
    assert "can_heartbeat_missed" in rig.kinds() or "can_sensor_silent" in rig.kinds()
    assert obs.readings[0].stale
    assert_slowed(obs, 0.9)


def test_a_saturated_reading_is_a_fault_and_an_obstacle_at_the_minimum_range():
    r = Rig()
    try:
        obs = r.run(0.5, x=1.07)  # the sensor 2 cm from the box's face: below its 4 cm
        assert "can_reading_fault" in r.kinds()
        r0 = obs.readings[0]
        assert r0.status == "saturated"
        assert r0.range_m == pytest.approx(0.04)
        assert not r0.stale
        assert "0" in obs.blind
        cmd, _ = guard_cmd(obs, 0.5)
        assert cmd[0] == 0.0  # an obstacle 4 cm ahead: no forward motion
    finally:
        r.close()


def test_an_implausible_range_is_a_fault(rig):
    rig.run(0.5)
    rig.board.add_fault("silence", 0.5, duration_s=0.5, sensors=(0,))  # the board's own stop
    tx = can.Bus(interface="virtual", channel=rig.channel, preserve_timestamps=True)
    try:
        cid, data = RangeLayout().encode_range(0, 9000, 100, Status.VALID, 25)  # 9 m > 4 m
        tx.send(can.Message(arbitration_id=cid, data=data, is_extended_id=False,
                            timestamp=0.555))
        obs = rig.run(0.6)
    finally:
        tx.shutdown()
    ev = [e for e in rig.events if e.kind == "can_reading_fault"]
    assert ev
    assert ev[0].fields["status"] == "implausible"
    assert obs.readings[0].range_m is None
    assert "0" in obs.blind
    assert_slowed(obs, 0.6)


def test_error_frames_and_bus_off_are_events_and_bus_off_blinds(rig):
    rig.run(0.5)
    rig.board.add_fault("error_frame", 0.5, duration_s=0.2)
    rig.run(0.7)
    assert "can_error_frame" in rig.kinds()
    assert rig.source.counters.error_frames >= 10
    assert rig.kinds().count("can_error_frame") <= 2  # repeated: once per second at most
    obs = rig.run(0.8)  # 0.1 s after the last error frame: frames may be lost, slow down
    assert obs.blind == ("0", "1")
    assert_slowed(obs, 0.8)
    obs = rig.run(1.0)
    assert obs.blind == ()
    rig.board.add_fault("bus_off", 1.0, duration_s=0.5)
    obs = rig.run(1.3)
    assert "can_bus_off" in rig.kinds()
    assert not obs.bus_ok
    assert obs.blind == ("0", "1")
    assert_slowed(obs, 1.3)
    obs = rig.run(2.5)
    assert "can_bus_restarted" in rig.kinds()
    assert obs.bus_ok
    assert obs.blind == ()


def test_a_bus_that_disappears_is_reopened_when_it_returns():
    attempts = {"n": 0, "fail": 0}

    def factory(settings):
        attempts["n"] += 1
        if attempts["fail"] > 0:
            attempts["fail"] -= 1
            raise can.CanInterfaceNotImplementedError("adapter unplugged (test)")
        return can.Bus(**settings.bus_kwargs())

    r = Rig(bus_factory=factory)
    try:
        r.run(0.5)
        attempts["fail"] = 2  # the next two opening attempts fail
        r.source.bus.shutdown()  # the adapter vanishes: the next read raises
        obs = r.run(0.6)
        assert "can_bus_lost" in r.kinds()
        assert not obs.bus_ok
        assert obs.blind == ("0", "1")
        assert_slowed(obs, 0.6)
        obs = r.run(2.0)  # retried at 1.6 s (fails), then 2.6 s...
        assert "can_bus_back" not in r.kinds()
        obs = r.run(3.9)
        assert "can_bus_back" in r.kinds()
        assert obs.bus_ok
        assert obs.blind == ()
        assert r.source.counters.bus_lost == 1
        assert r.source.counters.reconnects == 1
        # the silence while the bus was gone is the bus's: no silent-sensor episode after it
        after = r.kinds()[r.kinds().index("can_bus_back"):]
        assert "can_sensor_silent" not in after
        assert "can_heartbeat_missed" not in after
        assert obs.readings[0].range_m == pytest.approx(1.09, abs=0.005)
    finally:
        r.close()
