"""Speed never changes a sweep: the same runs (door, trap, corridor and paper worlds x dif
and switching) give the same row in every column but ``wall_s`` with
``NAVFUSION_KERNELS=numpy`` and ``numba`` (the planner's carrot and field, the map, the safety
filter, the mock's sonar), and families generated on a pool are the same files and runs."""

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


@pytest.mark.slow
def test_families_generated_on_a_pool_are_the_files_and_runs_of_one_process(tmp_path):
    from navfusion.sweep import spec

    fams = ["offset", "door", "corridor"]
    count = -(-spec.POOL_WORLDS // len(fams))  # enough worlds for the pool
    one = expand(fams, methods=["dif"], seeds=1, worlds_dir=tmp_path / "a", count=count, jobs=1)
    two = expand(fams, methods=["dif"], seeds=1, worlds_dir=tmp_path / "b", count=count, jobs=2)
    files_a = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*.yaml"))
    files_b = sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*.yaml"))
    assert files_a == files_b
    assert len(files_a) == 2 * count * len(fams)  # a world and a mission each
    for f in files_a:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
    assert [s.run_id for s in one] == [s.run_id for s in two]
    assert [s.shortest_path_m for s in one] == [s.shortest_path_m for s in two]


def test_a_run_leaves_no_cyclic_garbage_and_the_collector_as_it_was():
    """execute runs with the cyclic collector off (navfusion/sweep/worker.py): safe only while
    a run makes no reference cycles, and it must hand the collector back as it found it."""
    import gc
    from pathlib import Path

    tiny = str(Path(__file__).parent / "data" / "tiny.yaml")
    spec = expand([tiny], methods=["dif"], seeds=1)[0]
    execute(spec)  # imports and caches: whatever they leave is not the run's
    gc.collect()
    for enabled in (True, False):
        (gc.enable if enabled else gc.disable)()
        try:
            row = execute(spec)["row"]
            assert gc.isenabled() is enabled
        finally:
            gc.enable()
        assert row["outcome"] == "goal_reached"
        assert gc.collect() == 0


def test_the_collector_switched_on_again_finds_the_runs_log_already_freed():
    """execute drops the run's records before the collector is on again: its first collection
    then traverses what survives the run, not the ~40 objects a cycle of the log."""
    import gc
    from pathlib import Path

    tiny = str(Path(__file__).parent / "data" / "tiny.yaml")
    spec = expand([tiny], methods=["dif"], seeds=1)[0]
    execute(spec)
    gc.collect()
    young: list[int] = []

    def seen(phase: str, info: dict) -> None:
        if phase == "start":
            young.append(len(gc.get_objects(generation=0)))

    gc.callbacks.append(seen)
    try:
        row = execute(spec)["row"]
        [[] for _ in range(10)]  # an allocation: the collection comes now at the latest
    finally:
        gc.callbacks.remove(seen)
    assert row["outcome"] == "goal_reached"
    assert row["cycles"] > 30
    assert young  # a collection ran after the run
    assert young[0] < 5 * row["cycles"]
