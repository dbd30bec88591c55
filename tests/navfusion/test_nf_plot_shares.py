"""navfusion.plot.command_shares: what the plot's share panels show is how the command was
actually formed, re-checked against the loop's own records for every fusion method."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from navfusion import build_loop, preset
from navfusion.config import FUSION_METHODS
from navfusion.controllers import CONTROLLERS
from navfusion.plot import PRIOR, command_shares, log_priorities
from p2dx.params import model_params
from tests.navfusion.nf_helpers import World, run_closed_loop

P = model_params("p2dx")
# a corridor (the corridor controller speaks) opening into a room with a disc (avoid speaks)
WORLD = World(
    segments=[((-1, 1.6), (6, 1.6)), ((-1, -1.6), (6, -1.6)), ((6, 1.6), (6, 4.0)),
              ((6, -1.6), (6, -4.0)), ((6, 4.0), (14, 4.0)), ((6, -4.0), (14, -4.0))],
    circles=[((9.0, 0.3), 0.5)],
)
PRIOS = {n: CONTROLLERS[n].default_priority for n in ("goal", "avoid", "corridor")}


def _records(method: str, steps: int = 250) -> list[dict]:
    # the paper's three controllers (the planner, when it plans, outranks the goal in switching)
    three = tuple(c for c in preset("default").controllers if c.name in PRIOS)
    loop = build_loop(dataclasses.replace(preset("default"), method=method, controllers=three),
                      P, (12.0, 0.0), 0.2)
    _, recs = run_closed_loop(loop, WORLD, start=(0.0, 0.2, 0.1), steps=steps)
    return [json.loads(json.dumps(r.to_json())) for r in recs]


def _recombine(rec: dict, shares: dict[str, float], ch: int) -> float:
    u = sum(shares[n] * c["u"][ch] for n, c in rec["controllers"].items())
    if PRIOR in shares:
        u += shares[PRIOR] * rec["fused"]["prior"]["u"][ch]
    return u


@pytest.mark.parametrize("method", FUSION_METHODS)
def test_shares_sum_to_one_and_recombine_into_the_command(method):
    recs = _records(method)
    spoke = {n: 0 for n in PRIOS}
    for rec in recs:
        for ch in (0, 1):
            sh = command_shares(rec, ch, priorities=PRIOS)
            assert (PRIOR in sh) == (method in ("dif", "kf"))
            assert all(0.0 <= x <= 1.0 + 1e-12 for x in sh.values())
            informed = any(c["info"][ch] > 0.0 for c in rec["controllers"].values())
            if not informed:
                assert sum(sh.values()) == 0.0
                continue
            assert sum(sh.values()) == pytest.approx(1.0, abs=1e-9)
            # sum(share * u) is the fused command: the panel shows what made it
            assert _recombine(rec, sh, ch) == pytest.approx(rec["fused"]["u"][ch], abs=1e-9)
            for n, x in sh.items():
                if n in spoke and x > 0.05:
                    spoke[n] += 1
    assert all(spoke.values()), spoke  # the scenario exercises every controller


@pytest.mark.parametrize("method", ["dif", "kf"])
def test_the_prior_holds_a_large_share_in_steady_state(method):
    """What the old panel hid: in steady state the prior carries ~half the information."""
    recs = _records(method)
    prior_w = [command_shares(r, 1)[PRIOR] for r in recs[20:]]
    assert 0.3 < sum(prior_w) / len(prior_w) < 0.8


def test_switching_shows_a_single_winner_whose_command_was_sent():
    recs = _records("switching")
    winners = set()
    for rec in recs:
        for ch in (0, 1):
            sh = command_shares(rec, ch, priorities=PRIOS)
            won = [n for n, x in sh.items() if x > 0.0]
            if not won:
                continue
            assert len(won) == 1
            assert sh[won[0]] == 1.0
            assert rec["controllers"][won[0]]["u"][ch] == rec["fused"]["u"][ch]
            winners.add(won[0])
    assert {"avoid", "goal"} <= winners  # not always the same controller


def test_priority_weights_follow_the_logged_strengths():
    """One level at strength < 1 shares the rest with a lower level, in the resolver's ratio."""
    rec = {
        "fused": {"method": "priority", "u": [0.0, 0.0]},
        "controllers": {
            "goal": {"u": [0.4, 0.2], "info": [400.0, 11.1], "strength": [0.5, 0.5]},
            "avoid": {"u": [0.1, -0.6], "info": [100.0, 3.0], "strength": [0.25, 0.25]},
            "corridor": {"u": [0.4, 0.0], "info": [25.0, 0.0], "strength": [0.06, 0.0]},
        },
    }
    sh = command_shares(rec, 1, priorities=PRIOS)
    # avoid (priority 3) takes 0.25, corridor has no opinion on omega, goal adds 0.5: 1/3, 2/3
    assert sh == pytest.approx({"goal": 2.0 / 3.0, "avoid": 1.0 / 3.0, "corridor": 0.0})
    sh_v = command_shares(rec, 0, priorities=PRIOS)
    assert sh_v["corridor"] == pytest.approx(0.06 / 0.81)  # 0.25 + 0.06 + 0.5 used


def test_log_priorities_from_the_header_with_registry_defaults():
    header = {"fusion": {"controllers": {"goal": {"priority": 5}, "avoid": {}, "corridor": {}}}}
    assert log_priorities(header) == {"goal": 5, "avoid": 3, "corridor": 2}
    assert log_priorities({}) == {}


def test_records_without_prior_or_strength_still_share():
    """An old or hand-made record: no prior in dif counts as 0, no strength in priority as 1."""
    rec = {"fused": {"method": "dif"},
           "controllers": {"goal": {"u": [0.3, 0.1], "info": [1.0, 3.0]},
                           "avoid": {"u": [0.1, 0.5], "info": [3.0, None]}}}
    assert command_shares(rec, 0) == {"goal": 0.25, "avoid": 0.75, PRIOR: 0.0}
    assert command_shares(rec, 1) == {"goal": 1.0, "avoid": 0.0, PRIOR: 0.0}
    rec["fused"]["method"] = "priority"
    assert command_shares(rec, 0, priorities=PRIOS) == {"goal": 0.0, "avoid": 1.0}
    assert math.isclose(sum(command_shares(rec, 1, method="average").values()), 1.0)
