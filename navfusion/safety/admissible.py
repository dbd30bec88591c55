"""The admissible-command filter: the last stage before the wire (pure functions; m, s, rad).

A command (v m/s, w rad/s) is *admissible* when the robot's braking sweep keeps its footprint
(:mod:`p2dx.footprint`) clear of every remembered echo (:mod:`navfusion.safety.echoes`) by the
margin. The sweep, from the measured velocity (v0, w0) in the SIP, is the motion model of the
firmware (each channel ramps toward its setpoint at the acceleration limit when speeding up and
at the deceleration limit when slowing down, as ``firmware_mock.physics`` and P2OS do):

A. for ``latency_s`` the commands already sent act (committed): the one sent j cycles ago
   from ``latency_s - j hold_s`` on (with a latency longer than a cycle, two are in flight);
B. for ``hold_s`` (one SIP cycle, until the next command can act) the candidate is;
C. then (0, 0): both channels brake at their deceleration limits to a stop.

Phases B and C are checked at ``n_hold`` + ``n_brake`` poses (brake poses spaced for equal travel);
any pose between two checked ones has every body point within half the interval's swing
(``abs(ds) + r_max abs(dtheta)``) of a checked one, so that half is added to the margin
(*inflation*), plus ``integration_slack_m`` for the trapezoid integration of the path.

Per echo point j (robot frame, slack s_j, required clearance thr_j = margin + s_j) the test is
the footprint's *halfspace distance* h = max over edges of (n_i . p - d_i), never larger than the
true Euclidean distance for a point outside a convex polygon, so h >= thr implies clearance >=
thr. A candidate is admissible iff for every point either

* min over the sweep of h - inflation >= thr_j (stays clear by the margin), or
* the point is already within the margin when the candidate takes effect and no checked pose
  comes closer to it (moving away from a wall the robot is near is allowed; approaching is not).

Among admissible candidates (the fused command first, then a grid over (v, w) and the fused
command scaled on each channel) the one nearest the fused command in the fused information's
metric ``Yv dv^2 + Yw dw^2`` wins, so a confident w is bent less than an unsure one, plus
``smooth`` times the same metric to the command sent last (default 0: at 0.1 the demo's jerk
fell 3.01 -> 2.49 m/s^3 but the u_trap regression world collided; docs/safety.md). If none
is, the answer is (0, 0) (brake as hard as the firmware allows) and ``admissible`` is False.

Longer than ~400 lines on purpose: the motion model, the exact culling and point test and the
candidate search are one argument (the guarantee in docs/safety.md) over shared private
structures (:class:`Plan`, :class:`Committed`, :class:`Sweep`); split, the proof would be too.
The compiled path (``compiled=True``: :func:`_admit_compiled`, one call of
:func:`navfusion.safety.compiled.admit_all`) is the same argument run as loops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np

from p2dx.footprint import Footprint


@dataclass(frozen=True, slots=True)
class Dynamics:
    """Firmware ramp limits: accel (speeding up) and decel (slowing), m/s^2 and rad/s^2."""

    accel_v: float = 0.3
    decel_v: float = 0.3
    accel_w: float = math.radians(100.0)
    decel_w: float = math.radians(100.0)


@dataclass(frozen=True, slots=True)
class FilterParams:
    """What the filter assumes (m, s, rad).

    Attributes:
        margin_m: required clearance between the footprint and any echo (beyond its slack).
        latency_s: time from the SIP's state to the command taking effect (phase A).
        hold_s: time the command stays in effect before the next one can act (phase B).
        dyn: the firmware's ramp limits.
        v_max, w_max: command caps (m/s, rad/s); allow_reverse: candidates with v < 0.
        n_v, n_w: candidate grid size over v in [v_lo, v_max] and w in [-w_max, w_max].
        n_latency, n_hold, n_brake: checked intervals in phases A, B, C.
        integration_slack_m: bound on the path integration error (m).
        chunk: candidates in the first fully checked batch after the fused one (nearest
            first; each next batch is twice as large).
        smooth: weight of the distance to the last command sent in the replacement cost
            (:func:`replacement_cost`; 0: nearest the fused command only).
        probe: the points every candidate is first tested against (the nearest now; a
            refusal by them is final, an admission is checked against every point).
        probe_fused: the points the refused fused command's sweep came nearest, added to the
            probe (the binding one among them).
        max_eval: at most this many candidates are tried per cycle (the nearest); none of them
            admissible -> (0, 0) and ``admissible`` False (skipping candidates never admits a
            bad one: it only costs optimality).
        compiled: run the sweep and the point test as compiled loops
            (:mod:`navfusion.safety.compiled`, the ``fast`` extra; the same verdicts).
    """

    margin_m: float = 0.05
    latency_s: float = 0.2
    hold_s: float = 0.1
    dyn: Dynamics = Dynamics()
    v_max: float = 0.5
    w_max: float = math.radians(100.0)
    allow_reverse: bool = False
    n_v: int = 9
    n_w: int = 13
    n_latency: int = 4
    n_hold: int = 2
    n_brake: int = 10
    integration_slack_m: float = 0.003
    chunk: int = 2
    max_eval: int = 64
    probe: int = 24
    probe_fused: int = 8
    smooth: float = 0.0
    compiled: bool = False


@dataclass(frozen=True, slots=True)
class Verdict:
    """The filter's answer for one cycle.

    Attributes:
        v, w: the command to send (m/s, rad/s).
        admissible: an admissible command was found (False: (0, 0), brake).
        fused_ok: the fused command itself was admissible (unchanged).
        clearance_m: guaranteed clearance (m) of the chosen command's sweep to the remembered
            echoes (halfspace distance less inflation and slack; inf with no echo in reach).
        binding: index (into the given points) of the echo that rejected the fused command,
            or None.
        binding_clearance_m: the fused command's clearance to that echo (m, may be < 0).
        committed_clearance_m: clearance during phase A (already committed), m.
        evaluated: candidates evaluated.
    """

    v: float
    w: float
    admissible: bool
    fused_ok: bool
    clearance_m: float
    binding: int | None
    binding_clearance_m: float | None
    committed_clearance_m: float
    evaluated: int


def ramp(a: np.ndarray | float, b: np.ndarray | float, t: np.ndarray, up: float,
         dn: float) -> np.ndarray:
    """Velocity after ``t`` (s) ramping from ``a`` toward ``b``: ``up`` while its magnitude
    grows, ``dn`` while it shrinks (through zero: ``dn`` down to 0, then ``up``). Broadcasts."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    t = np.asarray(t, dtype=float)
    d = b - a
    sd = np.sign(d)
    cross = (a * b < 0.0)
    grow = (~cross) & (np.abs(b) > np.abs(a))
    rate = np.where(grow, up, dn)
    same = a + sd * np.minimum(rate * t, np.abs(d))
    t0 = np.abs(a) / dn
    first = a - np.sign(a) * dn * np.minimum(t, t0)
    second = np.sign(b) * np.minimum(up * np.maximum(t - t0, 0.0), np.abs(b))
    crossed = np.where(t < t0, first, second)
    return np.where(cross, crossed, same)


