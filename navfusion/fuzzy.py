"""A small zero-order Sugeno fuzzy engine for the ``fuzzy`` covariance law (docs/fusion.md §4.3).

Data, never code: a rule base is plain YAML data (lists and mappings) parsed and checked here;
nothing in it is executed. Pure functions, no I/O.

* **Terms** (membership functions): trapezoids ``[a, b, c, d]`` (a <= b <= c <= d, in the input's
  unit): 0 outside (a, d), 1 on [b, c], linear between; ``-.inf`` / ``.inf`` make shoulders
  (``[-.inf, -.inf, 0.5, 1.0]`` is 1 up to 0.5 and 0 from 1.0 on). A triangle is b == c.
* **Rules**: ``{if: {INPUT: TERM, ...}, then: {v: S, w: S}, weight: W}``. ``TERM`` may be a
  list of terms (their OR: the largest membership); the clauses of ``if`` are ANDed (the
  smallest). ``then`` gives each output channel (``v``, ``w``) a constant S >= 0: the scale on
  the law's base information (1 = as confident as the base, 0 = no opinion). ``weight``
  (default 1, in [0, 1]) scales the rule's firing strength.
* **Inference** (zero-order Sugeno, weighted average): per output,
  y = sum_r W_r mu_r S_r / sum_r W_r mu_r over the rules that name that output; when none of
  them fires (the sum is 0) the output is the law's ``else`` value.

Why our own engine and not a library: what is needed is exactly this weighted mean of
constants over trapezoids, about a hundred lines; the rule base must come from the mission file
with ``file:line`` errors for every wrong name or number, which a library's own rule syntax would
not give us; and it runs on every cycle of the control loop (measured in docs/fusion.md §4.3).
scikit-fuzzy pulls scipy and networkx and computes Mamdani outputs by discretised
defuzzification; simpful is light but reads rules from its own text syntax. Both were judged
from their documentation, not benchmarked.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

Path = tuple[Any, ...]
Problem = tuple[Path, str]

OUTPUTS: tuple[str, ...] = ("v", "w")
"""The output channels a rule may set: the information scale on v and on omega."""

MAX_SCALE = 100.0
"""Largest information scale a rule may give (dimensionless)."""

INF = math.inf

DEFAULT_TERMS: dict[str, dict[str, tuple[float, float, float, float]]] = {
    "d": {"near": (-INF, -INF, 0.5, 1.0), "mid": (0.5, 1.0, 1.5, 2.5), "far": (1.5, 2.5, INF, INF)},
    "goal_distance": {"near": (-INF, -INF, 0.5, 1.5), "mid": (0.5, 1.5, 3.0, 5.0),
                      "far": (3.0, 5.0, INF, INF)},
    "goal_bearing_deg": {"ahead": (-INF, -INF, 20.0, 45.0), "aside": (20.0, 45.0, 70.0, 100.0),
                         "behind": (70.0, 100.0, INF, INF)},
    "front": {"near": (-INF, -INF, 0.5, 1.0), "mid": (0.5, 1.0, 1.5, 2.5),
              "far": (1.5, 2.5, INF, INF)},
    "left": {"near": (-INF, -INF, 0.4, 0.8), "far": (0.4, 0.8, INF, INF)},
    "right": {"near": (-INF, -INF, 0.4, 0.8), "far": (0.4, 0.8, INF, INF)},
    "corridor": {"low": (-INF, -INF, 0.2, 0.5), "high": (0.5, 0.8, INF, INF)},
    "goal_offset": {"centred": (-INF, -INF, 0.15, 0.35), "beside": (0.15, 0.35, INF, INF)},
    "progress": {"stalled": (-INF, -INF, 0.02, 0.08), "moving": (0.02, 0.08, INF, INF)},
}
"""The built-in terms of every input (units: docs of :data:`navfusion.context.CONTEXT_INPUTS`);
a mission's ``terms:`` adds terms or replaces them by name."""


class FuzzyError(ValueError):
    """A rule base that does not parse: ``problems`` = [(path below ``covariance``, message)]."""

    def __init__(self, problems: list[Problem]) -> None:
        super().__init__("; ".join(f"{'.'.join(map(str, p))}: {m}" for p, m in problems))
        self.problems = problems


