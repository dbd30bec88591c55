"""The compiled kernels (the ``fast`` extra) answer as the numpy path, bit for bit.

The checked poses and inflations are the same numbers (same operations in the same order, the
headings' cos and sin from the same numpy calls), and on memory-sized echo clouds around the
robot :func:`admit` with ``compiled=True`` sends the command, the admissibility and the binding
echo the numpy path sends.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from test_filter_fast_paths import _cloud

from navfusion.safety import compiled
from navfusion.safety.admissible import (
    FilterParams,
    _edge_array,
    _packed,
    admit,
    candidates,
    committed,
    plan,
    sweep,
)
from p2dx.footprint import footprint
from p2dx.params import model_params

# The kernels' cos and sin are the C library's; the bit-for-bit contract needs numpy's to be
# the same (docs/safety.md, "Compiled kernels"). Where numpy dispatches them to SIMD code
# (AVX512) they differ in the last bit: both paths stay safe, but not equal, so these
# comparisons do not apply there (on this project's CI they run: the flag holds).
pytestmark = [
    pytest.mark.skipif(not compiled.AVAILABLE, reason="numba (the fast extra)"),
    pytest.mark.skipif(not compiled.LIBM_TRIG,
                       reason="numpy's float64 cos/sin are not the C library's on this CPU"),
]


def test_the_trig_check_tells_equal_from_unequal_loops(monkeypatch):
    assert compiled._libm_trig() is compiled.LIBM_TRIG
    one_ulp_up = np.array([np.nextafter(math.cos(v), np.inf) for v in np.linspace(-8, 8, 4001)])
    monkeypatch.setattr(compiled.np, "cos", lambda x: np.concatenate(
        [one_ulp_up, [math.cos(v) for v in x[4001:]]]))
    assert compiled._libm_trig() is False

FP = footprint(model_params("p2dx"))
P = FilterParams()
PC = dataclasses.replace(P, compiled=True)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(v0=st.floats(-0.5, 0.5), w0=st.floats(-1.7, 1.7), pv=st.floats(-0.5, 0.5),
       pw=st.floats(-1.7, 1.7), fv=st.floats(-0.5, 0.5), fw=st.floats(-1.7, 1.7))
def test_compiled_sweep_is_the_numpy_sweep_bit_for_bit(v0, w0, pv, pw, fv, fw):
    a = committed(v0, w0, [(pv, pw)], FP, P)
    cands = candidates(fv, fw, dataclasses.replace(P, allow_reverse=True), P.v_max, P.w_max)
    want = sweep(a, cands, FP, P)
    pl = plan(P)
    x1, y1, th1, v1, w1 = a.end
    got = compiled._sweep(v1, w1, th1, x1, y1, cands, pl.tb[0], pl.uc[0], _packed(P), FP.r_max)
    for name, arr in zip(("x", "y", "cos", "sin", "infl"), got, strict=True):
        assert np.array_equal(arr, getattr(want, name)), name


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_walls=st.integers(1, 6), gap=st.floats(0.3, 0.6),
       v0=st.floats(0.0, 0.5), w0=st.floats(-1.0, 1.0), pv=st.floats(0.0, 0.5),
       pw=st.floats(-1.0, 1.0), fv=st.floats(0.0, 0.5), fw=st.floats(-1.7, 1.7),
       yv=st.floats(0.1, 1e3), yw=st.floats(0.1, 1e3), slack=st.floats(0.0, 0.08))
def test_compiled_admit_answers_as_the_numpy_path(seed, n_walls, gap, v0, w0, pv, pw, fv, fw,
                                                   yv, yw, slack):
    xy = _cloud(seed, n_walls, gap)
    sl = np.full(len(xy), slack)
    args = ((fv, fw), (yv, yw), (v0, w0), [(pv, pw), (v0, w0)], xy, sl, FP)
    want = admit(*args, P)
    got = admit(*args, PC)
    event("fused admitted" if want.fused_ok else "replaced" if want.admissible else "none")
    assert (got.v, got.w, got.admissible, got.fused_ok) == (want.v, want.w, want.admissible,
                                                            want.fused_ok)
    assert got.binding == want.binding
    assert got.evaluated == want.evaluated
    if want.binding is not None:
        assert got.binding_clearance_m == want.binding_clearance_m
    assert (got.committed_clearance_m < P.margin_m) == (want.committed_clearance_m < P.margin_m)
    # an admitted command's clearance is the least over the points not culled (each culls
    # by its own exact bound, so the figures may differ), but whether it keeps the margin is
    # the same: a point nearer than that is never culled
    assert (got.clearance_m >= P.margin_m) == (want.clearance_m >= P.margin_m)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_walls=st.integers(1, 6), gap=st.floats(0.3, 0.6),
       v0=st.floats(0.0, 0.5), w0=st.floats(-1.0, 1.0),
       sent=st.lists(st.tuples(st.floats(0.0, 0.5), st.floats(-1.0, 1.0)), min_size=1,
                     max_size=8), fv=st.floats(0.0, 0.5), fw=st.floats(-1.7, 1.7))
def test_admit_answers_the_same_for_the_history_as_an_array_or_a_list(seed, n_walls, gap, v0,
                                                                      w0, sent, fv, fw):
    """The guard passes the commands sent as its preallocated (k, 2) array: the verdict is
    the list's, on both paths (two rows are two commands, never one (v, w) pair)."""
    xy = _cloud(seed, n_walls, gap)
    sl = np.full(len(xy), 0.03)
    hist = np.zeros((8, 2))
    hist[:len(sent)] = sent
    for p in (P, PC):
        want = admit((fv, fw), (50.0, 20.0), (v0, w0), sent, xy, sl, FP, p)
        got = admit((fv, fw), (50.0, 20.0), (v0, w0), hist[:len(sent)], xy, sl, FP, p)
        assert got == want


