"""Optical flow in the left and right image regions, de-rotated: what the flow law reads.

Between two grey frames taken ``dt`` s apart, :func:`measure_flow` tracks corners
(``cv2.goodFeaturesToTrack``, kept only above an absolute corner strength, so a blank wall
gives none) with OpenCV's pyramidal Lucas-Kanade tracker (``cv2.calcOpticalFlowPyrLK``),
forward and back: a point whose backward track misses its start by more than ``max_fb_px``
is dropped, and the miss is the point's residual. A tracked point's horizontal image motion
becomes the change of its bearing a = atan((cx - u) / f) (rad, + left); the robot's own
rotation over the interval (``dtheta``, from odometry at the two capture times) is added back
(a turn of +dtheta moves every bearing by -dtheta), leaving the translational part. For a
wall at perpendicular distance D seen at bearing b while driving at v along it, that part is
v sin(b) |sin(b)| / D (rad/s, b signed), so each point's rate divided by sin(b) |sin(b)|
estimates the side's *nearness rate* v / D (1/s); a camera ahead of the axle also slides
sideways while turning, which ``slip`` corrects. Per side (docs/flow.md):

    F = median over the side's points of |rate / sin^2 b|              (1/s)
    sigma_F = sqrt((1.4826 MAD)^2 + (sigma_px * conv)^2) / sqrt(n)    (1/s)

with conv the pixel-to-rate factor at the point and sigma_px = the median forward-backward
residual (px) floored at ``min_sigma_px``. Fewer than ``min_points`` points: the side is
unmeasured (sigma_F = inf), which the law turns into no information.

``cv2`` is imported when :func:`measure_flow` first runs (the ``vision`` extra):
:func:`require_cv2` raises :class:`VisionUnavailable` with the pip command when it is missing.
Units: s, rad, rad/s, 1/s, px.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

VISION_HINT = "pip install 'navfusion[vision]' (opencv-python-headless; docs/flow.md)"


class VisionUnavailable(RuntimeError):
    """OpenCV (the ``vision`` extra) is not installed."""


def require_cv2() -> Any:
    """The ``cv2`` module; :class:`VisionUnavailable` naming the extra if it is missing."""
    try:
        import cv2
    except ImportError as exc:
        raise VisionUnavailable(f"the camera and the flow controller need OpenCV: "
                                f"{VISION_HINT} ({exc})") from None
    return cv2


@dataclass(frozen=True, slots=True)
class FlowRegions:
    """Where flow is measured: bearings ``b_min_rad`` .. ``b_max_rad`` off the optical axis
    on each side, rows ``row_lo`` .. ``row_hi`` (fractions of the height, 0 = top). The
    defaults are the flow controller's (its ``b_min_deg`` 30, ``b_max_deg`` 58: inside the
    half field of view of the 120 deg camera, docs/flow.md)."""

    b_min_rad: float = math.radians(30.0)
    b_max_rad: float = math.radians(58.0)
    row_lo: float = 0.1
    row_hi: float = 0.9


@dataclass(frozen=True, slots=True)
class FlowSide:
    """One side's nearness rate ``f`` = v / D (1/s, >= 0 when the wall recedes as it should),
    its standard deviation ``sigma`` (1/s; inf when unmeasured), the points tracked ``n`` and
    their median forward-backward residual ``residual_px`` (px)."""

    f: float
    sigma: float
    n: int
    residual_px: float


@dataclass(frozen=True, slots=True)
class FlowMeasurement:
    """Both sides between two frames ``dt`` s apart, with the de-rotation ``dtheta`` (rad)."""

    left: FlowSide
    right: FlowSide
    dt: float
    dtheta: float


UNMEASURED = FlowSide(0.0, math.inf, 0, math.inf)


def _masks(shape: tuple[int, int], hfov_rad: float, reg: FlowRegions
           ) -> tuple[np.ndarray, np.ndarray, float]:
    h, w = shape
    f = 0.5 * w / math.tan(0.5 * hfov_rad)
    u = np.arange(w) + 0.5
    b = np.arctan((0.5 * w - u) / f)
    rows = np.zeros(h, bool)
    rows[int(reg.row_lo * h):int(math.ceil(reg.row_hi * h))] = True
    left = (b >= reg.b_min_rad) & (b <= reg.b_max_rad)
    right = (-b >= reg.b_min_rad) & (-b <= reg.b_max_rad)
    ml = (rows[:, None] & left[None, :]).astype(np.uint8) * 255
    mr = (rows[:, None] & right[None, :]).astype(np.uint8) * 255
    return ml, mr, f


def measure_flow(
    prev: np.ndarray, cur: np.ndarray, dt: float, dtheta: float, hfov_rad: float,
    regions: FlowRegions = FlowRegions(), *, slip: float = 0.0, max_points: int = 40,
    min_eig: float = 1e-3, min_points: int = 6, max_fb_px: float = 1.0, min_sigma_px: float = 0.05,
) -> FlowMeasurement:
    """The flow of both sides from ``prev`` to ``cur`` (uint8 grey, same shape) taken ``dt`` s
    apart, the robot having turned ``dtheta`` rad (CCW +) meanwhile; ``hfov_rad`` is the
    camera's horizontal field of view. ``slip`` = lateral / forward speed of the camera
    (a camera ``x`` m ahead of the axle slides sideways at x * omega while turning: slip =
    x dtheta / distance travelled). ``min_eig``: the smallest corner strength kept
    (``cv2.cornerMinEigenVal``, 3 x 3 block: 2-grey-level sensor noise alone stays under
    2e-4, the textured walls of docs/worlds-format.md reach 3e-3 to 2e-2), so a blank or
    blurred wall yields no points."""
    cv2 = require_cv2()
    if prev.shape != cur.shape or dt <= 0.0:
        return FlowMeasurement(UNMEASURED, UNMEASURED, dt, dtheta)
    ml, mr, f = _masks(prev.shape, hfov_rad, regions)
    # the image centre in OpenCV's point coordinates, where pixel j's centre is u = j (the
    # bearing model above and the mock's camera put it at j + 0.5): 0.5 * w here read every
    # bearing half a pixel (0.011 rad at 160 px, 120 deg) to the left, which made the far
    # side's flow look nearer by 2 cot(b) of that and biased omega by +0.022 rad/s
    cx = 0.5 * prev.shape[1] - 0.5
    eig = cv2.cornerMinEigenVal(prev, 3)
    sides = []
    for mask in (ml, mr):
        sides.append(_side(cv2, prev, cur, mask, eig, slip, cx, f, dt, dtheta, max_points,
                           min_eig, min_points, max_fb_px, min_sigma_px))
    return FlowMeasurement(sides[0], sides[1], dt, dtheta)


def _side(cv2: Any, prev: np.ndarray, cur: np.ndarray, mask: np.ndarray, eig: np.ndarray,
          slip: float, cx: float, f: float, dt: float, dtheta: float, max_points: int,
          min_eig: float, min_points: int, max_fb_px: float, min_sigma_px: float) -> FlowSide:
    pts = cv2.goodFeaturesToTrack(prev, max_points, 0.01, 4, mask=mask, blockSize=3)
    if pts is None:
        return UNMEASURED
    p = pts.reshape(-1, 2)
    strong = eig[p[:, 1].astype(int), p[:, 0].astype(int)] >= min_eig
    p = p[strong]
    if len(p) < min_points:
        return UNMEASURED
    p0 = p.reshape(-1, 1, 2).astype(np.float32)
    lk = {"winSize": (11, 11), "maxLevel": 2,
          "criteria": (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.01)}
    p1, st1, _ = cv2.calcOpticalFlowPyrLK(prev, cur, p0, None, **lk)
    pb, st2, _ = cv2.calcOpticalFlowPyrLK(cur, prev, p1, None, **lk)
    fb = np.linalg.norm((pb - p0).reshape(-1, 2), axis=1)
    ok = (st1.reshape(-1) == 1) & (st2.reshape(-1) == 1) & (fb <= max_fb_px)
    if int(ok.sum()) < min_points:
        return FlowSide(0.0, math.inf, int(ok.sum()), float(np.median(fb)) if len(fb) else
                        math.inf)
    u0 = p0.reshape(-1, 2)[ok, 0].astype(float)
    u1 = p1.reshape(-1, 2)[ok, 0].astype(float)
    a0, a1 = np.arctan((cx - u0) / f), np.arctan((cx - u1) / f)
    rate = (a1 - a0 + dtheta) / dt  # translational bearing rate (rad/s)
    bm = 0.5 * (a0 + a1)
    # a wall at distance D: rate = (v sin b - v_lat cos b) |sin b| / D, so v / D per point is
    # rate / ((sin b - slip cos b) |sin b|) (1/s)
    s2 = (np.sin(bm) - slip * np.cos(bm)) * np.abs(np.sin(bm))
    s2 = np.where(np.abs(s2) < 1e-3, np.copysign(1e-3, s2), s2)
    near = rate / s2
    med = float(np.median(near))
    mad = float(np.median(np.abs(near - med)))
    res = max(float(np.median(fb[ok])), min_sigma_px)
    # a pixel of error at the point moves its bearing by f / (f^2 + (cx - u)^2) rad
    conv = float(np.median(f / (f * f + (cx - u1) ** 2) / (dt * np.abs(s2))))
    n = int(ok.sum())
    sigma = math.sqrt((1.4826 * mad) ** 2 + (res * conv) ** 2) / math.sqrt(n)
    return FlowSide(med, sigma, n, res)
