"""The two centring figures of the textured corridors (docs/results.md): whole run, and steady."""

from __future__ import annotations

import math

import pytest

from navfusion import metrics

# a corridor along a diagonal axis (start (0, 0) to goal (8, 6): 10 m), walls 1 m either side
_U, _N = (0.8, 0.6), (-0.6, 0.8)  # the axis and its left normal


def _at(s: float, y: float) -> list[float]:
    """The pose s m along the axis and y m left of it."""
    return [s * _U[0] + y * _N[0], s * _U[1] + y * _N[1], math.atan2(_U[1], _U[0])]


def _wall(y: float) -> list[float]:
    a, b = _at(-2.0, y), _at(12.0, y)
    return [a[0], a[1], b[0], b[1]]


HEADER = {"type": "header", "start": {"x": 0.0, "y": 0.0}, "waypoints": [{"x": 8.0, "y": 6.0}],
          "world_geometry": {"segments": [_wall(1.0), _wall(-1.0)]}}
# a start transient (0.5, 0.3 m off within the first 3 m) and then 0.02 m either side
TRACK = [(0.0, 0.5), (1.5, 0.3), (3.0, 0.02), (5.0, -0.02), (7.0, 0.02), (9.0, -0.02)]


def _log(track):
    return [HEADER, *({"type": "cycle", "true_pose": _at(s, y)} for s, y in track)]


def test_steady_state_centring_leaves_out_the_start_transient():
    recs = _log(TRACK)
    assert metrics.centring_offset_rms_steady(recs) == pytest.approx(0.02)
    whole = math.sqrt((0.25 + 0.09 + 4 * 0.0004) / 6)
    assert metrics.centring_offset_rms(recs) == pytest.approx(whole)  # the transient dominates
    # from further along, fewer cycles; from the start, the whole-run figure
    assert metrics.centring_offset_rms_steady(recs, after_m=6.0) == pytest.approx(0.02)
    assert metrics.centring_offset_rms_steady(recs, after_m=0.0) == pytest.approx(whole)


def test_steady_state_centring_is_none_without_cycles_far_enough_or_walls():
    assert metrics.centring_offset_rms_steady(_log(TRACK[:2])) is None
    assert metrics.centring_offset_rms_steady([HEADER]) is None
    bare = {**HEADER, "world_geometry": {"segments": []}}
    assert metrics.centring_offset_rms_steady([bare, *_log(TRACK)[1:]]) is None
