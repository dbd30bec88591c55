"""Baseline ways of combining the same controllers' proposals (docs/fusion.md §5).

All work per channel (v, omega), on (u_j, I_j) plus a per-controller priority / weight /
strength. A controller with information 0 on a channel has no opinion there and is ignored on
that channel; when no controller has an opinion the channel's output is 0.

* :func:`switching`: the highest-priority controller with an opinion wins (ties: first listed).
* :func:`priority_resolve`: ARIA ArPriorityResolver (re-implemented from its documented
  algorithm, not copied): within one priority level d = sum(d s)/sum(s) and the level's strength
  is min(sum s, 1); levels from high to low are merged, a lower level adding at most
  1 - (strength used), d = (used d + add d_level)/(used + add); once strength 1 is reached lower
  levels are ignored. Strengths below :data:`MIN_STRENGTH` count as none. The result is the
  weighted desired value (a total strength below 1 does not scale it), as in ARIA. The
  strengths come from the controllers (see docs/fusion.md §5): with every strength 1 the
  resolver reduces to :func:`switching` plus same-level averaging.
* :func:`average`: fixed-weight mean.
"""

from __future__ import annotations

from collections.abc import Sequence


def switching(vals: Sequence[tuple[float, float, int]]) -> float:
    """``vals``: (u, I, priority) per controller for one channel. Returns the winner's u."""
    best = None
    best_p = 0
    for u, i, p in vals:
        if i > 0.0 and (best is None or p > best_p):
            best, best_p = u, p
    return 0.0 if best is None else best


MIN_STRENGTH = 1e-6
"""Smallest strength that counts (ARIA ArActionDesired::MIN_STRENGTH); MAX_STRENGTH is 1."""


def priority_resolve(vals: Sequence[tuple[float, float, int, float]]) -> tuple[float, float]:
    """``vals``: (u, I, priority, strength) per controller for one channel; strength in [0, 1]
    (values above 1 are capped at 1, as ARIA's setDesired does).

    Returns (u, total strength in [0, 1]); (0, 0) when nothing has strength. Controllers with
    I = 0 (no opinion) or strength < :data:`MIN_STRENGTH` are ignored.
    """
    levels: dict[int, list[tuple[float, float]]] = {}
    for u, i, p, s in vals:
        if i > 0.0 and s >= MIN_STRENGTH:
            levels.setdefault(p, []).append((u, s if s < 1.0 else 1.0))
    total = 0.0
    desired = 0.0
    for p in sorted(levels, reverse=True):
        if total >= 1.0:
            break
        entries = levels[p]
        ssum = sum(s for _, s in entries)
        d = sum(u * s for u, s in entries) / ssum
        s_level = min(ssum, 1.0)
        add = min(s_level, 1.0 - total)
        new_total = total + add
        desired = (total * desired + add * d) / new_total
        total = new_total
    return desired, total


def average(vals: Sequence[tuple[float, float, float]]) -> float:
    """``vals``: (u, I, weight) per controller for one channel. Fixed-weight mean over the
    controllers with I > 0 and weight > 0; 0.0 if none."""
    sw = 0.0
    su = 0.0
    for u, i, w in vals:
        if i > 0.0 and w > 0.0:
            sw += w
            su += w * u
    return su / sw if sw > 0.0 else 0.0
