"""What one control cycle decided, as immutable records in SI units; :meth:`CycleRecord.to_json`
is the design's ``cycle`` line of the telemetry log (docs/missions.md).

Every record is a named tuple: immutable like a frozen dataclass, built in a third of the time
(they are built once or more per SIP, in the control cycle's time budget); change one with
``rec._replace(...)``."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from navfusion.observations import Observations
from navfusion.telemetry import read_back


class Twist(NamedTuple):
    """A velocity command or measurement: v (m/s, forward) and omega (rad/s, CCW positive).
    A plain tuple too: ``robot.set_velocity(*twist)``; the log writes it as ``[v, omega]``."""

    v: float
    omega: float


def _f(x: float) -> float | None:
    """JSON-safe float: non-finite -> None."""
    return x if math.isfinite(x) else None


_FLOAT, _INT, _STR = frozenset((float,)), frozenset((int,)), frozenset((str,))


def _finite_floats(xs: list[Any]) -> bool:
    """Every value a finite ``float`` (not a subclass: read back from JSON, itself), checked
    in C: the set of the types, then the sum (a NaN or an infinity makes it non-finite; so does
    an overflow of finite values, a false alarm that only sends the record the slow way)."""
    return not xs or ({*map(type, xs)} == _FLOAT and math.isfinite(sum(xs)))


class ControllerRecord(NamedTuple):
    """One controller's proposal: u = (v m/s, omega rad/s), info = (I_v, I_omega) in (m/s)^-2,
    (rad/s)^-2; ``strength`` (method ``priority`` only): the effective ARIA strength
    (s_v, s_omega) in [0, 1] it entered the resolver with (configured strength x the
    controller's own)."""

    u: tuple[float, float]
    info: tuple[float, float]
    detail: dict[str, Any] | None = None
    strength: tuple[float, float] | None = None


class FusedRecord(NamedTuple):
    """Fusion output before limits and the prior it started from.

    For ``dif``/``kf``: info = posterior information (Yv, Yw); prior_u/prior_info = the random-
    walk prior (zeros with prior "none"). Check: Y = Y^- + sum I_j, u = (Y^- u^- + sum I_j u_j)/Y
    on every channel where sum I_j > 0 (otherwise u = 0). For the baselines info = sum I_j and
    the prior is zero; ``strength`` (``priority`` only) is the resolver's total strength used
    per channel, in [0, 1].
    """

    u: tuple[float, float]
    info: tuple[float, float]
    prior_u: tuple[float, float]
    prior_info: tuple[float, float]
    strength: tuple[float, float] | None = None


class LoopCounters(NamedTuple):
    """Running totals since the loop was built (or reset)."""

    cycles: int
    stale_readings: int
    missed_sips: int
    overruns: int


class CycleRecord(NamedTuple):
    """Everything one control cycle decided, in SI units. :meth:`to_json` = docs/design.md schema.

    Attributes:
        t: s since the loop's first step; clock_t: the SIP's clock time (s); seq: SIP counter.
        pose: odometry (x m, y m, theta rad); vel: measured (v m/s, omega rad/s).
        sonar: last range (m) per transducer of the ring, None where no reading yet (stale ones
            included).
        controllers: name -> proposal, in run order.
        fused: fusion output and prior; method: fusion method name.
        cmd: (v m/s, omega rad/s) to send, after limits; limits: names of the limits that acted.
        goal: (x, y) m; goal_reached: within tolerance (cmd is then (0, 0)).
        stale_sonars: indices whose reading was older than the stale age (not used).
        missed_sips: SIPs missing just before this one (seq gap or time gap).
        overrun: compute time above budget; compute_s: measured compute time (s).
        counters: running totals.
        observations: the cycle's observation bundle the stages saw (not in :meth:`to_json`:
            the log keeps its schema; ``sonar`` and ``stale_sonars`` are its sonar part).
    """

    t: float
    clock_t: float
    seq: int
    pose: tuple[float, float, float]
    vel: Twist
    sonar: tuple[float | None, ...]
    controllers: dict[str, ControllerRecord]
    fused: FusedRecord
    method: str
    cmd: Twist
    limits: tuple[str, ...]
    goal: tuple[float, float]
    goal_reached: bool
    stale_sonars: tuple[int, ...]
    missed_sips: int
    overrun: bool
    compute_s: float
    counters: LoopCounters
    observations: Observations | None = None
    safety: Any = None
    """The safety filter's record (:class:`navfusion.safety.guard.SafetyRecord`; it has
    ``to_json``), None when the filter is switched off."""

    def to_json(self) -> dict[str, Any]:
        """The docs/design.md ``{"type": "cycle", ...}`` object (a JSON-ready dict, SI units)."""
        ctrl: dict[str, Any] = {}
        for name, c in self.controllers.items():
            e: dict[str, Any] = {"u": [c.u[0], c.u[1]], "info": [_f(c.info[0]), _f(c.info[1])]}
            if c.detail:
                e["detail"] = c.detail
            if c.strength is not None:
                e["strength"] = [c.strength[0], c.strength[1]]
            ctrl[name] = e
        fz = self.fused
        cn = self.counters
        fused: dict[str, Any] = {
            "method": self.method,
            "u": list(fz.u),
            "info": [_f(fz.info[0]), _f(fz.info[1])],
            "prior": {"u": list(fz.prior_u), "info": [_f(x) for x in fz.prior_info]},
        }
        if fz.strength is not None:
            fused["strength"] = [fz.strength[0], fz.strength[1]]
        return {
            "type": "cycle",
            "t": self.t,
            "clock_t": self.clock_t,
            "seq": self.seq,
            "pose": list(self.pose),
            "vel": list(self.vel),
            "sonar": list(self.sonar),
            "controllers": ctrl,
            "fused": fused,
            "cmd": list(self.cmd),
            "limits": list(self.limits),
            "goal": list(self.goal),
            "goal_reached": self.goal_reached,
            "stale_sonars": list(self.stale_sonars),
            "missed_sips": self.missed_sips,
            "overrun": self.overrun,
            "compute_s": self.compute_s,
            "counters": {
                "cycles": cn.cycles,
                "stale_readings": cn.stale_readings,
                "missed_sips": cn.missed_sips,
                "overruns": cn.overruns,
            },
            "safety": self.safety.to_json() if self.safety is not None else None,
        }

    def stored_json(self, extra: dict[str, Any]) -> dict[str, Any] | None:
        """:meth:`to_json` with the ``extra`` fields after it, as its log line reads back
        (:func:`navfusion.telemetry.read_back` of it, for
        :meth:`navfusion.telemetry.TelemetryWriter.write_read_back`), built directly: the
        record's own numbers are placed once and checked (finite ``float``, an information
        any ``float``, ``int``, ``bool``, ``str``, a sonar's None), the parts it does not own
        (controller details, ``extra``) read back, the safety record's own
        ``stored_json`` where it has one; every container new. None where an own value is of
        another kind (a numpy scalar, an int where a float belongs, inf): then
        ``read_back(to_json())`` says what it reads back as. Building this costs about half of
        ``to_json`` plus the read-back."""
        fz, cn, vel, cmd, pose, goal = (self.fused, self.counters, self.vel, self.cmd,
                                        self.pose, self.goal)
        nums: list[Any] = [self.t, self.clock_t, self.compute_s, *pose, *vel, *cmd, *goal,
                           *fz.u, *fz.prior_u]
        infos: list[Any] = [*fz.info, *fz.prior_info]
        ctrl: dict[str, Any] = {}
        for name, c in self.controllers.items():
            if type(name) is not str:
                return None
            u0, u1 = c.u
            i0, i1 = c.info
            nums += (u0, u1)
            infos += (i0, i1)
            e: dict[str, Any] = {"u": [u0, u1], "info": [_f(i0), _f(i1)]}
            if c.detail:
                e["detail"] = read_back(c.detail)
            if c.strength is not None:
                st0, st1 = c.strength
                nums += (st0, st1)
                e["strength"] = [st0, st1]
            ctrl[name] = e
        if fz.strength is not None:
            nums += fz.strength
        sonar = [r for r in self.sonar if r is not None]
        if not (_finite_floats(nums) and _finite_floats(sonar)
                and {*map(type, infos)} <= _FLOAT
                and {*map(type, (self.seq, self.missed_sips, *cn, *self.stale_sonars))} == _INT
                and type(self.goal_reached) is bool and type(self.overrun) is bool
                and type(self.method) is str and {*map(type, self.limits)} <= _STR):
            return None
        fused: dict[str, Any] = {
            "method": self.method,
            "u": list(fz.u),
            "info": [_f(fz.info[0]), _f(fz.info[1])],
            "prior": {"u": list(fz.prior_u), "info": [_f(x) for x in fz.prior_info]},
        }
        if fz.strength is not None:
            fused["strength"] = [fz.strength[0], fz.strength[1]]
        safety = self.safety
        if safety is not None:
            stored = getattr(safety, "stored_json", None)
            safety = stored() if stored is not None else None
            if safety is None:
                safety = read_back(self.safety.to_json())
        out: dict[str, Any] = {
            "type": "cycle",
            "t": self.t,
            "clock_t": self.clock_t,
            "seq": self.seq,
            "pose": list(pose),
            "vel": list(vel),
            "sonar": list(self.sonar),
            "controllers": ctrl,
            "fused": fused,
            "cmd": list(cmd),
            "limits": list(self.limits),
            "goal": list(goal),
            "goal_reached": self.goal_reached,
            "stale_sonars": list(self.stale_sonars),
            "missed_sips": self.missed_sips,
            "overrun": self.overrun,
            "compute_s": self.compute_s,
            "counters": {
                "cycles": cn.cycles,
                "stale_readings": cn.stale_readings,
                "missed_sips": cn.missed_sips,
                "overruns": cn.overruns,
            },
            "safety": safety,
        }
        for k, v in extra.items():
            out[k] = read_back(v)
        return out