@dataclass(frozen=True, slots=True)
class Sweep:
    """Checked poses of candidate sweeps (phases B and C), robot frame at the SIP (m, rad):
    ``x, y, th`` (C, K), index 0 = the command takes effect; ``cos``, ``sin`` of ``th``;
    ``infl`` (C,) inflation (m)."""

    x: np.ndarray
    y: np.ndarray
    th: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    infl: np.ndarray


_SUB = 3  # integration sub-steps per checked interval


def _integrate(t: np.ndarray, v: np.ndarray, w: np.ndarray, x0: float, y0: float,
               th0: np.ndarray | float):
    """Trapezoid integration along the last axis: x, y, th at the nodes; abs(ds), abs(dth)
    per step (for the swing bound)."""
    dt = np.diff(t, axis=-1)
    lead = v.shape[:-1]
    th0a = np.broadcast_to(np.asarray(th0, dtype=float), lead)
    th = np.empty(v.shape)
    th[..., 0] = th0a
    th[..., 1:] = th0a[..., None] + np.cumsum(0.5 * (w[..., 1:] + w[..., :-1]) * dt, -1)
    vc, vs = v * np.cos(th), v * np.sin(th)
    x = np.empty(v.shape)
    y = np.empty(v.shape)
    x[..., 0] = x0
    y[..., 0] = y0
    x[..., 1:] = x0 + np.cumsum(0.5 * (vc[..., 1:] + vc[..., :-1]) * dt, -1)
    y[..., 1:] = y0 + np.cumsum(0.5 * (vs[..., 1:] + vs[..., :-1]) * dt, -1)
    av = np.abs(v)
    aw = np.abs(w)
    ads = 0.5 * (av[..., 1:] + av[..., :-1]) * dt
    adth = 0.5 * (aw[..., 1:] + aw[..., :-1]) * dt
    return x, y, th, ads, adth


def _swing_per_interval(ads: np.ndarray, adth: np.ndarray, r_max: float) -> np.ndarray:
    sw = ads + r_max * adth
    n = sw.shape[-1] // _SUB
    return sw[..., : n * _SUB].reshape(sw.shape[:-1] + (n, _SUB)).sum(-1)


@dataclass(frozen=True)
class Plan:
    """Constant node fractions and grids for one :class:`FilterParams` (built once)."""

    ta: np.ndarray
    tb: np.ndarray
    uc: np.ndarray
    unit_v: np.ndarray
    unit_w: np.ndarray
    decel: np.ndarray


_PLANS: dict[int, tuple[FilterParams, Plan]] = {}


def plan(p: FilterParams) -> Plan:
    """The :class:`Plan` of ``p`` (cached: the parameters are frozen; by identity first, since
    hashing the parameters costs more than the lookup saves)."""
    got = _PLANS.get(id(p))
    if got is not None and got[0] is p:
        return got[1]
    pl = _plan(p)
    if len(_PLANS) > 64:
        _PLANS.clear()
    _PLANS[id(p)] = (p, pl)
    return pl


@cache
def _plan(p: FilterParams) -> Plan:
    u = np.linspace(0.0, 1.0, p.n_brake * _SUB + 1)
    return Plan(
        ta=np.linspace(0.0, p.latency_s, p.n_latency * _SUB + 1),
        tb=np.linspace(0.0, p.hold_s, p.n_hold * _SUB + 1)[None, :],
        uc=(1.0 - np.sqrt(1.0 - u))[None, :],
        unit_v=np.linspace(0.0, 1.0, p.n_v),
        unit_w=np.linspace(-1.0, 1.0, p.n_w),
        decel=np.array([[[p.dyn.decel_v]], [[p.dyn.decel_w]]]),
    )


