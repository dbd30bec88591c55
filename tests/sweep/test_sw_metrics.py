"""The sweep's figures in navfusion.metrics, on synthetic logs with known answers."""

import math

import pytest

from navfusion import metrics


def log(cycles, segments=(), circles=(), model="p2dx"):
    head = {"type": "header", "params": {"model": model},
            "world_geometry": {"segments": list(segments), "circles": list(circles)}}
    return [head, *({"type": "cycle", **c} for c in cycles)]


@pytest.mark.parametrize(("pose", "expected"), [
    ([0, 0, 0], 1.0 - 0.21),            # the front face towards the wall x = 1
    ([0, 0, math.pi], 1.0 - 0.301),     # the rear face
    ([0, 0, math.pi / 2], 1.0 - 0.2125),  # a side
    ([0.8, 0, 0], 0.0),                  # overlapping
])
def test_footprint_to_wall_from_the_model(pose, expected):
    recs = log([{"t": 0, "true_pose": pose}], segments=[[1, -5, 1, 5]])
    assert metrics.min_footprint_clearance(recs) == pytest.approx(expected, abs=1e-9)


def test_the_header_footprint_wins_over_the_model():
    recs = log([{"t": 0, "true_pose": [0, 0, 0]}], segments=[[1, -5, 1, 5]])
    recs[0]["params"]["footprint"] = [[0.5, -0.1], [0.5, 0.1], [-0.1, 0.1], [-0.1, -0.1]]
    assert metrics.min_footprint_clearance(recs) == pytest.approx(0.5)


def test_a_circle_inside_the_body_is_contact():
    recs = log([{"t": 0, "true_pose": [0, 0, 0]}], circles=[[0.05, 0, 0.01]])
    assert metrics.min_footprint_clearance(recs) == 0.0


def test_min_footprint_clearance_over_a_log():
    recs = log([{"t": 0, "true_pose": [0, 0, 0]}, {"t": 1, "true_pose": [0.5, 0, 0]},
                {"t": 2, "true_pose": [0.2, 0, 0]}], segments=[[1, -5, 1, 5]])
    assert metrics.min_footprint_clearance(recs) == pytest.approx(0.5 - 0.21)
    assert metrics.min_footprint_clearance(log([{"t": 0, "pose": [0, 0, 0]}])) is None


def test_measured_angular_acceleration():
    # omega ramps 0 -> 1 rad/s over 1 s in 0.1 s steps: every difference is 1 rad/s^2
    cyc = [{"t": k / 10, "vel": [0.0, k / 10], "cmd": [0, 0]} for k in range(11)]
    assert metrics.rms_measured_angular_accel(log(cyc)) == pytest.approx(1.0)
    # alternating +-0.1 at 0.1 s: |dw/dt| = 2 everywhere
    cyc = [{"t": k / 10, "vel": [0.0, 0.1 * (-1) ** k], "cmd": [0, 0]} for k in range(11)]
    assert metrics.rms_measured_angular_accel(log(cyc)) == pytest.approx(2.0)


def test_sign_reversals_count_only_real_changes():
    ts = [float(k) for k in range(61)]  # one minute
    ws = [0.3] * 10 + [0.01] * 5 + [0.3] * 10 + [-0.2] * 10 + [0.0] * 5 + [0.5] * 21
    # +,~0,+ is no reversal; + -> - and - -> (0) -> + are two
    assert metrics.sign_reversals_per_min(ts, ws) == pytest.approx(2.0)
    assert metrics.sign_reversals_per_min([0, 0.5], [1, -1]) is None
    cyc = [{"t": t, "cmd": [0.1, w]} for t, w in zip(ts, ws, strict=True)]
    assert metrics.cmd_sign_reversals_per_min(log(cyc)) == pytest.approx(2.0)


def test_ratios():
    assert metrics.time_ratio(30.0, 10.0, 0.5) == pytest.approx(1.5)
    assert metrics.time_ratio(None, 10.0, 0.5) is None
    assert metrics.path_ratio(12.0, 10.0) == pytest.approx(1.2)
    assert metrics.path_ratio(12.0, None) is None
