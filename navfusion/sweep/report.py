"""The sweep's summaries: ``results.md`` (family x method tables) and ``failures.png``.

Pure table building (:func:`summary_table`) over the rows of results.csv; the contact sheet
draws the traces the workers kept for failed runs (matplotlib, the ``plot`` extra).
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

MEDIANS: tuple[tuple[str, str], ...] = (
    ("time_ratio", "time ratio"),
    ("path_ratio", "path ratio"),
    ("min_footprint_clearance_m", "clearance m"),
    ("mean_speed_m_s", "speed m/s"),
    ("rms_ang_accel_meas_rad_s2", "ang. acc. meas rad/s²"),
    ("rms_ang_accel_cmd_rad_s2", "ang. acc. cmd rad/s²"),
    ("rms_jerk_m_s3", "jerk m/s³"),
    ("omega_reversals_per_min", "ω rev./min"),
    ("centring_rms_m", "centring RMS m"),
)
"""Columns whose median the tables show (time and path ratio over reached goals only)."""


def median(xs: Iterable[float | None]) -> float | None:
    """Median of the values that are not None / NaN (None if there are none)."""
    v = [x for x in xs if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return statistics.median(v) if v else None


def _f(v: float | None) -> str:
    return "–" if v is None else f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"


def summary_table(rows: Sequence[dict[str, Any]], methods: Sequence[str]) -> list[str]:
    """Markdown lines: one table per (preset, variant), a line per family x method and an
    ``all`` line per method: runs, successes, collisions, errors, then :data:`MEDIANS`."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[(r["preset"], r["variant"])].append(r)
    out: list[str] = []
    head = ["family", "method", "runs", "success", "collision", "error",
            *(label for _, label in MEDIANS)]
    for (preset, variant), rs in sorted(groups.items()):
        title = f"preset `{preset}`" + (f", laws `{variant}`" if variant != "-" else "")
        out += [f"### {title}", "", "| " + " | ".join(head) + " |",
                "|" + "|".join("---" for _ in head) + "|"]
        fams = sorted({r["family"] for r in rs})
        for fam in [*fams, "all"]:
            for m in methods:
                sel = [r for r in rs if r["method"] == m and (fam == "all" or r["family"] == fam)]
                if not sel:
                    continue
                n = len(sel)
                ok = sum(r["outcome"] == "goal_reached" for r in sel)
                coll = sum((r["collisions"] or 0) > 0 or r["outcome"] == "collision" for r in sel)
                err = sum(r["outcome"] in ("error", "wall_cap") for r in sel)
                cells = [f"**{fam}**" if fam == "all" else fam, m, str(n),
                         f"{ok} ({100 * ok / n:.0f}%)", str(coll), str(err),
                         *(_f(median(r.get(k) for r in sel)) for k, _ in MEDIANS)]
                out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return out


