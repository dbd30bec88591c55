"""The filter's fast paths change its cost, never its answer.

Refuting candidates at a few of the checked poses first (the probe and each batch of the
search) is sound: a candidate refused there is refused at every pose. And with a memory-sized
echo cloud (hundreds of points, so every probe stage runs) :func:`admit` sends the command the
brute-force search over every (candidate, pose, point) sends.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from test_admissible import _admit_reference

from navfusion.safety.admissible import (
    PROBE_POSES,
    FilterParams,
    _at_poses,
    admit,
    candidates,
    committed,
    evaluate,
    evaluate_reference,
    sweep,
)
from p2dx.footprint import footprint
from p2dx.params import model_params

FP = footprint(model_params("p2dx"))
P = FilterParams()


def _cloud(seed: int, n_walls: int, gap: float) -> np.ndarray:
    """Echo points on a few walls around the robot, 4 cm apart (as the memory's grid)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_walls):
        d = rng.uniform(gap, gap + 0.4)
        a = rng.uniform(-math.pi, math.pi)
        u = np.arange(-1.0, 1.0, 0.04)
        out.append(np.stack([d * math.cos(a) - u * math.sin(a),
                             d * math.sin(a) + u * math.cos(a)], axis=1))
    return np.concatenate(out)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_walls=st.integers(1, 6), gap=st.floats(0.3, 0.6),
       v0=st.floats(0.0, 0.5), w0=st.floats(-1.5, 1.5), slack=st.floats(0.0, 0.08))
def test_refusal_at_a_few_poses_is_a_refusal_at_all(seed, n_walls, gap, v0, w0, slack):
    xy = _cloud(seed, n_walls, gap)
    thr = np.full(len(xy), P.margin_m + slack)
    a = committed(v0, w0, [(v0, w0)], FP, P)
    sw = sweep(a, candidates(v0, w0, P, P.v_max, P.w_max), FP, P)
    ok_few, _, _ = evaluate(_at_poses(sw, PROBE_POSES), FP, xy, thr, worst=False)
    ok_all, _ = evaluate_reference(sw, FP, xy, thr)
    assert not np.any(ok_all & ~ok_few)  # admitted at every pose => admitted at the few
    event(f"refused at the few poses: {int((~ok_few).sum())}, at all: {int((~ok_all).sum())}")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_walls=st.integers(2, 6), gap=st.floats(0.3, 0.5),
       v0=st.floats(0.2, 0.5), w0=st.floats(-0.5, 0.5), fv=st.floats(0.3, 0.5),
       fw=st.floats(-1.7, 1.7), yv=st.floats(0.1, 1e3), yw=st.floats(0.1, 1e3),
       slack=st.floats(0.0, 0.08))
def test_admit_with_a_memory_sized_cloud_sends_what_brute_force_sends(
    seed, n_walls, gap, v0, w0, fv, fw, yv, yw, slack
):
    xy = _cloud(seed, n_walls, gap)
    assert len(xy) > P.probe  # the probe stages run
    sl = np.full(len(xy), slack)
    v = admit((fv, fw), (yv, yw), (v0, w0), [(v0, w0)], xy, sl, FP, P)
    want, ok = _admit_reference((fv, fw), (yv, yw), (v0, w0), [(v0, w0)], xy, sl, P,
                                P.v_max, P.w_max)
    event("fused admitted" if v.fused_ok else "replaced" if v.admissible else "none")
    assert (v.v, v.w) == want
    assert v.admissible == ok
