"""The sweep: rows equal `navfusion sim`'s summaries, resume after SIGINT, Dask = local."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import cli
from navfusion.sweep import expand, read_rows, run_sweep
from navfusion.sweep.results import ResultsFile
from navfusion.sweep.worker import execute
from navfusion.telemetry import read_log

DATA = Path(__file__).parent / "data"
TINY = str(DATA / "tiny.yaml")
METHODS = ["dif", "kf", "switching", "priority", "average"]


def strip(rows):
    """Rows keyed by run id without the wall time (the only field that may differ)."""
    return {r["run_id"]: {k: v for k, v in r.items() if k != "wall_s"} for r in rows}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted in-process sweep of the two tiny missions x 5 methods x 2 seeds."""
    out = tmp_path_factory.mktemp("ref")
    specs = expand([str(DATA)], methods=METHODS, seeds=2)
    stats = run_sweep(specs, out, jobs=1)
    assert stats.ran == len(specs) == 20
    return specs, read_rows(out / "results.csv")


@pytest.mark.slow
def test_rows_equal_per_run_sim_summaries(reference, tmp_path):
    specs, rows = reference
    by_id = {r["run_id"]: r for r in rows}
    for spec in specs[::3]:
        logf = tmp_path / f"sim-{spec.run_id}.jsonl"
        r = CliRunner().invoke(cli, ["sim", spec.mission, "--fusion", spec.method, "--seed",
                                     str(spec.seed), "--log", str(logf), "-q"])
        assert r.exit_code in (0, 5), r.output
        s = read_log(logf).records[-1]
        assert s["type"] == "summary"
        row = by_id[spec.run_id]
        assert row["outcome"] == s["outcome"]
        assert row["collisions"] == s["collisions"]
        assert row["cycles"] == s["cycles"]
        for col, key in (("time_s", "time_s"), ("path_length_m", "path_length_m"),
                         ("min_clearance_m", "min_clearance_m"),
                         ("mean_speed_m_s", "mean_speed_m_s"),
                         ("rms_ang_accel_cmd_rad_s2", "rms_angular_accel_rad_s2"),
                         ("rms_jerk_m_s3", "rms_linear_jerk_m_s3"),
                         ("final_distance_m", "final_distance_to_goal_m")):
            assert row[col] == pytest.approx(s[key], rel=1e-5, abs=1e-9), col


@pytest.mark.slow
def test_shortest_path_from_meta_or_measured(reference):
    specs, rows = reference
    sp = {s.world: s.shortest_path_m for s in specs}
    assert sp["tiny"] == 2.518  # the file's meta
    assert 2.0 < sp["tiny-turn"] < 2.2  # measured: (0.5, 0) -> (2.5, -0.3)
    reached = [r for r in rows if r["outcome"] == "goal_reached"]
    assert reached  # the tiny missions are reachable: the ratios below are exercised
    for r in reached:
        assert r["time_ratio"] == pytest.approx(
            r["time_to_goal_s"] / (r["shortest_path_m"] / 0.5), rel=1e-4)


def test_a_crashing_run_is_an_error_row_and_a_slow_one_hits_the_wall_cap():
    spec = expand([TINY], methods=["dif"], seeds=1)[0]
    from dataclasses import replace

    bad = execute(replace(spec, mission=str(DATA / "missing.yaml")))
    assert bad["row"]["outcome"] == "error"
    assert "missing.yaml" in bad["row"]["error"]
    capped = execute(replace(spec, wall_cap_s=1e-6))
    assert capped["row"]["outcome"] == "wall_cap"
    assert capped["trace"]["path"]  # the contact sheet can draw it


def _sweep_cmd(out, jobs):
    code = "import sys; from cli.main import cli; sys.argv[0] = 'navfusion'; cli()"
    return [sys.executable, "-c", code, "sweep", str(DATA), "--methods", ",".join(METHODS),
            "--seeds", "2", "--jobs", str(jobs), "--out", str(out)]


def _data_rows(path):
    if not path.exists():
        return 0
    return max(0, path.read_text().count("\n") - 1)


@pytest.mark.parametrize("jobs", [1, 2])
@pytest.mark.slow
def test_resume_after_sigint_loses_and_duplicates_nothing(reference, tmp_path, jobs):
    _, ref_rows = reference
    csv_path = tmp_path / "results.csv"
    proc = subprocess.Popen(_sweep_cmd(tmp_path, jobs), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=str(tmp_path))
    deadline = time.monotonic() + 60
    while _data_rows(csv_path) < 1 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)  # polling the file the sweep writes, not waiting for a guess
    assert _data_rows(csv_path) >= 1
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    first = read_rows(csv_path)
    assert 1 <= len(first) < 20
    assert b"interrupted" in err

    r = subprocess.run(_sweep_cmd(tmp_path, jobs), capture_output=True, timeout=120,
                       cwd=str(tmp_path))
    assert r.returncode == 0, r.stderr.decode()
    assert f"{len(first)} already done".encode() in r.stdout
    with open(csv_path, newline="") as f:
        ids = [row["run_id"] for row in csv.DictReader(f)]
    assert len(ids) == len(set(ids)) == 20
    assert strip(read_rows(csv_path)) == strip(ref_rows)
    assert (tmp_path / "results.md").exists()


