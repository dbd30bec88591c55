"""The compiled kernels change a sweep's speed, never its rows: the same runs (door, trap,
corridor and paper worlds x dif and switching) give the same row in every column but
``wall_s`` with ``NAVFUSION_KERNELS=numpy`` and ``numba`` (the planner's carrot and field,
the map, the safety filter, the mock's sonar)."""

from __future__ import annotations

import pytest

from navfusion.sweep import expand
from navfusion.sweep.worker import execute

pytest.importorskip("numba")


@pytest.mark.slow
def test_numpy_and_compiled_kernels_give_the_same_rows(monkeypatch, tmp_path):
    specs = expand(["door", "trap", "corridor", "paper"], methods=["dif", "switching"],
                   seeds=1, worlds_dir=tmp_path, count=1)
    rows = {}
    for choice in ("numpy", "numba"):
        monkeypatch.setenv("NAVFUSION_KERNELS", choice)
        rows[choice] = [{k: v for k, v in execute(s)["row"].items() if k != "wall_s"}
                        for s in specs]
    assert rows["numba"] == rows["numpy"]
    assert all(r["outcome"] != "error" for r in rows["numba"])
    assert sum(r["outcome"] == "goal_reached" for r in rows["numba"]) >= 4  # runs that steer