def membership(x: float, a: float, b: float, c: float, d: float) -> float:
    """The trapezoid's membership of ``x`` in [0, 1] (see the module doc)."""
    if b <= x <= c:
        return 1.0
    if a < x < b:
        return (x - a) / (b - a)
    if c < x < d:
        return (d - x) / (d - c)
    return 0.0


@dataclass(frozen=True, slots=True)
class Rule:
    """One parsed rule: clauses ((input, (term, ...)), ...) ANDed, each an OR of terms;
    ``then`` output -> scale; ``weight`` in [0, 1]."""

    clauses: tuple[tuple[str, tuple[str, ...]], ...]
    then: tuple[tuple[str, float], ...]
    weight: float = 1.0


@dataclass(frozen=True, slots=True)
class RuleBase:
    """Terms by input (input -> term -> trapezoid) and the rules; :func:`infer` evaluates it."""

    terms: Mapping[str, Mapping[str, tuple[float, float, float, float]]]
    rules: tuple[Rule, ...]

    def used(self) -> tuple[tuple[str, str], ...]:
        """Every (input, term) some rule reads, once each, in first-use order."""
        seen: dict[tuple[str, str], None] = {}
        for r in self.rules:
            for var, terms in r.clauses:
                for t in terms:
                    seen[(var, t)] = None
        return tuple(seen)


def _number(v: Any) -> float | None:
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str) and v.strip().lower() in ("inf", "+inf", "-inf", ".inf", "-.inf"):
        return -INF if v.strip().startswith("-") else INF
    return None


def _parse_terms(data: Any, inputs: Sequence[str], out: list[Problem]
                 ) -> dict[str, dict[str, tuple[float, float, float, float]]]:
    terms = {k: dict(v) for k, v in DEFAULT_TERMS.items()}
    if data is None:
        return terms
    if not isinstance(data, Mapping):
        out.append((("terms",), "must be a mapping INPUT: {TERM: [a, b, c, d]}"))
        return terms
    for var, tdefs in data.items():
        path = ("terms", var)
        if var not in inputs:
            out.append((path, f"unknown input {var!r} (inputs: {', '.join(inputs)})"))
            continue
        if not isinstance(tdefs, Mapping):
            out.append((path, "must be a mapping TERM: [a, b, c, d]"))
            continue
        for name, pts in tdefs.items():
            tp = (*path, name)
            nums = [_number(p) for p in pts] if isinstance(pts, list) else []
            if len(nums) != 4 or any(n is None or math.isnan(n) for n in nums):
                out.append((tp, f"must be four numbers [a, b, c, d] ({'.inf'} allowed), got "
                                f"{pts!r}"))
                continue
            a, b, c, d = (float(n) for n in nums)  # type: ignore[arg-type]
            if not a <= b <= c <= d:
                out.append((tp, f"needs a <= b <= c <= d, got {pts!r}"))
                continue
            if b == INF or c == -INF:
                out.append((tp, f"is empty: 1 nowhere, got {pts!r}"))
                continue
            terms[str(var)][str(name)] = (a, b, c, d)
    return terms


def _parse_rule(k: int, r: Any, terms: Mapping[str, Mapping[str, Any]], out: list[Problem]
                ) -> Rule | None:
    path: Path = ("rules", k)
    if not isinstance(r, Mapping):
        out.append((path, "must be a mapping {if: {...}, then: {...}}"))
        return None
    n0 = len(out)
    for key in r:
        if key not in ("if", "then", "weight"):
            out.append(((*path, key), f"unknown key {key!r} of a rule (keys: if, then, weight)"))
    cond, then = r.get("if"), r.get("then")
    clauses: list[tuple[str, tuple[str, ...]]] = []
    if not isinstance(cond, Mapping) or not cond:
        out.append(((*path, "if"), "must be a non-empty mapping INPUT: TERM"))
    else:
        for var, t in cond.items():
            cp = (*path, "if", var)
            if var not in terms:
                out.append((cp, f"unknown input {var!r} (inputs: {', '.join(terms)})"))
                continue
            names = t if isinstance(t, list) else [t]
            bad = [n for n in names if not isinstance(n, str) or n not in terms[var]]
            if bad or not names:
                out.append((cp, f"unknown term {bad[0] if bad else t!r} of {var!r} (terms: "
                                f"{', '.join(terms[var])})"))
                continue
            clauses.append((str(var), tuple(names)))
    outs: list[tuple[str, float]] = []
    if not isinstance(then, Mapping) or not then:
        out.append(((*path, "then"), f"must be a non-empty mapping OUTPUT: SCALE (outputs: "
                                     f"{', '.join(OUTPUTS)})"))
    else:
        for o, v in then.items():
            op = (*path, "then", o)
            x = _number(v)
            if o not in OUTPUTS:
                out.append((op, f"unknown output {o!r} (outputs: {', '.join(OUTPUTS)})"))
            elif x is None or not 0.0 <= x <= MAX_SCALE:
                out.append((op, f"must be a number in [0, {MAX_SCALE:g}] (the scale on the "
                                f"base information), got {v!r}"))
            else:
                outs.append((str(o), x))
    w = _number(r.get("weight", 1.0))
    if w is None or not 0.0 <= w <= 1.0:
        out.append(((*path, "weight"), f"must be a number in [0, 1], got {r.get('weight')!r}"))
    if len(out) > n0:
        return None
    return Rule(tuple(clauses), tuple(outs), float(w))  # type: ignore[arg-type]


