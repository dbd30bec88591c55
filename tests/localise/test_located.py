"""The runner's localisation stage fed as the p2os firmware fires: one bank of 8 sonars per
SIP, the other 8 stale (docs/localisation.md, "In the loop"), and a kidnapped robot found again."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from firmware_mock.aria_map import map_path
from navfusion.localise import MclConfig
from navfusion.run_localise import Localisation
from p2dx.params import model_params
from p2dx.state import RobotState
from tests.localise.run import drive, office


def _state(k: int, pose, ranges) -> RobotState:
    bank = range(0, 8) if k % 2 == 0 else range(8, 16)
    return RobotState(t=0.1 * k, seq=k + 1, x=pose[0], y=pose[1], theta=pose[2], v=0.0,
                      omega=0.0, left_vel=0.0, right_vel=0.0, battery_v=13.0,
                      sonar_range=tuple(float(r) for r in ranges), sonar_new=frozenset(bank))


def test_the_belief_stays_on_the_true_path_with_one_bank_per_sip():
    start = (2.0, 7.0, math.radians(10.0))
    mission = SimpleNamespace(map=str(map_path("office")), seed=0,
                              start=SimpleNamespace(x=start[0], y=start[1], theta=start[2]))
    loc = Localisation(mission, model_params("p2dx"))
    states: list[RobotState] = []
    cs, sn = math.cos(start[2]), math.sin(start[2])

    def cycle(_mcl, odom, ranges):
        # the runner hands the stage the odometry pose composed with the start (world frame)
        world = (start[0] + cs * odom[0] - sn * odom[1], start[1] + sn * odom[0] + cs * odom[1],
                 math.remainder(start[2] + odom[2], math.tau))
        st = loc.locate(_state(len(states), world, ranges))
        states.append(st)
        return SimpleNamespace(x=st.x, y=st.y, theta=st.theta, lost=loc.estimate.lost)

    tr = drive(office(), loc.mcl, start=start, on_cycle=cycle)
    pos, ang = tr.est_error()
    opos, _ = tr.odom_error()
    assert tr.travelled[-1] > 20.0
    assert opos.max() > 0.6
    assert pos.max() < 0.3
    assert np.degrees(ang.max()) < 10.0
    f = loc.fields()
    assert np.array(f["pose_cov"]).shape == (3, 3)
    # everything but the pose is the SIP's
    assert states[5].seq == 6
    assert states[5].sonar_new == frozenset(range(8, 16))


def _kidnapped(seed: int, max_inject: float):
    """The loop's stage on the office route, the robot carried 1 m back, 0.3 m aside and
    turned 20 deg at cycle 150 (about 6 m along the corridor), unseen by its odometry."""
    start = (2.0, 7.0, 0.0)
    mission = SimpleNamespace(map=str(map_path("office")), seed=seed,
                              start=SimpleNamespace(x=start[0], y=start[1], theta=start[2]))
    loc = Localisation(mission, model_params("p2dx"), MclConfig(max_inject=max_inject))
    n = [0]

    def cycle(_mcl, odom, ranges):
        world = (start[0] + odom[0], start[1] + odom[1], odom[2])  # start heading 0
        st = loc.locate(_state(n[0], world, ranges))
        n[0] += 1
        return SimpleNamespace(x=st.x, y=st.y, theta=st.theta, lost=loc.estimate.lost)

    at = 150
    tr = drive(office(), loc.mcl, start=start, seed=seed, on_cycle=cycle,
               kidnap=(at, -1.0, 0.3, math.radians(-20.0)))
    pos, ang = tr.est_error()
    bad = np.nonzero((pos >= 0.3) | (ang >= math.radians(10.0)))[0]
    travelled = np.array(tr.travelled)
    good_after = travelled[bad.max() + 1] - travelled[at] if bad.max() + 1 < len(pos) else None
    return pos[at], good_after


@pytest.mark.slow
def test_a_kidnapped_robot_is_relocalised_by_the_loop_without_being_told():
    """Re-localisation from a lost state is automatic: nothing calls ``relocalise()``; the
    particles the filter injects when the sonar stops fitting find the robot again. The
    same run with injection off (``max_inject=0``) is still lost 3 m later: that is what
    the injection buys (measured, seeds 0, 1, 2: back within 0.3 m / 10 deg after 1.5, 0.9,
    1.7 m with it, 6.8, 13.6, 11.7 m without; docs/localisation.md)."""
    err0, good_after = _kidnapped(0, MclConfig().max_inject)
    assert err0 > 0.8  # the kidnap put the estimate 0.9 m off
    assert good_after is not None
    assert good_after < 3.0
    _, without = _kidnapped(0, 0.0)
    assert without is None or without > 3.0