def test_compiled_admit_brakes_for_a_wall_ahead_as_the_numpy_path():
    u = np.arange(-1.0, 1.0, 0.04)
    wall = np.stack([np.full_like(u, 0.45), u], axis=1)
    sl = np.full(len(wall), 0.03)
    args = ((0.5, 0.0), (50.0, 20.0), (0.4, 0.0), [(0.4, 0.0)], wall, sl, FP)
    want = admit(*args, P)
    got = admit(*args, PC)
    assert not want.fused_ok
    assert (got.v, got.w, got.admissible) == (want.v, want.w, want.admissible)
    assert got.binding == want.binding
    assert math.isfinite(got.binding_clearance_m)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), p_none=st.floats(0.0, 0.5),
       capacity=st.sampled_from([96, 512]))
def test_compiled_memory_keeps_the_same_points(seed, p_none, capacity):
    """Two memories fed the same readings (echoes, blanked, no echo, silent), one carving and
    inserting in numpy and one by the compiled kernels, hold the same points after every
    cycle, filling and evicting."""
    from navfusion.safety.echoes import EchoConfig, EchoMemory

    poses = model_params("p2dx").sonar_poses
    rng = np.random.default_rng(seed)
    cfg = EchoConfig(capacity=capacity)
    a, b = EchoMemory(poses, cfg), EchoMemory(poses, cfg, compiled=True)
    x = y = th = 0.0
    for k in range(120):
        t = 0.1 * k
        v, w = rng.uniform(0.0, 0.4), rng.uniform(-1.0, 1.0)
        th += w * 0.1
        x += v * 0.1 * math.cos(th)
        y += v * 0.1 * math.sin(th)
        r = rng.choice([0.05, 5.0, 0.0], size=16, p=[0.05, 0.15, 0.8])
        r = np.where(r == 0.0, rng.uniform(0.15, 2.6, 16), r)
        times = [t if rng.random() > p_none else None for _ in range(16)]
        for m in (a, b):
            m.update(t, (x, y, th), (v, w), list(r), times)
        pa, pb = a.points(), b.points()
        for u, z in zip(pa, pb, strict=True):
            assert np.array_equal(u, z)
        assert a.carved == b.carved
        assert a.evicted == b.evicted
        for age in (0.0, 0.1, 0.35, 2.0):  # the kernel's oldest time decides as the full test
            assert a.silent(t, age) == b.silent(t, age)
            assert a.silent(t + 1.0, age) == b.silent(t + 1.0, age)
    assert a.carved > 0  # the carving ran
    if capacity < 100:
        assert a.evicted > 0  # and the eviction


