"""``navfusion plot`` on logs of every fusion method (and on records that lack the prior or the
strengths, as older logs do): it draws, at the requested size, with events on the time axes."""

from __future__ import annotations

import math

import pytest

from navfusion.config import FUSION_METHODS
from navfusion.plot import plot_log, png_size
from navfusion.telemetry import write_records


def _log(method: str, with_prior: bool = True, with_strength: bool = True) -> list[dict]:
    recs: list[dict] = [{
        "type": "header", "mission": "t", "fusion": {"method": method, "controllers": {
            "goal": {"weight": 1}, "avoid": {"weight": 1}, "corridor": {"weight": 1}}},
        "waypoints": [{"x": 2.0, "y": 0.0, "tolerance": 0.2}, {"x": 4.0, "y": 0.0}],
    }]
    for k in range(60):
        t = 0.1 * k
        a = max(0.0, math.sin(0.2 * k))
        ctrls = {
            "goal": {"u": [0.4, 0.1], "info": [400.0, 11.0]},
            "avoid": {"u": [0.1, -0.5], "info": [100.0 * a, 3.0 * a]},
            "corridor": {"u": [0.4, 0.02], "info": [25.0, 100.0 if k < 30 else 0.0]},
        }
        if with_strength and method == "priority":
            for n, s in (("goal", 0.5), ("avoid", 0.3 * a), ("corridor", 0.9)):
                ctrls[n]["strength"] = [s, s]
        fused = {"method": method, "u": [0.3, 0.0], "info": [500.0, 100.0]}
        if with_prior:
            fused["prior"] = {"u": [0.3, 0.0], "info": [600.0, 30.0]}
        recs.append({"type": "cycle", "t": t, "pose": [0.07 * k, 0.0, 0.0], "cmd": [0.3, 0.0],
                     "controllers": ctrls, "fused": fused})
    recs.append({"type": "event", "t": 3.0, "kind": "goal_reached", "index": 0, "final": False})
    recs.append({"type": "event", "t": 5.9, "kind": "goal_reached", "index": 1, "final": True})
    recs.append({"type": "event", "t": 4.0, "kind": "collision", "true_pose": [2.8, 0.0, 0.0]})
    return recs


@pytest.mark.slow
@pytest.mark.parametrize("method", FUSION_METHODS)
def test_plot_draws_every_method(tmp_path, method):
    pytest.importorskip("matplotlib")
    log = tmp_path / f"{method}.jsonl"
    write_records(log, _log(method))
    png = plot_log(log, tmp_path / f"{method}.png", size_px=(600, 700))
    assert png_size(png) == (600, 700)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["dif", "priority"])
def test_plot_of_records_without_prior_or_strength(tmp_path, method):
    pytest.importorskip("matplotlib")
    log = tmp_path / "old.jsonl"
    write_records(log, _log(method, with_prior=False, with_strength=False))
    assert png_size(plot_log(log, tmp_path / "old.png", size_px=(500, 600))) == (500, 600)
