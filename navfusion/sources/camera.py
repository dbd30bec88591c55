"""A camera as an observation source: grey frames with capture times, their age, drops counted.

:class:`CameraSource` (name ``camera``) asks its *feed* at every control cycle for the frames
that have arrived, keeps the newest, and hands the loop a :class:`CameraObservation`: the
image (uint8 grey, the mission's ``width`` x ``height``), its capture time on the loop's
clock, the odometry pose at capture (interpolated over the recent cycles), its age, and a
``stale`` mark past ``stale_s``. Frames that arrived but were overtaken before a cycle took
them, and frames the feed itself lost, are counted as dropped (:attr:`CameraSource.dropped`).

Feeds:

* :class:`OpenCvFeed` opens ``cv2.VideoCapture(device)`` (a device index, a video file or an
  RTSP/HTTP URL) and reads it in a background thread (a file at its own frame rate, as a
  camera would deliver it), stamping each frame with
  :func:`time.monotonic` (the real robot's clock) minus the camera's ``latency_s``; it keeps
  only the newest frame, counting the ones it overwrote. A camera that cannot be opened, or a
  missing ``vision`` extra, raises :class:`CameraError` naming the device. A camera that stops
  delivering mid-run (unplugged, a stream cut, a file at its end) sets the feed's ``failed``;
  the source reports it once as a ``camera_failed`` event (:meth:`CameraSource.events`; the
  runner logs it, as it logs the CAN board's faults) and the camera then goes stale.
* In simulation the mock's camera (:class:`firmware_mock.camera.SimCamera`) is the feed:
  :mod:`navfusion.sim` registers it under a ``sim://`` device name (:func:`register_sim_feed`),
  in process, the way a second USB device sits beside the robot's serial line. Its frames are
  stamped with the mock's clock, which is the loop's clock in simulation.

Units: s, m, rad, px.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from typing import Any, NamedTuple, Protocol

import numpy as np

from navfusion.flow import VisionUnavailable, require_cv2
from navfusion.observations import Pose2
from navfusion.safety.guard import SIP_FIXED_BYTES
from navfusion.sources.camera_config import CameraSettings
from p2dx.errors import P2dxError
from p2dx.state import RobotState

CAMERA = "camera"
"""The camera's source name in an :class:`~navfusion.observations.Observations` bundle."""

POSE_HISTORY_S = 3.0
"""How far back (s) the source remembers odometry, to place a late frame's capture pose."""


class CameraError(P2dxError):
    """The camera cannot be used (not installed, not found, not opened): a run ends with
    outcome ``error`` and this sentence."""


class Frame(NamedTuple):
    """One frame: capture time ``t`` (s, the loop's clock), sequence number, grey image."""

    t: float
    seq: int
    image: np.ndarray


class Feed(Protocol):
    """Where frames come from."""

    dropped: int
    failed: str | None
    """Why the feed stopped delivering frames for good (None while it delivers)."""

    def poll(self) -> list[Frame]:
        """The frames arrived since the last call, oldest first."""
        ...

    def close(self) -> None:
        """Release the device."""
        ...


class CameraEvent(NamedTuple):
    """A camera fault for the log: ``kind``, robot time ``t`` (s), a sentence, and fields."""

    kind: str
    t: float
    detail: str
    fields: dict[str, Any]


class CameraObservation(NamedTuple):
    """The camera at one control cycle (an :class:`~navfusion.observations.Observation`).

    Attributes:
        source, t, pose, age_s, stale: as for every observation (``t``: the frame's capture
            time; ``pose``: odometry at capture, None if before the first cycle).
        seq: the frame's sequence number; image: uint8 grey, height x width.
        hfov_rad: horizontal field of view; x_m: mounting, ahead of the axle (m).
        frames, dropped: frames received and dropped so far.
    """

    source: str
    t: float
    pose: Pose2 | None
    age_s: float
    stale: bool
    seq: int
    image: np.ndarray
    hfov_rad: float
    x_m: float
    frames: int
    dropped: int


