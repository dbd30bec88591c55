"""``navfusion plot``: the picture of a run, drawn from its telemetry log only.

Top: the world (simulation), the path (odometry dashed, true pose solid in simulation), start,
goals with their tolerance circles, and the sonar hits. Below: the commanded v and omega over
time, and, per channel, how the command was formed (:func:`command_shares`), the picture a
reader of the seed's Figure 6 wants:

* ``dif`` / ``kf``: each controller's share of the fused information, **with the prior** (the
  random-walk prediction from the last command, ``fused.prior.info``), which in steady state
  holds about half of it;
* ``switching``: the winner, the one controller whose proposal was sent (share 1);
* ``priority``: each controller's weight in the ARIA resolver, from the strengths of the log
  (``controllers.<name>.strength``), with the resolver's total strength as a line;
* ``average``: the configured weights of the controllers that had an opinion.

Waypoint and goal events (and collisions, aborts) are marked on the time axes.

matplotlib is optional (the ``plot`` extra) and imported only when a plot is drawn, with the Agg
backend (no display needed).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from navfusion.baselines import MIN_STRENGTH
from navfusion.plot_map import draw_map
from navfusion.telemetry import Log, read_log

PRIOR = "prior"
"""Name of the prior's band in :func:`command_shares` (dif / kf)."""
INSTALL_HINT = "pip install '.[plot]'  (or: pip install matplotlib)"
DEFAULT_SIZE_PX = (1000, 1100)
DPI = 100
_COLORS = {"goal": "tab:green", "avoid": "tab:red", "corridor": "tab:blue", "flow": "tab:purple",
           "planner": "tab:olive", PRIOR: "0.75"}
_EVENT_STYLE = {"goal_reached": ("tab:green", "--"), "waypoint": ("tab:green", "--"),
                "collision": ("magenta", "-"), "aborted": ("tab:red", "-")}
_SHARE_LABEL = {"dif": "share of\ninformation", "kf": "share of\ninformation",
                "switching": "winner", "priority": "resolver\nweight",
                "average": "weight"}


class PlotUnavailable(ImportError):
    """matplotlib is not installed."""


