"""The CAN readings as members of the avoid filter and as a second echo memory of the guard."""

from __future__ import annotations

import math

import pytest

from navfusion.controllers.avoid import avoid_law, extra_rows, sonar_table
from navfusion.laws import make_law
from navfusion.presets import preset
from navfusion.safety.echoes import EchoConfig
from navfusion.safety.guard import RangeEchoes, SafetyGuard
from navfusion.spec import LawSpec
from p2dx.params import SonarPose, model_params
from tests.can.can_rig import state

LAW = make_law(LawSpec("inverse_distance", {"activation": 2.0, "d_min": 0.1}))
SONAR_LAW = make_law(LawSpec("inverse_distance", {}))
TABLE = sonar_table(0.08, 1.2217304763960306)
FREE = (5.0,) * 16


def _avoid(readings, prev=0):
    rows = extra_rows(readings, 0.08, 1.2217304763960306)
    return avoid_law(FREE, TABLE, SONAR_LAW, extra=rows, prev_sign=prev)


def test_a_reading_on_the_left_turns_right_and_one_on_the_right_turns_left():
    left, _ = _avoid([(math.radians(30), 0.6, LAW)])
    right, _ = _avoid([(math.radians(-30), 0.6, LAW)])
    assert left.omega < 0.0 < right.omega
    assert left.info_omega > 0.0
    assert left.detail["extra_iw"] == [left.info_omega]


def test_it_sits_where_a_seed_sonar_at_its_heading_would():
    # heading +30 deg = p -1.5 = seed sonar 2 (i - 3.5 = -1.5): the same (v, w) proposal
    (row,) = extra_rows([(math.radians(30), 0.6, LAW)], 0.08, 1.2217304763960306)
    assert (row.v, row.omega) == pytest.approx(TABLE[1])


def test_a_dead_ahead_reading_engages_the_tie_break():
    p, sign = _avoid([(0.0, 0.8, LAW)])
    assert sign != 0
    assert p.detail["turn"] == sign
    assert math.copysign(1.0, p.omega) == sign
    far, sign_far = _avoid([(0.0, 1.9, LAW)])  # beyond the tie-break range (1.5 m)
    assert sign_far == 0


def test_readings_facing_sideways_or_back_are_not_members():
    assert extra_rows([(math.radians(90), 0.3, LAW), (math.pi, 0.3, LAW)], 0.08, 1.2) == ()
    alone, _ = avoid_law(FREE, TABLE, SONAR_LAW)
    assert "extra_iw" not in alone.detail


def _feed(r: float | None, t: float, blind: tuple[str, ...] = ()) -> RangeEchoes:
    return RangeEchoes("can", (SonarPose(0.26, 0.0, 0.0),),
                       EchoConfig(cone_half_angle_rad=math.radians(13.5), min_range_m=0.04,
                                  max_range_m=4.0), (r,), (t,), blind)


def test_the_guard_stops_for_an_obstacle_only_the_group_sees():
    g = SafetyGuard(preset("default"), model_params("p2dx"))
    rec = g.filter(state(1.0), (0.4, 0.0), (400.0, 10.0), (0.4, 0.0), (_feed(0.06, 1.0),))
    assert rec.cmd[0] < 0.4
    assert rec.binding is not None
    assert rec.binding["group"] == "can"
    clear = SafetyGuard(preset("default"), model_params("p2dx"))
    rec = clear.filter(state(1.0), (0.4, 0.0), (400.0, 10.0), (0.4, 0.0), (_feed(3.9, 1.0),))
    assert rec.cmd == (0.4, 0.0)  # free ahead to the sensor's range: nothing to stop for


def test_a_blind_group_caps_the_speed():
    g = SafetyGuard(preset("default"), model_params("p2dx"))
    rec = g.filter(state(1.0), (0.4, 0.0), (400.0, 10.0), (0.1, 0.0),
                   (_feed(None, 1.0, ("0",)),))
    assert "blind:can:0" in rec.flags
    assert rec.cmd[0] <= preset("default").limits.blind_speed_m_s + 1e-9