def test_compiled_memory_tells_silent_transducers_as_the_numpy_memory():
    """Before any reading every transducer is silent, after one reading of each none is until
    the oldest ages out, one never read stays silent, and a memory without transducers has
    none silent: the same answers from the kernel's oldest time as from the numpy test."""
    from navfusion.safety.echoes import EchoMemory

    poses = model_params("p2dx").sonar_poses
    a, b = EchoMemory(poses), EchoMemory(poses, compiled=True)
    assert a.silent(0.0, 1.0) == b.silent(0.0, 1.0) == tuple(range(16))
    times = [0.1 * i for i in range(16)]
    for m in (a, b):
        m.update(1.6, (0.0, 0.0, 0.0), (0.0, 0.0), [1.0] * 16, times)
    for t in (1.6, 2.0, 2.05, 2.5, 3.0):
        assert a.silent(t, 2.0) == b.silent(t, 2.0)
    assert b.silent(2.0, 2.0) == ()
    assert b.silent(2.05, 2.0) == (0,)
    times[3] = None  # transducer 3 never read
    a, b = EchoMemory(poses), EchoMemory(poses, compiled=True)
    for m in (a, b):
        m.update(1.7, (0.0, 0.0, 0.0), (0.0, 0.0), [1.0] * 16, times)
    assert a.silent(1.7, 2.0) == b.silent(1.7, 2.0) == (3,)
    assert EchoMemory((), compiled=True).silent(5.0, 1.0) == EchoMemory(()).silent(5.0, 1.0) == ()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(v0=st.floats(-0.5, 0.5), w0=st.floats(-1.7, 1.7),
       prev=st.lists(st.tuples(st.floats(-0.5, 0.5), st.floats(-1.7, 1.7)), min_size=0,
                     max_size=4),
       latency=st.floats(0.05, 0.45))
def test_compiled_phase_a_is_the_python_phase_a_bit_for_bit(v0, w0, prev, latency):
    p = dataclasses.replace(P, latency_s=latency)
    want = committed(v0, w0, prev, FP, p)
    xs, ys, ths, infl, v, w = compiled._committed(
        v0, w0, np.array(prev, dtype=float).reshape(-1, 2), _packed(p), FP.r_max)
    for name, arr in zip(("x", "y", "th"), (xs, ys, ths), strict=True):
        assert np.array_equal(arr, getattr(want, name)), name
    assert infl == want.infl
    assert (xs[-1], ys[-1], ths[-1], v, w) == want.end


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fv=st.floats(-0.5, 0.5), fw=st.floats(-1.7, 1.7), lv=st.floats(-0.5, 0.5),
       lw=st.floats(-1.7, 1.7), yv=st.floats(1e-3, 1e4), yw=st.floats(1e-3, 1e4),
       smooth=st.sampled_from([0.0, 0.1]), reverse=st.booleans())
def test_compiled_candidate_order_is_the_numpy_order(fv, fw, lv, lw, yv, yw, smooth, reverse):
    from navfusion.safety.admissible import _SCALES, plan, replacement_cost

    p = dataclasses.replace(P, smooth=smooth, allow_reverse=reverse)
    vf = min(max(fv, -p.v_max if reverse else 0.0), p.v_max)
    wf = min(max(fw, -p.w_max), p.w_max)
    rest = candidates(fv, fw, p, p.v_max, p.w_max)[1:]
    cost = replacement_cost(rest, (vf, wf), (lv, lw), yv, yw, p)
    want = rest[np.argsort(cost, kind="stable")][: p.max_eval - 1]
    pl = plan(p)
    got = compiled.ordered_candidates(vf, wf, -p.v_max if reverse else 0.0, p.v_max, p.w_max,
                                      pl.unit_v, pl.unit_w, _SCALES, lv, lw, yv, yw, p.smooth,
                                      p.max_eval - 1)
    assert np.array_equal(got, want)


