"""The plain-tick loop (firmware_mock/plain_ticks.py, in Python and compiled:
firmware_mock/ticks_compiled.py) gives the general tick path's bytes and floats exactly, and
leaves to the general path every tick it must not run."""

from __future__ import annotations

import random
from dataclasses import asdict

import pytest

import firmware_mock.controller as controller
from firmware_mock import MockRobot, Pose
from firmware_mock.link import Faults
from firmware_mock.physics import OdometryNoise
from firmware_mock.ticks_compiled import AVAILABLE
from p2dx.protocol.commands import Cmd, encode_command, encode_vel2

SYNC = [encode_command(c) for c in (0, 1, 2)] + [encode_command(Cmd.OPEN)]


def snapshot(r: MockRobot) -> tuple:
    """Everything a tick can change, compared with == (floats bit for bit)."""
    d = r.drive
    return (
        r._tick, d.x, d.y, d.theta, d.v, d.w, d.odo_x, d.odo_y, d.odo_th, d.enc_left,
        d.enc_right, d._free, d.stall_left, d.stall_right, d.bumpers_front, d.bumpers_rear,
        d.collisions, asdict(r.counters), r.watchdog_tripped, r._slot, list(r._fired),
        r.output_queued, r.uart.bytes_sent,
    )


def drive_script(seed: int, steps: int, *, vel2: bool = False, modes: bool = False,
                 pauses: bool = False) -> list[tuple[float, list[bytes]]]:
    """Random commands at random times: (time step s, packets sent before advancing)."""
    rng = random.Random(seed)
    out: list[tuple[float, list[bytes]]] = []
    for _ in range(steps):
        pk: list[bytes] = []
        u = rng.random()
        if vel2 and u < 0.3:
            pk.append(encode_vel2(rng.randint(-20, 20), rng.randint(-20, 20)))
        elif modes and u < 0.1:
            pk.append(encode_command(Cmd.MOVE, rng.randint(-400, 400)))
        elif modes and u < 0.2:
            pk.append(encode_command(Cmd.HEAD, rng.randint(-180, 180)))
        elif modes and u < 0.25:
            pk.append(encode_command(Cmd.ENABLE, rng.randint(0, 1)))
        elif modes and u < 0.27:
            pk.append(encode_command(Cmd.ESTOP))
        elif u < 0.85:
            pk.append(encode_command(Cmd.VEL, rng.choice([0, 150, 400, 700, -300])))
            pk.append(encode_command(Cmd.RVEL, rng.randint(-60, 60)))
        dt = rng.choice([0.003, 0.01, 0.037, 0.05, 0.1, 0.25])
        if pauses and rng.random() < 0.05:
            dt = 2.6  # past the 2 s firmware watchdog
        out.append((dt, pk))
    return out


START = Pose(1.0, 1.0, 0.3)


def play(fast: bool, script, world="paper", compiled: bool = False, start: Pose = START,
         **kw) -> list:
    r = MockRobot(world, start=start, seed=3, sonar_noise_m=0.01, **kw)
    r.fast_ticks = fast
    r.compiled = compiled  # the sonar's cast too: compare like with like
    for p in SYNC:
        r.receive(p)
        r.advance_to(r.now + 0.05)
    r.receive(encode_command(Cmd.ENABLE, 1))
    trace = []
    t = r.now
    for dt, pk in script:
        for p in pk:
            r.receive(p)
        t += dt
        r.advance_to(t)
        trace.append((r.read_output(t), snapshot(r)))
    return trace


COMPILED = [False, pytest.param(True, marks=pytest.mark.skipif(
    not AVAILABLE, reason="numba (the fast extra) is not installed"))]


@pytest.mark.parametrize("compiled", COMPILED)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fast_and_general_ticks_send_the_same_bytes_and_reach_the_same_poses(seed, compiled):
    script = drive_script(seed, 600)
    fast, slow = play(True, script, compiled=compiled), play(False, script, compiled=compiled)
    assert fast == slow
    last = fast[-1][1]
    assert last[16] > 0, "the script never hit a wall: the collision path went untested"
    assert sum(len(b) for b, _ in fast) > 10_000  # SIPs went out all along


@pytest.mark.parametrize("compiled", COMPILED)
def test_wheel_commands_position_modes_motors_off_and_estop_agree(compiled):
    script = drive_script(7, 800, vel2=True, modes=True)
    assert play(True, script, compiled=compiled) == play(False, script, compiled=compiled)


@pytest.mark.parametrize("compiled", COMPILED)
def test_the_watchdog_trips_at_the_same_tick_on_both_paths(compiled):
    script = drive_script(11, 400, pauses=True)
    fast, slow = play(True, script, compiled=compiled), play(False, script, compiled=compiled)
    assert fast == slow
    assert fast[-1][1][17]["watchdog_trips"] > 0


@pytest.mark.parametrize("compiled", COMPILED)
def test_mobilesim_profile_agrees_all_sonar_each_cycle_and_a_warning_watchdog(compiled):
    script = drive_script(5, 400, pauses=True)
    fast = play(True, script, profile="mobilesim", compiled=compiled)
    assert fast == play(False, script, profile="mobilesim", compiled=compiled)
    assert fast[-1][1][17]["watchdog_warnings"] > 0