@dataclass(frozen=True, slots=True)
class Committed:
    """Phase A (the previous command during the latency), robot frame at the SIP.

    ``x, y, th``: checked poses (m, rad); ``infl``: its inflation (m); ``end``: (x, y, th, v, w)
    when the new command takes effect."""

    x: np.ndarray
    y: np.ndarray
    th: np.ndarray
    infl: float
    end: tuple[float, float, float, float, float]


def ramp1(a: float, b: float, t: float, up: float, dn: float) -> float:
    """Scalar :func:`ramp` (plain floats: phase A is one profile)."""
    if a * b < 0.0:
        t0 = abs(a) / dn
        if t < t0:
            return a - math.copysign(dn * t, a)
        return math.copysign(min(up * (t - t0), abs(b)), b)
    rate = up if abs(b) > abs(a) else dn
    d = b - a
    return a + math.copysign(min(rate * t, abs(d)), d) if d else a


def schedule(prev: Sequence[tuple[float, float]], p: FilterParams
             ) -> list[tuple[float, tuple[float, float]]]:
    """The setpoints during phase A: [(time s from the SIP, (v, w)), ...], the first at 0.

    ``prev`` are the commands already sent, newest first: the one sent j cycles before this one
    (j = 1 for the newest) acts from ``latency_s - j hold_s`` on; the newest one acting at 0
    is the starting setpoint. With no history the setpoint is (0, 0)."""
    lat, hold = p.latency_s, p.hold_s
    out: list[tuple[float, tuple[float, float]]] = []
    start: tuple[float, float] = (0.0, 0.0)
    for j, u in enumerate(prev, start=1):
        t = lat - j * hold
        if t <= 0.0:
            start = (float(u[0]), float(u[1]))
            break
        out.append((t, (float(u[0]), float(u[1]))))
    else:
        if prev and lat - len(prev) * hold > 0.0:
            start = (float(prev[-1][0]), float(prev[-1][1]))  # history too short: oldest known
    out.append((0.0, start))
    return sorted(out)


def committed(v0: float, w0: float, prev: Sequence[tuple[float, float]], fp: Footprint,
              p: FilterParams) -> Committed:
    """Phase A from the measured velocity (v0 m/s, w0 rad/s) under the commands already sent
    (``prev``, newest first; see :func:`schedule`), integrated exactly at the switch times."""
    dyn = p.dyn
    sched = schedule(prev, p)
    n = p.n_latency * _SUB
    nodes = sorted({p.latency_s * k / n for k in range(n + 1)} |
                   {t for t, _ in sched if 0.0 < t < p.latency_s})
    x = y = th = 0.0
    v = v0
    w = w0
    xs, ys, ths = [0.0], [0.0], [0.0]
    sw_max = 0.0
    r_max = fp.r_max
    k_set = 0
    for t0, t1 in zip(nodes[:-1], nodes[1:], strict=True):
        while k_set + 1 < len(sched) and sched[k_set + 1][0] <= t0 + 1e-12:
            k_set += 1
        target = sched[k_set][1]
        dt = t1 - t0
        v2 = ramp1(v, target[0], dt, dyn.accel_v, dyn.decel_v)
        w2 = ramp1(w, target[1], dt, dyn.accel_w, dyn.decel_w)
        th2 = th + 0.5 * (w + w2) * dt
        x += 0.5 * (v * math.cos(th) + v2 * math.cos(th2)) * dt
        y += 0.5 * (v * math.sin(th) + v2 * math.sin(th2)) * dt
        sw_max = max(sw_max, 0.5 * (abs(v) + abs(v2)) * dt + r_max * 0.5 * (abs(w) + abs(w2)) * dt)
        th, v, w = th2, v2, w2
        xs.append(x)
        ys.append(y)
        ths.append(th)
    infl = 0.5 * sw_max + p.integration_slack_m
    return Committed(np.array(xs), np.array(ys), np.array(ths), infl, (x, y, th, v, w))


def _ramp_from(a: float, b: np.ndarray, t: np.ndarray, up: float, dn: float) -> np.ndarray:
    """:func:`ramp` from one start value ``a`` to targets ``b`` (C, 1) at times ``t`` (1, K)."""
    if a == 0.0:
        return np.sign(b) * np.minimum(up * t, np.abs(b))
    d = b - a
    ab = np.abs(b)
    rate = np.where(ab > abs(a), up, dn)
    out = a + np.sign(d) * np.minimum(rate * t, np.abs(d))
    cross = (b * a) < 0.0
    if cross.any():
        t0 = abs(a) / dn
        first = a - math.copysign(dn, a) * np.minimum(t, t0)
        second = np.sign(b) * np.minimum(up * np.maximum(t - t0, 0.0), ab)
        out = np.where(cross, np.where(t < t0, first, second), out)
    return out