def test_compiled_guard_records_are_the_numpy_guards():
    """Two guards, numpy and compiled, fed the same 150 cycles of a robot weaving past walls:
    the same record every cycle (command, clearance sign, binding echo, flags, echoes)."""
    from sf_helpers import state

    from navfusion import preset
    from navfusion.safety.guard import SafetyGuard

    spec = preset("default")
    params = model_params("p2dx")
    ga, gb = SafetyGuard(spec, params, compiled=False), SafetyGuard(spec, params, compiled=True)
    rng = np.random.default_rng(7)
    x = y = th = 0.0
    for k in range(150):
        t = 0.1 * k
        v, w = 0.3, 0.6 * math.sin(0.2 * k)
        th += w * 0.1
        x += v * 0.1 * math.cos(th)
        y += v * 0.1 * math.sin(th)
        ranges = rng.uniform(0.3, 2.0, 16)
        st_ = state(x=x, y=y, theta=th, v=v, w=w, t=t, ranges=ranges, new=range(16))
        fused = (0.45, 0.8 * math.sin(0.3 * k))
        ra = ga.filter(st_, fused, (50.0, 20.0), (v, w))
        rb = gb.filter(st_, fused, (50.0, 20.0), (v, w))
        assert (rb.cmd, rb.admissible, rb.flags, rb.echoes, rb.evaluated) == (
            ra.cmd, ra.admissible, ra.flags, ra.echoes, ra.evaluated)
        assert rb.binding == ra.binding
        assert (rb.clearance_m >= 0.05) == (ra.clearance_m >= 0.05)
    assert ga.interventions > 0  # the search ran
    assert ga.interventions == gb.interventions


@settings(max_examples=80, deadline=None)
@given(xs=st.lists(st.sampled_from([0.0, 0.1, 0.5, 1.0, 2.0, math.inf, -1.5]) | st.floats(
    -10.0, 10.0), min_size=1, max_size=200), k=st.integers(0, 199))
def test_the_kernels_sorts_are_numpys(xs, k):
    """The hand-written sorts (numba's np.sort family is slow to compile): a stable argsort in
    numpy's stable order (ties included) and the k-th smallest value."""
    a = np.array(xs)
    assert np.array_equal(compiled.argsort_stable(a), np.argsort(a, kind="stable"))
    k = min(k, len(a) - 1)
    assert compiled.kth_smallest(a, k) == np.sort(a)[k]


def test_a_compiled_guard_loads_its_kernels_when_built_not_in_the_first_cycle():
    """The guard calls each kernel once when built, with the real calls' types: the control
    loop's cycles then use the loaded code (no new specialisation, no load: a real-time loop
    would drop SIPs for the ~1 s it takes)."""
    from sf_helpers import state

    from navfusion import preset
    from navfusion.safety import compiled_echoes
    from navfusion.safety.guard import SafetyGuard

    g = SafetyGuard(preset("default"), model_params("p2dx"), compiled=True)
    kernels = (compiled.admit_all, compiled_echoes.update)
    loaded = [list(k.signatures) for k in kernels]
    assert all(loaded)
    for k in range(5):
        st_ = state(x=0.04 * k, t=0.1 * k, v=0.4, ranges=[0.6 + 0.1 * i for i in range(16)],
                    new=range(16))
        g.filter(st_, (0.4, 0.3), (50.0, 20.0), (0.4, 0.0))
    assert [list(k.signatures) for k in kernels] == loaded


def _hold_ramps(v1, w1, cands, p):
    pl = plan(p)
    n = pl.tb.shape[1] + pl.uc.shape[1] - 1
    out = []
    for cv, cw in cands:
        v, w, t = np.empty(n), np.empty(n), np.empty(n)
        compiled._row_hold(v1, w1, cv, cw, pl.tb[0], _packed(p), v, w, t)
        nb = pl.tb.shape[1]
        out.append((tuple(v[:nb].tolist()), tuple(w[:nb].tolist())))
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(v0=st.floats(-0.5, 0.5), w0=st.floats(-1.7, 1.7), pv=st.floats(-0.5, 0.5),
       pw=st.floats(-1.7, 1.7), fv=st.floats(-0.5, 0.5), fw=st.floats(-1.7, 1.7))
