"""Validation of a :class:`~navfusion.spec.FusionSpec` against the registries and field tables.

:func:`validate_spec` returns :class:`Problem` s: the path of the value in the mission-file
format (docs/missions.md) and a message that states values and ranges in that key's own unit
(deg/s for ``*_deg`` keys), so a loader maps each one straight to ``file:line``. It sits above
the registries (:data:`navfusion.controllers.CONTROLLERS`, :data:`navfusion.laws.LAWS`,
:data:`navfusion.fusers.METHODS`), which sit above the plain types of :mod:`navfusion.spec`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

from navfusion.controllers import CONTROLLERS
from navfusion.fields import check_number, closest, describe, problem_text
from navfusion.fusers import METHODS
from navfusion.laws import LAWS
from navfusion.spec import (
    CHANNEL_MODES,
    FUSION_FIELDS,
    LIMIT_FIELDS,
    PRIOR_KINDS,
    SPEC_ONLY_FIELDS,
    Field,
    FusionSpec,
    resolved,
)


class Problem(NamedTuple):
    """What :func:`validate_spec` finds wrong: ``path`` of the value in the mission-file format
    (e.g. ``("fusion", "controllers", "avoid", "covariance", "activation")``) and ``message``
    (no location prefix; ``str()`` adds the dotted path)."""

    path: tuple[Any, ...]
    message: str

    def __str__(self) -> str:
        return problem_text(self.path, self.message)


_CONTROLLER_KEYS = ("enabled", "priority", "weight", "strength", "covariance")
"""Keys of a controller entry that are not gains (for "did you mean" hints on typos)."""


def _unknown(
    what: str, name: Any, known: Sequence[str], label: str = "known", of: str = "",
    hint_from: Sequence[str] = (),
) -> str:
    listed = ", ".join(known) or "(none)"
    hint = closest(name, [*known, *hint_from])
    return f"unknown {what} {name!r}{of}{hint} ({label}: {listed})"


def validate_spec(spec: FusionSpec) -> list[Problem]:
    """Check ``spec`` against the registries and field tables; return every :class:`Problem`
    (empty = valid). Disabled controllers are checked too, except for availability."""
    out: list[Problem] = []

    def bad(path: tuple[Any, ...], message: str | None) -> None:
        if message:
            out.append(Problem(path, message))

    def fields(obj: Any, table: tuple[Field, ...], section: str) -> None:
        for f in table:
            bad((section, f.key), f.check(f.from_attr(getattr(obj, f.attr))))

    for key, value, known, what in (
        ("method", spec.method, list(METHODS), "fusion method"),
        ("prior", spec.prior, PRIOR_KINDS, "prior"),
        ("channels", spec.channels, CHANNEL_MODES, "channel mode"),
    ):
        if value not in known:
            bad(("fusion", key), _unknown(what, value, known))
    fields(spec, FUSION_FIELDS + SPEC_ONLY_FIELDS, "fusion")

    seen: set[Any] = set()
    n_enabled = 0
    for c in spec.controllers:
        where = ("fusion", "controllers", c.name)
        info = CONTROLLERS.get(c.name)
        if info is None:
            bad(where, _unknown("controller", c.name, list(CONTROLLERS)))
            continue
        if c.name in seen:
            bad(where, "controller listed twice")
        seen.add(c.name)
        if not isinstance(c.enabled, bool):
            bad((*where, "enabled"), f"must be true or false, got {describe(c.enabled)}")
        elif c.enabled:
            n_enabled += 1
            if not info.available:
                bad(where, info.unavailable_reason)
                continue
        gains = {g.name: g for g in info.gains}
        for k, v in c.gains.items():
            g = gains.get(k)
            bad((*where, k), g.check(v) if g else _unknown(
                "gain", k, list(gains), "gains", f" of controller {c.name!r}", _CONTROLLER_KEYS
            ))
        cov = (*where, "covariance")
        law = LAWS.get(c.law.name) if isinstance(c.law.name, str) else None
        if law is None:
            bad((*cov, "law"), _unknown("covariance law", c.law.name, list(LAWS)))
        elif law.name not in info.allowed_laws:
            bad((*cov, "law"), f"law {law.name!r} does not apply to controller {c.name!r}; "
                f"allowed: {', '.join(info.allowed_laws)}")
        else:
            known = {p.name: p for p in law.params}
            n_before = len(out)
            for k, v in c.law.params.items():
                p = known.get(k)
                bad((*cov, k), p.check(v) if p else _unknown(
                    "parameter", k, list(known), "parameters", f" of law {law.name!r}"
                ))
            for k in c.law.data:
                if k not in law.data_keys:
                    bad((*cov, k), _unknown("parameter", k, list(known), "parameters",
                                            f" of law {law.name!r}"))
            if law.check_data is not None and c.law.data:
                for sub, message in law.check_data(c.law.data):
                    bad((*cov, *sub), message)
            if law.check is not None and len(out) == n_before:
                found = law.check(resolved(law.params, c.law.params))
                if found is not None:
                    bad((*cov, found[0]), found[1])
        bad((*where, "weight"), check_number(c.weight, "", 0.0, 1e6))
        bad((*where, "strength"), check_number(c.strength, "", 0.0, 1.0))
        if c.priority is not None:
            bad((*where, "priority"), check_number(c.priority, "", -math.inf, math.inf,
                                                    integer=True))
    if not spec.controllers:
        bad(("fusion", "controllers"), "no controller given")
    elif n_enabled == 0:
        bad(("fusion", "controllers"), "no controller is enabled")

    lim = spec.limits
    n_before = len(out)
    fields(lim, LIMIT_FIELDS, "limits")
    distances_ok = not any(p.path[1].endswith("_distance") for p in out[n_before:])
    if distances_ok and lim.slow_distance_m <= lim.stop_distance_m:
        bad(("limits", "slow_distance"), f"{lim.slow_distance_m:g} m must be above "
            f"stop_distance {lim.stop_distance_m:g} m")
    return out


def check_spec(spec: FusionSpec) -> FusionSpec:
    """Return ``spec`` if valid, else raise ValueError listing every problem (one per line)."""
    problems = validate_spec(spec)
    if problems:
        raise ValueError("invalid fusion spec:\n" + "\n".join(map(str, problems)))
    return spec
