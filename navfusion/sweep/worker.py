"""One run of a sweep: :func:`execute` (a RunSpec in, a result row out; never raises).

The run is ``navfusion sim``'s: the mission is loaded with the same overrides
(:func:`navfusion.mission_loader.load_mission`), simulated by :func:`navfusion.sim.simulate`
with the same defaults, and summarised by :func:`navfusion.metrics.summarize` from the log's
records, plus the sweep's figures from the same records (navfusion.metrics). The log is kept
in memory only: each record as its line would read back (:func:`navfusion.telemetry.read_back`),
so nothing is printed to JSON and parsed again for a file nobody reads; a failed run returns a
small trace (the path, the world, where it ended) for the contact sheet.
"""

from __future__ import annotations

import contextlib
import gc
import math
import time
import traceback
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

from navfusion.sweep.spec import RunSpec

TRACE_POINTS = 400
"""Most path points kept in a failed run's trace."""


class WallCapExceeded(Exception):
    """The run's wall-clock cap passed (raised from the progress callback, between cycles)."""


def init_worker() -> None:
    """Pool initializer: import the project once per worker and leave SIGINT to the parent
    (which stops handing out runs and terminates the workers: a run in flight is discarded
    and writes no file, so SIGTERM's default, exit at once, is right)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import navfusion.mission_loader  # noqa: F401
    import navfusion.sim  # noqa: F401
    import p2dx.robot  # noqa: F401


def load_run_mission(spec: RunSpec, log: str | None) -> Any:
    """The spec's mission as ``navfusion sim`` would load it (same overrides, same checks:
    :func:`~navfusion.mission_loader.load_mission` is this with the file parsed anew)."""
    from pathlib import Path

    from navfusion.mission_loader import MissionError, mission_from_doc, parse_law
    from p2dx.yamlsource import YamlSourceError, load_yaml

    try:  # parsed once per worker: load_yaml remembers a file's text (p2dx/yamlsource.py)
        doc = load_yaml(spec.mission)
    except YamlSourceError as exc:
        raise MissionError([str(e) for e in exc.errors]) from None
    return mission_from_doc(doc, base_dir=Path(spec.mission).resolve().parent,
                            fusion_method=spec.method, seed=spec.seed, log=log,
                            preset=None if spec.preset == "file" else spec.preset,
                            laws=[parse_law(t) for t in spec.laws])


def _base(spec: RunSpec) -> dict[str, Any]:
    return {"run_id": spec.run_id, "family": spec.family, "world": spec.world,
            "method": spec.method, "seed": spec.seed, "preset": spec.preset,
            "variant": ";".join(spec.laws) or "-", "shortest_path_m": spec.shortest_path_m}


def row_from_records(spec: RunSpec, records: list[dict[str, Any]], outcome: str,
                     max_speed_m_s: float) -> dict[str, Any]:
    """The result row of a run from its log records (all figures via navfusion.metrics)."""
    from navfusion import metrics

    # the summary record sim wrote (summarize over these very records); recomputed only for a
    # log without one
    s = next((r for r in reversed(records) if r.get("type") == "summary"), None)
    if s is None:
        s = metrics.summarize(records)
    reached = outcome == "goal_reached"
    return {
        **_base(spec),
        "outcome": outcome,
        "reason": None if reached else (s.get("failure") or _why(records, outcome)),
        "collisions": s["collisions"],
        "time_s": s["time_s"],
        "time_to_goal_s": s["time_to_goal_s"],
        "time_ratio": metrics.time_ratio(s["time_to_goal_s"], spec.shortest_path_m,
                                         max_speed_m_s) if reached else None,
        "path_length_m": s["path_length_m"],
        "path_ratio": metrics.path_ratio(s["path_length_m"], spec.shortest_path_m)
        if reached else None,
        "min_clearance_m": s["min_clearance_m"],
        "min_footprint_clearance_m": _footprint_clearance(s, records),
        "mean_speed_m_s": s["mean_speed_m_s"],
        "rms_ang_accel_meas_rad_s2": metrics.rms_measured_angular_accel(records),
        "rms_ang_accel_cmd_rad_s2": s["rms_angular_accel_rad_s2"],
        "rms_jerk_m_s3": s["rms_linear_jerk_m_s3"],
        "omega_reversals_per_min": metrics.cmd_sign_reversals_per_min(records),
        "centring_rms_m": metrics.centring_offset_rms(records),
        "final_distance_m": s["final_distance_to_goal_m"],
        "cycles": s["cycles"],
    }


def _footprint_clearance(summary: dict[str, Any], records: list[dict[str, Any]]) -> Any:
    """:func:`navfusion.metrics.min_footprint_clearance` of the records (m): the summary's
    ``min_clearance_m`` where that is the same computation (the world's, every cycle's true
    pose, the header's footprint), else computed (a ~1 000-pose batch: ~5 % of a run)."""
    from navfusion import metrics

    header = records[0] if records and records[0].get("type") == "header" else {}
    if (summary.get("clearance_source") == "world"
            and (header.get("params") or {}).get("footprint")):
        return summary["min_clearance_m"]
    return metrics.min_footprint_clearance(records)


def _why(records: list[dict[str, Any]], outcome: str) -> str:
    """The failure mode for a log whose summary predates ``failure`` (or a wall-capped run)."""
    from navfusion.diagnose import diagnose

    return diagnose(records).reason or outcome


def _trace(records: list[dict[str, Any]]) -> dict[str, Any]:
    header = next((r for r in records if r.get("type") == "header"), {})
    pts = [c["true_pose"][:2] for c in records if c.get("type") == "cycle" and c.get("true_pose")]
    step = max(1, math.ceil(len(pts) / TRACE_POINTS))
    kept = pts[::step] + (pts[-1:] if pts and (len(pts) - 1) % step else [])
    return {"world_geometry": header.get("world_geometry") or {},
            "start": header.get("start"), "waypoints": header.get("waypoints") or [],
            "path": [[round(x, 3), round(y, 3)] for x, y in kept]}


@contextlib.contextmanager
def _no_cyclic_gc() -> Iterator[None]:
    """The cyclic garbage collector off for one run (on again after it, as it was): a run
    makes no reference cycles (a collection after one finds none), but the log it keeps in
    memory (~100 objects a cycle) is traversed again by every collection of the oldest
    generation, ~3 % of a run's CPU. Reference counting still frees everything else. The
    caller drops the run's records before leaving: switched on again, the collector runs at
    the next allocation over every object made while it was off that is still alive (~4 ms
    for a 500-cycle log)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def execute(spec: RunSpec) -> dict[str, Any]:
    """Run ``spec``; return ``{"row": {...}, "trace": {...} or None}``. Never raises: a run
    that crashes is a row with outcome ``error`` and the exception in ``error``."""
    t0 = time.perf_counter()
    row: dict[str, Any]
    trace = None
    try:
        with _no_cyclic_gc():
            row, trace = _run(spec, t0)  # its records are freed on return, the collector off
    except Exception as exc:  # one broken run must never stop a sweep
        row = {**_base(spec), "outcome": "error",
               "error": f"{type(exc).__name__}: {exc}".replace("\n", " ")[:300]}
        trace = {"traceback": traceback.format_exc()}
    row["wall_s"] = time.perf_counter() - t0
    return {"row": row, "trace": trace}


def _run(spec: RunSpec, t0: float) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The row and the trace (None for a reached goal) of ``spec``'s run, started at ``t0``
    (``time.perf_counter``); raises what the run raises."""
    from navfusion.sim import simulate

    kept: list[dict[str, Any]] = []
    m = load_run_mission(spec, None)
    if spec.sim_cap_s < m.limits.timeout_s:
        m = replace(m, limits=replace(m.limits, timeout_s=spec.sim_cap_s))
    deadline = t0 + spec.wall_cap_s

    def progress(_: dict[str, Any]) -> None:
        if time.perf_counter() > deadline:
            raise WallCapExceeded

    records = None
    try:
        res = simulate(m, progress=progress, kept=kept)
        outcome, records = res.outcome, res.records
    except WallCapExceeded:
        outcome = "wall_cap"
    if outcome == "interrupted":  # Ctrl-C of an in-process sweep: not a result, stop
        raise KeyboardInterrupt("SIGINT")
    if records is None:  # cut short by the wall cap: what was written up to the cap
        records = kept
    row = row_from_records(spec, records, outcome, m.limits.max_speed_m_s)
    return row, (_trace(records) if outcome != "goal_reached" else None)
