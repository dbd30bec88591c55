"""A mission's ``limits:`` keys override its fusion preset's hard limits (the escape's keys
and ``allow_reverse`` among them: on in ``default``, off in ``seed``, docs/safety.md)."""

from __future__ import annotations

import pytest

from navfusion.mission_loader import MissionError, mission_from_doc
from p2dx.yamlsource import load_yaml_text

BASE = "mission: m\nrobot: {port: mock}\ngoal: {x: 1, y: 0}\n"


def _load(text: str, **kw):
    return mission_from_doc(load_yaml_text(BASE + text, "m.yaml"), **kw)


def test_the_default_preset_reverses_and_escapes_the_seed_does_not():
    d = _load("")
    assert d.fusion.limits.allow_reverse is True
    assert d.fusion.limits.recovery is True
    s = _load("fusion: {preset: seed}\n")
    assert s.fusion.limits.allow_reverse is False
    assert s.fusion.limits.recovery is False
    assert s.limits.hard is s.fusion.limits  # one object, as before


def test_mission_limits_override_the_presets_key_by_key():
    m = _load("limits: {allow_reverse: false, recovery_after: 5, recovery_backoff: 0.5,"
              " recovery_speed: 0.1, max_speed: 0.4}\n")
    lim = m.fusion.limits
    assert (lim.allow_reverse, lim.recovery) == (False, True)
    assert (lim.recovery_after_s, lim.recovery_backoff_m, lim.recovery_speed_m_s) == \
        (5.0, 0.5, 0.1)
    assert lim.max_speed_m_s == pytest.approx(0.4)
    seed = _load("limits: {recovery: true}\nfusion: {preset: seed}\n")
    assert (seed.fusion.limits.recovery, seed.fusion.limits.allow_reverse) == (True, False)


def test_a_command_line_preset_brings_its_own_limits_under_the_files_keys():
    m = _load("limits: {recovery_after: 4}\n", preset="seed")
    assert m.fusion.limits.allow_reverse is False
    assert m.fusion.limits.recovery_after_s == 4.0


@pytest.mark.parametrize(("line", "msg"), [
    ("limits: {recovery: 1}", "limits.recovery must be true or false"),
    ("limits: {recovery_speed: 0}", "limits.recovery_speed"),
    ("limits: {recovery_backoff: 9}", "limits.recovery_backoff"),
])
def test_bad_escape_keys_name_the_file_and_line(line, msg):
    with pytest.raises(MissionError) as e:
        _load(line + "\n")
    text = str(e.value)
    assert "m.yaml:4" in text
    assert msg in text
