"""Telemetry writer/reader and the summary metrics, on synthetic records."""

from __future__ import annotations

import json
import math

import pytest

from navfusion.metrics import derivatives, info_shares, point_clearance, summarize
from navfusion.telemetry import TelemetryError, TelemetryWriter, read_log


def cycle(t, pose, cmd, **kw):
    rec = {"type": "cycle", "t": t, "pose": list(pose), "vel": [0, 0], "sonar": [None] * 16,
           "controllers": {}, "cmd": list(cmd)}
    rec.update(kw)
    return rec


def test_every_record_is_on_disk_before_the_next_is_written(tmp_path):
    p = tmp_path / "run.jsonl"
    w = TelemetryWriter(p)
    w.header(mission="m")
    for k in range(3):
        w.cycle(cycle(k * 0.1, (k, 0, 0), (0.1, 0.0)))
        # not closed: the file already holds every line written so far (crash-safe)
        lines = p.read_text().splitlines()
        assert len(lines) == k + 2
        assert json.loads(lines[-1])["t"] == pytest.approx(k * 0.1)
    w.close()


def test_non_finite_numbers_are_written_as_null_and_tuples_as_lists(tmp_path):
    p = tmp_path / "run.jsonl"
    with TelemetryWriter(p) as w:
        stored = w.cycle(cycle(0.0, (0, 0, 0), (0, 0), fused={"info": (math.inf, math.nan)}))
    text = p.read_text()
    assert "Infinity" not in text
    assert "NaN" not in text
    assert stored["fused"]["info"] == [None, None]
    assert read_log(p).cycles[0]["fused"]["info"] == [None, None]


def test_writer_refuses_unknown_record_types(tmp_path):
    with TelemetryWriter(tmp_path / "x.jsonl") as w, pytest.raises(ValueError, match="record type"):
        w.write({"type": "bogus"})


def test_reader_reports_file_and_line(tmp_path):
    p = tmp_path / "bad.jsonl"
    p.write_text('{"type":"header"}\n{"type":"cycle","t":0}\nnot json\n{"type":"cycle","t":1}\n')
    with pytest.raises(TelemetryError, match=r"bad.jsonl:3: not a JSON line"):
        read_log(p)
    p.write_text('{"type":"header"}\n{"type":"weird"}\n')
    with pytest.raises(TelemetryError, match=r"bad.jsonl:2: unknown record type 'weird'"):
        read_log(p)
    p.write_text('{"type":"cycle","t":0}\n{"type":"header"}\n')
    with pytest.raises(TelemetryError, match=r"bad.jsonl:2: header must be the first"):
        read_log(p)
    p.write_text('{"type":"header"}\n[1, 2]\n')
    with pytest.raises(TelemetryError, match=r"bad.jsonl:2: a record must be a JSON object"):
        read_log(p)
    with pytest.raises(TelemetryError, match="file not found"):
        read_log(tmp_path / "none.jsonl")


def test_a_cut_off_last_line_loses_only_that_record(tmp_path):
    p = tmp_path / "crash.jsonl"
    p.write_text('{"type":"header"}\n{"type":"cycle","t":0,"cmd":[0,0]}\n{"type":"cycle","t":0.1,"cm')
    log = read_log(p)
    assert log.truncated
    assert len(log.cycles) == 1


def test_derivatives_divide_by_dt():
    ts = [0.0, 0.1, 0.2, 0.3, 0.5]
    vs = [0.5 * t * t for t in ts]  # v = t^2/2: dv/dt = t, d2v/dt2 = 1 (non-uniform dt too)
    d1, d2 = derivatives(ts, vs)
    assert d1 == pytest.approx([0.05, 0.15, 0.25, 0.4])
    assert d2 == pytest.approx([1.0, 1.0, 1.0])


def test_derivatives_floor_dt_at_half_a_cycle():
    # two SIPs 8 ms apart (a backlog after OPEN) must not make a 12 m/s^2 spike
    d1, _ = derivatives([0.0, 0.008, 0.108], [0.1, 0.198, 0.297], min_dt=0.05)
    assert d1 == pytest.approx([1.96, 0.99])


