"""The run picture on a map: the point cloud as one scatter (not thousands of patches), the
forbidden zones, the named places and the planned path, read from the log alone."""

from __future__ import annotations

import pytest

pytest.importorskip("matplotlib")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from firmware_mock.aria_map import load_map, map_circles_m, map_world  # noqa: E402
from firmware_mock.world import world_geometry  # noqa: E402
from navfusion.plot import DEFAULT_SIZE_PX, plot_log, png_size  # noqa: E402
from navfusion.plot_map import draw_map  # noqa: E402
from navfusion.telemetry import write_records  # noqa: E402


def test_header_geometry_of_a_map_world_names_its_cloud_places_and_zones():
    m = load_map("office")
    geo = world_geometry(map_world(m))
    rec = geo["map"]
    assert rec["points"] == len(map_circles_m(m)) == 64  # the cabinet (walls: their lines)
    # the cloud is the first circles: the plot can tell it from the world's own discs
    assert geo["circles"][0] == map_circles_m(m)[0].tolist()
    assert [p["name"] for p in rec["places"]][:3] == ["home", "dock", "room1"]
    assert rec["forbidden_lines"] == [[21.9, 6.0, 23.1, 6.0]]
    assert len(rec["forbidden_areas"]) == 1


def test_draw_map_draws_every_layer_and_nothing_without_a_map():
    geo = world_geometry(map_world(load_map("office")))
    events = [{"kind": "plan", "path": [[2, 7], [3, 6], [3, 3]]},
              {"kind": "replan", "path": [[2.5, 6.5], [3, 3]]}, {"kind": "goal_reached"}]
    fig, ax = plt.subplots()
    try:
        n = draw_map(ax, geo, events)
        assert n == geo["map"]["points"]
        assert len(ax.collections) == 1  # one scatter for the whole cloud
        assert len(ax.collections[0].get_offsets()) == n
        assert len(ax.patches) == 1  # the forbidden area
        labels = {t.get_text() for t in ax.texts}
        assert {"room1", "lab", "kitchen", "home", "dock"} <= labels
        planned = [ln for ln in ax.lines if ln.get_color() == "tab:purple"
                   and ln.get_linestyle() in ("--", ":")]
        assert len(planned) == 2
        ax2 = fig.add_subplot(2, 1, 2)
        assert draw_map(ax2, {"segments": [], "circles": [[1, 1, 0.2]]}, events) == 0
        assert not ax2.lines
        assert not ax2.collections
    finally:
        plt.close(fig)


def test_plot_log_of_a_map_run(tmp_path):
    geo = world_geometry(map_world(load_map("office")))
    header = {"type": "header", "mission": "m", "world_geometry": geo,
              "start": {"x": 2, "y": 7}, "waypoints": [{"x": 3, "y": 3, "tolerance": 0.2,
                                                        "name": "room1"}],
              "fusion": {"method": "dif"}}
    cycles = [{"type": "cycle", "t": 0.1 * k, "pose": [2, 7 - 0.1 * k, 0],
               "true_pose": [2, 7 - 0.1 * k, 0], "cmd": [0.1, 0.0], "controllers": {}}
              for k in range(5)]
    events = [{"type": "event", "t": 0.0, "kind": "plan", "path": [[2, 7], [3, 3]]}]
    log = tmp_path / "r.jsonl"
    write_records(log, [header, *events, *cycles])
    out = plot_log(log, tmp_path / "r.png")
    assert png_size(out) == DEFAULT_SIZE_PX