@pytest.mark.parametrize("compiled", COMPILED)
def test_an_empty_world_and_an_unpaced_uart_agree(compiled):
    script = drive_script(9, 300)
    kw = dict(world=None, paced=False, compiled=compiled)
    assert play(True, script, **kw) == play(False, script, **kw)


@pytest.mark.parametrize("compiled", COMPILED)
def test_a_start_heading_beyond_pi_and_whole_number_poses_agree(compiled):
    # a start pose straight from YAML: ints, a heading past pi (the kernel waits until the
    # first tick has wrapped it)
    script = drive_script(4, 200)
    kw = dict(compiled=compiled, start=Pose(1, 1, 4))
    assert play(True, script, **kw) == play(False, script, **kw)


@pytest.mark.skipif(not AVAILABLE, reason="numba (the fast extra) is not installed")
def test_the_compiled_kernel_runs_most_ticks(monkeypatch):
    import firmware_mock.plain_ticks as pt

    ticks = []
    kernel = pt._kernel()

    def spy(tick, n, *a):
        out = kernel(tick, n, *a)
        ticks.append(out[0] - tick)
        return out

    monkeypatch.setattr(pt, "_KERNEL", [spy])
    trace = play(True, drive_script(1, 100), compiled=True)
    assert sum(ticks) > 0.85 * (trace[-1][1][0] - trace[0][1][0])


def count_plain_ticks(monkeypatch) -> list[int]:
    """Patch the loop to count the ticks it runs."""
    ran: list[int] = []
    real = controller.run_plain_ticks

    def spy(robot, n, *a):
        t0 = robot._tick
        real(robot, n, *a)
        ran.append(robot._tick - t0)

    monkeypatch.setattr(controller, "run_plain_ticks", spy)
    return ran


def test_the_common_case_does_take_the_plain_loop(monkeypatch):
    ran = count_plain_ticks(monkeypatch)
    trace = play(True, drive_script(1, 100))
    ticks = trace[-1][1][0] - trace[0][1][0]
    assert sum(ran) > 0.9 * ticks  # the ticks left: before ENABLE, around the first SIP


@pytest.mark.parametrize("case", ["odometry_noise", "slip", "fault", "peripheral", "forced_off"])
def test_the_plain_loop_is_never_taken_where_it_must_not_be(monkeypatch, case):
    ran = count_plain_ticks(monkeypatch)
    kw: dict = {}
    if case == "odometry_noise":
        kw["odometry_noise"] = OdometryNoise(distance_sigma=0.01)
    elif case == "slip":
        kw["odometry_noise"] = OdometryNoise(slip_sigma=0.01)
    elif case == "fault":
        f = Faults()
        f.add("drop", 1e9)  # listed, never due: its mere presence sends ticks the general way
        kw["faults"] = f
    r = MockRobot("paper", start=Pose(1.0, 1.0, 0.3), **kw)
    if case == "peripheral":
        seen = []

        class Probe:
            def tick(self, t, x, y, th):
                seen.append((t, x, y, th))

        r.peripherals.append(Probe())
    if case == "forced_off":
        r.fast_ticks = False
    for p in [*SYNC, encode_command(Cmd.ENABLE, 1), encode_command(Cmd.VEL, 200)]:
        r.receive(p)
        r.advance_to(r.now + 0.05)
    r.advance_to(r.now + 3.0)
    assert sum(ran) == 0
    assert r.drive.x > 1.2  # it did drive (the general path ran the ticks)
    if case == "peripheral":
        assert len(seen) > 300  # every tick reached the peripheral


def test_the_loop_stops_before_the_watchdog_tick(monkeypatch):
    r = MockRobot("paper", start=Pose(1.0, 1.0, 0.3))
    for p in [*SYNC, encode_command(Cmd.ENABLE, 1), encode_command(Cmd.VEL, 200)]:
        r.receive(p)
        r.advance_to(r.now + 0.05)
    last = r._last_cmd_t
    r.advance_to(last + 1.5)
    assert controller.plain(r)
    r.advance_to(last + 3.0)  # the watchdog (2 s) trips on the way, in the general path
    assert r.watchdog_tripped
    assert r.counters.watchdog_trips == 1
    assert not controller.plain(r)
    assert r.drive.v == 0.0  # halted by the watchdog (200 mm/s at 300 mm/s^2: 0.67 s)


def test_a_delayed_packet_keeps_the_ticks_on_the_general_path(monkeypatch):
    ran = count_plain_ticks(monkeypatch)
    f = Faults()
    f.add("delay", 0.31, duration_s=1e9, delay_s=1.0, count=1)  # the first SIP: 1 s late
    r = MockRobot("paper", start=Pose(1.0, 1.0, 0.3), faults=f)
    for p in [*SYNC, encode_command(Cmd.ENABLE, 1), encode_command(Cmd.VEL, 200)]:
        r.receive(p)
        r.advance_to(r.now + 0.05)
    assert not r._delayed
    assert r.now == pytest.approx(0.3)
    r.advance_to(r.now + 0.1)
    assert len(r._delayed) == 1
    f.faults.clear()  # no fault left, but the packet is still held back
    t_out = r._delayed[0][0]
    r.advance_to(t_out - 0.02)
    assert sum(ran) == 0
    assert r._delayed
    r.advance_to(t_out + 0.5)  # released at its time; then the plain loop takes over
    assert not r._delayed
    assert sum(ran) > 20
