"""``navfusion plot``: the picture of a run, drawn from its telemetry log only.

Top: the world (simulation), the path (odometry dashed, true pose solid in simulation), start,
goals with their tolerance circles, and the sonar hits. Below: the commanded v and omega over
time, and each controller's share of the information on each channel, the picture a reader of
the seed's Figure 6 wants.

matplotlib is optional (the ``plot`` extra) and imported only when a plot is drawn, with the Agg
backend (no display needed).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from navfusion.metrics import info_shares
from navfusion.telemetry import Log, read_log

INSTALL_HINT = "pip install '.[plot]'  (or: pip install matplotlib)"
DEFAULT_SIZE_PX = (1000, 1100)
DPI = 100
_COLORS = {"goal": "tab:green", "avoid": "tab:red", "corridor": "tab:blue", "flow": "tab:purple"}


class PlotUnavailable(ImportError):
    """matplotlib is not installed."""


def _mpl() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise PlotUnavailable(
            f"the plot needs matplotlib, which is not installed: {INSTALL_HINT}"
        ) from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def sonar_hits(log: Log, max_range_m: float = 4.9) -> list[tuple[float, float]]:
    """World positions (m) of new sonar echoes: each cycle, every sonar whose range changed,
    projected from the (true, else odometry) pose through the sonar pose of the header."""
    poses = (log.header or {}).get("params", {}).get("sonar_poses") or []
    hits: list[tuple[float, float]] = []
    prev: list[Any] = [None] * len(poses)
    for c in log.cycles:
        pose = c.get("true_pose") or c.get("pose")
        sonar = c.get("sonar") or []
        if not pose:
            continue
        x, y, th = pose
        ct, st = math.cos(th), math.sin(th)
        for i, r in enumerate(sonar[: len(poses)]):
            if r is None or r == prev[i]:
                continue
            prev[i] = r
            if r >= max_range_m:
                continue
            sx, sy, sh = poses[i]
            ox = x + ct * sx - st * sy
            oy = y + st * sx + ct * sy
            hits.append((ox + r * math.cos(th + sh), oy + r * math.sin(th + sh)))
    return hits


def plot_log(
    log_path: str | Path,
    out_path: str | Path,
    size_px: tuple[int, int] = DEFAULT_SIZE_PX,
    title: str | None = None,
) -> Path:
    """Draw the log at ``log_path`` into the PNG ``out_path`` of ``size_px`` (width, height).

    Raises:
        PlotUnavailable: matplotlib is missing (the message says how to install it).
        TelemetryError: the log is malformed (``file:line: message``).
    """
    log = read_log(log_path)
    plt = _mpl()
    from matplotlib.patches import Circle

    w_px, h_px = size_px
    fig = plt.figure(figsize=(w_px / DPI, h_px / DPI), dpi=DPI)
    gs = fig.add_gridspec(5, 1, height_ratios=[4.0, 1.0, 1.0, 1.0, 1.0], hspace=0.45)
    fig.subplots_adjust(left=0.09, right=0.97, top=0.96, bottom=0.05)
    ax = fig.add_subplot(gs[0])
    header = log.header or {}
    cycles = log.cycles

    # world
    geo = header.get("world_geometry") or {}
    for x1, y1, x2, y2 in geo.get("segments") or []:
        ax.plot([x1, x2], [y1, y2], color="0.2", lw=2.0, solid_capstyle="butt")
    for cx, cy, r in geo.get("circles") or []:
        ax.add_patch(Circle((cx, cy), r, color="0.35"))

    hits = sonar_hits(log)
    if hits:
        ax.scatter([h[0] for h in hits], [h[1] for h in hits], s=2, color="tab:orange",
                   alpha=0.35, label="sonar echoes", zorder=2)
    odo = [c["pose"] for c in cycles if c.get("pose")]
    true = [c["true_pose"] for c in cycles if c.get("true_pose")]
    if true:
        ax.plot([p[0] for p in true], [p[1] for p in true], color="tab:blue", lw=1.8,
                label="true path", zorder=3)
    if odo:
        ax.plot([p[0] for p in odo], [p[1] for p in odo], color="k", lw=1.0, ls="--",
                label="odometry", zorder=4)
    start = (header.get("start") or {})
    sx, sy = start.get("x", odo[0][0] if odo else 0.0), start.get("y", odo[0][1] if odo else 0.0)
    ax.plot([sx], [sy], marker="o", color="tab:green", ms=9, ls="none", label="start", zorder=5)
    for i, g in enumerate(header.get("waypoints") or []):
        ax.add_patch(Circle((g["x"], g["y"]), g.get("tolerance", 0.2), fill=False,
                            color="tab:red", lw=1.5, zorder=5))
        ax.plot([g["x"]], [g["y"]], marker="*", color="tab:red", ms=13, ls="none",
                label="goal" if i == 0 else None, zorder=5)
    for e in log.events:
        if e.get("kind") == "collision" and e.get("true_pose"):
            p = e["true_pose"]
            ax.plot([p[0]], [p[1]], marker="x", color="magenta", ms=10, mew=2, ls="none",
                    zorder=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    summ = log.summary or {}
    method = (header.get("fusion") or {}).get("method", "")
    ttl = title or f"{header.get('mission', 'run')} - {method}"
    if summ:
        ttl += f"  [{summ.get('outcome')}, {summ.get('time_s', 0):.1f} s, " \
               f"{summ.get('path_length_m', 0):.1f} m]"
    ax.set_title(ttl)

    ts = [c["t"] for c in cycles]
    names: list[str] = []
    for c in cycles:
        for n in c.get("controllers") or {}:
            if n not in names:
                names.append(n)
    ax_v = fig.add_subplot(gs[1])
    ax_w = fig.add_subplot(gs[2], sharex=ax_v)
    ax_sv = fig.add_subplot(gs[3], sharex=ax_v)
    ax_sw = fig.add_subplot(gs[4], sharex=ax_v)
    if cycles:
        ax_v.plot(ts, [c["cmd"][0] for c in cycles], color="k", lw=1.2, label="v sent")
        ax_v.plot(ts, [(c.get("fused") or {}).get("u", [0, 0])[0] for c in cycles],
                  color="tab:gray", lw=0.8, ls=":", label="v fused")
        ax_w.plot(ts, [c["cmd"][1] for c in cycles], color="k", lw=1.2, label="omega sent")
        ax_w.plot(ts, [(c.get("fused") or {}).get("u", [0, 0])[1] for c in cycles],
                  color="tab:gray", lw=0.8, ls=":", label="omega fused")
        for axs, ch in ((ax_sv, 0), (ax_sw, 1)):
            shares = [info_shares(c, ch) for c in cycles]
            ys = [[s.get(n, 0.0) for s in shares] for n in names]
            axs.stackplot(ts, ys, labels=names,
                          colors=[_COLORS.get(n, f"C{i}") for i, n in enumerate(names)],
                          alpha=0.8)
            axs.set_ylim(0, 1)
    ax_v.set_ylabel("v (m/s)")
    ax_w.set_ylabel("omega (rad/s)")
    ax_sv.set_ylabel("share of\ninfo on v")
    ax_sw.set_ylabel("share of\ninfo on omega")
    ax_sw.set_xlabel("t (s)")
    for a in (ax_v, ax_w):
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=7)
    if names:
        ax_sv.legend(loc="upper right", fontsize=7, ncol=len(names))
    out = Path(out_path)
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def png_size(path: str | Path) -> tuple[int, int]:
    """(width, height) in pixels from a PNG file's IHDR chunk."""
    data = Path(path).read_bytes()[:24]
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG file")
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
