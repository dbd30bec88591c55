"""Localisation in the loop, end to end: ``navfusion sim`` on the in-process mock (the SIPs
through the wire, the simulated clock) on the office map with the odometry drifting.

With odometry alone the loop believes it reached room1 while the robot stands well outside the
tolerance; with MCL it is inside it in the true frame. Both runs use the same seed and drift, so
the difference is the pose the loop steered on."""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner

from cli.main import cli
from navfusion.localise.figures import localisation_error
from navfusion.mission_loader import MissionError, load_mission
from navfusion.overrides import parse_goal, parse_pose
from navfusion.telemetry import read_log

DRIFT = "distance_scale=0.03,rotation_scale=-0.04,distance_sigma=0.02,rotation_sigma=0.04"
GOAL = (3.0, 3.0, 0.2)  # room1 of the office map (m)


def _sim(tmp_path, localise: str, *more: str):
    log = tmp_path / f"{localise}.jsonl"
    res = CliRunner().invoke(cli, ["sim", "office", "--goal", "room1", "--odometry-error", DRIFT,
                                   "--localise", localise, "--log", str(log), *more])
    return res, read_log(log)


def _true_miss(lg) -> float:
    x, y, _ = lg.cycles[-1]["true_pose"]
    return math.hypot(GOAL[0] - x, GOAL[1] - y)


@pytest.mark.slow
def test_mcl_reaches_room1_in_the_true_frame_where_odometry_misses_it(tmp_path):
    res_o, odo = _sim(tmp_path, "odometry")
    res_m, mcl = _sim(tmp_path, "mcl")
    assert res_m.exit_code == 0, res_m.output
    # odometry claims the goal on its own pose, the robot is elsewhere
    assert odo.summary["outcome"] == "goal_reached"
    assert _true_miss(odo) > GOAL[2] + 0.1
    assert _true_miss(mcl) <= GOAL[2]
    assert mcl.summary["final_distance_to_goal_m"] == pytest.approx(_true_miss(mcl))
    assert mcl.summary["pose_error_max_m"] < 0.3
    assert math.degrees(mcl.summary["heading_error_max_rad"]) < 10.0
    assert odo.summary["pose_error_max_m"] > mcl.summary["pose_error_max_m"]
    assert "pose error:" in res_m.output
    # the log: the estimate is the cycle's pose, odometry and covariance beside it
    assert mcl.header["localise"]["method"] == "mcl"
    assert odo.header["localise"] == {"method": "odometry"}
    c = mcl.cycles[-1]
    cov = np.array(c["pose_cov"])
    assert cov.shape == (3, 3)
    assert np.all(np.linalg.eigvalsh(cov) >= 0)
    assert c["pose"] != c["odom_pose"]
    assert "pose_cov" not in odo.cycles[-1]
    # the odometry beside the estimate drifted as far as the odometry-only run's pose did
    drift = localisation_error({"pose": c["odom_pose"], "true_pose": c["true_pose"]}
                               for c in mcl.cycles)
    assert drift["pose_error_max_m"] > 0.1


@pytest.mark.slow
def test_a_wrong_start_pose_is_recovered_in_the_loop(tmp_path):
    """--pose 1.0 m and 17 deg off the robot's true place (the mock stays at home): the estimate
    is within 0.3 m and 10 deg after 3 m of travel, and the goal is reached in the true frame."""
    from firmware_mock.physics import odometry_error
    from navfusion.sim import simulate

    m = load_mission("office", goals=[parse_goal("room2")], pose=parse_pose("3.0,7.3,17"),
                     log=str(tmp_path / "r.jsonl"))
    noise = odometry_error({k: float(v) for k, v in (kv.split("=") for kv in DRIFT.split(","))})
    r = simulate(m, mock_options={"odometry_noise": noise, "start": (2.0, 7.0, 0.0)})
    assert r.outcome == "goal_reached"
    lg = read_log(r.log_path)
    p = np.array([c["pose"] for c in lg.cycles])
    t = np.array([c["true_pose"] for c in lg.cycles])
    err = np.hypot(p[:, 0] - t[:, 0], p[:, 1] - t[:, 1])
    ang = np.abs(np.remainder(p[:, 2] - t[:, 2] + math.pi, math.tau) - math.pi)
    travelled = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(t[:, :2], axis=0).T))])
    assert err[0] > 0.5  # it did start wrong
    after = travelled > 3.0
    assert err[after].max() < 0.3
    assert np.degrees(ang[after]).max() < 10.0
    assert lg.summary["final_distance_to_goal_m"] <= 0.2


