"""The flow controller end to end: a mission in simulation, the centring metric, a video."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from click.testing import CliRunner  # noqa: E402

from cli.main import cli  # noqa: E402
from firmware_mock.camera import render  # noqa: E402
from navfusion import metrics  # noqa: E402
from navfusion.mission_loader import MissionError, load_mission  # noqa: E402
from navfusion.sim import simulate  # noqa: E402
from navfusion.telemetry import read_log  # noqa: E402
from tests.vision.vision_rig import CAM, corridor  # noqa: E402

WORLD = """texture: {seed: 11, scale_m: 0.12}
walls:
  - [[-1, -1.3], [6, -1.3]]
  - [[6, -1.3], [6, 1.3]]
  - [[6, 1.3], [-1, 1.3]]
  - [[-1, 1.3], [-1, -1.3]]
"""
MISSION = """mission: flow-test
robot: {port: mock, baud: 9600, model: p2dx}
world: w.yaml
start: {x: 0, y: 0.5, heading_deg: 0}
goal: {x: 4.5, y: 0, tolerance: 0.3}
limits: {max_speed: 0.5, timeout_s: 30}
fusion: {preset: flow}
camera: {}
"""


def test_a_flow_mission_runs_in_simulation_and_centres(tmp_path):
    (tmp_path / "w.yaml").write_text(WORLD)
    (tmp_path / "m.yaml").write_text(MISSION)
    log = tmp_path / "run.jsonl"
    m = load_mission(tmp_path / "m.yaml", log=str(log))
    assert m.camera is not None
    assert "flow" in [c.name for c in m.fusion.controllers]
    assert simulate(m).outcome == "goal_reached"
    recs = read_log(log).records
    cyc = [r for r in recs if r.get("type") == "cycle"]
    flow = [c["controllers"]["flow"] for c in cyc if c["t"] > 1.0]
    active = [f for f in flow if f["info"][1] > 0.0]
    assert len(active) > 0.6 * len(flow)
    assert any(f["u"][1] < -0.05 for f in active[:10])  # starting left of centre: turns right
    seqs = [c["camera"]["seq"] for c in cyc]
    assert seqs == sorted(seqs)
    assert seqs[-1] > 0.8 * cyc[-1]["t"] * 10
    assert all(c["camera"]["age_s"] <= 0.2 for c in cyc)
    # the metric: started 0.5 m off, ended near the centre line
    rms = metrics.centring_offset_rms(recs)
    assert rms is not None
    assert rms < 0.4
    assert abs(cyc[-1]["true_pose"][1]) < 0.25


def test_the_flow_controller_needs_a_camera_section(tmp_path):
    (tmp_path / "w.yaml").write_text(WORLD)
    (tmp_path / "m.yaml").write_text(MISSION.replace("camera: {}\n", ""))
    with pytest.raises(MissionError, match="the flow controller needs a camera"):
        load_mission(tmp_path / "m.yaml")


def test_centring_offset_rms_from_the_log():
    header = {"type": "header", "start": {"x": 0.0, "y": 0.0}, "waypoints": [{"x": 10, "y": 0}],
              "world_geometry": {"segments": [[-1, -1, 20, -1], [-1, 1, 20, 1]]}}
    cyc = [{"type": "cycle", "true_pose": [x, y, 0.0]} for x, y in ((1, 0.2), (2, -0.2), (3, 0))]
    outside = {"type": "cycle", "true_pose": [30.0, 5.0, 0.0]}  # no walls across: not counted
    got = metrics.centring_offset_rms([header, *cyc, outside])
    assert got == pytest.approx(math.sqrt((0.04 + 0.04 + 0.0) / 3))
    assert metrics.centring_offset_rms([header]) is None


def test_navfusion_flow_prints_the_proposals_of_a_recorded_video(tmp_path):
    w = corridor()
    path = tmp_path / "drive.avi"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (160, 120), False)
    for k in range(8):  # 0.4 m/s, 0.4 m left of the centre line
        vw.write(np.clip(render(w, 0.04 * k, 0.4, 0.0, CAM), 0, 255).astype(np.uint8))
    vw.release()
    assert path.stat().st_size < 100_000
    r = CliRunner().invoke(cli, ["flow", str(path), "--speed", "0.4", "--json"])
    assert r.exit_code == 0, r.output
    rows = [json.loads(line) for line in r.output.splitlines()]
    assert len(rows) == 8
    assert rows[0]["omega"] is None
    for row in rows[1:]:
        assert row["f_left"] == pytest.approx(0.4 / 0.8, rel=0.1)
        assert row["omega"] < 0.0
        assert row["sigma_omega"] > 0.0
    r = CliRunner().invoke(cli, ["flow", str(path)])
    assert "omega" in r.output
    assert "silent" in r.output.splitlines()[1]
    r = CliRunner().invoke(cli, ["flow", str(tmp_path / "missing.avi")])
    assert r.exit_code == 2
    assert f"no such video file: {tmp_path / 'missing.avi'}" in r.output
    (tmp_path / "notes.txt").write_text("not a video\n")
    r = CliRunner().invoke(cli, ["flow", str(tmp_path / "notes.txt")])
    assert r.exit_code == 2
    assert f"cannot read {tmp_path / 'notes.txt'} as a video" in r.output


def test_without_opencv_a_camera_mission_and_the_video_command_name_the_extra(tmp_path,
                                                                             monkeypatch):
    import importlib.util
    import sys

    (tmp_path / "w.yaml").write_text(WORLD)
    (tmp_path / "m.yaml").write_text(MISSION)
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "cv2" else real(name, *a))
    monkeypatch.setitem(sys.modules, "cv2", None)  # `import cv2` raises ImportError
    with pytest.raises(MissionError) as exc:
        load_mission(tmp_path / "m.yaml")
    line = MISSION.splitlines().index("camera: {}") + 1
    assert any(e.startswith(f"{tmp_path / 'm.yaml'}:{line}:") and
               "pip install 'navfusion[vision]'" in e for e in exc.value.errors), exc.value.errors
    (tmp_path / "v.avi").write_bytes(b"\0" * 16)
    r = CliRunner().invoke(cli, ["flow", str(tmp_path / "v.avi")])
    assert r.exit_code == 2
    assert "pip install 'navfusion[vision]'" in r.output
