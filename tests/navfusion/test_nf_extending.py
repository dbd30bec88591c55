"""The extension points work as docs/architecture.md says: a controller, a law, a fusion method
and an observation source are each one module (nf_examples.py) plus one registration, and a
robot with another sonar ring runs through the same loop."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest

from navfusion import ControllerSpec, LawSpec, build_loop, preset, validate_spec
from navfusion.controllers import CONTROLLERS
from navfusion.fusers import METHODS
from navfusion.laws import LAWS
from navfusion.sonar import SonarRing, SonarSource
from p2dx.params import SonarPose, model_params
from tests.navfusion.nf_examples import CRUISE, FIRST, FLAT, RangeBoardSource
from tests.navfusion.nf_helpers import World, make_state, run_closed_loop

P = model_params("p2dx")
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def registered():
    """The three examples registered (the one line each), removed again afterwards."""
    CONTROLLERS.register(CRUISE)
    LAWS.register(FLAT)
    METHODS.register(FIRST)
    yield
    CONTROLLERS.unregister("cruise")
    LAWS.unregister("flat")
    METHODS.unregister("first")


def _spec(method: str = "dif", law: LawSpec | None = None):
    base = preset("default")
    cruise = ControllerSpec("cruise", law or LawSpec("constant", {}), {"speed": 0.25})
    return dataclasses.replace(base, method=method, controllers=(cruise,), prior="none")


def test_a_registered_controller_is_validated_and_run(registered):
    loop = build_loop(_spec(), P, (10.0, 0.0), 0.2)
    rec = loop.step(make_state(t=0.0))
    assert rec.controllers["cruise"].u == (0.25, 0.0)
    assert rec.cmd == pytest.approx((0.25, 0.0))  # alone and without a prior: its proposal
    bad = dataclasses.replace(_spec(), controllers=(ControllerSpec(
        "cruise", LawSpec("constant", {}), {"sped": 0.2}),))
    assert "did you mean 'speed'" in str(validate_spec(bad)[0])


def test_a_registered_law_is_validated_and_bound(registered):
    loop = build_loop(_spec(law=LawSpec("flat", {"sigma": 0.5})), P, (10.0, 0.0), 0.2)
    assert loop.step(make_state()).controllers["cruise"].info == (4.0, 4.0)
    problems = validate_spec(_spec(law=LawSpec("flat", {"sigma": 50.0})))
    assert [p.path[-1] for p in problems] == ["sigma"]
    # a law no controller allows is refused for that controller
    wrong = dataclasses.replace(preset("default"), controllers=(
        ControllerSpec("goal", LawSpec("flat", {})),))
    assert "does not apply to controller 'goal'" in str(validate_spec(wrong)[0])


def test_a_registered_fusion_method_runs_in_the_loop(registered):
    spec = dataclasses.replace(preset("default"), method="first")
    assert validate_spec(spec) == []
    loop = build_loop(spec, P, (10.0, 3.0), 0.2)
    rec = loop.step(make_state())
    goal = rec.controllers["goal"].u  # first in run order, and it has an opinion
    assert rec.fused.u == pytest.approx(goal)
    assert rec.method == "first"


def test_unregistered_names_are_refused():
    assert "unknown fusion method 'first'" in str(
        validate_spec(dataclasses.replace(preset("default"), method="first"))[0])
    with pytest.raises(ValueError, match="already registered"):
        CONTROLLERS.register(CONTROLLERS["goal"])


def test_an_observation_source_reaches_every_stage_and_goes_stale():
    board = RangeBoardSource([(0.0, 1.5), (0.3, 1.2)], max_age_s=0.25)
    sources = (SonarSource(SonarRing.from_params(P), 1.0), board)
    loop = build_loop(preset("default"), P, (10.0, 0.0), 0.2, sources=sources)
    seen = []
    for k in range(8):
        rec = loop.step(make_state(t=0.1 * k, seq=k + 1, x=0.01 * k))
        seen.append(rec.observations.get("range_board"))
    assert [o.range_m for o in seen] == [1.5, 1.5, 1.5, 1.2, 1.2, 1.2, 1.2, 1.2]
    assert [o.stale for o in seen] == [False, False, False, False, False, False, True, True]
    assert seen[4].age_s == pytest.approx(0.1)
    assert seen[5].pose == seen[3].pose == (pytest.approx(0.03), 0.0, 0.0)  # pose at capture
    assert rec.observations.stale_sources == ("range_board",)


# -- a robot with another sonar ring ----------------------------------------------------------

_DEG = math.radians
# eight transducers, numbered in an order unlike a Pioneer's: the roles come from the poses
EIGHT = (
    SonarPose(0.20, -0.04, _DEG(-15)),   # 0 front, right of centre
    SonarPose(-0.15, 0.17, _DEG(90)),    # 1 left rear
    SonarPose(0.20, 0.04, _DEG(15)),     # 2 front, left of centre
    SonarPose(0.10, -0.17, _DEG(-90)),   # 3 right front
    SonarPose(0.16, 0.12, _DEG(55)),     # 4 front left
    SonarPose(0.10, 0.17, _DEG(90)),     # 5 left front
    SonarPose(0.16, -0.12, _DEG(-55)),   # 6 front right
    SonarPose(-0.15, -0.17, _DEG(-90)),  # 7 right rear
)
EIGHT_MODEL = dataclasses.replace(P, name="eight", sonar_poses=EIGHT)


def test_ring_roles_come_from_the_model_poses():
    ring = SonarRing.from_params(EIGHT_MODEL)
    assert ring.front == (4, 2, 0, 6)
    assert ring.limit_front == (2, 0)
    assert ring.side_pairs == (5, 1, 3, 7)
    pioneer = SonarRing.from_params(P)
    assert pioneer.front == (1, 2, 3, 4, 5, 6)
    assert pioneer.limit_front == (2, 3, 4, 5)
    assert pioneer.side_pairs == (0, 15, 7, 8)


@pytest.mark.parametrize(("walls", "circles", "reached"), [
    ([((3.0, -20.0), (3.0, 20.0))], [], False),  # a wall across the way: avoid, never touch
    ([], [((3.0, 0.3), 0.3)], True),              # a post just off the line: round it
])
def test_a_robot_with_another_ring_avoids_obstacles(walls, circles, reached):
    world = World(segments=walls, circles=circles, params=EIGHT_MODEL)
    loop = build_loop(preset("default"), EIGHT_MODEL, (6.0, 0.0), 0.2)
    poses, recs = run_closed_loop(loop, world, steps=400)
    assert min(world.clearance(x, y) for x, y, _ in poses) > 0.05
    assert len(recs[-1].sonar) == 8
    assert any(r.controllers["avoid"].info[1] > 0.0 for r in recs)  # its front sonars see it
    assert recs[-1].goal_reached is reached


def test_the_limiter_watches_the_rings_own_front():
    loop = build_loop(preset("default"), EIGHT_MODEL, (6.0, 0.0), 0.2)
    near = [5.0] * 8
    near[2] = 0.25  # 15 deg left, inside the limiter's cone
    assert loop.step(make_state(ranges=near, seq=1)).cmd.v == 0.0
    side = [5.0] * 8
    side[4] = 0.25  # 55 deg left: avoid's business, not the limiter's
    assert "stop" not in loop.step(make_state(ranges=side, seq=2, t=0.1)).limits


def test_a_robot_with_another_ring_centres_in_a_corridor():
    walls = [((-1.0, 1.0), (20.0, 1.0)), ((-1.0, -1.0), (20.0, -1.0))]
    world = World(segments=walls, params=EIGHT_MODEL)
    loop = build_loop(preset("default"), EIGHT_MODEL, (15.0, 0.0), 0.2)
    _, recs = run_closed_loop(loop, world, start=(0.0, 0.4, 0.0), steps=200)
    assert any(r.controllers["corridor"].info[1] > 0.0 for r in recs)  # uses pairs 5/1, 3/7
    assert abs(recs[-1].pose[1]) < 0.15


def test_validating_a_mission_imports_no_simulator():
    code = (
        "import sys; from click.testing import CliRunner; from cli.main import cli; "
        "r = CliRunner().invoke(cli, ['validate', 'paper']); assert r.exit_code == 0, r.output; "
        "bad = [m for m in sys.modules if m.startswith(('navfusion.sim', 'navfusion.runner', "
        "'firmware_mock'))]; assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, timeout=60)


def test_sonar_readings_carry_mount_capture_time_and_robot_pose():
    """What an echo memory consumes: per transducer range, mount, capture time, robot pose at
    capture; a reading that outlives the stale age is marked, not reused as fresh."""
    src = SonarSource(SonarRing.from_params(P), max_age_s=0.5)
    ranges = [None] * 16
    ranges[3] = 1.2
    first = dataclasses.replace(
        make_state(x=1.0, y=2.0, theta=0.5, t=10.0, ranges=ranges), sonar_new=frozenset({3}))
    obs = src.observe(first)
    (r,) = obs.readings()
    assert (r.index, r.range_m, r.t, r.stale) == (3, 1.2, 10.0, False)
    assert r.robot_pose == (1.0, 2.0, 0.5)
    assert r.mount == P.sonar_poses[3]
    assert (obs.t, obs.pose, obs.fresh[3]) == (10.0, (1.0, 2.0, 0.5), 1.2)
    # 0.6 s later, no new echo and the robot has moved: stale, logged with its old pose
    later = dataclasses.replace(first, t=10.6, x=1.3, sonar_new=frozenset())
    obs = src.observe(later)
    (r,) = obs.readings()
    assert r.stale
    assert r.robot_pose == (1.0, 2.0, 0.5)
    assert r.age_s == pytest.approx(0.6)
    assert obs.fresh[3] is None
    assert obs.stale_indices == (3,)
    assert obs.stale