def parse_rule_base(rules: Any, terms: Any = None,
                    inputs: Sequence[str] = tuple(DEFAULT_TERMS)) -> RuleBase:
    """The rule base of a mission's ``rules`` (a list of rule mappings) and optional ``terms``
    (INPUT: {TERM: [a, b, c, d]}, merged over :data:`DEFAULT_TERMS`).

    Raises:
        FuzzyError: every problem, each with its path (``("rules", 2, "if", "front")``).
    """
    out: list[Problem] = []
    t = _parse_terms(terms, inputs, out)
    parsed: list[Rule] = []
    if not isinstance(rules, list) or not rules:
        out.append((("rules",), "must be a non-empty list of rules {if: {...}, then: {...}}"))
    else:
        for k, r in enumerate(rules):
            rule = _parse_rule(k, r, t, out)
            if rule is not None:
                parsed.append(rule)
    if out:
        raise FuzzyError(out)
    return RuleBase(t, tuple(parsed))


def infer(rb: RuleBase, x: Mapping[str, float], otherwise: Mapping[str, float]
          ) -> dict[str, float]:
    """Each output's scale for the inputs ``x`` (input -> value): the weighted mean of the
    fired rules' constants, ``otherwise[output]`` where none fires."""
    mu = {(var, t): membership(x[var], *rb.terms[var][t]) for var, t in rb.used()}
    num = dict.fromkeys(OUTPUTS, 0.0)
    den = dict.fromkeys(OUTPUTS, 0.0)
    for r in rb.rules:
        s = r.weight
        for var, terms in r.clauses:
            m = max(mu[(var, t)] for t in terms)
            if m < s:
                s = m
        if s <= 0.0:
            continue
        for o, c in r.then:
            num[o] += s * c
            den[o] += s
    return {o: (num[o] / den[o] if den[o] > 0.0 else otherwise[o]) for o in OUTPUTS}


def compile_rule_base(rb: RuleBase, otherwise: Mapping[str, float]):
    """A fast closure ``f(x) -> (scale_v, scale_w)`` equal to :func:`infer` (tested), with the
    memberships and rules laid out as tuples once: it runs on every control cycle."""
    used = rb.used()
    index = {k: i for i, k in enumerate(used)}
    mfs = tuple((var, rb.terms[var][t]) for var, t in used)
    rules = tuple(
        (r.weight, tuple(tuple(index[(var, t)] for t in ts) for var, ts in r.clauses),
         tuple((OUTPUTS.index(o), c) for o, c in r.then))
        for r in rb.rules
    )
    else_v, else_w = otherwise["v"], otherwise["w"]

    def f(x: Mapping[str, float]) -> tuple[float, float]:
        mu = [membership(x[var], a, b, c, d) for var, (a, b, c, d) in mfs]
        nv = dv = nw = dw = 0.0
        for w, clauses, outs in rules:
            s = w
            for alts in clauses:
                m = max(mu[i] for i in alts) if len(alts) > 1 else mu[alts[0]]
                if m < s:
                    s = m
            if s <= 0.0:
                continue
            for o, c in outs:
                if o == 0:
                    nv += s * c
                    dv += s
                else:
                    nw += s * c
                    dw += s
        return (nv / dv if dv > 0.0 else else_v), (nw / dw if dw > 0.0 else else_w)

    return f