def test_candidates_with_the_same_hold_ramps_have_the_same_sweep(v0, w0, pv, pw, fv, fw):
    """What lets the search skip a candidate: its sweep is a function of its hold ramps (and
    the ramps saturate, so most of the grid shares a few)."""
    p = dataclasses.replace(P, allow_reverse=True)
    a = committed(v0, w0, [(pv, pw)], FP, p)
    cands = candidates(fv, fw, p, p.v_max, p.w_max)
    x1, y1, th1, v1, w1 = a.end
    pl = plan(p)
    rows = compiled._sweep(v1, w1, th1, x1, y1, cands, pl.tb[0], pl.uc[0], _packed(p), FP.r_max)
    first: dict = {}
    for c, key in enumerate(_hold_ramps(v1, w1, cands, p)):
        c0 = first.setdefault(key, c)
        for arr in rows:
            assert np.array_equal(arr[c], arr[c0])
    assert len(first) < len(cands) / 2  # the grid's targets share a few ramps


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_walls=st.integers(1, 6), gap=st.floats(0.2, 0.5),
       v0=st.floats(0.0, 0.5), w0=st.floats(-1.0, 1.0), fv=st.floats(0.0, 0.5),
       fw=st.floats(-1.7, 1.7), slack=st.floats(0.0, 0.08))
def test_the_search_skipping_refused_sweeps_picks_the_first_admissible_candidate(
        seed, n_walls, gap, v0, w0, fv, fw, slack):
    """The search (refuters, skipped sweeps, early ends) answers as testing every candidate's
    whole sweep against every point, and skips candidates only when the fused command is
    refused or an earlier one was."""
    xy = _cloud(seed, n_walls, gap)
    thr = np.full(len(xy), P.margin_m + slack)
    a = committed(v0, w0, [(v0, w0)], FP, P)
    x1, y1, th1, v1, w1 = a.end
    pl = plan(P)
    prm = _packed(P)
    rest = candidates(fv, fw, P, P.v_max, P.w_max)[1:][: P.max_eval - 1]
    fused = np.array([[fv, fw]])
    work = np.zeros(len(compiled.WORK_FIELDS), dtype=np.int64)
    fx = compiled._sweep(v1, w1, th1, x1, y1, fused, pl.tb[0], pl.uc[0], prm, FP.r_max)
    edges = _edge_array(FP)
    order = np.arange(len(xy))
    f_ok = compiled.test_dense(*fx, xy, thr, order, edges, FP.symmetric, FP.r_max,
                               FP.h_ratio, work)[0][0]
    if f_ok:
        return  # the search runs only for a refused fused command
    got, _ = compiled._search(v1, w1, th1, x1, y1, rest, fv, fw, pl.tb[0], pl.uc[0], prm, xy,
                              thr, order, edges, FP.symmetric, FP.r_max, FP.h_ratio, work)
    rows = compiled._sweep(v1, w1, th1, x1, y1, rest, pl.tb[0], pl.uc[0], prm, FP.r_max)
    ok = compiled.test_dense(*rows, xy, thr, order, edges, FP.symmetric, FP.r_max,
                             FP.h_ratio, work)[0]
    want = int(ok.argmax()) if ok.any() else -1
    assert got == want
    same, swept = work[compiled.W_SAME], work[compiled.W_SWEPT]
    assert same + swept == (want + 1 if want >= 0 else len(rest))
    event("skipped some" if same else "skipped none")


