"""The mission's ``camera:`` section: which camera, its optics and timing (docs/flow.md).

```yaml
camera:
  device: 0              # a device index (USB camera, framegrabber), a video file or a URL
                         # (rtsp://..., http://...); ignored by `navfusion sim` (the mock's camera)
  width: 160             # frames are converted to grey and resized to width x height (px)
  height: 120
  hfov_deg: 120          # horizontal field of view after the resize (deg)
  x: 0.2                 # mounted this far ahead of the axle (m), on the centre line,
                         # facing forward
  stale_s: 0.5           # a frame older than this (s) is stale: never used
  latency_s: 0.05        # exposure-to-grab delay (s): subtracted from a real frame's stamp;
                         # in simulation the mock's frame latency
  rate_hz: 10            # simulation: frames per second
  noise: 2.0             # simulation: pixel noise (std, grey levels)
```

Pure data and its checks (``file:line`` problems through the mission loader's
:class:`~navfusion.mission_errors.ProblemLog`); nothing here opens a camera. Units: m, s, rad
inside (``_deg`` keys in the file), px, Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from navfusion.fields import Field
from navfusion.mission_errors import ProblemLog, fill, mapping_of


@dataclass(frozen=True, slots=True)
class CameraSettings:
    """The camera: ``device`` (index, file or URL), image size (px), field of view (rad),
    mounting (m ahead of the axle), staleness and latency (s), and the simulated camera's
    rate (Hz) and pixel noise (grey levels)."""

    device: int | str = 0
    width: int = 160
    height: int = 120
    hfov_rad: float = math.radians(120.0)
    x_m: float = 0.2
    stale_s: float = 0.5
    latency_s: float = 0.05
    rate_hz: float = 10.0
    noise: float = 2.0


CAMERA_FIELDS: tuple[Field, ...] = (
    Field("width", "width", "px", 16, 4096, "image width after the resize", kind="int"),
    Field("height", "height", "px", 16, 4096, "image height after the resize", kind="int"),
    Field("hfov_deg", "hfov_rad", "deg", 10.0, 170.0, "horizontal field of view",
          scale=math.pi / 180.0),
    Field("x", "x_m", "m", -1.0, 1.0, "mounting position, ahead of the axle"),
    Field("stale_s", "stale_s", "s", 0.0, 10.0, "frames older than this are stale",
          lo_open=True),
    Field("latency_s", "latency_s", "s", 0.0, 5.0, "exposure-to-grab delay"),
    Field("rate_hz", "rate_hz", "Hz", 0.0, 200.0, "simulation: frame rate", lo_open=True),
    Field("noise", "noise", "", 0.0, 100.0, "simulation: pixel noise std (grey levels)"),
)
_KEYS = ("device", *(f.key for f in CAMERA_FIELDS))


def parse_camera(src: ProblemLog, d: Any) -> CameraSettings | None:
    """The ``camera:`` section (None if absent); problems go to ``src``."""
    if d is None:
        return None
    m = mapping_of(src, ("camera",), d, "camera", _KEYS)
    if m is None:
        return None
    kw = fill(src, ("camera",), m, CAMERA_FIELDS)
    dev = m.get("device", 0)
    if isinstance(dev, bool) or not isinstance(dev, (int, str)) or dev == "":
        src.err(("camera", "device"), "must be a device index (0, 1...), a video file or a "
                "URL (rtsp://..., http://...)")
    else:
        kw["device"] = dev
    return CameraSettings(**kw)


def check_camera(src: ProblemLog, cam: CameraSettings | None, flow_enabled: bool) -> None:
    """Report a flow controller without a ``camera:`` section, and a missing ``vision``
    extra when a camera is configured."""
    import importlib.util

    if flow_enabled and cam is None:
        src.err(("fusion", "controllers", "flow"), "the flow controller needs a camera: add a "
                "camera: section (docs/flow.md)")
    if cam is not None and importlib.util.find_spec("cv2") is None:
        src.err(("camera",), "needs OpenCV: pip install 'navfusion[vision]' (docs/flow.md)",
                named=False)


def camera_to_data(cam: CameraSettings) -> dict[str, Any]:
    """The section back to the file format (every default filled in)."""
    return {"device": cam.device,
            **{f.key: f.from_attr(getattr(cam, f.attr)) for f in CAMERA_FIELDS}}
