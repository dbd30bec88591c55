"""``results.csv``: one row per run, appended and flushed per row, keyed by ``run_id``.

Only the sweep's parent process writes it. On restart the completed ids are read back and
skipped; a torn last line (the process killed mid-write) is cut off first, so a run is either
in the file once or will be run again. Numbers are written with 6 significant digits; an empty
field is None (not applicable, e.g. the time ratio of a failed run). ``reason`` is why a run
that did not reach its goal failed (:mod:`navfusion.diagnose`: trapped, oscillating,
blocked_door, safety_stop, timeout, collision, ...), empty for a reached goal.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

COLUMNS: tuple[str, ...] = (
    "run_id", "family", "world", "method", "seed", "preset", "variant", "outcome", "reason",
    "collisions", "time_s", "time_to_goal_s", "shortest_path_m", "time_ratio",
    "path_length_m", "path_ratio", "min_clearance_m", "min_footprint_clearance_m",
    "mean_speed_m_s", "rms_ang_accel_meas_rad_s2", "rms_ang_accel_cmd_rad_s2", "rms_jerk_m_s3",
    "omega_reversals_per_min", "centring_rms_m", "final_distance_m", "cycles", "wall_s",
    "error",
)
"""The columns, in order (units in the names: s, m, m/s, rad/s^2, m/s^3, 1/min)."""

NUMERIC = frozenset(COLUMNS[COLUMNS.index("collisions"):COLUMNS.index("error")]) | {"seed"}


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def row_line(row: dict[str, Any]) -> str:
    """One CSV line (with its newline) of ``row`` in :data:`COLUMNS` order."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_fmt(row.get(c)) for c in COLUMNS])
    return buf.getvalue()


def parse_row(rec: dict[str, str]) -> dict[str, Any]:
    """A row read back: numbers as float/int, empty fields as None."""
    out: dict[str, Any] = {}
    for k in COLUMNS:
        v = rec.get(k, "")
        if v == "" or v is None:
            out[k] = None
        elif k in ("seed", "collisions", "cycles"):
            out[k] = int(float(v))
        elif k in NUMERIC:
            out[k] = float(v)
        else:
            out[k] = v
    return out


class ResultsFile:
    """The append-only results file at ``path`` (created with its header line)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size:
            self._cut_torn_line()
            with open(self.path, encoding="utf-8") as f:
                first = f.readline().rstrip("\n")
            if first.split(",") != list(COLUMNS):
                raise ValueError(f"{self.path}:1: not a results file of this version (columns "
                                 "differ); use another --out or remove it")
        else:
            self.path.write_text(",".join(COLUMNS) + "\n", encoding="utf-8")
        self._f = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 (closed in close())

    def _cut_torn_line(self) -> None:
        data = self.path.read_bytes()
        if data.endswith(b"\n"):
            return
        cut = data.rfind(b"\n") + 1
        with open(self.path, "r+b") as f:
            f.truncate(cut)

    def rows(self) -> list[dict[str, Any]]:
        """Every row so far, first occurrence of each run id."""
        return read_rows(self.path)

    def done_ids(self) -> set[str]:
        """Run ids already in the file."""
        return {r["run_id"] for r in self.rows()}

    def append(self, row: dict[str, Any]) -> None:
        """Write one row and push it to the disk before returning."""
        self._f.write(row_line(row))
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a results file (first occurrence of each run id; a torn last line is
    skipped)."""
    text = Path(path).read_text(encoding="utf-8")
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    seen: set[str] = set()
    out = []
    for rec in csv.DictReader(io.StringIO(text)):
        r = parse_row(rec)
        if r["run_id"] in seen:
            continue
        seen.add(r["run_id"])
        out.append(r)
    return out


def sort_rows(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows in run-id order (the file holds them in completion order)."""
    return sorted(rows, key=lambda r: r["run_id"])