def to_grey(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """A frame as uint8 grey of ``width`` x ``height`` px (colour converted, resized)."""
    cv2 = require_cv2()
    img = image
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if img.shape != (height, width):
        img = cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(img, dtype=np.uint8)


def open_capture(device: int | str) -> Any:
    """``cv2.VideoCapture`` opened on ``device``; :class:`CameraError` if it is not."""
    try:
        cv2 = require_cv2()
    except VisionUnavailable as exc:
        raise CameraError(str(exc)) from None
    cap = cv2.VideoCapture(device)
    if not cap.isOpened():
        cap.release()
        what = f"device {device}" if isinstance(device, int) else repr(device)
        raise CameraError(f"cannot open the camera {what}: no such device, file or stream, "
                          "or it is in use")
    return cap


class OpenCvFeed:
    """Frames from ``cv2.VideoCapture`` in a reader thread (see the module doc)."""

    def __init__(self, settings: CameraSettings, clock: Any = time.monotonic) -> None:
        self.settings = settings
        self.clock = clock
        self.cap = open_capture(settings.device)
        self.dropped = 0
        self.failed: str | None = None
        self._lock = threading.Lock()
        self._latest: Frame | None = None
        self._seq = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="camera", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        s = self.settings
        period = _file_period(self.cap, s.device)
        t0, k = time.monotonic(), 0
        while not self._stop.is_set():
            ok, img = self.cap.read()
            if not ok:
                self.failed = "the camera stopped delivering frames"
                return
            if period:  # a video file: delivered at its own frame rate, not as fast as it decodes
                if self._stop.wait(max(0.0, t0 + k * period - time.monotonic())):
                    return
                k += 1
            t = self.clock() - s.latency_s
            frame = Frame(t, self._seq, to_grey(img, s.width, s.height))
            self._seq += 1
            with self._lock:
                if self._latest is not None:
                    self.dropped += 1
                self._latest = frame

    def poll(self) -> list[Frame]:
        with self._lock:
            f, self._latest = self._latest, None
        return [f] if f is not None else []

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.cap.release()


def _file_period(cap: Any, device: int | str) -> float:
    """Seconds between frames for a video file (its frame rate), 0 for a device or a stream
    (those deliver in real time by themselves)."""
    if isinstance(device, int) or "://" in device:
        return 0.0
    fps = float(cap.get(5) or 0.0)  # cv2.CAP_PROP_FPS
    return 1.0 / fps if 0.0 < fps < 1000.0 else 0.0


_SIM_FEEDS: dict[str, Any] = {}


def register_sim_feed(name: str, camera: Any) -> None:
    """Make a simulated camera (anything with ``ready(now)`` returning frames with ``t``,
    ``seq``, ``image``, and ``dropped``) the device ``sim://NAME``."""
    _SIM_FEEDS[name] = camera


def unregister_sim_feed(name: str) -> None:
    """Forget ``sim://NAME``."""
    _SIM_FEEDS.pop(name, None)


class SimFeed:
    """The frames of a registered simulated camera, by the loop's clock."""

    def __init__(self, camera: Any, clock: Any) -> None:
        self.camera = camera
        self.clock = clock
        self.failed: str | None = None  # the mock's camera never stops

    @property
    def dropped(self) -> int:
        return int(self.camera.dropped)

    def poll(self) -> list[Frame]:
        return [Frame(f.t, f.seq, f.image) for f in self.camera.ready(self.clock())]

    def close(self) -> None:
        """Nothing to release."""


def open_feed(settings: CameraSettings, clock: Any = time.monotonic) -> Feed:
    """The feed for ``settings.device``: a registered ``sim://`` camera, else OpenCV."""
    dev = settings.device
    if isinstance(dev, str) and dev.startswith("sim://"):
        cam = _SIM_FEEDS.get(dev[len("sim://"):])
        if cam is None:
            raise CameraError(f"no simulated camera {dev!r} (only `navfusion sim` has one)")
        return SimFeed(cam, clock)
    return OpenCvFeed(settings, clock)


class CameraSource:
    """The camera (see the module doc). ``feed``: where frames come from; ``baud``: the
    robot link's (bits/s): a SIP's pose is as old as the SIP's time on the wire when it is
    decoded (:data:`~navfusion.safety.guard.SIP_FIXED_BYTES` plus 3 bytes a sonar reading,
    10 bits a byte; 54 ms at 9600 baud), and a frame's capture pose is interpolated on the
    poses' own times (0.1 rad/s of flow error per 0.01 rad of rotation error at 10 Hz, the
    size of the signal itself: docs/flow.md)."""

    name = CAMERA

    def __init__(self, settings: CameraSettings, feed: Feed, baud: int = 9600) -> None:
        self.settings = settings
        self.feed = feed
        self.baud = int(baud)
        self.frames = 0
        self._skipped = 0
        self._events: list[CameraEvent] = []
        self._failure_reported = False  # a feed fails once: reset() does not re-arm it
        self.reset()

    @property
    def dropped(self) -> int:
        """Frames lost by the feed plus frames overtaken before a cycle took them."""
        return self.feed.dropped + self._skipped

    def reset(self) -> None:
        """Forget the newest frame and the pose history."""
        self._latest: Frame | None = None
        self._pose: Pose2 | None = None
        self._history: deque[tuple[float, Pose2]] = deque()

    def close(self) -> None:
        """Release the camera."""
        self.feed.close()

    def events(self) -> list[CameraEvent]:
        """The events since the last call (oldest first): ``camera_failed`` when the feed
        stopped delivering (fields: ``device``, ``frames`` received until then)."""
        out, self._events = self._events, []
        return out

    def observe(self, state: RobotState) -> CameraObservation | None:
        """Take what arrived; the newest frame's observation at ``state.t`` (None before the
        first frame)."""
        now = state.t
        wire = (SIP_FIXED_BYTES + 3 * len(state.sonar_new)) * 10.0 / max(self.baud, 1)
        self._history.append((now - wire, (state.x, state.y, state.theta)))
        while self._history and self._history[0][0] < now - POSE_HISTORY_S:
            self._history.popleft()
        got = self.feed.poll()
        self.frames += len(got)
        if got:
            newest = max(got, key=lambda f: f.t)
            if self._latest is not None and self._latest.t >= newest.t:
                self._skipped += len(got)  # older than what we have
            else:
                self._skipped += len(got) - 1
                self._latest = newest
                self._pose = self._pose_at(newest.t)
        failed = self.feed.failed
        if failed is not None and not self._failure_reported:
            # after the poll: the frames delivered before the end are counted and used
            self._failure_reported = True
            dev = self.settings.device
            what = f"device {dev}" if isinstance(dev, int) else repr(dev)
            self._events.append(CameraEvent(
                "camera_failed", now, f"camera {what}: {failed} after {self.frames} frames; "
                "the camera goes stale and the flow controller falls silent",
                {"device": str(dev), "frames": self.frames}))
        f = self._latest
        if f is None:
            return None
        age = max(0.0, now - f.t)
        s = self.settings
        return CameraObservation(CAMERA, f.t, self._pose, age, age > s.stale_s, f.seq, f.image,
                                 s.hfov_rad, s.x_m, self.frames, self.dropped)

    def _pose_at(self, t: float) -> Pose2 | None:
        """Odometry at ``t``, interpolated between the poses around it, extrapolated from the
        last two past the newest (None if older than the history)."""
        h = self._history
        if not h or t < h[0][0] - 1e-9:
            return None
        if len(h) == 1:
            return h[0][1]
        prev = h[0]
        for cur in h:
            if cur[0] >= t:
                return _lerp(prev, cur, t)
            prev = cur
        return _lerp(h[-2], h[-1], t)


def _lerp(a: tuple[float, Pose2], b: tuple[float, Pose2], t: float) -> Pose2:
    """The pose at ``t`` on the line through two timed poses (angles unwrapped)."""
    (t0, p0), (t1, p1) = a, b
    if t1 <= t0:
        return p1
    k = (t - t0) / (t1 - t0)
    dth = math.remainder(p1[2] - p0[2], math.tau)
    return (p0[0] + k * (p1[0] - p0[0]), p0[1] + k * (p1[1] - p0[1]), p0[2] + k * dth)
