"""Flow on synthetic image pairs with known motion, blank walls, late frames, the source."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

pytest.importorskip("cv2")

from navfusion.controllers.flow import FlowController  # noqa: E402
from navfusion.flow import FlowRegions, measure_flow  # noqa: E402
from navfusion.laws import make_law  # noqa: E402
from navfusion.observations import Observations  # noqa: E402
from navfusion.sources.camera import (  # noqa: E402
    CAMERA,
    CameraError,
    CameraObservation,
    CameraSource,
    Frame,
    open_capture,
)
from navfusion.sources.camera_config import CameraSettings  # noqa: E402
from navfusion.spec import ControllerSpec, LawSpec  # noqa: E402
from tests.navfusion.nf_helpers import make_state  # noqa: E402
from tests.vision.vision_rig import CAM, HALF_W, corridor, frame  # noqa: E402

REG = FlowRegions(math.radians(30.0), math.radians(58.0))
V, DT = 0.5, 0.1


@pytest.mark.parametrize("y", [0.4, 0.0, -0.3])
def test_known_translation_gives_each_walls_nearness(y):
    w = corridor()
    a, b = frame(w, 1.0, y, 0.0, seed=1), frame(w, 1.0 + V * DT, y, 0.0, seed=2)
    m = measure_flow(a, b, DT, 0.0, CAM.hfov_rad, REG)
    assert m.left.f == pytest.approx(V / (HALF_W - y), rel=0.08)
    assert m.right.f == pytest.approx(V / (HALF_W + y), rel=0.08)
    assert m.left.n >= 20
    assert m.right.n >= 20
    assert 0.0 < m.left.sigma < 0.05
    assert 0.0 < m.right.sigma < 0.05


def test_on_the_centre_line_the_flow_law_does_not_steer():
    """Both walls equally near: the flow balance is 0 on average over a drive, to 1 % of the
    nearness (a bearing read half a pixel off once made it 4 %: omega +0.022 rad/s)."""
    w = corridor()
    bal = []
    for k in range(12):
        x = 0.3 * k
        m = measure_flow(frame(w, x, 0.0, 0.0, seed=2 * k), frame(w, x + V * DT, 0.0, 0.0,
                         seed=2 * k + 1), DT, 0.0, CAM.hfov_rad, REG)
        bal.append((m.left.f - m.right.f) / (m.left.f + m.right.f))
    assert abs(float(np.mean(bal))) < 0.01


def test_rotation_is_taken_out_with_the_measured_turn():
    w = corridor()
    th = 0.04  # the robot turned 0.04 rad (0.4 rad/s) between the frames
    x0, y0 = 1.0, 0.3
    a = frame(w, x0, y0, 0.0, seed=1)
    b = frame(w, x0 + V * DT, y0, th, seed=2)
    ds = V * DT
    # the camera, 0.2 m ahead of the axle, slid sideways by 0.2 sin(th) while turning
    m = measure_flow(a, b, DT, th, CAM.hfov_rad, REG, slip=CAM.x_m * th / ds)
    raw = measure_flow(a, b, DT, 0.0, CAM.hfov_rad, REG)
    want_l, want_r = V / (HALF_W - y0), V / (HALF_W + y0)
    assert m.left.f == pytest.approx(want_l, rel=0.2)
    assert m.right.f == pytest.approx(want_r, rel=0.2)
    # not de-rotated, the turn swamps the signal: the left reads far less than it is
    assert abs(raw.left.f - want_l) > 3 * abs(m.left.f - want_l)


def test_blank_walls_give_no_points_and_a_silent_controller():
    w = corridor("texture: null")
    a, b = frame(w, 1.0, 0.2, 0.0, seed=1), frame(w, 1.05, 0.2, 0.0, seed=2)
    m = measure_flow(a, b, DT, 0.0, CAM.hfov_rad, REG)
    assert m.left.n == 0
    assert m.right.n == 0
    assert math.isinf(m.left.sigma)
    assert math.isinf(m.right.sigma)
    ctl = FlowController(ControllerSpec("flow", LawSpec("flow_quality")))
    props = _drive(ctl, w, ages=[0.05] * 4)
    assert all(p.info_omega == 0.0 for p in props)


def _cam_obs(img, t, seq, pose, age, stale=False):
    return CameraObservation(CAMERA, t, pose, age, stale, seq, img, CAM.hfov_rad, CAM.x_m,
                             seq + 1, 0)


def _drive(ctl, world, ages, y=0.3, stale_after=None):
    """Frames 0.1 s apart along the corridor at V, each seen at the given age (s)."""
    out = []
    for k, age in enumerate(ages):
        t = k * DT
        pose = (V * t, y, 0.0)
        img = frame(world, *pose, seed=k)
        now = t + age
        st = make_state(x=V * now, y=y, v=V, t=now)
        stale = stale_after is not None and age > stale_after
        out.append(ctl.propose(st, Observations(now, {CAMERA: _cam_obs(img, t, k, pose, age,
                                                                       stale)})))
    return out


def test_late_frames_carry_less_information():
    w = corridor()
    infos = []
    for age in (0.0, 0.1, 0.2, 0.4):
        ctl = FlowController(ControllerSpec("flow", LawSpec("flow_quality")))
        p = _drive(ctl, w, ages=[age] * 3)[-1]
        assert p.omega < 0.0  # left wall nearer: turn right
        infos.append(p.info_omega)
    assert infos == sorted(infos, reverse=True)
    assert infos[-1] < 0.5 * infos[0]
    ctl = FlowController(ControllerSpec("flow", LawSpec("flow_quality")))
    assert _drive(ctl, w, ages=[0.6] * 3, stale_after=0.5)[-1].info_omega == 0.0
    law = make_law(LawSpec("flow_quality", {"sigma_w_floor": 0.05, "sigma_w_age": 1.0}))
    assert law(0.0, None, 0.01)[1] == pytest.approx(1.0 / (0.01 + 0.05 ** 2))
    assert law(0.3, None, 0.01)[1] == pytest.approx(1.0 / (0.01 + 0.05 ** 2 + 0.09))
    assert law(0.0, None, None) == (0.0, 0.0)


class _Feed:
    def __init__(self):
        self.queue, self.dropped, self.failed = [], 0, None

    def poll(self):
        out, self.queue = self.queue, []
        return out

    def close(self):
        pass


def test_source_keeps_the_newest_frame_counts_drops_and_marks_stale():
    feed = _Feed()
    src = CameraSource(CameraSettings(stale_s=0.3), feed, baud=9600)
    img = np.zeros((120, 160), np.uint8)
    assert src.observe(make_state(t=0.0)) is None  # nothing yet
    src.observe(make_state(t=0.1, x=0.05))
    feed.queue = [Frame(0.05, 0, img), Frame(0.12, 1, img)]
    o = src.observe(make_state(t=0.2, x=0.1))
    assert (o.seq, o.t, o.stale, src.dropped) == (1, 0.12, False, 1)
    assert o.age_s == pytest.approx(0.08)
    # the pose at capture: the states' poses are one SIP wire time old (40 bytes at 9600
    # baud: 41.7 ms), and 0.12 s lies between the poses of t = 0.2 and t = 0.1
    wire = 40 * 10 / 9600
    assert o.pose[0] == pytest.approx(0.05 + 0.05 * (0.12 - (0.1 - wire)) / 0.1)
    feed.queue = [Frame(0.10, 2, img)]  # older than what it has: dropped, not used
    o = src.observe(make_state(t=0.3))
    assert (o.seq, src.dropped) == (1, 2)
    assert src.observe(make_state(t=0.5)).stale  # 0.38 s old


def test_a_camera_that_stops_is_one_logged_event_and_then_stale():
    feed = _Feed()
    src = CameraSource(CameraSettings(device=2, stale_s=0.3), feed, baud=9600)
    img = np.zeros((120, 160), np.uint8)
    feed.queue = [Frame(0.05, 0, img)]
    assert not src.observe(make_state(t=0.1)).stale
    assert src.events() == []  # delivering: nothing to report
    feed.queue, feed.failed = [Frame(0.15, 1, img)], "the camera stopped delivering frames"
    o = src.observe(make_state(t=0.2))
    assert o.seq == 1  # the last frame before the end is still used
    (e,) = src.events()
    assert (e.kind, e.t) == ("camera_failed", 0.2)
    assert e.fields == {"device": "2", "frames": 2}
    assert "device 2: the camera stopped delivering frames after 2 frames" in e.detail
    assert src.observe(make_state(t=0.6)).stale  # no frame since: the flow falls silent
    src.reset()  # a reset (a reconnect) does not report the same failure again
    assert src.observe(make_state(t=0.7)) is None
    assert src.events() == []


def test_a_video_that_ends_is_a_camera_failed_event_in_the_log_and_the_summary(tmp_path):
    import types

    import cv2

    from navfusion import metrics
    from navfusion.run_sources import CameraStage

    path = tmp_path / "v.avi"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (160, 120), False)
    for k in range(3):
        vw.write(frame(corridor(), 0.05 * k, 0.0, 0.0, seed=k))
    vw.release()
    mission = types.SimpleNamespace(camera=CameraSettings(device=str(path)),
                                    robot=types.SimpleNamespace(baud=9600))
    stage = CameraStage(mission, types.SimpleNamespace(now=lambda: 10.0))
    try:
        stage.source.feed._thread.join(timeout=10.0)  # the file ends: the reader gives up
        assert not stage.source.feed._thread.is_alive()
        logged = []

        def log_event(kind, t, detail="", **fields):
            logged.append({"type": "event", "t": t, "kind": kind, "detail": detail, **fields})

        rec = types.SimpleNamespace(observations=Observations(10.0))
        stage.source.observe(make_state(t=10.0))
        stage.cycle(rec, log_event, lambda t: t - 4.0)  # clock s -> run s
        stage.source.observe(make_state(t=10.1))
        stage.cycle(rec, log_event, lambda t: t - 4.0)
    finally:
        stage.close()
    assert [(e["kind"], e["t"], e["frames"]) for e in logged] == [("camera_failed", 6.0, 1)]
    assert "the camera stopped delivering frames" in logged[0]["detail"]
    header = {"type": "header", "waypoints": [{"x": 1.0, "y": 0.0}]}
    s = metrics.summarize([header, *logged])
    assert s["camera_failed_s"] == 6.0
    text = metrics.format_summary(s)
    assert f"camera:           failed at 6.0 s ({logged[0]['detail']})" in text
    assert "camera:" not in metrics.format_summary(metrics.summarize([header]))


def test_a_camera_that_does_not_open_is_a_clear_error(tmp_path):
    with pytest.raises(CameraError, match="cannot open the camera"):
        open_capture(str(tmp_path / "none.avi"))


def test_the_opencv_feed_reads_a_video_keeps_the_newest_and_counts_the_rest(tmp_path):
    import cv2

    w = corridor()
    path = tmp_path / "v.avi"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (160, 120), False)
    for k in range(6):
        vw.write(frame(w, 0.05 * k, 0.0, 0.0, seed=k))
    vw.release()
    from navfusion.sources.camera import OpenCvFeed

    t0 = time.monotonic()
    feed = OpenCvFeed(CameraSettings(device=str(path), latency_s=0.05), clock=lambda: 10.0)
    feed._thread.join(timeout=10.0)  # a file ends: the reader stops by itself
    assert not feed._thread.is_alive()
    assert time.monotonic() - t0 >= 0.5 - 0.02  # 6 frames at the file's 10 frames/s, not at once
    assert feed.failed == "the camera stopped delivering frames"
    got = feed.poll()
    feed.close()
    assert [(f.seq, f.t) for f in got] == [(5, pytest.approx(9.95))]  # clock minus latency
    assert got[0].image.shape == (120, 160)
    assert feed.dropped == 5  # overwritten before anyone polled
    assert feed.poll() == []


def test_the_default_flow_regions_are_the_controllers():
    ctl = FlowController(ControllerSpec("flow", LawSpec("flow_quality")))
    assert ctl.regions == FlowRegions()


@pytest.mark.tcp
def test_the_opencv_feed_reads_an_http_stream(tmp_path):
    """A URL (here HTTP from 127.0.0.1) is opened by OpenCV as a stream: its frames arrive, the
    newest is kept, the others counted as dropped."""
    import functools
    import http.server
    import threading

    import cv2

    from navfusion.sources.camera import OpenCvFeed

    vw = cv2.VideoWriter(str(tmp_path / "s.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10,
                         (160, 120), False)
    for k in range(4):
        vw.write(frame(corridor(), 0.05 * k, 0.0, 0.0, seed=k))
    vw.release()

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    srv = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(tmp_path)))
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{srv.server_address[1]}/s.avi"
        feed = OpenCvFeed(CameraSettings(device=url), clock=lambda: 1.0)
        feed._thread.join(timeout=10.0)
        assert not feed._thread.is_alive()
        got = feed.poll()
        feed.close()
    finally:
        srv.shutdown()
        srv.server_close()
    assert [f.seq for f in got] == [3]
    assert feed.dropped == 3