def outcome_counts(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Markdown lines: how the runs ended, per outcome, per (preset, method)."""
    keys = sorted({(r["preset"], r["method"]) for r in rows})
    outcomes = sorted({r["outcome"] for r in rows})
    out = ["| preset | method | " + " | ".join(outcomes) + " |",
           "|---|---|" + "|".join("---" for _ in outcomes) + "|"]
    for p, m in keys:
        sel = [r for r in rows if r["preset"] == p and r["method"] == m]
        out.append(f"| {p} | {m} | "
                   + " | ".join(str(sum(r["outcome"] == o for r in sel)) for o in outcomes) + " |")
    return out


def reason_counts(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Markdown lines: why the runs that missed their goal failed (the ``reason`` column,
    :mod:`navfusion.diagnose`), per (preset, variant, method) and family; [] if none failed."""
    failed = [r for r in rows if r["outcome"] != "goal_reached"]
    if not failed:
        return []
    reasons = sorted({r.get("reason") or r["outcome"] for r in failed})
    keys = sorted({(r["preset"], r["variant"], r["method"], r["family"]) for r in failed})
    out = ["| preset | laws | method | family | " + " | ".join(reasons) + " |",
           "|---|---|---|---|" + "|".join("---" for _ in reasons) + "|"]
    for p, v, m, fam in keys:
        sel = [r for r in failed if (r["preset"], r["variant"], r["method"], r["family"])
               == (p, v, m, fam)]
        out.append(f"| {p} | {v} | {m} | {fam} | " + " | ".join(
            str(sum((r.get("reason") or r["outcome"]) == x for r in sel)) for x in reasons)
            + " |")
    return out


SMOOTHNESS: tuple[tuple[str, str], ...] = (
    ("rms_ang_accel_meas_rad_s2", "RMS angular acceleration, measured"),
    ("rms_ang_accel_cmd_rad_s2", "RMS angular acceleration, commanded"),
    ("rms_jerk_m_s3", "RMS jerk, commanded"),
    ("omega_reversals_per_min", "ω sign reversals per minute"),
)


def paired_comparison(rows: Sequence[dict[str, Any]], a: str = "dif",
                      b: str = "switching") -> list[str]:
    """Markdown lines comparing methods ``a`` and ``b`` run for run: for each preset, the
    pairs (same world, seed, variant) where both reached the goal, and for each smoothness
    figure how many pairs ``a`` is lower in and the median ratio a / b; then the success
    counts over all pairs. Only what the rows show: nothing is said about pairs that are
    missing or failed."""
    out: list[str] = []
    key = ("family", "world", "seed", "variant")
    for preset in sorted({r["preset"] for r in rows}):
        ra = {tuple(r[k] for k in key): r for r in rows if r["preset"] == preset
              and r["method"] == a}
        rb = {tuple(r[k] for k in key): r for r in rows if r["preset"] == preset
              and r["method"] == b}
        both = sorted(set(ra) & set(rb))
        if not both:
            continue
        ok = [k for k in both if ra[k]["outcome"] == rb[k]["outcome"] == "goal_reached"]
        sa = sum(ra[k]["outcome"] == "goal_reached" for k in both)
        sb = sum(rb[k]["outcome"] == "goal_reached" for k in both)
        ca = sum((ra[k]["collisions"] or 0) > 0 for k in both)
        cb = sum((rb[k]["collisions"] or 0) > 0 for k in both)
        out += [f"**preset `{preset}`**: {len(both)} paired runs; goal reached {sa} ({a}) vs "
                f"{sb} ({b}); runs with a collision {ca} vs {cb}. On the {len(ok)} pairs where "
                "both reached the goal:", ""]
        out += [f"| figure | {a} lower in | median {a} / {b} |", "|---|---|---|"]
        for col, label in SMOOTHNESS:
            vals = [(ra[k][col], rb[k][col]) for k in ok
                    if ra[k][col] is not None and rb[k][col] is not None]
            if not vals:
                continue
            lower = sum(x < y for x, y in vals)
            ratios = [x / y for x, y in vals if y > 0]
            out.append(f"| {label} | {lower} of {len(vals)} ({100 * lower / len(vals):.0f}%) "
                       f"| {_f(median(ratios))} |")
        tr = [(ra[k]["time_ratio"], rb[k]["time_ratio"]) for k in ok
              if ra[k]["time_ratio"] and rb[k]["time_ratio"]]
        if tr:
            out.append(f"| time ratio (lower = faster) | {sum(x < y for x, y in tr)} of {len(tr)} "
                       f"| {_f(median([x / y for x, y in tr]))} |")
        out.append("")
    return out


def write_results_md(rows: Sequence[dict[str, Any]], path: str | Path, methods: Sequence[str],
                     command: str = "") -> None:
    """Write ``results.md`` for ``rows``."""
    lines = ["# Sweep results", ""]
    if command:
        lines += ["Regenerate:", "", "```", command, "```", ""]
    lines += [f"{len(rows)} runs. Medians over all runs of a cell (time and path ratio: over the "
              "runs that reached the goal). Columns: docs/sweep.md.", ""]
    lines += summary_table(rows, methods)
    lines += ["### Outcomes", "", *outcome_counts(rows), ""]
    why = reason_counts(rows)
    if why:
        lines += ["### Why the failed runs failed", "", "The `reason` column "
                  "(docs/fusion.md §14.1).", "", *why, ""]
    if "dif" in methods and "switching" in methods:
        lines += ["### dif against switching, run for run", "", *paired_comparison(rows)]
    Path(path).write_text("\n".join(lines), encoding="utf-8")


def pick_failures(traces: Sequence[dict[str, Any]], limit: int) -> list[dict[str, Any]]:
    """At most ``limit`` traces, taken in turn from each (family, outcome) group so that
    every failure mode shows."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for t in traces:
        if "path" in t:
            groups[(t["row"]["family"], t["row"]["outcome"])].append(t)
    queues = [groups[k] for k in sorted(groups)]
    out: list[dict[str, Any]] = []
    k = 0
    while len(out) < limit and any(queues):
        q = queues[k % len(queues)]
        if q:
            out.append(q.pop(0))
        k += 1
    return out


def contact_sheet(traces: Sequence[dict[str, Any]], path: str | Path, limit: int = 48,
                  cols: int = 6) -> int:
    """Draw the failed runs (world, true path, start, goal, where it ended) into ``path``;
    returns how many panels were drawn (0: no picture written)."""
    from navfusion.plot import PlotUnavailable

    chosen = pick_failures(traces, limit)
    if not chosen:
        return 0
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise PlotUnavailable("the contact sheet needs matplotlib: pip install "
                              "'navfusion[plot]'") from exc
    cols = min(cols, len(chosen))
    rows_n = math.ceil(len(chosen) / cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(3.0 * cols, 2.6 * rows_n), squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    from matplotlib.collections import LineCollection

    for ax, t in zip(axes.flat, chosen, strict=False):
        w = t.get("world_geometry") or {}
        segs = w.get("segments") or []
        if segs:  # one artist for the walls, not one per segment
            ax.add_collection(LineCollection([((x1, y1), (x2, y2)) for x1, y1, x2, y2 in segs],
                                             colors="0.2", linewidths=1))
        for cx, cy, r in w.get("circles") or []:
            ax.add_patch(plt.Circle((cx, cy), r, color="0.4"))
        p = t["path"]
        if p:
            ax.plot([q[0] for q in p], [q[1] for q in p], color="tab:blue", lw=1)
            ax.plot(*p[-1], "x", color="red", ms=9, mew=2)
        s = t.get("start") or {}
        ax.plot(s.get("x", 0), s.get("y", 0), "o", color="tab:green", ms=5)
        for g in t.get("waypoints") or []:
            ax.plot(g["x"], g["y"], "*", color="tab:orange", ms=10)
        r = t["row"]
        ax.set_aspect("equal")
        ax.autoscale_view()
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        # the panel's size in the title instead of tick labels: laying out and drawing every
        # tick of every panel was half of the sheet's time
        ax.set_title(f"{r['world']} {r['method']} s{r['seed']} {r['preset']}\n{r['outcome']}"
                     f"  ({x1 - x0:.1f} x {y1 - y0:.1f} m)", fontsize=8)
        ax.set_axis_on()
        ax.set_xticks([])
        ax.set_yticks([])
    n_all = sum(1 for t in traces if "path" in t)
    fig.suptitle(f"failed runs: {len(chosen)} of {n_all} shown (red x: where the run ended)",
                 fontsize=11)
    # fixed margins (inches) for the two-line titles: tight_layout measured every label of
    # every panel, ~9 s of a 48-panel sheet
    h, w = 2.6 * rows_n, 3.0 * cols
    fig.subplots_adjust(left=0.1 / w, right=1.0 - 0.1 / w, bottom=0.1 / h,
                        top=1.0 - 1.0 / h, wspace=0.15, hspace=0.45)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return len(chosen)
