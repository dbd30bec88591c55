"""The filter against its previous implementation (tests/safety/legacy_admissible.py).

The refuter search (points that refused one candidate refute the rest first; the refused fused
sweep's nearest points join the probe), phase A tested with the fused command and the compiled
kernels change which (candidate, pose, point) triples are computed and in which order, never
the test each one is: on random echo sets and commands the command sent, its admissibility and
the binding echo are the legacy filter's (tolerance: none). The clearance reported for an
admitted command may only be more exact (the least over the points neither culls).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from legacy_admissible import FilterParams as LegacyParams
from legacy_admissible import admit as legacy_admit
from test_filter_fast_paths import _cloud

from navfusion.safety import compiled
from navfusion.safety.admissible import FilterParams, admit
from p2dx.footprint import footprint
from p2dx.params import model_params

FP = footprint(model_params("p2dx"))
P = FilterParams()
KERNELS = [False] + ([True] if compiled.AVAILABLE else [])


def _scattered(rng: np.random.Generator, n: int) -> np.ndarray:
    r = rng.uniform(0.3, 2.4, n)
    a = rng.uniform(-math.pi, math.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


@pytest.mark.parametrize("use_compiled", KERNELS)
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 100_000), n_walls=st.integers(0, 6), n_free=st.integers(0, 120),
       gap=st.floats(0.25, 0.7), v0=st.floats(0.0, 0.5), w0=st.floats(-1.2, 1.2),
       pv=st.floats(0.0, 0.5), pw=st.floats(-1.2, 1.2), fv=st.floats(0.0, 0.5),
       fw=st.floats(-1.7, 1.7), yv=st.floats(0.01, 1e3), yw=st.floats(0.01, 1e3),
       slack=st.floats(0.0, 0.1), latency=st.floats(0.1, 0.35),
       caps=st.sampled_from([(None, None), (0.15, 0.46)]))
def test_verdicts_are_the_legacy_filters(use_compiled, seed, n_walls, n_free, gap, v0, w0, pv,
                                         pw, fv, fw, yv, yw, slack, latency, caps):
    rng = np.random.default_rng(seed)
    parts = [_cloud(seed, n_walls, gap)] if n_walls else []
    parts.append(_scattered(rng, n_free))
    xy = np.concatenate(parts)
    sl = rng.uniform(0.0, slack, len(xy))
    p = FilterParams(latency_s=latency, compiled=use_compiled)
    q = LegacyParams(latency_s=latency)
    prev = [(pv, pw), (v0, w0)]
    got = admit((fv, fw), (yv, yw), (v0, w0), prev, xy, sl, FP, p, *caps)
    want = legacy_admit((fv, fw), (yv, yw), (v0, w0), prev, xy, sl, FP, q, *caps)
    event("fused admitted" if want.fused_ok else "replaced" if want.admissible else "none")
    # never admits what the legacy refuses, never refuses what it admits: the same command
    assert (got.v, got.w) == (want.v, want.w)
    assert (got.admissible, got.fused_ok) == (want.admissible, want.fused_ok)
    assert got.binding == want.binding
    assert got.evaluated == want.evaluated
    if want.binding is not None:
        assert got.binding_clearance_m == pytest.approx(want.binding_clearance_m, abs=1e-12)
    # an admitted command's clearance is the least over the points not culled (each culls
    # by its own exact bound, so the figures may differ), but whether it keeps the margin is
    # the same: a point nearer than that is never culled
    assert (got.clearance_m >= P.margin_m) == (want.clearance_m >= P.margin_m)
    assert (got.committed_clearance_m < p.margin_m) == (want.committed_clearance_m < q.margin_m)


def test_legacy_reference_is_the_old_module_not_the_new_one():
    assert LegacyParams is not FilterParams
    assert not hasattr(LegacyParams(), "compiled")
    assert dataclasses.fields(LegacyParams)  # a dataclass of its own
