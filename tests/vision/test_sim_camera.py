"""The mock's camera: textures from the world file, the renderer, frame timing and noise."""

from __future__ import annotations

import numpy as np
import pytest

from firmware_mock.camera import CEILING_GREY, FLOOR_GREY, WALL_GREY, SimCamera, render
from firmware_mock.world import load_world_text
from p2dx.yamlsource import YamlSourceError
from tests.vision.vision_rig import CAM, corridor


def test_texture_keys_per_world_and_per_wall():
    w = load_world_text("""
texture: {seed: 3, scale_m: 0.2, contrast: 0.5}
walls:
  - [[0, 0], [1, 0]]
  - {from: [0, 1], to: [1, 1], texture: null}
  - {from: [0, 2], to: [1, 2], texture: {seed: 9}}
circles:
  - {center: [5, 5], radius: 0.3}
""")
    seeds, scales, contrast = w.seg_textures.T
    assert seeds[1] == -1.0  # blank
    assert seeds[0] >= 0
    assert seeds[2] >= 0
    assert seeds[0] != seeds[2]
    assert scales[0] == 0.2
    assert scales[2] == 0.1
    assert contrast[0] == 0.5
    assert contrast[2] == 1.0
    assert w.circle_textures[0, 0] >= 0
    assert (load_world_text("walls: [[[0, 0], [1, 0]]]").seg_textures[:, 0] == -1).all()


@pytest.mark.parametrize(("text", "message"), [
    ("texture: {seed: -1}", "texture seed must be an integer"),
    ("texture: {seed: 1, scale_m: 0}", "texture scale_m must be 0.005..10 m"),
    ("texture: {seed: 1, contrast: 2}", "texture contrast must be 0..1"),
    ("texture: {seed: 1, colour: red}", "unknown key"),
    ("walls:\n  - {from: [0, 0], too: [1, 1]}", "unknown key"),
])
def test_bad_texture_is_a_file_line_error(text, message):
    with pytest.raises(YamlSourceError) as e:
        load_world_text(text, "w.yaml")
    assert message in str(e.value)
    assert "w.yaml:" in str(e.value)


def test_render_sees_floor_ceiling_and_textured_walls():
    img = render(corridor(), 0.0, 0.0, 0.0, CAM)
    assert img.shape == (120, 160)
    assert img[-1, 80] == FLOOR_GREY
    assert img[0, 80] == CEILING_GREY
    side = img[50:70, 5:25]  # the left wall, near
    assert side.std() > 15.0
    blank = render(corridor("texture: null"), 0.0, 0.0, 0.0, CAM)
    assert (blank[50:70, 5:25] == WALL_GREY).all()
    assert set(np.unique(blank)) == {WALL_GREY, FLOOR_GREY, CEILING_GREY}


def test_the_camera_is_deterministic_in_simulated_time():
    def frames(seed):
        cam = SimCamera(corridor(), CAM, rate_hz=10.0, latency_s=0.1, noise=2.0, seed=seed)
        out = []
        for tick in range(60):  # 0.6 s of 10 ms firmware ticks, driving at 0.5 m/s
            t = tick * 0.01
            cam.tick(t, 0.5 * t, 0.1, 0.0)
            out += cam.ready(t)
        return out

    a, b, c = frames(1), frames(1), frames(2)
    assert [f.t for f in a] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])  # 0.5 still in flight
    assert all(f.ready_t == pytest.approx(f.t + 0.1) for f in a)
    assert all(np.array_equal(x.image, y.image) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0].image, c[0].image)  # another seed, other noise
    assert not np.array_equal(a[0].image, a[1].image)  # it moved


def test_a_full_queue_drops_the_oldest_frames():
    cam = SimCamera(corridor(), CAM, rate_hz=100.0, latency_s=0.0, max_queue=3)
    for tick in range(10):
        cam.tick(tick * 0.01, 0.0, 0.0, 0.0)
    got = cam.ready(1.0)
    assert [f.seq for f in got] == [7, 8, 9]
    assert cam.dropped == 7
