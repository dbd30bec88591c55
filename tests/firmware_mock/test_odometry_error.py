# ruff: noqa: PT018
"""The mock's odometry error (issue 16 item 1): scale and random-walk drift in what the
encoders report, the true pose untouched; seeded; off by default; set in a world or on the CLI."""

from __future__ import annotations

import math

import pytest
from click.testing import CliRunner

import firmware_mock
from cli.main import cli
from firmware_mock import MockRobot
from firmware_mock.physics import Drive, OdometryNoise, odometry_error
from firmware_mock.world import load_world_text
from p2dx.yamlsource import YamlSourceError


def _drive_straight(noise: OdometryNoise, metres: float, seed: int | None = 0) -> Drive:
    d = Drive(noise=noise, seed=seed)
    d.set_vel(500.0)
    for _ in range(100_000):  # bounded: 5 m at 0.5 m/s is ~1000 steps of 10 ms
        if d.x >= metres:
            break
        d.step(0.01, enabled=True)
    return d


def test_two_percent_scale_reports_5_1_m_for_a_true_5_m():
    d = _drive_straight(OdometryNoise(distance_scale=0.02), 5.0)
    assert d.x == pytest.approx(5.0, abs=0.006)  # one 10 ms step at 0.5 m/s past the line
    assert d.y == 0.0 and d.theta == 0.0
    assert d.odo_x / 1000.0 == pytest.approx(1.02 * d.x, rel=1e-9)
    assert d.odo_x / 1000.0 == pytest.approx(5.1, abs=0.007)


def test_rotation_scale_makes_a_true_turn_read_long():
    d = Drive(noise=OdometryNoise(rotation_scale=0.05), seed=0)
    d.set_rvel(45.0)
    turned = 0.0
    for _ in range(10_000):
        if turned >= math.pi / 2:
            break
        th0 = d.theta
        d.step(0.01, enabled=True)
        turned += math.remainder(d.theta - th0, math.tau)
    assert d.odo_th == pytest.approx(1.05 * turned, rel=1e-9)


def test_random_walk_is_seeded_and_grows_with_distance():
    n = OdometryNoise(distance_sigma=0.05, rotation_sigma=0.05)
    a, b, c = (_drive_straight(n, 5.0, seed=s) for s in (3, 3, 4))
    assert (a.odo_x, a.odo_y, a.odo_th) == (b.odo_x, b.odo_y, b.odo_th)
    assert (a.odo_x, a.odo_th) != (c.odo_x, c.odo_th)
    # straight true path: only the odometry strays
    assert a.y == 0.0 and a.theta == 0.0
    errs = [abs(_drive_straight(n, 5.0, seed=s).odo_x / 1000.0 - 5.0) for s in range(12)]
    # sigma after 5 m is 0.05 * sqrt(5) = 0.11 m: the spread is there and of that size
    rms = math.sqrt(sum(e * e for e in errs) / len(errs))
    assert 0.04 < rms < 0.3


def test_off_by_default_odometry_equals_the_true_pose():
    d = _drive_straight(OdometryNoise(), 5.0)
    assert d.odo_x / 1000.0 == pytest.approx(d.x, abs=1e-9)
    assert not OdometryNoise().enabled
    assert OdometryNoise(distance_scale=0.02).enabled


def test_world_yaml_sets_the_mock_odometry_error():
    w = load_world_text("world: w\nodometry_error: {distance_scale: 0.02, rotation_sigma: 0.01}\n")
    assert w.odometry_error == {"distance_scale": 0.02, "rotation_sigma": 0.01}
    robot = MockRobot(w, seed=1)
    assert robot.drive.noise == OdometryNoise(distance_scale=0.02, rotation_sigma=0.01)
    # an explicit model wins over the world's
    assert MockRobot(w, odometry_noise=OdometryNoise()).drive.noise == OdometryNoise()
    assert MockRobot("paper").drive.noise == OdometryNoise()


@pytest.mark.parametrize(("text", "where", "what"), [
    ("world: w\nodometry_error: {distance_scal: 0.02}\n", ":2", "distance_scal"),
    ("world: w\nodometry_error:\n  distance_scale: abc\n", ":3", "distance_scale"),
    ("world: w\nodometry_error:\n  rotation_sigma: -0.1\n", ":", "rotation_sigma"),
    ("world: w\nodometry_error: 3\n", ":2", "odometry_error"),
])
def test_bad_odometry_error_names_file_line(text, where, what):
    with pytest.raises(YamlSourceError) as ei:
        load_world_text(text, "w.yaml")
    msg = str(ei.value)
    assert msg.startswith("w.yaml" + where) and what in msg, msg


def test_odometry_error_rejects_unknown_keys_and_bad_values():
    with pytest.raises(ValueError, match="unknown"):
        odometry_error({"scale": 0.1})
    with pytest.raises(ValueError, match="above -1"):
        odometry_error({"distance_scale": -1.0})


def test_mock_cli_option_reaches_the_robot(monkeypatch):
    got = []
    monkeypatch.setattr(firmware_mock, "serve_tcp",
                        lambda robot, host, port, stop, on_event: got.append(robot.drive.noise))
    r = CliRunner().invoke(cli, ["mock", "--tcp", "8101", "--world", "empty",
                                 "--odometry-error", "distance_scale=0.02,rotation_sigma=0.05"])
    assert r.exit_code == 0, r.output
    assert got == [OdometryNoise(distance_scale=0.02, rotation_sigma=0.05)]
    r = CliRunner().invoke(cli, ["mock", "--tcp", "8101", "--odometry-error", "bogus=1"])
    assert r.exit_code == 2 and "--odometry-error" in r.stderr and "bogus" in r.stderr
    assert len(got) == 1
