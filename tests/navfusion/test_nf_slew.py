"""The slew bound of the information filter (navfusion/fusers.py, ``slew_w_rad_s2``): the fused
omega moves at most slew x dt per cycle from the last command sent, in both channel modes, for
dif and kf; without the prior or without a bound a step passes as the filter gives it."""

from __future__ import annotations

import math

import pytest

from navfusion.controllers.base import Proposal
from navfusion.fusers import METHODS
from navfusion.spec import FusionSpec

STEP = Proposal(0.3, 1.0, 100.0, 100.0, None)  # a loud controller asks a full turn at once


def _fuser(method="dif", **kw):
    return METHODS[method].build(FusionSpec(method=method, **kw), ())


@pytest.mark.parametrize("method", ["dif", "kf"])
@pytest.mark.parametrize("channels", ["independent", "joint"])
def test_a_step_in_omega_becomes_a_ramp_at_the_slew(method, channels):
    f = _fuser(method, channels=channels, slew_w_rad_s2=0.5)
    ws = []
    for _ in range(30):
        rec, _ = f.fuse([STEP], 0.1)
        ws.append(rec.u[1])
        f.sent(rec.u)
    steps = [b - a for a, b in zip([0.0, *ws], ws, strict=False)]
    assert max(steps) == pytest.approx(0.05)  # 0.5 rad/s^2 x 0.1 s
    assert ws[9] == pytest.approx(0.5)  # still on the ramp after 1 s
    assert ws[-1] == pytest.approx(1.0, abs=1e-3)  # and then where the controller asks
    assert rec.u[0] > 0.2  # v is not held back


def test_the_bound_counts_from_the_command_sent_not_the_one_fused():
    f = _fuser(slew_w_rad_s2=0.5)
    rec, _ = f.fuse([STEP], 0.1)
    f.sent((0.0, -0.4))  # e.g. the safety filter turned the other way
    rec, _ = f.fuse([STEP], 0.1)
    assert rec.u[1] == pytest.approx(-0.35)


def test_without_a_bound_or_without_the_prior_the_step_passes():
    free, _ = _fuser().fuse([STEP], 0.1)
    assert free.u[1] > 0.3
    seed, _ = _fuser(prior="none", slew_w_rad_s2=0.5).fuse([STEP], 0.1)
    assert seed.u[1] == pytest.approx(1.0)


def test_no_opinion_on_omega_still_means_zero_at_once():
    f = _fuser(slew_w_rad_s2=0.5)
    f.sent((0.3, 0.8))
    rec, _ = f.fuse([Proposal(0.3, 0.0, 100.0, 0.0, None)], 0.1)
    assert rec.u[1] == 0.0
    assert math.isfinite(rec.info[0])