def test_pose_option_replaces_the_start_and_bad_values_are_usage_errors():
    m = load_mission("office", pose=parse_pose("3,6.5,-90"))
    assert (m.start.x, m.start.y, m.start.heading_deg) == (3.0, 6.5, -90.0)
    assert "--pose 3,6.5,-90" in m.overrides
    for bad, says in (("1,2", "expected X,Y,THETA_DEG"), ("1,2,x", "THETA_DEG must be a number"),
                      ("1,2,400", "-360..360")):
        with pytest.raises(ValueError, match=says):
            parse_pose(bad)
    res = CliRunner().invoke(cli, ["sim", "office", "--pose", "1,2"])
    assert res.exit_code == 2
    assert "--pose" in res.output


def test_localise_defaults_to_mcl_with_a_map_and_needs_one(tmp_path):
    assert load_mission("office").localise == "mcl"
    assert load_mission("paper").localise == "odometry"
    assert load_mission("office", localise="odometry").localise == "odometry"
    f = tmp_path / "m.yaml"
    f.write_text("mission: m\ngoal: {x: 1, y: 0}\nlocalise: mcl\n")
    with pytest.raises(MissionError) as exc:
        load_mission(f)
    assert exc.value.errors[0].startswith(f"{f}:3: localise: mcl needs the mission's map")
    f.write_text("mission: m\nmap: office\ngoal: room1\nlocalise: gps\n")
    with pytest.raises(MissionError, match="must be one of mcl, odometry"):
        load_mission(f)


def test_localisation_error_of_records():
    recs = [{"pose": [0.3, 0.4, 0.1], "true_pose": [0.0, 0.0, 0.0]},
            {"pose": [1.0, 1.0, -0.3], "true_pose": [1.0, 1.0, 0.0]},
            {"pose": [5.0, 5.0, 0.0]}]  # no truth: not counted
    e = localisation_error(recs)
    assert e["pose_error_mean_m"] == pytest.approx(0.25)
    assert e["pose_error_max_m"] == pytest.approx(0.5)
    assert e["heading_error_mean_rad"] == pytest.approx(0.2)
    assert e["heading_error_max_rad"] == pytest.approx(0.3)
    assert set(localisation_error([{"pose": [0, 0, 0]}]).values()) == {None}


def test_ellipses_every_metre_with_the_covariance_axes():
    from navfusion.plot_localise import uncertainty_ellipses

    cov = [[0.04, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.001]]  # std 0.2 m along x, 0.1 y
    cycles = [{"pose": [0.1 * k, 0.0, 0.0], "pose_cov": cov} for k in range(31)]
    ell = uncertainty_ellipses(cycles, every_m=1.0, sigmas=2.0)
    assert [round(e[0], 6) for e in ell] == [0.0, 1.0, 2.0, 3.0]
    x, y, w, h, a = ell[0]
    assert (w, h) == (pytest.approx(0.8), pytest.approx(0.4))
    assert abs(math.remainder(a, 180.0)) == pytest.approx(0.0, abs=1e-9)  # long axis along x
    assert uncertainty_ellipses([{"pose": [0, 0, 0]}]) == []


def test_goals_carried_between_the_map_and_the_odometry_frame():
    """A correction of 1 m east and 90 deg: a map point reaches the loop's frame by it and
    comes back; the goal radius shrinks by two position stds, at most by half."""
    from types import SimpleNamespace

    from navfusion.run_localise import Localisation

    loc = Localisation.__new__(Localisation)
    loc.estimate = SimpleNamespace(x=1.0, y=0.0, theta=math.pi / 2,
                                   cov=np.diag([0.0025, 0.0004, 0.01]))
    loc._odom = SimpleNamespace(x=0.0, y=0.0, theta=0.0)
    # 1 m ahead of the estimate (north in the map) is 1 m ahead of the odometry pose (east)
    assert loc.to_odom(1.0, 1.0) == (pytest.approx(1.0), pytest.approx(0.0))
    back = loc.to_map(np.array([[1.0, 0.0], [0.0, -2.0]]))
    assert back.tolist() == [[pytest.approx(1.0), pytest.approx(1.0)],
                             [pytest.approx(3.0), pytest.approx(0.0)]]
    assert loc.tolerance(0.5) == pytest.approx(0.5 - 2 * 0.05)
    assert loc.tolerance(0.1) == pytest.approx(0.05)  # at most half
