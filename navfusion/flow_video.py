"""The flow controller over a recorded video, offline (``navfusion flow VIDEO``, docs/flow.md).

Each frame of the file (read with ``cv2.VideoCapture``, converted to grey and resized) goes to
the very :class:`~navfusion.controllers.flow.FlowController` the loop runs, as a fresh
``camera`` observation; the video carries no odometry, so the robot is taken to move at a
constant ``speed`` (m/s) and ``turn_rate`` (rad/s) from (0, 0, 0), and frame k is stamped
k / fps (s; the file's frame rate, or ``fps`` when the file has none). One
:class:`FlowRow` per frame: the flow of each side and the proposal (omega, sigma_omega) or
silence.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from navfusion.controllers.flow import FlowController
from navfusion.observations import Observations
from navfusion.sources.camera import (
    CAMERA,
    CameraError,
    CameraObservation,
    open_capture,
    to_grey,
)
from navfusion.spec import ControllerSpec, LawSpec
from p2dx.state import RobotState


@dataclass(frozen=True, slots=True)
class FlowRow:
    """One frame: its number and time (s); F_L, F_R (1/s) and points per side (None before a
    pair); the proposal's omega (rad/s) and sigma_omega (rad/s), None when silent."""

    frame: int
    t: float
    f_left: float | None
    f_right: float | None
    n_left: int
    n_right: int
    omega: float | None
    sigma_omega: float | None


def video_proposals(
    path: str, *, hfov_rad: float = math.radians(120.0), speed: float = 0.4,
    turn_rate: float = 0.0, width: int = 160, height: int = 120, fps: float = 10.0,
    x_m: float = 0.2, max_frames: int | None = None,
) -> Iterator[FlowRow]:
    """Rows of the flow controller's proposals over the video at ``path`` (see the module
    doc). Raises :class:`~navfusion.sources.camera.CameraError` if the file cannot be read."""
    if not Path(path).is_file():
        raise CameraError(f"no such video file: {path}")
    try:
        cap = open_capture(path)  # before the first row: a bad file fails at the call
    except CameraError as exc:
        if "OpenCV" in str(exc):  # the vision extra is missing: say so as it is
            raise
        raise CameraError(f"cannot read {path} as a video: not a format OpenCV decodes "
                          "(try an .avi or .mp4)") from None
    return _rows(cap, hfov_rad, speed, turn_rate, width, height, fps, x_m, max_frames)


def _rows(cap: Any, hfov_rad: float, speed: float, turn_rate: float, width: int, height: int,
          fps: float, x_m: float, max_frames: int | None) -> Iterator[FlowRow]:
    try:
        rate = cap.get(5) or fps  # cv2.CAP_PROP_FPS
        ctl = FlowController(ControllerSpec("flow", LawSpec("flow_quality")))
        k = 0
        while max_frames is None or k < max_frames:
            ok, img = cap.read()
            if not ok:
                return
            t = k / rate
            th = turn_rate * t
            if abs(turn_rate) > 1e-9:
                x = speed / turn_rate * math.sin(th)
                y = speed / turn_rate * (1.0 - math.cos(th))
            else:
                x, y = speed * t, 0.0
            pose = (x, y, th)
            state = RobotState(t, k + 1, x, y, th, speed, turn_rate, speed, speed, 12.0)
            cam = CameraObservation(CAMERA, t, pose, 0.0, False, k,
                                    to_grey(img, width, height), hfov_rad, x_m, k + 1, 0)
            ctl.last = None
            p = ctl.propose(state, Observations(t, {CAMERA: cam}))
            m = ctl.last
            sig = 1.0 / math.sqrt(p.info_omega) if p.info_omega > 0.0 else None
            yield FlowRow(k, t, m.left.f if m else None, m.right.f if m else None,
                          m.left.n if m else 0, m.right.n if m else 0,
                          p.omega if sig is not None else None, sig)
            k += 1
    finally:
        cap.release()
