"""Shared pieces of the camera and flow tests: a textured corridor, frames from known poses."""

from __future__ import annotations

import math

import numpy as np

from firmware_mock.camera import CameraModel, render
from firmware_mock.world import World, load_world_text

HALF_W = 1.2
"""Half width (m) of the test corridor."""

CAM = CameraModel(hfov_rad=math.radians(120.0))


def corridor(texture: str = "texture: {seed: 5, scale_m: 0.12}") -> World:
    """A straight corridor along x, 2 x HALF_W wide, 40 m long, walls textured as given."""
    return load_world_text(f"""
{texture}
walls:
  - [[-5, {-HALF_W}], [40, {-HALF_W}]]
  - [[-5, {HALF_W}], [40, {HALF_W}]]
""")


def frame(world: World, x: float, y: float, theta: float, noise: float = 2.0,
          seed: int = 0) -> np.ndarray:
    """The uint8 image from pose (x, y, theta) with seeded pixel noise (grey levels)."""
    img = render(world, x, y, theta, CAM)
    img = img + np.random.default_rng(seed).normal(0.0, noise, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
