"""results.md tables and the failures contact sheet, on synthetic rows with known answers."""

import pytest

from navfusion.sweep.report import contact_sheet, median, pick_failures, summary_table


def row(family, method, outcome, tr=None, coll=0, clear=0.2, preset="file"):
    return {"family": family, "method": method, "outcome": outcome, "preset": preset,
            "variant": "-", "collisions": coll, "time_ratio": tr, "path_ratio": None,
            "min_footprint_clearance_m": clear, "mean_speed_m_s": 0.3,
            "rms_ang_accel_meas_rad_s2": 1.0, "rms_ang_accel_cmd_rad_s2": 2.0,
            "rms_jerk_m_s3": 3.0, "omega_reversals_per_min": 4.0, "world": "w", "seed": 0}


def test_summary_table_counts_and_medians():
    rows = [row("door", "dif", "goal_reached", 1.2), row("door", "dif", "goal_reached", 1.6),
            row("door", "dif", "collision", coll=1, clear=0.0), row("door", "dif", "error"),
            row("trap", "dif", "timeout"), row("door", "kf", "goal_reached", 2.0)]
    lines = summary_table(rows, ["dif", "kf"])
    door_dif = next(ln for ln in lines if ln.startswith("| door | dif |"))
    cells = [c.strip() for c in door_dif.strip("|").split("|")]
    assert cells[2:6] == ["4", "2 (50%)", "1", "1"]
    assert cells[6] == "1.4"  # median time ratio of the two reached runs
    assert cells[8] == "0.2"  # median clearance of 0.2, 0.2, 0.0, 0.2
    all_dif = next(ln for ln in lines if ln.startswith("| **all** | dif |"))
    assert "| 5 | 2 (40%) |" in all_dif
    assert not any(ln.startswith("| trap | kf |") for ln in lines)  # no runs, no line


def test_median_skips_missing_values():
    assert median([None, 1.0, 3.0, float("nan")]) == 2.0
    assert median([None]) is None


def test_pick_failures_takes_each_mode_in_turn(tmp_path):
    traces = ([{"row": row("door", "dif", "timeout"), "path": [[0, 0], [1, 1]]}] * 5
              + [{"row": row("trap", "kf", "collision"), "path": [[0, 0]]}] * 2
              + [{"row": row("room", "dif", "error"), "traceback": "..."}])  # nothing to draw
    got = pick_failures(traces, 4)
    assert [t["row"]["family"] for t in got] == ["door", "trap", "door", "trap"]
    pytest.importorskip("matplotlib")
    assert contact_sheet(traces, tmp_path / "f.png", limit=3) == 3
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    assert contact_sheet([], tmp_path / "none.png") == 0
    assert not (tmp_path / "none.png").exists()


def test_paired_comparison_counts_only_pairs_that_both_reached_the_goal():
    from navfusion.sweep.report import paired_comparison

    def r(method, seed, outcome, acc):
        x = row("door", method, outcome, tr=1.0)
        x.update(seed=seed, rms_ang_accel_meas_rad_s2=acc)
        return x

    rows = [r("dif", 0, "goal_reached", 1.0), r("switching", 0, "goal_reached", 2.0),
            r("dif", 1, "goal_reached", 3.0), r("switching", 1, "goal_reached", 1.5),
            r("dif", 2, "goal_reached", 0.1), r("switching", 2, "timeout", 9.0),
            r("dif", 3, "goal_reached", 0.1)]  # no switching run: not a pair
    lines = paired_comparison(rows)
    assert lines[0].startswith("**preset `file`**: 3 paired runs; goal reached 3 (dif) vs 2")
    meas = next(ln for ln in lines if ln.startswith("| RMS angular acceleration, measured"))
    assert "| 1 of 2 (50%) | 1.25 |" in meas  # ratios 0.5 and 2.0
