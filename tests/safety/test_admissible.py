"""navfusion.safety.admissible: the admitted command's braking sweep, checked against the
mock's own motor server, never comes within the margin of a remembered echo."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from sf_helpers import closed_loop, min_distance, mock_sweep

from navfusion.safety.admissible import FilterParams, admit, ramp
from p2dx.footprint import distance_to_points, footprint
from p2dx.params import model_params

FP = footprint(model_params("p2dx"))
P = FilterParams()
TOL = 1e-3  # the mock's 10 ms ticks vs the filter's integration (its slack is 3 mm)


def _wall(y: float, x0: float = -2.0, x1: float = 2.0, step: float = 0.04) -> np.ndarray:
    xs = np.arange(x0, x1 + 1e-9, step)
    return np.stack([xs, np.full(len(xs), y)], axis=1)


def test_ramp_speeds_up_slows_down_and_crosses_zero_like_the_firmware():
    t = np.array([0.0, 0.5, 1.0, 3.0])
    assert ramp(0.0, 0.5, t, 0.3, 0.6).tolist() == pytest.approx([0.0, 0.15, 0.3, 0.5])
    assert ramp(0.5, 0.2, t, 0.3, 0.6).tolist() == pytest.approx([0.5, 0.2, 0.2, 0.2])
    # 0.4 -> -0.2: decelerate to 0 at 0.6 (0.667 s), then accelerate at 0.3
    got = ramp(0.4, -0.2, np.array([0.5, 0.8, 3.0]), 0.3, 0.6)
    assert got.tolist() == pytest.approx([0.1, -0.04, -0.2])


def test_free_space_admits_the_fused_command_unchanged():
    v = admit((0.4, 0.5), (10.0, 10.0), (0.3, 0.0), (0.3, 0.0), np.zeros((0, 2)), np.zeros(0),
              FP, P)
    assert (v.v, v.w, v.fused_ok, v.admissible) == (0.4, 0.5, True, True)
    assert v.clearance_m == math.inf


def test_a_wall_ahead_slows_the_robot_to_a_stop_that_clears_it():
    wall = np.stack([np.full(60, 0.86), np.linspace(-1.2, 1.2, 60)], axis=1)
    slack = np.full(len(wall), 0.05)
    v = admit((0.5, 0.0), (100.0, 100.0), (0.5, 0.0), (0.5, 0.0), wall, slack, FP, P)
    assert v.admissible
    assert not v.fused_ok
    assert v.v < 0.5
    assert v.binding is not None
    assert v.binding_clearance_m < P.margin_m
    d = min_distance(FP, mock_sweep(0.5, 0.0, (0.5, 0.0), (v.v, v.w), P, FP), wall)
    assert d.min() >= P.margin_m + 0.05 - TOL
    raw = min_distance(FP, mock_sweep(0.5, 0.0, (0.5, 0.0), (0.5, 0.0), P, FP), wall)
    assert raw.min() < P.margin_m + 0.05  # the fused command would not have kept the margin


def test_the_metric_bends_the_less_confident_channel():
    # a post ahead-left: the fused curve at speed comes too near; slowing or turning less
    # clears it
    post = np.array([[0.65, 0.3]])
    slack = np.array([0.05])
    fused = (0.4, 0.8)
    sure_w = admit(fused, (1.0, 1e4), fused, (0.4, 0.0), post, slack, FP, P)
    sure_v = admit(fused, (1e4, 1.0), fused, (0.4, 0.0), post, slack, FP, P)
    assert sure_w.admissible
    assert sure_v.admissible
    assert not sure_w.fused_ok
    assert not sure_v.fused_ok
    assert sure_w.w == pytest.approx(0.8)  # confident w: w kept, v changed
    assert sure_w.v < 0.4
    assert abs(sure_v.v - 0.4) < abs(sure_w.v - 0.4)  # confident v: v bent less
    assert abs(sure_v.w - 0.8) > abs(sure_w.w - 0.8)  # ... and w more


def test_spin_beside_a_wall_is_stopped_before_the_rear_corner_swings_into_it():
    # axle 0.30 m from a wall on the left: the body's half-width 0.2125 m clears it, the
    # rear corners' swing radius 0.324 m does not; the fused command keeps spinning clockwise
    wall = np.array([[-3.0, 0.30, 3.0, 0.30]])

    def spin(pose, vel):
        return (0.0, -1.5)

    raw, raw_clear = closed_loop(wall, (0.0, 0.0, 0.0), spin, P, FP, use_filter=False)
    assert raw.collisions > 0  # the mock's own physics: the rear corner hits the wall
    assert raw_clear < 1e-3
    safe, clear = closed_loop(wall, (0.0, 0.0, 0.0), spin, P, FP)
    assert safe.collisions == 0
    assert clear >= P.margin_m - TOL  # kept the margin (echo slack 0.01 m included)
    assert safe.theta < -0.05  # it did turn, as far as it safely could


def test_moving_away_from_an_echo_already_within_the_margin_is_allowed():
    wall = _wall(0.24)  # 0.0275 m beside the left side: inside a 0.05 m margin
    slack = np.full(len(wall), 0.0)
    v = admit((0.2, -0.3), (1.0, 1.0), (0.0, 0.0), (0.0, 0.0), wall, slack, FP, P)
    assert v.admissible  # veering right, away from the wall
    closer = admit((0.2, 0.3), (1.0, 1.0), (0.0, 0.0), (0.0, 0.0), wall, slack, FP, P)
    assert (closer.v, closer.w) != (0.2, 0.3)  # veering left, into it: refused


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(
    pts=st.lists(st.tuples(st.floats(-1.2, 1.2), st.floats(-1.0, 1.0)), min_size=1,
                 max_size=25),
    v0=st.floats(0.0, 0.5), w0=st.floats(-1.7, 1.7),
    pv=st.floats(0.0, 0.5), pw=st.floats(-1.7, 1.7),
    fv=st.floats(0.0, 0.5), fw=st.floats(-1.7, 1.7),
    yv=st.floats(0.1, 1e3), yw=st.floats(0.1, 1e3),
    slack=st.floats(0.0, 0.1),
)
@pytest.mark.slow
def test_property_admitted_sweeps_keep_the_margin_from_every_echo(
    pts, v0, w0, pv, pw, fv, fw, yv, yw, slack
):
    xy = np.array(pts, dtype=float)
    sl = np.full(len(xy), slack)
    thr = P.margin_m + sl
    assume(np.all(distance_to_points(FP, 0.0, 0.0, 0.0, xy) >= thr + 0.01))
    v = admit((fv, fw), (yv, yw), (v0, w0), (pv, pw), xy, sl, FP, P)
    event("fused admitted" if v.fused_ok else "replaced" if v.admissible else "none admissible")
    assume(v.admissible)
    assume(v.committed_clearance_m >= P.margin_m)
    poses = mock_sweep(v0, w0, (pv, pw), (v.v, v.w), P, FP)
    n_a = int(round(P.latency_s / 0.01))
    d_a = min_distance(FP, poses[: n_a + 1], xy)
    d_end_a = distance_to_points(FP, *poses[n_a], xy)
    d_bc = min_distance(FP, poses[n_a:], xy)
    # clear by the margin, or (already within it when the command acts) never closer
    need = np.minimum(thr, d_end_a)
    assert np.all(d_bc >= need - TOL), (v, d_bc - need)
    assert np.all(d_a >= thr - TOL)


@settings(max_examples=25, deadline=None)
@given(gap=st.floats(0.23, 0.40), w=st.floats(0.3, 1.7), sign=st.sampled_from((-1.0, 1.0)),
       turn=st.sampled_from((-1.0, 1.0)), v=st.floats(0.0, 0.3))
@pytest.mark.slow
def test_property_spins_and_arcs_next_to_a_wall_never_touch_it(gap, w, sign, turn, v):
    wall = np.array([[-3.0, sign * gap, 3.0, sign * gap]])
    d, clear = closed_loop(wall, (0.0, 0.0, 0.0), lambda pose, vel: (v, turn * w), P, FP,
                           cycles=30)
    assert d.collisions == 0
    assert clear >= min(P.margin_m, gap - 0.2125) - TOL


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(
    pts=st.lists(st.tuples(st.floats(0.45, 1.6), st.floats(-math.pi, math.pi)), min_size=3,
                 max_size=30),
    v0=st.floats(0.0, 0.5), w0=st.floats(-1.7, 1.7), slack=st.floats(0.0, 0.08),
    pick=st.lists(st.integers(0, 10_000), min_size=4, max_size=4),
)
@pytest.mark.slow
def test_property_every_candidate_the_grid_admits_is_safe_and_batches_agree(
    pts, v0, w0, slack, pick
):
    from navfusion.safety.admissible import candidates, committed, evaluate, sweep

    xy = np.array([(r * math.cos(a), r * math.sin(a)) for r, a in pts])
    sl = np.full(len(xy), slack)
    thr = P.margin_m + sl
    assume(np.all(distance_to_points(FP, 0.0, 0.0, 0.0, xy) >= thr + 0.01))
    prev = [(v0, w0)]
    a = committed(v0, w0, prev, FP, P)
    cands = candidates(v0, w0, P, P.v_max, P.w_max)
    ok, clear, _ = evaluate(sweep(a, cands, FP, P), FP, xy, thr)
    # a batch of candidates answers as each candidate alone
    for k in (0, len(cands) // 2, len(cands) - 1):
        ok1, clear1, _ = evaluate(sweep(a, cands[k:k + 1], FP, P), FP, xy, thr)
        assert bool(ok1[0]) == bool(ok[k])
        assert clear1[0] == pytest.approx(clear[k])
    good = np.flatnonzero(ok)
    assume(len(good) and len(good) < len(cands))  # some admitted, some refused
    ha = min_distance(FP, mock_sweep(v0, w0, (v0, w0), (v0, w0), P, FP)[:21], xy)
    assume(np.all(ha >= thr))  # the committed phase itself clear
    event("refused some candidates")
    n_a = int(round(P.latency_s / 0.01))
    for i in {int(good[q % len(good)]) for q in pick}:
        cmd = (float(cands[i, 0]), float(cands[i, 1]))
        poses = mock_sweep(v0, w0, (v0, w0), cmd, P, FP)
        d_end_a = distance_to_points(FP, *poses[n_a], xy)
        d_bc = min_distance(FP, poses[n_a:], xy)
        assert np.all(d_bc >= np.minimum(thr, d_end_a) - TOL), (cmd, d_bc - thr)


def _admit_reference(fused, info, vel, prev, pts, slack, p, v_cap, w_cap):
    """The exact slow path: every candidate's sweep tested against every point (no culling,
    no probing, no batching), the first admissible one in the metric's order."""
    from navfusion.safety.admissible import (
        _metric,
        candidates,
        committed,
        evaluate_reference,
        sweep,
    )

    cands = candidates(fused[0], fused[1], p, v_cap, w_cap)
    thr = p.margin_m + slack
    a = committed(vel[0], vel[1], prev, FP, p)
    ok, _ = evaluate_reference(sweep(a, cands, FP, p), FP, pts, thr)
    if ok[0]:
        return (float(cands[0, 0]), float(cands[0, 1])), True
    yv, yw = _metric(info[0], info[1], v_cap, w_cap)
    rest = cands[1:]
    dv, dw = rest[:, 0] - cands[0, 0], rest[:, 1] - cands[0, 1]
    ev, ew = rest[:, 0] - prev[0][0], rest[:, 1] - prev[0][1]
    cost = yv * (dv ** 2 + p.smooth * ev ** 2) + yw * (dw ** 2 + p.smooth * ew ** 2)
    order = np.argsort(cost, kind="stable")[: p.max_eval - 1]
    for i in order:
        if ok[1 + i]:
            return (float(rest[i, 0]), float(rest[i, 1])), True
    return (0.0, 0.0), False


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    wall_d=st.floats(0.5, 1.2), wall_a=st.floats(-1.2, 1.2),
    pts=st.lists(st.tuples(st.floats(0.36, 1.3), st.floats(-math.pi, math.pi)), min_size=0,
                 max_size=30),
    v0=st.floats(0.0, 0.3), w0=st.floats(-0.5, 0.5),
    pv=st.floats(0.0, 0.3), pw=st.floats(-0.5, 0.5),
    fv=st.floats(0.2, 0.5), fw=st.floats(-1.7, 1.7),
    yv=st.floats(0.1, 1e3), yw=st.floats(0.1, 1e3),
    slack=st.floats(0.0, 0.1), probe=st.sampled_from((1, 4, 24)),
)
@pytest.mark.slow
def test_property_fast_path_answers_as_the_exact_slow_path(
    wall_d, wall_a, pts, v0, w0, pv, pw, fv, fw, yv, yw, slack, probe
):
    """Culling, probing with the nearest points and batching change the cost, never the
    answer: the same command as brute force over every (candidate, pose, point), on a wall
    at a random distance and bearing plus scattered echoes."""
    import dataclasses

    from navfusion.safety.admissible import candidates, committed, evaluate, evaluate_reference
    from navfusion.safety.admissible import sweep as sweep_of

    p = dataclasses.replace(P, probe=probe)
    u = np.arange(-1.5, 1.5, 0.04)
    ca, sa = math.cos(wall_a), math.sin(wall_a)
    wall = np.stack([wall_d * ca - u * sa, wall_d * sa + u * ca], axis=1)
    extra = np.array([(r * math.cos(a), r * math.sin(a)) for r, a in pts]).reshape(-1, 2)
    xy = np.concatenate([wall, extra])
    sl = np.full(len(xy), slack)
    v = admit((fv, fw), (yv, yw), (v0, w0), [(pv, pw)], xy, sl, FP, p)
    want, ok = _admit_reference((fv, fw), (yv, yw), (v0, w0), [(pv, pw)], xy, sl, p,
                                p.v_max, p.w_max)
    event("fused admitted" if v.fused_ok else "replaced" if v.admissible else "none")
    assert (v.v, v.w) == want
    assert v.admissible == ok
    # and the batch test itself: same refusals, same violations, as the reference
    a = committed(v0, w0, [(pv, pw)], FP, p)
    sw = sweep_of(a, candidates(fv, fw, p, p.v_max, p.w_max), FP, p)
    ok_f, clear_f, _ = evaluate(sw, FP, xy, p.margin_m + sl)
    ok_r, clear_r = evaluate_reference(sw, FP, xy, p.margin_m + sl)
    assert ok_f.tolist() == ok_r.tolist()
    assert np.minimum(clear_f, 0.0) == pytest.approx(np.minimum(clear_r, 0.0))