def test_torn_last_line_is_cut_and_rerun(tmp_path):
    specs = expand([TINY], methods=["dif", "kf"], seeds=1)
    run_sweep(specs, tmp_path, jobs=1)
    p = tmp_path / "results.csv"
    text = p.read_text()
    p.write_text(text[: text.rstrip("\n").rfind("\n") + 1] + "tiny/tiny/kf/s0/fi")  # torn
    with ResultsFile(p) as rf:
        assert len(rf.done_ids()) == 1
    stats = run_sweep(specs, tmp_path, jobs=1)
    assert (stats.skipped, stats.ran) == (1, 1)
    assert len(read_rows(p)) == 2


@pytest.mark.slow
def test_dask_cluster_gives_the_local_rows(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    specs, ref_rows = reference
    pick = specs[:4]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        stats = run_sweep(pick, tmp_path, scheduler=cluster.scheduler_address)
    assert stats.ran == 4
    ref = strip(ref_rows)
    assert strip(read_rows(tmp_path / "results.csv")) == {s.run_id: ref[s.run_id] for s in pick}


def test_cli_sweep_writes_the_table_and_rejects_bad_input(tmp_path):
    r = CliRunner().invoke(cli, ["sweep", TINY, "--methods", "dif,average", "--jobs", "1",
                                 "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    md = (tmp_path / "results.md").read_text()
    assert "| tiny | dif | 1 |" in md
    assert "| tiny | average | 1 |" in md
    bad = CliRunner().invoke(cli, ["sweep", TINY, "--methods", "dif,fancy", "--out",
                                   str(tmp_path)])
    assert bad.exit_code == 2
    assert "fancy" in bad.output
    nope = CliRunner().invoke(cli, ["sweep", "nowhere", "--out", str(tmp_path)])
    assert nope.exit_code == 2
    assert "not a mission file" in nope.output
    assert os.path.exists(tmp_path / "results.csv")


@pytest.mark.slow
def test_presets_and_law_variants_are_runs_of_their_own_equal_to_sim(tmp_path):
    specs = expand([TINY], methods=["dif"], seeds=1, presets=["file", "seed"],
                   law_variants=[(), ("avoid=distance",)])
    assert [(s.preset, s.laws) for s in specs] == [
        ("file", ()), ("file", ("avoid=distance",)), ("seed", ()), ("seed", ("avoid=distance",))]
    assert len({s.run_id for s in specs}) == 4
    for spec, extra in ((specs[1], ["--law", "avoid=distance"]), (specs[2], ["--preset", "seed"])):
        got = execute(spec)["row"]
        logf = tmp_path / f"s-{spec.run_id}.jsonl"
        r = CliRunner().invoke(cli, ["sim", TINY, "--fusion", "dif", "--seed", "0", "--log",
                                     str(logf), "-q", *extra])
        assert r.exit_code in (0, 5), r.output
        s = read_log(logf).records[-1]
        assert (got["outcome"], got["cycles"]) == (s["outcome"], s["cycles"])
        assert got["time_s"] == pytest.approx(s["time_s"], rel=1e-9)
    base = execute(specs[0])["row"]
    assert execute(specs[2])["row"]["time_s"] != base["time_s"]  # the preset did change the run


def _dies_on_seed_1(spec):
    """A run function whose run with seed 1 kills its worker process (as a segfault would)."""
    if spec.seed == 1:
        os._exit(3)
    return {"row": {"run_id": spec.run_id, "outcome": "goal_reached"}, "trace": None}


def _dies_mid_message_on_seed_1(spec):
    """A run function whose run with seed 1 dies halfway through writing its result to the
    parent (as a worker terminated while it sends does): a message header promising 1 MiB,
    a few bytes of it, then the end of the process."""
    import gc
    import struct
    from multiprocessing.connection import Connection

    if spec.seed == 1:
        (conn,) = [o for o in gc.get_objects() if isinstance(o, Connection)]  # the worker's end
        os.write(conn.fileno(), struct.pack("!i", 1 << 20) + b"half a res")
        os._exit(3)
    return {"row": {"run_id": spec.run_id, "outcome": "goal_reached"}, "trace": None}


@pytest.mark.slow
@pytest.mark.parametrize("fn", [_dies_on_seed_1, _dies_mid_message_on_seed_1])
def test_a_worker_that_dies_is_an_error_row_and_the_others_still_run(fn):
    from navfusion.sweep.run import _local

    specs = expand([TINY], methods=METHODS, seeds=2)  # 5 runs with seed 1 among 10
    got = {r["row"]["run_id"]: r["row"] for r in _local(specs, 2, fn)}
    assert set(got) == {s.run_id for s in specs}  # each exactly once: none lost, none twice
    for s in specs:
        want = "error" if s.seed == 1 else "goal_reached"
        assert got[s.run_id]["outcome"] == want, s.run_id
        if s.seed == 1:  # the run that killed its worker is known exactly
            assert "exit code 3" in got[s.run_id]["error"]


def _replies_then_dies_on_seed_1(spec):
    """A run function whose run with seed 1 sends its whole reply, then its worker process
    ends (an out-of-memory kill of an idle worker): the parent reads a complete result from a
    worker that is already gone when the next run is handed to it."""
    import gc
    from multiprocessing.connection import Connection

    row = {"row": {"run_id": spec.run_id, "outcome": "goal_reached"}, "trace": None}
    if spec.seed == 1:
        time.sleep(0.5)  # while the parent is away (the consumer holds another row)
        (conn,) = [o for o in gc.get_objects() if isinstance(o, Connection)]
        conn.send((True, row))
        os._exit(3)
    return row


@pytest.mark.slow
def test_a_worker_gone_after_its_reply_keeps_its_row_and_the_next_run_goes_elsewhere():
    from navfusion.sweep.run import _local

    specs = expand([TINY], methods=METHODS, seeds=2)
    specs = [s for s in specs if s.seed == 1][:1] + [s for s in specs if s.seed == 0][:4]
    got = {}
    for r in _local(specs, 2, _replies_then_dies_on_seed_1):
        assert r["row"]["run_id"] not in got
        got[r["row"]["run_id"]] = r["row"]
        time.sleep(1.0)  # the consumer holds the row (fsync, progress)
    assert set(got) == {s.run_id for s in specs}  # none lost (the sweep did not crash)
    assert all(r["outcome"] == "goal_reached" for r in got.values())


def _stalls_after_seed_0(spec):
    """A run function whose runs other than seed 0 stall far longer than the test may last."""
    if spec.seed != 0:
        time.sleep(600)  # a stand-in for a long run, which the interrupt must not wait for
    return {"row": {"run_id": spec.run_id, "outcome": "goal_reached"}, "trace": None}


def _drain_checking(rows, allowed: set[str]) -> None:
    for r in rows:
        assert r["row"]["run_id"] in allowed


@pytest.mark.slow
def test_sigint_terminates_the_workers_and_is_raised_again_between_steps():
    from navfusion.sweep.run import _local

    specs = sorted(expand([TINY], methods=METHODS[:2], seeds=2), key=lambda s: s.seed)
    before = signal.getsignal(signal.SIGINT)
    rows = _local(specs, 2, _stalls_after_seed_0)
    first = next(rows)
    assert first["row"]["outcome"] == "goal_reached"
    signal.raise_signal(signal.SIGINT)  # while the consumer holds a row: only noted
    # raised without waiting for the 600 s runs in flight; a run that had already finished
    # when the signal came (both seed 0 runs can end in the same wait) may still come out
    # first: it is kept, not lost
    others = {s.run_id for s in specs if s.seed == 0} - {first["row"]["run_id"]}
    with pytest.raises(KeyboardInterrupt):
        _drain_checking(rows, others)
    assert signal.getsignal(signal.SIGINT) is before


@pytest.mark.slow
def test_a_signal_noted_before_the_consumer_closes_the_rows_is_still_raised():
    import multiprocessing as mp

    from navfusion.sweep.run import _local

    specs = sorted(expand([TINY], methods=METHODS[:2], seeds=2), key=lambda s: s.seed)
    before = signal.getsignal(signal.SIGINT)
    rows = _local(specs, 2, _stalls_after_seed_0)
    next(rows)
    signal.raise_signal(signal.SIGINT)  # while the consumer holds a row: only noted
    with pytest.raises(KeyboardInterrupt):
        rows.close()  # the consumer stops early (an error of its own, a break)
    assert signal.getsignal(signal.SIGINT) is before
    assert not [p for p in mp.active_children() if p.name == "navfusion-sweep-worker"]


def test_folder_targets_take_sub_folders_and_skip_world_files(tmp_path):
    r = CliRunner().invoke(cli, ["worlds", "all", "--count", "1", "--out", str(tmp_path / "w")])
    assert r.exit_code == 0, r.output
    specs = expand([str(tmp_path / "w")], methods=["dif"], seeds=1)
    assert sorted(s.family for s in specs) == sorted(
        ["corridor", "offset", "room", "turn", "door", "trap", "paper", "textured"])
    assert all(s.shortest_path_m for s in specs)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no mission files"):
        expand([str(tmp_path / "empty")], methods=["dif"], seeds=1)