def last_local_map(cycles: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The newest local-map snapshot in the log (the planner's detail ``map``, written every
    few seconds; docs/planner.md), or None."""
    for c in reversed(cycles):
        d = ((c.get("controllers") or {}).get("planner") or {}).get("detail") or {}
        if "map" in d:
            return d["map"]
    return None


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


def can_hits(log: Log) -> list[tuple[float, float]]:
    """World positions (m) of the CAN range sensors' fresh hits (docs/can.md): each cycle's
    ``can`` ranges projected from the (true, else odometry) pose through each sensor's
    mounting pose in the header's mission data."""
    sensors = (((log.header or {}).get("mission_data") or {}).get("can") or {}).get("sensors")
    hits: list[tuple[float, float]] = []
    if not sensors:
        return hits
    for c in log.cycles:
        pose = c.get("true_pose") or c.get("pose")
        ranges = c.get("can")
        if not pose or not ranges:
            continue
        x, y, th = pose
        ct, st = math.cos(th), math.sin(th)
        for s, r in zip(sensors, ranges, strict=False):
            if r is None:
                continue
            sx, sy, sh = s["x"], s["y"], math.radians(s.get("heading_deg", 0.0))
            ox, oy = x + ct * sx - st * sy, y + st * sx + ct * sy
            hits.append((ox + r * math.cos(th + sh), oy + r * math.sin(th + sh)))
    return hits


def log_priorities(header: dict[str, Any]) -> dict[str, int]:
    """Each controller's priority for ``switching`` / ``priority``: the header's
    ``fusion.controllers.<name>.priority``, else the registry default."""
    from navfusion.controllers import CONTROLLERS

    out: dict[str, int] = {}
    for name, c in ((header.get("fusion") or {}).get("controllers") or {}).items():
        p = (c or {}).get("priority")
        if p is None:
            info = CONTROLLERS.get(name)
            p = info.default_priority if info is not None else 0
        out[name] = int(p)
    return out


def _info(c: dict[str, Any], ch: int) -> float:
    i = (c.get("info") or [0.0, 0.0])[ch]
    return 0.0 if i is None else float(i)


def command_shares(
    cycle: dict[str, Any],
    channel: int,
    method: str | None = None,
    priorities: dict[str, int] | None = None,
    weights: dict[str, float] | None = None,
) -> dict[str, float]:
    """How much each controller (and, for dif/kf, the prior, key :data:`PRIOR`) made the command
    on ``channel`` (0 = v, 1 = omega) in one cycle record; the values sum to 1, or are all 0
    when no controller had an opinion (the command is then 0 by rule).

    ``method`` defaults to the record's ``fused.method``. dif/kf: information shares,
    Y_j / (Y_prior + sum Y); switching: 1 for the winner (the highest-priority controller with
    information, ties to the first listed, as :func:`navfusion.baselines.switching`);
    priority: the weight of each controller in :func:`navfusion.baselines.priority_resolve`
    from its logged strength; average: the fixed ``weights`` over those with information.
    With these, sum(share * u) (u_prior for the prior) is the fused command.
    """
    ctrls = cycle.get("controllers") or {}
    fused = cycle.get("fused") or {}
    m = method or fused.get("method") or "dif"
    names = list(ctrls)
    infos = {n: _info(ctrls[n], channel) for n in names}
    out = {n: 0.0 for n in names}
    if m in ("dif", "kf"):
        out[PRIOR] = 0.0
    active = [n for n in names if infos[n] > 0.0]
    if not active:
        return out
    prio = priorities or {}
    if m in ("dif", "kf"):
        pi = ((fused.get("prior") or {}).get("info") or [0.0, 0.0])[channel]
        pi = 0.0 if pi is None else float(pi)
        total = pi + sum(infos[n] for n in active)
        for n in active:
            out[n] = infos[n] / total
        out[PRIOR] = pi / total
    elif m == "switching":
        best = None
        for n in active:
            if best is None or prio.get(n, 0) > prio.get(best, 0):
                best = n
        out[best] = 1.0  # type: ignore[index]
    elif m == "priority":
        levels: dict[int, list[tuple[str, float]]] = {}
        for n in active:
            st = ctrls[n].get("strength")
            s = 1.0 if st is None else float(st[channel])
            if s >= MIN_STRENGTH:
                levels.setdefault(prio.get(n, 0), []).append((n, min(s, 1.0)))
        used = 0.0
        for p in sorted(levels, reverse=True):
            if used >= 1.0:
                break
            ssum = sum(s for _, s in levels[p])
            add = min(min(ssum, 1.0), 1.0 - used)
            for n, s in levels[p]:
                out[n] = add * s / ssum
            used += add
        if used > 0.0:
            for n in out:
                out[n] /= used
    else:
        wts = weights or {}
        ws = {n: float(wts.get(n, 1.0)) for n in active}
        tot = sum(w for w in ws.values() if w > 0.0)
        if tot > 0.0:
            for n, w in ws.items():
                out[n] = w / tot if w > 0.0 else 0.0
    return out


def safety_interventions(cycles: list[dict[str, Any]]) -> list[int]:
    """Indices of the cycles where the safety filter changed the command."""
    return [k for k, c in enumerate(cycles) if (c.get("safety") or {}).get("changed")]


def _event_label(e: dict[str, Any]) -> str:
    kind = e.get("kind", "")
    if kind in ("goal_reached", "waypoint"):
        if e.get("final", True) is False and e.get("index") is not None:
            return f"wp {int(e['index']) + 1}"
        return "goal"
    return "abort" if kind == "aborted" else kind


def _mark_events(axes: list[Any], events: list[dict[str, Any]]) -> None:
    """Vertical lines at the goal / waypoint / collision / abort events (t in s), labelled
    above the first axis."""
    for e in events:
        style = _EVENT_STYLE.get(e.get("kind", ""))
        if style is None or e.get("t") is None:
            continue
        t = float(e["t"])
        for a in axes:
            a.axvline(t, color=style[0], ls=style[1], lw=1.0, alpha=0.8, zorder=5)
        axes[0].annotate(_event_label(e), (t, 1.0), xycoords=("data", "axes fraction"),
                         xytext=(0, 2), textcoords="offset points", ha="center", va="bottom",
                         fontsize=7, color=style[0])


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
    low_s, low_c = set(geo.get("low_segments") or ()), set(geo.get("low_circles") or ())
    for k, (x1, y1, x2, y2) in enumerate(geo.get("segments") or []):
        low = k in low_s  # below the sonar plane: lighter, dashed
        ax.plot([x1, x2], [y1, y2], color="0.55" if low else "0.2", lw=2.0,
                ls="--" if low else "-", solid_capstyle="butt")
    n_cloud = draw_map(ax, geo, log.events)  # an ARIA map: its points, zones, places, plans
    circles = geo.get("circles") or []
    for k in range(n_cloud, len(circles)):
        cx, cy, r = circles[k]
        ax.add_patch(Circle((cx, cy), r, color="0.7" if k in low_c else "0.35"))

    snap = last_local_map(cycles)
    if snap is not None:
        c = float(snap["cell"])
        occ = snap.get("occ") or []
        if occ:
            ax.scatter([snap["x0"] + (j + 0.5) * c for _, j, _ in occ],
                       [snap["y0"] + (i + 0.5) * c for i, _, _ in occ], s=4, marker="s",
                       c=[min(1.0, v / 4.0) for *_, v in occ], cmap="Greys", vmin=0.0,
                       vmax=1.0, linewidths=0, label="local map (last snapshot)", zorder=1)
    hits = sonar_hits(log)
    if hits:
        ax.scatter([h[0] for h in hits], [h[1] for h in hits], s=2, color="tab:orange",
                   alpha=0.35, label="sonar echoes", zorder=2)
    chits = can_hits(log)
    if chits:
        ax.scatter([h[0] for h in chits], [h[1] for h in chits], s=3, color="tab:purple",
                   alpha=0.5, label="CAN range hits", zorder=2)
    odo = [c["pose"] for c in cycles if c.get("pose")]
    true = [c["true_pose"] for c in cycles if c.get("true_pose")]
    if true:
        ax.plot([p[0] for p in true], [p[1] for p in true], color="tab:blue", lw=1.8,
                label="true path", zorder=3)
    from navfusion.plot_localise import draw_localisation

    if not draw_localisation(ax, cycles) and odo:  # with MCL: odometry, estimate, ellipses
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
    # safety filter interventions (issue 11): where it changed the command
    cut = safety_interventions(cycles)
    if cut:
        path = true if true else odo
        if path:
            pts = [path[k] for k in cut if k < len(path)]
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=14, marker="s",
                       facecolors="none", edgecolors="tab:red", lw=0.8,
                       label="safety filter changed the command", zorder=6)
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
    prios = log_priorities(header)
    weights = {n: float((c or {}).get("weight", 1.0)) for n, c in
               ((header.get("fusion") or {}).get("controllers") or {}).items()}
    bands = [*names, PRIOR] if method in ("dif", "kf") else names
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
        if cut:
            for axc, ch, name in ((ax_v, 0, "v"), (ax_w, 1, "omega")):
                axc.scatter([ts[k] for k in cut], [cycles[k]["safety"]["fused"][ch] for k in cut],
                            s=10, marker="s", facecolors="none", edgecolors="tab:red", lw=0.7,
                            label=f"{name} before the safety filter", zorder=4)
        for axs, ch in ((ax_sv, 0), (ax_sw, 1)):
            shares = [command_shares(c, ch, method or None, prios, weights) for c in cycles]
            ys = [[s.get(n, 0.0) for s in shares] for n in bands]
            labels = ["prior (last command)" if n == PRIOR else n for n in bands]
            axs.stackplot(ts, ys, labels=labels,
                          colors=[_COLORS.get(n, f"C{i}") for i, n in enumerate(bands)],
                          alpha=0.8, step="post" if method == "switching" else None)
            if method == "priority":
                axs.plot(ts, [((c.get("fused") or {}).get("strength") or [0, 0])[ch]
                              for c in cycles], color="k", lw=0.8, label="total strength")
            axs.set_ylim(0, 1.05 if method == "priority" else 1)
        _mark_events([ax_v, ax_w, ax_sv, ax_sw], log.events)
    ch_label = _SHARE_LABEL.get(method, "share")
    ax_v.set_ylabel("v (m/s)")
    ax_w.set_ylabel("omega (rad/s)")
    ax_sv.set_ylabel(f"{ch_label}\non v")
    ax_sw.set_ylabel(f"{ch_label}\non omega")
    ax_sw.set_xlabel("t (s)")
    for a in (ax_v, ax_w):
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=7)
    if names:
        n_leg = len(bands) + (1 if method == "priority" else 0)
        ax_sv.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=7, ncol=n_leg,
                     frameon=False, borderaxespad=0.1)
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