def test_point_clearance_to_segments_and_circles():
    segs = [[0, 1, 4, 1]]
    circs = [[2, -2, 0.5]]
    assert point_clearance(2, 0, segs, circs) == pytest.approx(1.0)
    assert point_clearance(2, -1.2, segs, circs) == pytest.approx(0.3)
    assert point_clearance(6, 1, segs, []) == pytest.approx(2.0)  # past the segment's end
    assert point_clearance(0, 0, [], []) == math.inf


def test_info_shares():
    c = {"controllers": {"goal": {"info": [100, 10]}, "avoid": {"info": [0, 30]}}}
    assert info_shares(c, 1) == pytest.approx({"goal": 0.25, "avoid": 0.75})
    assert info_shares(c, 0) == pytest.approx({"goal": 1.0, "avoid": 0.0})
    assert info_shares({"controllers": {"goal": {"info": [0, None]}}}) == {"goal": 0.0}


def _synthetic(with_truth: bool):
    hdr = {"type": "header", "fusion": {"method": "dif"},
           "params": {"robot_radius_m": 0.25},
           "waypoints": [{"x": 3.0, "y": 4.0, "tolerance": 0.2}]}
    if with_truth:
        hdr["world_geometry"] = {"segments": [[0, 2, 10, 2]], "circles": []}
    recs = [hdr]
    for k in range(6):
        t = 0.1 * k
        kw = {"true_pose": [0.6 * k, 0.8 * k * 0.5, 0.0]} if with_truth else {}
        sonar = [None] * 16
        sonar[3] = 2.0 - 0.1 * k
        recs.append(cycle(t, (0.6 * k, 0.8 * k, 0.0), (0.1 * k, 0.2 * (k % 2)), sonar=sonar, **kw))
    return recs


def test_summary_from_odometry_and_sonar():
    s = summarize(_synthetic(False) + [{"type": "event", "t": 0.5, "kind": "goal_reached",
                                        "index": 0, "final": True}])
    assert s["outcome"] == "goal_reached"
    assert s["reason"] is None
    assert s["time_s"] == pytest.approx(0.5)
    assert s["time_to_goal_s"] == pytest.approx(0.5)
    assert s["path_length_m"] == pytest.approx(5.0)
    assert s["path_source"] == "odometry"
    assert s["min_clearance_m"] == pytest.approx(1.5)
    assert s["clearance_source"] == "sonar"
    # v = 0.1 k: dv/dt = 1 m/s^2, no jerk; w alternates 0, 0.2: dw/dt = +-2 rad/s^2
    assert s["rms_linear_accel_m_s2"] == pytest.approx(1.0)
    assert s["rms_linear_jerk_m_s3"] == pytest.approx(0.0, abs=1e-9)
    assert s["rms_angular_accel_rad_s2"] == pytest.approx(2.0)
    assert s["final_distance_to_goal_m"] == pytest.approx(0.0)
    assert s["waypoints_reached"] == 1
    assert s["method"] == "dif"


def test_summary_in_simulation_uses_true_pose_and_world():
    s = summarize(_synthetic(True) + [{"type": "event", "t": 0.5, "kind": "aborted",
                                       "reason": "timeout"}])
    assert s["outcome"] == "timeout"
    assert s["time_to_goal_s"] is None
    assert s["path_source"] == "true_pose"
    assert s["path_length_m"] == pytest.approx(5 * math.hypot(0.6, 0.4))
    # closest true pose to the wall y = 2 is (3, 2) at k = 5 -> 0 m - radius
    assert s["min_clearance_m"] == pytest.approx(0.0 - 0.25)
    assert s["clearance_source"] == "world"


def test_summary_of_a_log_that_just_ends():
    s = summarize(_synthetic(False))
    assert s["outcome"] == "incomplete"
    assert summarize([])["cycles"] == 0