def test_a_heading_is_reused_only_when_it_is_the_same_double():
    assert compiled._same(0.25, 0.25)
    assert not compiled._same(0.25, np.nextafter(0.25, 1.0))
    assert not compiled._same(0.0, -0.0)  # their sines differ in sign
    assert compiled._same(-0.0, -0.0)
    assert not compiled._same(math.nan, math.nan)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_walls=st.integers(1, 6), gap=st.floats(0.1, 0.5),
       v0=st.floats(0.0, 0.5), w0=st.floats(-1.0, 1.0), fv=st.floats(-0.5, 0.5),
       fw=st.floats(-1.7, 1.7), slack=st.floats(0.0, 0.08), shuffle=st.booleans())
def test_the_dense_test_skipping_poses_gives_every_poses_answer(seed, n_walls, gap, v0, w0, fv,
                                                                  fw, slack, shuffle):
    """test_dense (points in any order, poses skipped where they cannot matter) gives the
    admissibility, clearance and worst point (the lowest index among equals) of testing
    every pose of every near point in index order."""
    xy = _cloud(seed, n_walls, gap)
    rng = np.random.default_rng(seed)
    thr = P.margin_m + rng.uniform(0.0, slack, len(xy))
    a = committed(v0, w0, [(v0, w0)], FP, P)
    x1, y1, th1, v1, w1 = a.end
    pl = plan(P)
    cands = candidates(fv, fw, dataclasses.replace(P, allow_reverse=True), P.v_max,
                       P.w_max)[:12]
    x, y, co, si, infl = compiled._sweep(v1, w1, th1, x1, y1, cands, pl.tb[0], pl.uc[0],
                                         _packed(P), FP.r_max)
    edges = _edge_array(FP)
    order = rng.permutation(len(xy)) if shuffle else compiled._by_rings(xy, 1.5)
    work = np.zeros(len(compiled.WORK_FIELDS), dtype=np.int64)
    ok, clear, worst = compiled.test_dense(x, y, co, si, infl, xy, thr, order, edges,
                                           FP.symmetric, FP.r_max, FP.h_ratio, work)
    for c in range(len(cands)):
        mx, my, base = compiled._bound(x, y, c, FP.r_max)
        want_ok, want_clear, want_worst = True, math.inf, -1
        for j in range(len(xy)):
            if not compiled._near(xy[j, 0], xy[j, 1], base, thr[j], infl[c], mx, my,
                                  FP.h_ratio):
                continue
            m, refused, _ = compiled._point(xy[j, 0], xy[j, 1], thr[j] + infl[c], x, y, co,
                                            si, c, edges, FP.symmetric, math.inf)
            if m < want_clear:
                want_clear, want_worst = m, j
            want_ok = want_ok and not refused
        assert (ok[c], clear[c], worst[c]) == (want_ok, want_clear, want_worst)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_walls=st.integers(1, 6), gap=st.floats(0.1, 0.5),
       v0=st.floats(-0.5, 0.5), w0=st.floats(-1.7, 1.7), slack=st.floats(0.0, 0.08))
def test_the_committed_clearance_is_the_dense_tests_within_the_margin(seed, n_walls, gap, v0,
                                                                       w0, slack):
    """Phase A's clearance: the number every pose gives where it is below 0 (the committed
    flag), >= 0 where that is."""
    xy = _cloud(seed, n_walls, gap)
    rng = np.random.default_rng(seed)
    thr = P.margin_m + rng.uniform(0.0, slack, len(xy))
    a = committed(v0, w0, [(v0, w0)], FP, P)
    k = len(a.x)
    x, y = a.x.reshape(1, k), a.y.reshape(1, k)
    co, si = np.cos(a.th).reshape(1, k), np.sin(a.th).reshape(1, k)
    edges = _edge_array(FP)
    order = compiled._by_rings(xy, 1.5)
    work = np.zeros(len(compiled.WORK_FIELDS), dtype=np.int64)
    want = compiled.test_dense(x, y, co, si, np.array([a.infl]), xy, thr, order, edges,
                               FP.symmetric, FP.r_max, FP.h_ratio, work)[1][0]
    got = compiled.committed_clearance(x, y, co, si, a.infl, xy, thr, order, edges,
                                       FP.symmetric, FP.r_max, FP.h_ratio, work)
    assert got == want if want < 0.0 else got >= 0.0
    event("within the margin" if want < 0.0 else "clear")