def sweep(a: Committed, cands: np.ndarray, fp: Footprint, p: FilterParams) -> Sweep:
    """The checked poses of phases B and C of every candidate (see the module docstring).

    Both channels (v, w) go through each step together, as one (2, C, nodes) array: the
    same element-wise arithmetic as :func:`_integrate` (its trapezoids, its cumulative sums)
    in half the numpy calls, which is what a sweep of a few candidates costs."""
    dyn = p.dyn
    pl = plan(p)
    x1, y1, th1, v1, w1 = a.end
    tb = pl.tb
    nb = tb.shape[1]
    n_c = len(cands)
    n = nb + pl.uc.shape[1] - 1
    vw = np.empty((2, n_c, n))  # v (m/s), w (rad/s) at every node
    vw[0, :, :nb] = _ramp_from(v1, cands[:, 0:1], tb, dyn.accel_v, dyn.decel_v)
    vw[1, :, :nb] = _ramp_from(w1, cands[:, 1:2], tb, dyn.accel_w, dyn.decel_w)
    # phase C: brake; nodes spaced for equal travel of a linear ramp to rest
    e = vw[:, :, nb - 1:nb]
    ae = np.abs(e)
    t_stop = np.maximum(ae[0] / dyn.decel_v, ae[1] / dyn.decel_w)
    tc = t_stop * pl.uc[:, 1:]
    brake = pl.decel * tc  # (2, C, n - nb): decel_v tc, decel_w tc
    np.subtract(ae, brake, out=brake)
    np.maximum(brake, 0.0, out=brake)
    np.multiply(np.sign(e), brake, out=vw[:, :, nb:])
    t = np.empty((n_c, n))
    t[:, :nb] = tb
    np.add(p.hold_s, tc, out=t[:, nb:])
    # trapezoids along the nodes (as _integrate)
    dt = t[:, 1:] - t[:, :-1]
    w = vw[1]
    th = np.empty((n_c, n))
    th[:, 0] = th1
    inc = w[:, 1:] + w[:, :-1]
    inc *= 0.5
    inc *= dt
    np.cumsum(inc, axis=-1, out=inc)
    np.add(th1, inc, out=th[:, 1:])
    cs = np.empty((2, n_c, n))
    np.cos(th, out=cs[0])
    np.sin(th, out=cs[1])
    k = slice(None, None, _SUB)
    cs_k = cs[:, :, k].copy()  # cos, sin at the checked poses (not computed twice)
    cs *= vw[0]
    step = cs[:, :, 1:] + cs[:, :, :-1]
    step *= 0.5
    step *= dt
    np.cumsum(step, axis=-1, out=step)
    xy = np.empty((2, n_c, n))
    xy[0, :, 0] = x1
    xy[1, :, 0] = y1
    np.add(np.array([[[x1]], [[y1]]]), step, out=xy[:, :, 1:])
    avw = np.abs(vw)
    da = avw[:, :, 1:] + avw[:, :, :-1]
    da *= 0.5
    da *= dt  # abs(ds), abs(dth) per step
    sw = _swing_per_interval(da[0], da[1], fp.r_max)
    infl = 0.5 * sw.max(axis=1) + p.integration_slack_m
    return Sweep(xy[0][:, k], xy[1][:, k], th[:, k], cs_k[0], cs_k[1], infl)


def halfspace(fp: Footprint, x: np.ndarray, y: np.ndarray, th: np.ndarray,
              pts: np.ndarray) -> np.ndarray:
    """Halfspace distance (m) of points (N, 2) to the footprint at poses (...): shape (..., N).

    max over edges of (n_i . p_local - d_i): <= the Euclidean distance outside, < 0 inside.
    A footprint symmetric about its x axis needs only its left edges, at abs(y_local)."""
    c = np.cos(th)[..., None]
    s = np.sin(th)[..., None]
    dx = pts[:, 0] - x[..., None]
    dy = pts[:, 1] - y[..., None]
    lx = c * dx
    lx += s * dy
    ly = c * dy
    ly -= s * dx
    return _edges(fp, lx, ly)


def _edges(fp: Footprint, lx: np.ndarray, ly: np.ndarray) -> np.ndarray:
    """max over edges of (n_i . (lx, ly) - d_i), robot-frame coordinates (m)."""
    if fp.symmetric:
        ly = np.abs(ly)
    h: np.ndarray | None = None
    e = np.empty(lx.shape)
    for nx, ny, di in _edge_list(fp):
        # n . p - d with the products by 1.0 and -1.0 (exact) left out: the same numbers
        if nx == 0.0 or ny == 0.0:
            k, a = (ny, ly) if nx == 0.0 else (nx, lx)
            if k == 1.0:
                np.subtract(a, di, out=e)
            else:
                np.multiply(a, k, out=e)
                e -= di
        else:
            np.multiply(lx, nx, out=e)
            e += ny * ly
            e -= di
        if h is None:
            h, e = e, np.empty(lx.shape)
        else:
            np.maximum(h, e, out=h)
    assert h is not None
    return h


_EDGES: dict[int, tuple[Footprint, tuple[tuple[float, float, float], ...]]] = {}


def _edge_list(fp: Footprint) -> tuple[tuple[float, float, float], ...]:
    """(nx, ny, d) of the edges :func:`_edges` tests (the left ones of a symmetric footprint),
    as plain floats, built once per footprint (it is immutable)."""
    got = _EDGES.get(id(fp))
    if got is not None and got[0] is fp:
        return got[1]
    n, d = fp.normals, fp.offsets
    if fp.symmetric:
        keep = np.flatnonzero(n[:, 1] >= -1e-12)
        n, d = n[keep], d[keep]
    edges = tuple((float(a), float(b), float(c)) for (a, b), c in zip(n, d, strict=True))
    if len(_EDGES) > 16:
        _EDGES.clear()
    _EDGES[id(fp)] = (fp, edges)
    return edges


