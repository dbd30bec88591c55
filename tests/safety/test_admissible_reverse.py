"""Reverse motion under the admissible-command filter (``allow_reverse``): the same guarantee as
forward (braking sweep, rear corners, latency), checked against the mock's own motor server."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from sf_helpers import closed_loop, min_distance, mock_sweep

from navfusion.safety.admissible import FilterParams, admit
from p2dx.footprint import distance_to_points, footprint
from p2dx.params import model_params

FP = footprint(model_params("p2dx"))
P = FilterParams(allow_reverse=True)
TOL = 1e-3  # the mock's 10 ms ticks vs the filter's integration (its slack is 3 mm)
REAR = 0.301  # the P2DX's rear face behind the axle (m)


def _admitted_sweep_is_safe(v, xy, thr, v0, w0, prev) -> None:
    poses = mock_sweep(v0, w0, prev, (v.v, v.w), P, FP)
    n_a = int(round(P.latency_s / 0.01))
    d_end_a = distance_to_points(FP, *poses[n_a], xy)
    d_bc = min_distance(FP, poses[n_a:], xy)
    assert np.all(d_bc >= np.minimum(thr, d_end_a) - TOL), (v, d_bc - thr)
    assert np.all(min_distance(FP, poses[: n_a + 1], xy) >= thr - TOL)


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(v0=st.floats(-0.4, 0.0), w0=st.floats(-0.5, 0.5), fv=st.floats(-0.5, -0.05),
       fw=st.floats(-0.5, 0.5), lateral=st.floats(-0.25, 0.25), frac=st.floats(0.0, 1.0),
       slack=st.floats(0.0, 0.05))
def test_property_reverse_is_refused_when_a_rear_echo_is_inside_its_braking_sweep(
        v0, w0, fv, fw, lateral, frac, slack):
    prev = (v0, w0)
    thr = P.margin_m + slack
    poses = mock_sweep(v0, w0, prev, (fv, fw), P, FP)
    reach = -min(p[0] for p in poses) + thr  # the rear face's travel, obeyed then braked
    xy = np.array([[-REAR - frac * reach, lateral]])  # an echo behind, within that reach
    sl = np.array([slack])
    assume(distance_to_points(FP, 0.0, 0.0, 0.0, xy)[0] >= thr + 0.005)
    # the candidate's part of the sweep (from when it takes effect) comes too near: nearer
    # than the margin, and nearer than the committed motion already brought it
    n_a = int(round(P.latency_s / 0.01))
    d_end_a = distance_to_points(FP, *poses[n_a], xy)[0]
    assume(min_distance(FP, poses[n_a:], xy)[0] < min(thr, d_end_a) - 0.005)
    v = admit((fv, fw), (10.0, 10.0), (v0, w0), [prev], xy, sl, FP, P)
    assert not v.fused_ok
    event("replaced" if v.admissible else "none admissible (already committed)")
    if v.admissible and v.committed_clearance_m >= P.margin_m:
        _admitted_sweep_is_safe(v, xy, np.array([thr]), v0, w0, prev)


@settings(max_examples=120, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(
    pts=st.lists(st.tuples(st.floats(-1.4, 1.0), st.floats(-1.0, 1.0)), min_size=1,
                 max_size=25),
    v0=st.floats(-0.5, 0.5), w0=st.floats(-1.7, 1.7),
    fv=st.floats(-0.5, 0.5), fw=st.floats(-1.7, 1.7),
    yv=st.floats(0.1, 1e3), yw=st.floats(0.1, 1e3),
    slack=st.floats(0.0, 0.1),
)
@pytest.mark.slow
def test_property_with_reverse_admitted_sweeps_keep_the_margin_from_every_echo(
        pts, v0, w0, fv, fw, yv, yw, slack):
    xy = np.array(pts, dtype=float)
    sl = np.full(len(xy), slack)
    thr = P.margin_m + sl
    assume(np.all(distance_to_points(FP, 0.0, 0.0, 0.0, xy) >= thr + 0.01))
    v = admit((fv, fw), (yv, yw), (v0, w0), [(v0, w0)], xy, sl, FP, P)
    event("reverse" if v.v < 0 else "forward or still")
    assume(v.admissible and v.committed_clearance_m >= P.margin_m)
    _admitted_sweep_is_safe(v, xy, thr, v0, w0, (v0, w0))


@pytest.mark.parametrize("gap", [0.05, 0.15, 0.4])
@pytest.mark.parametrize("w", [0.0, 0.6, -0.6])
def test_reversing_toward_a_wall_behind_stops_short_of_it(gap, w):
    x_wall = -REAR - gap
    wall = np.array([[x_wall, -3.0, x_wall, 3.0]])
    d, clear = closed_loop(wall, (0.0, 0.0, 0.0), lambda pose, vel: (-0.3, w), P, FP,
                           cycles=40)
    assert d.collisions == 0
    assert clear >= min(P.margin_m, gap) - TOL
    assert d.x < 0.0 or gap < P.margin_m + 0.05  # it did reverse where there was room


def test_without_allow_reverse_nothing_reverses():
    xs = np.arange(-3.0, 3.0, 0.02)
    pts = np.stack([np.full(len(xs), 0.3), xs], axis=1)  # a wall just ahead
    sl = np.full(len(pts), 0.01)
    on = admit((-0.3, 0.0), (10.0, 10.0), (0.0, 0.0), [(0.0, 0.0)], pts, sl, FP, P)
    assert on.fused_ok
    assert on.v == pytest.approx(-0.3)
    off = admit((-0.3, 0.0), (10.0, 10.0), (0.0, 0.0), [(0.0, 0.0)], pts, sl, FP,
                replace(P, allow_reverse=False))
    assert off.v >= 0.0


def test_the_escape_reverses_clear_of_a_post_beside_the_shoulder():
    # a post by the front-right corner: forward-right and the spin are refused, reversing
    # (the filter's own candidates include it) is admitted and keeps the margin
    post = np.array([[0.27, -0.30]])
    v = admit((-0.15, 0.0), (10.0, 10.0), (0.0, 0.0), [(0.0, 0.0)], post, np.array([0.02]),
              FP, P)
    assert v.fused_ok
    assert v.v == pytest.approx(-0.15)
    assert v.clearance_m >= P.margin_m
    assert math.isfinite(v.clearance_m)
