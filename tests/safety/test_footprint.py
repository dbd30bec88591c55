# ruff: noqa: PT018
"""p2dx.footprint: ARIA's octagon from models.json, exact distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from p2dx.footprint import (
    distance_to_points,
    distance_to_segments,
    distance_to_world,
    footprint,
    inside,
    octagon,
    placed,
    polygon,
)
from p2dx.params import known_models, model_params


def test_p2dx_octagon_has_the_aria_dimensions():
    fp = footprint(model_params("p2dx"))
    v = fp.vertices
    assert v[:, 0].max() == pytest.approx(0.210) and v[:, 0].min() == pytest.approx(-0.301)
    assert v[:, 1].max() == pytest.approx(0.2125) and v[:, 1].min() == pytest.approx(-0.2125)
    front = v[np.isclose(v[:, 0], 0.210)]
    assert sorted(front[:, 1]) == pytest.approx([-0.120, 0.120])  # RobotDiagonal 120 mm
    assert len(v) == 8 and fp.symmetric
    assert fp.r_max == pytest.approx(math.hypot(0.301, 0.120))
    assert fp.h_ratio == pytest.approx(math.cos(math.radians(22.5)))


@pytest.mark.parametrize("model", known_models())
def test_every_model_has_a_convex_footprint_inside_its_box(model):
    p = model_params(model)
    fp = footprint(p)
    assert fp.vertices[:, 0].max() == pytest.approx(p.robot_length_front_m)
    assert -fp.vertices[:, 0].min() == pytest.approx(p.robot_length_rear_m)
    assert 2 * fp.vertices[:, 1].max() == pytest.approx(p.robot_width_m)


def test_polygon_refuses_a_clockwise_or_concave_outline():
    with pytest.raises(ValueError, match="convex"):
        polygon(np.array([[0, 0], [0, 1], [1, 1], [1, 0]], dtype=float))
    with pytest.raises(ValueError, match="chamfers"):
        octagon(0.1, 0.1, 0.4, 0.01)  # chamfers deeper than the body


def test_distances_are_exact_for_points_and_segments():
    fp = octagon(0.2, 0.3, 0.4, 0.2)  # a rectangle x in [-0.3, 0.2], y in [-0.2, 0.2]
    pts = np.array([[1.2, 0.0], [0.0, 0.7], [-0.3 - 0.1, 0.2 + 0.1], [0.0, 0.0]])
    d = distance_to_points(fp, 0.0, 0.0, 0.0, pts)
    assert d == pytest.approx([1.0, 0.5, math.hypot(0.1, 0.1), 0.0])
    # rotated by 90 deg the front points along +y
    assert distance_to_points(fp, 0.0, 0.0, math.pi / 2, np.array([[0.0, 1.2]]))[0] == (
        pytest.approx(1.0)
    )
    wall = np.array([[1.0, -5.0, 1.0, 5.0]])
    assert distance_to_segments(fp, 0.0, 0.0, 0.0, wall) == pytest.approx(0.8)
    crossing = np.array([[-1.0, 0.0, 1.0, 0.0]])
    assert distance_to_segments(fp, 0.0, 0.0, 0.0, crossing) == 0.0
    inner = np.array([[-0.05, 0.0, 0.05, 0.0]])  # entirely inside: touches no edge
    assert distance_to_segments(fp, 0.0, 0.0, 0.0, inner) == 0.0
    circ = np.array([[0.0, 1.0, 0.3]])
    assert distance_to_world(fp, 0, 0, 0, np.zeros((0, 4)), circ) == pytest.approx(0.5)


def test_distance_matches_a_dense_boundary_sampling():
    fp = footprint(model_params("p2dx"))
    rng = np.random.default_rng(3)
    corners = placed(fp, 0.3, -0.2, 0.7)
    edges = [corners[k] + np.linspace(0, 1, 400)[:, None] * (np.roll(corners, -1, 0)[k] -
             corners[k]) for k in range(len(corners))]
    border = np.concatenate(edges)
    pts = rng.uniform(-1.5, 1.5, size=(200, 2))
    d = distance_to_points(fp, 0.3, -0.2, 0.7, pts)
    local = pts - (0.3, -0.2)
    c, s = math.cos(0.7), math.sin(0.7)
    loc = np.stack([c * local[:, 0] + s * local[:, 1], -s * local[:, 0] + c * local[:, 1]], 1)
    ins = inside(fp, loc)
    ref = np.min(np.hypot(pts[:, None, 0] - border[None, :, 0],
                          pts[:, None, 1] - border[None, :, 1]), axis=1)
    assert np.all(d[ins] == 0.0)
    assert d[~ins] == pytest.approx(ref[~ins], abs=2e-3)