def candidates(v_f: float, w_f: float, p: FilterParams, v_cap: float, w_cap: float) -> np.ndarray:
    """(C, 2) candidate commands, the (capped) fused one first (m/s, rad/s): then the fused
    command scaled by 0, 1/4, 1/2, 3/4 on v, on w and on both, then the (v, w) grid."""
    v_lo = -v_cap if p.allow_reverse else 0.0
    vf = min(max(v_f, v_lo), v_cap)
    wf = min(max(w_f, -w_cap), w_cap)
    pl = plan(p)
    gv = v_lo + (v_cap - v_lo) * pl.unit_v
    gw = w_cap * pl.unit_w
    n_v, n_w = len(gv), len(gw)
    out = np.empty((13 + n_v * n_w, 2))
    out[0] = vf, wf
    k = _SCALES
    out[1:5, 0], out[1:5, 1] = vf * k, wf
    out[5:9, 0], out[5:9, 1] = vf, wf * k
    out[9:13, 0], out[9:13, 1] = vf * k, wf * k
    out[13:, 0] = np.repeat(gv, n_w)
    out[13:, 1] = np.tile(gw, n_v)
    return out


_SCALES = np.array([0.0, 0.25, 0.5, 0.75])


def _metric(yv: float, yw: float, v_cap: float, w_cap: float) -> tuple[float, float]:
    """Weights of the metric: the fused information, made finite and positive."""
    big = 1e12
    yv = min(yv, big) if not math.isnan(yv) else 0.0
    yw = min(yw, big) if not math.isnan(yw) else 0.0
    if yv <= 0.0 and yw <= 0.0:
        return 1.0 / max(v_cap, 1e-3) ** 2, 1.0 / max(w_cap, 1e-3) ** 2
    top = max(yv, yw)
    return max(yv, top * 1e-6), max(yw, top * 1e-6)


def replacement_cost(c: np.ndarray, fused: tuple[float, float], last: tuple[float, float],
                     yv: float, yw: float, p: FilterParams) -> np.ndarray:
    """Cost (dimensionless) of replacement candidates ``c`` (C, 2): the fused information's
    metric ``Yv dv^2 + Yw dw^2`` to the fused command plus ``p.smooth`` times the same metric
    to the command sent last (``last``, m/s and rad/s), so that successive interventions pick
    neighbouring commands instead of jumping across the grid (chatter, jerk)."""
    dv, dw = c[:, 0] - fused[0], c[:, 1] - fused[1]
    ev, ew = c[:, 0] - last[0], c[:, 1] - last[1]
    return yv * (dv * dv + p.smooth * ev * ev) + yw * (dw * dw + p.smooth * ew * ew)


