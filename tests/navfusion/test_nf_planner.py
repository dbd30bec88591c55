"""The planning controller (navfusion/controllers/planner.py): it maps what the sonars see,
plans round what blocks the straight way, and so takes the fused loop out of a U-shaped trap
that holds the paper's three controllers; it is quiet where the straight way is clear."""

from __future__ import annotations

import dataclasses
import math

import pytest

from navfusion import build_loop, preset
from navfusion.controllers import CONTROLLERS
from navfusion.controllers.planner import PlannerController
from navfusion.laws import LAWS, make_law
from navfusion.spec import ControllerSpec, LawSpec
from p2dx.params import model_params
from tests.navfusion.nf_helpers import P2DX_RING, World, make_state, observe, run_closed_loop

P = model_params("p2dx")
GOAL = (6.0, 0.0)
U_TRAP = World(segments=[((3.0, -1.5), (3.0, 1.5)), ((3.0, 1.5), (1.6, 1.5)),
                         ((3.0, -1.5), (1.6, -1.5))])


def _planner(goal=GOAL) -> PlannerController:
    return PlannerController(ControllerSpec("planner", LawSpec("plan", {})), P2DX_RING, P,
                             goal, 0.3)


def test_registered_with_its_law():
    assert CONTROLLERS["planner"].default_law == "plan"
    assert "plan" in LAWS
    assert "planner" in [c.name for c in preset("default").controllers]
    assert "planner" not in [c.name for c in preset("seed").controllers]  # the paper's three


def test_the_plan_law_rises_with_need_from_its_floor():
    law = make_law(LawSpec("plan", {"sigma_v": 0.1, "sigma_w": 0.1, "need_full": 2.0,
                                    "floor": 0.1}))
    assert law(None, None, None) == (0.0, 0.0)
    assert law(0.0, None, None) == law(0.1, None, None) == pytest.approx((10.0, 10.0))
    assert law(1.0, None, None) == pytest.approx((50.0, 50.0))
    assert law(5.0, None, None) == law(2.0, None, None) == pytest.approx((100.0, 100.0))


def test_in_free_space_it_heads_for_the_goal_with_a_quiet_voice():
    ctrl = _planner()
    for k in range(12):  # a few cycles: the first plan converges
        st = make_state(t=0.1 * k, seq=k + 1)
        p = ctrl.propose(st, observe(st))
    assert abs(p.omega) < 0.05
    assert p.v > 0.4
    assert p.detail["need"] < 0.05
    floor = make_law(LawSpec("plan", {}))(0.0, None, None)
    assert (p.info_v, p.info_omega) == floor


def test_a_wall_across_the_way_turns_it_aside_and_raises_its_information():
    ctrl = _planner()
    for k in range(40):  # facing a 3 m wall 1.5 m ahead
        st = make_state(t=0.1 * k, seq=k + 1)
        p = ctrl.propose(st, observe(st, U_TRAP.ranges(0.0, 0.0, 0.0)))
    assert abs(p.omega) > 0.3  # round the wall, not into it
    assert p.detail["need"] > 0.5
    floor = make_law(LawSpec("plan", {}))(0.0, None, None)
    assert p.info_omega > 3.0 * floor[1]


def _run(spec, steps=1200):
    loop = build_loop(spec, P, GOAL, 0.3)
    poses, recs = run_closed_loop(loop, U_TRAP, start=(0.0, 0.0, 0.0), steps=steps)
    return poses, recs


def test_the_default_preset_escapes_a_u_trap_the_paper_controllers_cannot():
    spec = preset("default")
    poses, recs = _run(spec)
    assert recs[-1].goal_reached
    assert min(U_TRAP.clearance(x, y, radius=0.3) for x, y, _ in poses) > 0.0
    without = dataclasses.replace(
        spec, controllers=tuple(c for c in spec.controllers if c.name != "planner"))
    _, recs = _run(without, steps=600)
    assert not recs[-1].goal_reached
    assert math.hypot(recs[-1].pose[0] - GOAL[0], recs[-1].pose[1] - GOAL[1]) > 2.0


POCKET = World(segments=[((4.0, -1.5), (4.0, 1.5)), ((4.0, 1.5), (1.0, 1.5)),
                         ((4.0, -1.5), (1.0, -1.5))])
"""A dead-end pocket 3 m wide and 3 m deep, open toward -x, the goal behind its end wall."""


def test_stalled_in_a_pocket_it_follows_the_way_out_not_the_clear_floor_toward_the_goal():
    # stalled, the lookahead shrinks to ~0.4 m and the floor straight ahead is clear: that
    # short straight carrot toward the goal led back into the pocket, the field's way out
    # turned the robot round again, and it circled there until the timeout (trap-014)
    ctrl = _planner(goal=(8.0, 0.0))
    for k in range(100):  # 10 s without progress, facing the end wall from the pocket's middle
        st = make_state(x=2.0, t=0.1 * k, seq=k + 1)
        p = ctrl.propose(st, observe(st, POCKET.ranges(2.0, 0.0, 0.0)))
    assert p.detail["carrot"][0] < 2.0  # back toward the opening
    assert abs(p.detail["alpha"]) > math.radians(90.0)
    assert p.v == 0.0  # it turns in place toward the way out


@pytest.mark.parametrize("short_times", [False, True])
def test_each_stamped_reading_is_mapped_once_and_an_unstamped_one_every_cycle(short_times):
    """A reading whose time stamp has not changed is not mapped again; one without a stamp
    counts as new every cycle (also where the observation lists fewer stamps than readings:
    the rest are unstamped)."""
    from navfusion.observations import Observations

    p = _planner()
    sizes = []
    add = p.map.add_readings
    p.map.add_readings = lambda batch: (sizes.append(len(batch)), add(batch))[1]

    def cycle(t, times):
        obs = observe(make_state(t=t, ranges=[2.0] * 16, sonar_time=times))
        if short_times:
            obs = Observations(obs.t, obs.items, obs.sonar._replace(times=obs.sonar.times[:8]))
        p.propose(make_state(t=t, ranges=[2.0] * 16, sonar_time=times), obs)

    times = [0.0] * 16
    times[3] = None
    cycle(0.1, times)
    cycle(0.2, times)
    times[5] = 0.15
    cycle(0.3, times)
    unstamped = 1 + (8 if short_times else 0)
    assert sizes == [16, unstamped, unstamped + 1]


def test_the_sonar_observation_carries_no_echo_group():
    """The planner skips the sonar's observation when it looks for other sensors' echo groups
    and readings (``echoes``, ``fresh_ranges``): right only while it has neither."""
    from navfusion.sonar import SonarObservation

    obs = observe(make_state(ranges=[2.0] * 16))
    assert isinstance(obs.items["sonar"], SonarObservation)
    assert obs.sonar is obs.items["sonar"]
    assert not hasattr(obs.sonar, "echoes")
    assert not hasattr(obs.sonar, "fresh_ranges")
