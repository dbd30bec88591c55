"""The mission loop: simulated runs of the shipped missions, and every way out of the runner
stops and closes the robot."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest

from navfusion.config import FUSION_METHODS
from navfusion.metrics import summarize
from navfusion.mission_loader import MissionError, load_mission, parse_goal
from navfusion.runner import run_loop, to_world
from navfusion.sim import simulate
from navfusion.telemetry import TelemetryWriter, read_log
from p2dx.clock import SimClock
from p2dx.errors import LinkLost
from p2dx.params import model_params
from p2dx.protocol.sip import Identity
from p2dx.state import RobotState


@pytest.mark.slow
@pytest.mark.parametrize("method", FUSION_METHODS)
def test_paper_mission_reaches_the_goal_without_collision(tmp_path, method):
    m = load_mission("paper", fusion_method=method, log=str(tmp_path / "p.jsonl"))
    r = simulate(m)
    s = r.summary
    assert r.outcome == "goal_reached", (method, s)
    assert s["collisions"] == 0
    assert s["min_clearance_m"] > 0.0
    assert s["final_distance_to_goal_m"] <= 0.2 + 0.05  # true pose within the tolerance
    assert s["path_length_m"] >= math.hypot(15, 5)
    assert s["time_to_goal_s"] < m.limits.timeout_s
    log = read_log(tmp_path / "p.jsonl")
    assert all("true_pose" in c for c in log.cycles)
    assert log.header["fusion"]["method"] == method
    assert log.header["world_geometry"]["segments"]


def test_the_log_of_a_run_recomputes_the_same_summary(tmp_path):
    p = tmp_path / "run.jsonl"
    simulate(load_mission("paper", log=str(p), goals=[parse_goal("5,0")]))
    log = read_log(p)
    assert log.summary is not None
    written = {k: v for k, v in log.summary.items() if k != "type"}
    assert summarize(log.records) == written
    assert written["outcome"] == "goal_reached"


@pytest.mark.slow
def test_waypoints_are_visited_in_order(tmp_path):
    p = tmp_path / "o.jsonl"
    r = simulate(load_mission("obstacles", log=str(p)))
    assert r.outcome == "goal_reached", r.summary
    reached = [e for e in read_log(p).events if e["kind"] == "goal_reached"]
    assert [(e["index"], e["final"]) for e in reached] == [(0, False), (1, True)]
    assert r.summary["waypoints_reached"] == 2


@pytest.mark.slow
def test_goal_and_law_from_the_command_line_are_in_the_log_header(tmp_path):
    from navfusion.mission_loader import parse_law

    p = tmp_path / "h.jsonl"
    m = load_mission("paper", log=str(p), goals=[parse_goal("4,0")],
                     laws=[parse_law("avoid=distance")])
    simulate(m)
    h = read_log(p).header
    assert [o for o in h["overrides"] if not o.startswith("--log")] == [
        "--goal 4,0", "--law avoid=distance"]
    assert h["waypoints"] == [{"x": 4.0, "y": 0.0, "tolerance": 0.2}]
    assert h["fusion"]["controllers"]["avoid"]["covariance"]["law"] == "distance"


def test_timeout_ends_the_run_and_is_the_outcome(tmp_path):
    text = (Path(__file__).resolve().parents[2] / "missions" / "paper.yaml").read_text()
    text = text.replace("timeout_s: 240", "timeout_s: 3")
    (tmp_path / "m.yaml").write_text(text)
    r = simulate(load_mission(tmp_path / "m.yaml"))
    assert r.outcome == "timeout"
    assert 3.0 <= r.summary["time_s"] < 3.3


CRASH = (
    "mission: crash\nworld: paper\nstart: {{x: 0, y: 0, heading_deg: 180}}\n"
    "goal: {{x: -3, y: 0}}\n"
    "limits: {{stop_distance: 0, slow_distance: 0.01, timeout_s: 30, safety: {safety}}}\n"
    "fusion: {{controllers: {{goal: {{}}}}}}\n"
)


def test_a_collision_aborts_the_simulation(tmp_path):
    # no avoidance, no slow-down, no safety filter: the goal controller drives into the
    # corridor's end wall
    (tmp_path / "m.yaml").write_text(CRASH.format(safety="false"))
    p = tmp_path / "c.jsonl"
    r = simulate(load_mission(tmp_path / "m.yaml", log=str(p)))
    assert r.outcome in ("collision", "stall"), r.summary
    kinds = [e["kind"] for e in read_log(p).events]
    assert kinds[-1] == "aborted"
    assert read_log(p).header["safety"]["state"] == "off"
    assert r.summary["safety"] == "off"


@pytest.mark.slow
def test_the_safety_filter_stops_the_same_crash_short_of_the_wall(tmp_path):
    (tmp_path / "m.yaml").write_text(CRASH.format(safety="true"))
    p = tmp_path / "c.jsonl"
    r = simulate(load_mission(tmp_path / "m.yaml", log=str(p)))
    assert r.outcome == "timeout", r.summary  # stopped short of the goal behind the wall
    assert r.summary["collisions"] == 0
    assert r.summary["min_clearance_m"] > 0.0
    assert r.summary["safety_interventions"] > 0
    cyc = read_log(p).cycles
    changed = [c for c in cyc if c["safety"]["changed"]]
    assert changed
    assert all("safety" in c["limits"] for c in changed)
    assert any(c["safety"]["binding"] is not None for c in changed)


def test_start_pose_places_the_odometry_in_the_world():
    st = RobotState(t=0, seq=1, x=1.0, y=0.0, theta=0.0, v=0, omega=0, left_vel=0,
                    right_vel=0, battery_v=12)
    w = to_world(st, 2.0, 3.0, math.pi / 2)
    assert (w.x, w.y, w.theta) == pytest.approx((2.0, 4.0, math.pi / 2))


# ---------------------------------------------------------------- every exit stops the robot


class FakeRobot:
    """The Robot API the runner uses, scripted: ``script(n)`` returns a state or raises."""

    def __init__(self, clock, script):
        self.clock = clock
        self.script = script
        self.identity = Identity("fake", "Pioneer", "p2dx")
        self.params = model_params("p2dx")
        self.description = "fake"
        self.calls: list[str] = []
        self.n = 0
        self.reconnect_ok = False

    def on_event(self, cb):
        return lambda: None

    def enable_motors(self):
        self.calls.append("enable")

    def wait_sip(self, timeout_s=1.0):
        self.n += 1
        self.clock.advance(0.1)
        return self.script(self)

    def wait_connected(self, timeout_s):
        self.calls.append("wait_connected")
        return self.reconnect_ok

    def set_velocity(self, v, w):
        self.calls.append("vel")

    def stop(self):
        self.calls.append("stop")

    def close(self):
        self.calls.append("close")


def _state(r, sonar_t=None):
    """A state at the clock's time; every sonar reads 4 m, last updated at ``sonar_t``
    (default: now, i.e. fresh)."""
    t = r.clock.now()
    ts = t if sonar_t is None else sonar_t
    return RobotState(t=t, seq=r.n, x=0.0, y=0.0, theta=0.0, v=0, omega=0,
                      left_vel=0, right_vel=0, battery_v=12, sonar_range=(4.0,) * 16,
                      sonar_time=(ts,) * 16)


def _run_fake(tmp_path, script, limits=None, **kw):
    clock = SimClock()
    robot = FakeRobot(clock, script)
    for k, v in kw.items():
        setattr(robot, k, v)
    m = load_mission("paper")
    m = replace(m, limits=replace(m.limits, timeout_s=5.0, **(limits or {})))
    w = TelemetryWriter(tmp_path / "f.jsonl")
    r = run_loop(m, robot, clock, w)
    return r, robot, read_log(tmp_path / "f.jsonl")


def _raise_after(n, exc):
    def script(r):
        if r.n > n:
            raise exc
        return _state(r)

    return script


@pytest.mark.parametrize(
    ("exc", "outcome"),
    [(KeyboardInterrupt(), "interrupted"), (LinkLost("gone"), "link_lost"),
     (RuntimeError("bug"), None)],
)
def test_every_way_out_stops_and_closes_the_robot(tmp_path, exc, outcome):
    if outcome is None:
        with pytest.raises(RuntimeError):
            _run_fake(tmp_path, _raise_after(3, exc))
        return
    r, robot, log = _run_fake(tmp_path, _raise_after(3, exc))
    assert r.outcome == outcome
    assert robot.calls[-2:] == ["stop", "close"]
    assert log.events[-1]["kind"] == "aborted"
    assert log.events[-1]["reason"] == outcome
    assert log.summary["outcome"] == outcome
    assert log.summary["cycles"] == 3


def test_an_unexpected_error_still_stops_and_closes(tmp_path):
    clock = SimClock()
    robot = FakeRobot(clock, _raise_after(2, RuntimeError("bug")))
    w = TelemetryWriter(tmp_path / "e.jsonl")
    with pytest.raises(RuntimeError):
        run_loop(load_mission("paper"), robot, clock, w)
    assert robot.calls[-2:] == ["stop", "close"]
    log = read_log(tmp_path / "e.jsonl")
    assert log.summary["outcome"] == "error"
    assert "RuntimeError: bug" in log.events[-1]["detail"]


def test_link_loss_then_reconnect_re_enables_the_motors(tmp_path):
    def script(r):
        if r.n == 3:
            raise LinkLost("gone")
        return _state(r)

    r, robot, log = _run_fake(tmp_path, script, reconnect_ok=True)
    # the loop was steering when the link went: after the reconnect the pose is uncertain by
    # more than the goal tolerance, so the mission ends rather than risk a false success
    assert r.outcome == "link_lost"
    assert [e["kind"] for e in log.events] == ["pose_reanchored", "aborted"]
    i = robot.calls.index("wait_connected")
    assert robot.calls[i + 1] == "enable"
    assert robot.calls[0] == "enable"
    assert robot.calls[-2:] == ["stop", "close"]


@pytest.mark.slow
def test_simulation_is_reproducible_per_seed_and_the_seed_matters():
    goal = [parse_goal("5,0")]

    # Overruns are measured on the wall clock (how busy the machine is), not simulated.
    def simulated(summary):
        return {k: v for k, v in summary.items() if k != "overruns"}

    def run(seed):
        return simulated(simulate(load_mission("paper", goals=goal, seed=seed)).summary)

    a, b, c = run(1), run(1), run(2)
    assert a == b
    assert a["path_length_m"] != c["path_length_m"]
    ideal = simulate(load_mission("paper", goals=goal, seed=1),
                     mock_options={"sonar_noise_m": 0.0}).summary
    assert simulated(ideal) == simulated(simulate(load_mission("paper", goals=goal, seed=2),
                                                  mock_options={"sonar_noise_m": 0.0}).summary)


def test_an_engaged_emergency_stop_aborts_the_run_and_stops_the_robot(tmp_path):
    def script(r):
        st = _state(r)
        return replace(st, estop=True) if r.n >= 4 else st

    r, robot, log = _run_fake(tmp_path, script)
    assert r.outcome == "estop"
    kinds = [e["kind"] for e in log.events]
    assert "estop" in kinds
    assert kinds[-1] == "aborted"
    assert robot.calls[-2:] == ["stop", "close"]


# ---------------------------------------------------------------- blind: no fresh front sonar


def _sonars_freeze_at(n_freeze):
    """Sonars update until SIP ``n_freeze``, then keep their last time stamp (a dead ring)."""
    frozen: list[float] = []

    def script(r):
        if r.n <= n_freeze:
            return _state(r)
        if not frozen:
            frozen.append(r.clock.now() - 0.1)
        return _state(r, sonar_t=frozen[0])

    return script


def test_sonars_that_stop_updating_log_blind_then_abort_the_run(tmp_path):
    # sonars freeze after SIP 5 (t = 0.5 s); stale after fusion.stale_sonar_s = 1 s, so blind
    # from t ~ 1.5 s; limits.blind_abort_s = 1 s later the run aborts (timeout is 5 s)
    r, robot, log = _run_fake(tmp_path, _sonars_freeze_at(5), limits={"blind_abort_s": 1.0})
    assert r.outcome == "blind", r
    assert robot.calls[-2:] == ["stop", "close"]
    blind = [e for e in log.events if e["kind"] == "blind"]
    assert len(blind) == 1
    assert blind[0]["stale_sonars"] == [2, 3, 4, 5]
    assert 1.2 <= blind[0]["since"] <= 1.6
    assert log.events[-1]["kind"] == "aborted"
    assert log.events[-1]["reason"] == "blind"
    assert log.summary["outcome"] == "blind"
    assert blind[0]["since"] + 1.0 <= log.cycles[-1]["t"] <= blind[0]["since"] + 1.2
    # while blind the speed cap acted (the goal controller wants more than 0.1 m/s)
    assert any("blind" in c["limits"] for c in log.cycles if c["t"] > blind[0]["since"])


def test_blind_abort_time_comes_from_the_mission_and_defaults_to_3_s(tmp_path):
    assert load_mission("paper").limits.blind_abort_s == 3.0
    p = tmp_path / "m.yaml"
    p.write_text("mission: b\ngoal: {x: 1, y: 0}\nlimits: {blind_abort_s: 0.5}\n")
    m = load_mission(p)
    assert m.limits.blind_abort_s == 0.5
    assert m.data["limits"]["blind_abort_s"] == 0.5
    p.write_text("mission: b\ngoal: {x: 1, y: 0}\nlimits: {blind_abort_s: -1}\n")
    with pytest.raises(MissionError, match="blind_abort_s"):
        load_mission(p)
    # default 3 s: sonars dead from the start, the run ends blind at ~3 s, not at the timeout
    r, robot, log = _run_fake(tmp_path, lambda r: _state(r, sonar_t=-10.0))
    assert r.outcome == "blind"
    assert 3.0 <= log.summary["time_s"] < 3.3


def test_a_single_blind_first_cycle_is_not_an_event(tmp_path):
    # no sonar has fired before the first SIP: that alone is not worth an event
    r, robot, log = _run_fake(
        tmp_path, lambda r: _state(r, sonar_t=None if r.n > 1 else -10.0))
    assert r.outcome == "timeout"
    assert "blind" not in [e["kind"] for e in log.events]