def evaluate(sw: Sweep, fp: Footprint, pts: np.ndarray, thr: np.ndarray, worst: bool = True,
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per candidate: admissible (C,), clearance (C,) beyond the margin (min over points and
    poses of h - inflation - thr_j; >= 0 = clear; +inf when no point is near) and the worst
    point's index (C,; -1 when none is near, or when ``worst`` is False: it costs a sort).

    Culled exactly: every checked pose of candidate c lies within rho_c of the poses' mean m_c,
    and h >= h_ratio x (Euclidean distance) >= h_ratio x (distance to the pose - r_max), so a
    point farther than rho_c + r_max + (thr_j + infl_c) / h_ratio from m_c has h >= thr_j +
    infl_c at every pose of c; only the other (candidate, point) pairs are tested.
    :func:`evaluate_reference` is the same test without culling (the tests compare them)."""
    ok, clear, bad_c, _, _ = _evaluate(sw, fp, pts, thr, worst)
    return ok, clear, bad_c


def _evaluate(sw: Sweep, fp: Footprint, pts: np.ndarray, thr: np.ndarray, worst: bool,
              refuters: bool = False,
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """:func:`evaluate`, also returning the tested point indices ``cols`` (n,) and the
    clearances ``m`` (C, n) beyond the margin (inf for a culled pair; None with no point).
    With ``refuters`` the third result is, per candidate, a point that refuses it (-1: none)
    instead of the worst one."""
    n_c, n_k = sw.x.shape
    mx = np.add.reduce(sw.x, axis=1) / n_k  # = mean(axis=1), without its Python layer
    my = np.add.reduce(sw.y, axis=1) / n_k
    ex = sw.x - mx[:, None]
    ey = sw.y - my[:, None]
    ex *= ex
    ey *= ey
    ex += ey
    rho = np.sqrt(np.maximum.reduce(ex, axis=1))
    dxc = pts[:, 0][None, :] - mx[:, None]
    dyc = pts[:, 1][None, :] - my[:, None]
    lim = (rho + fp.r_max)[:, None] + (thr[None, :] + sw.infl[:, None]) / fp.h_ratio
    dxc *= dxc
    dyc *= dyc
    dxc += dyc
    lim *= lim
    near = dxc < lim  # (C, N)
    cols = np.logical_or.reduce(near, axis=0).nonzero()[0]
    if not len(cols):
        return np.ones(n_c, dtype=bool), np.full(n_c, math.inf), np.full(n_c, -1), cols, None
    bad_c = np.full(n_c, -1)
    # dense over the points some candidate may reach: (C, K, n), few numpy calls
    q = pts[cols]
    dx = q[:, 0] - sw.x[..., None]
    dy = q[:, 1] - sw.y[..., None]
    c = sw.cos[..., None]
    s = sw.sin[..., None]
    lx = c * dx
    lx += s * dy
    dy *= c  # ly = c dy - s dx, as halfspace() computes it
    dx *= s
    dy -= dx
    h = _edges(fp, lx, dy)
    need = thr[cols][None, :] + sw.infl[:, None]  # (C, n)
    h0 = h[:, 0, :]
    hmin = np.minimum.reduce(h, axis=1)
    m = np.where(near[:, cols], hmin - need, math.inf)
    clear = np.minimum.reduce(m, axis=1)
    if worst:
        j = m.argmin(axis=1)
        bad_c = np.where(np.isfinite(clear), cols[j], -1)
    # violated: excused only if the point is within the margin when the command takes effect
    # and no later checked pose comes closer (moving away is allowed)
    refused = m < 0.0
    if not refused.any():
        return np.ones(n_c, dtype=bool), clear, bad_c, cols, m
    refused &= ~((h0 < need) & (hmin >= h0))
    ok = ~np.logical_or.reduce(refused, axis=1)
    if refuters:  # a point that refuses each candidate (its worst unexcused one), -1: none
        j = np.where(refused, m, math.inf).argmin(axis=1)
        bad_c = np.where(ok, -1, cols[j])
    return ok, clear, bad_c, cols, m


def evaluate_reference(sw: Sweep, fp: Footprint, pts: np.ndarray, thr: np.ndarray,
                       ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`evaluate` without culling, every (candidate, point, pose) (slow; for tests):
    admissible (C,) and clearance (C,) beyond the margin (+inf with no point)."""
    n_c = sw.x.shape[0]
    if not len(pts):
        return np.ones(n_c, dtype=bool), np.full(n_c, math.inf)
    h = halfspace(fp, sw.x, sw.y, sw.th, pts)  # (C, K, N)
    need = thr[None, :] + sw.infl[:, None]  # (C, N)
    hmin = h.min(axis=1)
    m = hmin - need
    excused = (h[:, 0, :] < need) & (hmin >= h[:, 0, :])
    ok = np.all((m >= 0.0) | excused, axis=1)
    return ok, m.min(axis=1)


PROBE_POSES = 3
"""Checked poses (evenly spread, the first and the last included) of the first refutation
pass in :func:`admit`."""


def _at_poses(sw: Sweep, n: int) -> Sweep:
    """The sweep at ``n`` of its checked poses, evenly spread, pose 0 first (same inflation)."""
    k = sw.x.shape[1]
    if n >= k:
        return sw
    idx = _pose_index(k, n)
    return Sweep(sw.x[:, idx], sw.y[:, idx], sw.th[:, idx], sw.cos[:, idx], sw.sin[:, idx],
                 sw.infl)


@cache
def _pose_index(k: int, n: int) -> np.ndarray:
    return np.unique(np.linspace(0, k - 1, n).round().astype(int))


def _take(sw: Sweep, idx: np.ndarray) -> Sweep:
    """The candidates ``idx`` of a sweep."""
    return Sweep(sw.x[idx], sw.y[idx], sw.th[idx], sw.cos[idx], sw.sin[idx], sw.infl[idx])


def _halfspace_pairs(fp: Footprint, x: np.ndarray, y: np.ndarray, th: np.ndarray,
                     p: np.ndarray) -> np.ndarray:
    """Halfspace distance (m) of point p[..., :] to the footprint at pose (x, y, th) [...],
    elementwise (shapes broadcast: (P,) with (P, 2), or (B, K) with (B, 1, 2))."""
    c = np.cos(th)
    s = np.sin(th)
    dx = p[..., 0] - x
    dy = p[..., 1] - y
    lx = c * dx + s * dy
    ly = c * dy - s * dx
    return _edges(fp, lx, ly)


def _with_phase_a(sw: Sweep, a: Committed) -> Sweep:
    """A one-candidate sweep with phase A's poses as a second row (both padded to the same
    length by repeating their last pose, which changes neither minimum nor pose 0)."""
    k_b, k_a = sw.x.shape[1], len(a.x)
    k = max(k_b, k_a)
    rows = []
    for arr_b, arr_a in ((sw.x[0], a.x), (sw.y[0], a.y), (sw.th[0], a.th)):
        out = np.empty((2, k))
        out[0, :k_b] = arr_b
        out[0, k_b:] = arr_b[-1]
        out[1, :k_a] = arr_a
        out[1, k_a:] = arr_a[-1]
        rows.append(out)
    th = rows[2]
    cos = np.empty((2, k))
    sin = np.empty((2, k))
    cos[0, :k_b] = sw.cos[0]
    sin[0, :k_b] = sw.sin[0]
    np.cos(th[1], out=cos[1])
    np.sin(th[1], out=sin[1])
    cos[0, k_b:] = sw.cos[0, -1]
    sin[0, k_b:] = sw.sin[0, -1]
    return Sweep(rows[0], rows[1], th, cos, sin, np.array([sw.infl[0], a.infl]))


def _refute(sw: Sweep, alive: np.ndarray, fp: Footprint, q: np.ndarray, q_thr: np.ndarray,
            ) -> np.ndarray:
    """The candidates ``alive`` (indices into ``sw``, order kept) that the points ``q``
    (thresholds ``q_thr``) do not refuse: first at a few of the checked poses (pose 0 among
    them: a refusal there is a refusal at all of them, since the minimum over more poses is
    lower and :func:`evaluate`'s excuse needs it at pose 0), then the survivors at every pose."""
    ok, _, _ = evaluate(_at_poses(_take(sw, alive), PROBE_POSES), fp, q, q_thr, worst=False)
    alive = alive[ok]
    if len(alive):
        ok, _, _ = evaluate(_take(sw, alive), fp, q, q_thr, worst=False)
        alive = alive[ok]
    return alive


def reach(vel: tuple[float, float], prev: Sequence[tuple[float, float]], v_cap: float,
          w_cap: float,
          fp: Footprint, p: FilterParams) -> float:
    """Bound (m) on how far from the axle centre any body point gets in any candidate's sweep
    (the fastest one's travel and turn, plus its largest possible inflation)."""
    dyn = p.dyn
    t_c = p.latency_s + p.hold_s
    v_top = max([abs(vel[0]), v_cap] + [abs(u[0]) for u in prev])
    w_top = max([abs(vel[1]), w_cap] + [abs(u[1]) for u in prev])
    dist = v_top * t_c + v_top * v_top / (2.0 * dyn.decel_v)
    turn = w_top * t_c + w_top * w_top / (2.0 * dyn.decel_w)
    return fp.r_max + dist + 0.5 * (dist + fp.r_max * turn) + p.integration_slack_m


def admit(
    fused: tuple[float, float],
    info: tuple[float, float],
    vel: tuple[float, float],
    prev: Sequence[tuple[float, float]] | tuple[float, float],
    pts: np.ndarray,
    slack: np.ndarray,
    fp: Footprint,
    p: FilterParams,
    v_cap: float | None = None,
    w_cap: float | None = None,
    work: np.ndarray | None = None,
) -> Verdict:
    """Filter one fused command (pure).

    Args:
        fused: the command after the hard limits (v m/s, w rad/s).
        info: the fused information (Yv, Yw) in (m/s)^-2, (rad/s)^-2 (the metric).
        vel: measured (v0, w0) at the SIP (m/s, rad/s).
        prev: the commands already sent, newest first (still acting or in flight during the
            latency: :func:`schedule`); a single (v, w) pair means the last one only.
        pts: (N, 2) echo points in the robot frame at the SIP (m); slack: (N,) m.
        fp: footprint; p: parameters; v_cap, w_cap: tighter caps (blind, bumper), m/s, rad/s.
        work: compiled path only, counters added to (int64,
            :data:`navfusion.safety.compiled.WORK_FIELDS`: a load-independent measure of the
            cycle's cost); the answer does not depend on it.
    """
    if len(prev) == 2 and not isinstance(prev[0], (tuple, list)):
        prev = [(float(prev[0]), float(prev[1]))]  # type: ignore[index]
    prev = list(prev)  # type: ignore[arg-type]
    vc = p.v_max if v_cap is None else max(0.0, min(v_cap, p.v_max))
    wc = p.w_max if w_cap is None else max(0.0, min(w_cap, p.w_max))
    # the capped fused command, as candidates() makes its first row (the rest only if needed)
    f_v = float(min(max(fused[0], -vc if p.allow_reverse else 0.0), vc))
    f_w = float(min(max(fused[1], -wc), wc))
    unchanged = f_v == fused[0] and f_w == fused[1]
    if p.compiled:
        return _admit_compiled(f_v, f_w, unchanged, vc, wc, info, vel, prev, pts, slack, fp,
                               p, work)
    thr_all = p.margin_m + slack
    if len(pts):
        r = reach(vel, prev, vc, wc, fp, p)
        near = np.hypot(pts[:, 0], pts[:, 1]) <= r + thr_all
        idx = near.nonzero()[0]
        pts, thr = pts[idx], thr_all[idx]
    if not len(pts):
        return Verdict(f_v, f_w, True, unchanged, math.inf, None, None, math.inf, 1)
    a = committed(vel[0], vel[1], prev, fp, p)
    # the fused command's sweep and phase A in one test: row 0 decides, row 1 is the phase's
    # clearance (its excuse is not used)
    ok, clear, worst, cols, m0 = _evaluate(_with_phase_a(sweep(a, np.array([[f_v, f_w]]), fp,
                                                                  p), a), fp, pts, thr, True)
    committed_clear = float(clear[1]) + p.margin_m
    if ok[0]:
        return Verdict(f_v, f_w, True, unchanged, float(clear[0]) + p.margin_m, None, None,
                       committed_clear, 1)
    binding = int(idx[worst[0]])
    b_clear = float(clear[0]) + p.margin_m
    yv, yw = _metric(info[0], info[1], vc, wc)
    rest = candidates(fused[0], fused[1], p, vc, wc)[1:]
    cost = replacement_cost(rest, (f_v, f_w), prev[0] if prev else (0.0, 0.0), yv, yw, p)
    rest = rest[np.argsort(cost, kind="stable")][: max(p.max_eval - 1, 0)]
    n_eval = 1 + len(rest)
    if not len(rest):
        return Verdict(0.0, 0.0, False, False, -math.inf, binding, b_clear, committed_clear,
                       n_eval)
    sw = sweep(a, rest, fp, p)
    # Refuting is cheap, admitting is not: a candidate refused by a subset of the points is
    # refused (admissible = every point clear), so the candidates still alive are first tested
    # against a few *refuters*, the points nearest the robot now plus those the refused fused
    # sweep came nearest, and only the survivors, nearest first, against all of them, a batch
    # at a time. Each point that refuses a candidate of a batch joins the refuters for the
    # rest (an obstacle ahead refutes most of the grid, not only the candidate it bound).
    alive = np.arange(len(rest))
    known: np.ndarray | None = None
    if len(pts) > p.probe and m0 is not None:
        # the points nearest the footprint during phase A (row 1; a culled point is farther
        # than any tested one) and those the fused sweep came nearest (row 0)
        k_a = min(p.probe, len(cols))
        near_a = cols[np.argpartition(m0[1], k_a - 1)[:k_a]] if k_a < len(cols) else cols
        k_f = max(1, min(p.probe_fused, len(cols)))
        top = cols[np.argpartition(m0[0], k_f - 1)[:k_f]] if k_f < len(cols) else cols
        known = np.union1d(near_a, top)  # the order of the points is immaterial
    size = p.chunk
    while len(alive):
        if known is not None and len(known):
            alive = _refute(sw, alive, fp, pts[known], thr[known])
            if not len(alive):
                break
        sel, alive = alive[:size], alive[size:]
        size *= 2
        found: list[np.ndarray] = []
        if len(sel) > 1:  # refute at a few poses first (as the probe), then check in full
            ok, _, ref, _, _ = _evaluate(_at_poses(_take(sw, sel), PROBE_POSES), fp, pts, thr,
                                         False, refuters=True)
            found.append(ref[~ok])
            sel = sel[ok]
        if len(sel):
            ok, clear, ref, _, _ = _evaluate(_take(sw, sel), fp, pts, thr, False,
                                             refuters=True)
            hit = ok.nonzero()[0]
            if len(hit):
                j = int(hit[0])
                c = rest[sel[j]]
                return Verdict(float(c[0]), float(c[1]), True, False,
                               float(clear[j]) + p.margin_m, binding, b_clear,
                               committed_clear, n_eval)
            found.append(ref)
        known = np.unique(np.concatenate(found)) if found and len(alive) else None
    return Verdict(0.0, 0.0, False, False, -math.inf, binding, b_clear, committed_clear, n_eval)


_EDGE_ARRAYS: dict[int, tuple[Footprint, np.ndarray]] = {}


def _edge_array(fp: Footprint) -> np.ndarray:
    got = _EDGE_ARRAYS.get(id(fp))
    if got is None or got[0] is not fp:
        got = _EDGE_ARRAYS[id(fp)] = (fp, np.array(_edge_list(fp), dtype=float).reshape(-1, 3))
    return got[1]


def _admit_compiled(f_v: float, f_w: float, unchanged: bool, vc: float, wc: float,
                    info: tuple[float, float], vel: tuple[float, float],
                    prev: list[tuple[float, float]], pts: np.ndarray, slack: np.ndarray,
                    fp: Footprint, p: FilterParams, work: np.ndarray | None = None) -> Verdict:
    """:func:`admit` from the capped fused command on, by one compiled call
    (:func:`navfusion.safety.compiled.admit_all`): the same cull, phase A, fused test,
    candidates in the same order, each admitted iff no point refuses it (the same test)."""
    admit_all, n_work, (prm, tb, uc, unit_v, unit_w, edges) = _compiled_args(p, fp)
    yv, yw = _metric(info[0], info[1], vc, wc)
    hist = np.array(prev, dtype=float) if prev else np.zeros((0, 2))
    kind, v, w, clear, b, b_clear, c_clear, n_eval = admit_all(
        pts, slack, f_v, f_w, float(vel[0]), float(vel[1]), hist, prm,
        -vc if p.allow_reverse else 0.0, vc, wc, yv, yw, tb, uc, unit_v, unit_w, _SCALES,
        edges, fp.symmetric, fp.r_max, fp.h_ratio,
        np.zeros(n_work, dtype=np.int64) if work is None else work)
    if kind == 0:
        return Verdict(f_v, f_w, True, unchanged, math.inf, None, None, math.inf, 1)
    if kind == 1:
        return Verdict(f_v, f_w, True, unchanged, clear, None, None, c_clear, 1)
    return Verdict(v, w, kind == 2, False, clear, b, b_clear, c_clear, n_eval)


_COMPILED_ARGS: dict[tuple[int, int], tuple[FilterParams, Footprint, tuple]] = {}


def _compiled_args(p: FilterParams, fp: Footprint) -> tuple:
    """The kernel (:func:`navfusion.safety.compiled.admit_all`, imported on first use: it
    imports numba), its work counters' length and its arguments fixed by ``p`` and ``fp``,
    looked up by identity (as :func:`plan`): a cycle spends no time building them."""
    got = _COMPILED_ARGS.get((id(p), id(fp)))
    if got is not None and got[0] is p and got[1] is fp:
        return got[2]
    from navfusion.safety.compiled import WORK_FIELDS, admit_all

    pl = plan(p)
    args = (admit_all, len(WORK_FIELDS),
            (_packed(p), pl.tb[0], pl.uc[0], pl.unit_v, pl.unit_w, _edge_array(fp)))
    if len(_COMPILED_ARGS) > 64:
        _COMPILED_ARGS.clear()
    _COMPILED_ARGS[(id(p), id(fp))] = (p, fp, args)
    return args


_PACKED: dict[int, tuple[FilterParams, np.ndarray]] = {}


def _packed(p: FilterParams) -> np.ndarray:
    """The parameters as :func:`navfusion.safety.compiled.admit_all` reads them (its indices;
    cached by identity, as :func:`plan`)."""
    got = _PACKED.get(id(p))
    if got is not None and got[0] is p:
        return got[1]
    d = p.dyn
    arr = np.array([p.margin_m, p.latency_s, p.hold_s, d.accel_v, d.decel_v, d.accel_w,
                    d.decel_w, p.integration_slack_m, p.smooth, p.max_eval,
                    p.n_latency * _SUB, _SUB], dtype=float)
    if len(_PACKED) > 64:
        _PACKED.clear()
    _PACKED[id(p)] = (p, arr)
    return arr
