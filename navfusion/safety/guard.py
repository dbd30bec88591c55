"""The safety filter as the fused loop runs it: echo memory + latency + admissible command.

:class:`SafetyGuard` is built once by :class:`navfusion.loop.FusedLoop` and called once per
cycle, right after the hard limits, with the SIP's state and the limited fused command. The
latency it assumes (s) is, per cycle (docs/safety.md "Latency"):

* the SIP's time on the wire at the link's baud (its bytes: :data:`SIP_FIXED_BYTES` plus 3 per
  sonar reading it carries, 10 bits a byte): the state is that old when decoded;
* the command's time on the wire (VEL + RVEL, :data:`COMMAND_BYTES`);
* one firmware cycle (:data:`p2dx.conventions.SIP_CYCLE_S`): the firmware acts on a command
  at its next cycle at the latest;
* ``limits.safety_latency_s``: the host's allowance (decode to send, scheduling jitter).

Where it cannot guarantee anything it says so in ``flags`` and slows down: a transducer silent
for ``limits.safety_silent_s`` (``blind``), a pressed bumper (``bumper``; no motion toward it)
or a stall (``stall``) cap abs(v) at ``limits.blind_speed_m_s`` and abs(w) so that no body
point moves faster than that.

More range sensors join through ``extra`` (:class:`RangeEchoes`, one per sensor group, e.g. the
CAN board of :mod:`navfusion.sources.can_range`): each group gets its own :class:`EchoMemory`
(its mounts, its cone and ranges), whose points the filter checks with the sonar's; a group's
``blind`` sensors (silent, stale, faulty, bus lost) slow the robot as a silent sonar does
(flag ``blind:<group>:<ids>``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from navfusion.config import FusionSpec
from navfusion.kernels import use_compiled
from navfusion.safety.admissible import Dynamics, FilterParams, Verdict, admit
from navfusion.safety.echoes import EchoConfig, EchoMemory
from navfusion.safety.recovery import IDLE, RecoveryInput, RecoveryMemory, RecoveryParams
from navfusion.safety.recovery import step as recovery_step
from navfusion.telemetry import read_back
from p2dx.conventions import SIP_CYCLE_S
from p2dx.footprint import Footprint, footprint
from p2dx.params import ModelParams, SonarPose
from p2dx.state import RobotState

SIP_FIXED_BYTES = 40
"""A standard SIP without sonar readings, framing and checksum included (bytes, bound)."""
COMMAND_BYTES = 2 * 9
"""VEL and RVEL with a 2-byte argument, framing included (bytes)."""
HISTORY = 8
"""Commands remembered (newest first): enough for a latency of 7 cycles."""
HISTORY_SLACK = 56
"""Rows of the command history's buffer beyond :data:`HISTORY` (cycles between two slides)."""
DEFAULT_BAUD = 9600
"""The P2OS HOST-port default: the slowest link, so the safe default."""
@dataclass(frozen=True, slots=True)
class RangeEchoes:
    """One cycle of another range-sensor group for the guard.

    Attributes:
        name: the group (its memory's key; ``binding`` names it).
        mounts: each sensor's pose on the body (m, rad), index = position in ``ranges``.
        config: its cone, ranges and memory bounds.
        ranges: last range (m) per sensor, None = no usable reading (never, stale or faulty).
        times: capture time (s, the robot clock) per sensor, None = never.
        blind: sensors (their labels) the group cannot vouch for now: the guard slows down.
    """

    name: str
    mounts: tuple[SonarPose, ...]
    config: EchoConfig
    ranges: tuple[float | None, ...]
    times: tuple[float | None, ...]
    blind: tuple[str, ...] = ()


class SafetyRecord(NamedTuple):
    """What the filter did this cycle (SI units). :meth:`to_json` goes into the cycle record.
    A named tuple, as the loop's records (:mod:`navfusion.records`): immutable, and built once
    per cycle in a third of a frozen dataclass's time.

    Attributes:
        fused: the command it was given (after the hard limits), m/s and rad/s.
        cmd: the command it let through.
        changed: ``cmd`` differs from ``fused``; delta: cmd - fused.
        admissible: an admissible command existed (False: it braked, (0, 0)).
        clearance_m: guaranteed clearance of ``cmd``'s braking sweep to the remembered echoes.
        binding: the echo that rejected the fused command: odometry x, y (m), sonar, age (s),
            the fused command's clearance to it (m); None when the fused command was admitted.
        flags: where it could not guarantee anything (``blind:i,j``, ``bumper``, ``stall``,
            ``no_admissible``, ``committed``: the command already sent may touch an echo).
        latency_s: the latency it assumed; echoes: points in memory; evaluated: candidates.
        recovery: the escape's state (:mod:`navfusion.safety.recovery`: ``idle``,
            ``back_off``, ``rotate``; None when it is off); when not ``idle``, ``fused`` is the
            escape's proposal, not the fusion's.
        recovery_event: ``recovery`` (one started this cycle), ``recovered`` (one ended) or
            None.
    """

    fused: tuple[float, float]
    cmd: tuple[float, float]
    changed: bool
    delta: tuple[float, float]
    admissible: bool
    clearance_m: float
    binding: dict[str, Any] | None
    flags: tuple[str, ...]
    latency_s: float
    echoes: int
    evaluated: int
    recovery: str | None = None
    recovery_event: str | None = None

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (non-finite numbers become None)."""
        def f(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {
            "fused": list(self.fused), "cmd": list(self.cmd), "changed": self.changed,
            "delta": list(self.delta), "admissible": self.admissible,
            "clearance_m": f(self.clearance_m), "binding": self.binding,
            "flags": list(self.flags), "latency_s": self.latency_s, "echoes": self.echoes,
            "evaluated": self.evaluated, "recovery": self.recovery,
            "recovery_event": self.recovery_event,
        }

    def stored_json(self) -> dict[str, Any] | None:
        """:meth:`to_json` as its log line reads it back (``telemetry.read_back`` of it: the
        cycle record's :meth:`~navfusion.records.CycleRecord.stored_json` asks), built
        directly with new containers; None where a value is not of the kind that reads back
        as itself (a numpy scalar, an infinity where it is not turned into None): then
        ``read_back(to_json())`` says what it reads back as."""
        fused, cmd, delta, clr = self.fused, self.cmd, self.delta, self.clearance_m
        if not (_stored_floats((*fused, *cmd, *delta, self.latency_s))
                and type(clr) is float and type(self.echoes) is int
                and type(self.evaluated) is int and type(self.changed) is bool
                and type(self.admissible) is bool and {*map(type, self.flags)} <= _STR
                and type(self.recovery) in _TEXT
                and type(self.recovery_event) in _TEXT):
            return None
        binding = self.binding
        if binding is not None:  # the generic read-back: it is built from kernel values
            binding = read_back(binding)
        return {
            "fused": list(fused), "cmd": list(cmd), "changed": self.changed,
            "delta": list(delta), "admissible": self.admissible,
            "clearance_m": clr if clr - clr == 0.0 else None, "binding": binding,
            "flags": list(self.flags), "latency_s": self.latency_s, "echoes": self.echoes,
            "evaluated": self.evaluated, "recovery": self.recovery,
            "recovery_event": self.recovery_event,
        }


_PLAIN, _STR = frozenset((float,)), frozenset((str,))
_TEXT = frozenset((str, type(None)))


def _stored_floats(xs: tuple[Any, ...]) -> bool:
    """Every value a finite ``float`` (not a subclass), checked in C: the set of the types,
    then the sum (NaN or an infinity, or an overflow of finite values: a false alarm that
    only takes the slow way, is non-finite)."""
    return {*map(type, xs)} == _PLAIN and math.isfinite(sum(xs))


def cycle_latency(baud: int, sonar_readings: int, host_s: float) -> float:
    """The latency (s) the filter assumes: SIP + command wire time at ``baud`` (bits/s, 10
    bits a byte), one firmware cycle, and the host allowance ``host_s``."""
    wire = (SIP_FIXED_BYTES + 3 * sonar_readings + COMMAND_BYTES) * 10.0 / max(baud, 1)
    return wire + SIP_CYCLE_S + host_s


def filter_clearance_m() -> float:
    """The clearance (m) a side the safety filter (docs/safety.md) needs beyond the footprint to
    admit driving past an echo, for a robot at rest, perfectly placed: its margin
    (``limits.safety_margin``, 0.05 m), the slack every stored echo point carries (half the
    arc step, half the echo grid's diagonal, the range tolerance: 0.063 m), the path
    integration's 3 mm, and the free-space carving's tolerance (0.05 m: an arc point of a wall
    or post seen obliquely lies up to that much nearer than the surface and is never carved).
    0.166 m with the defaults: a gap narrower than 0.425 + 2 x 0.166 = 0.758 m is one the
    filter may, rightly, never let a P2DX through (docs/sweep.md "Passable for the filter"; the
    world generator's check 3, docs/worlds.md, asks for it)."""
    from navfusion.spec import LimitsSpec

    echo = EchoConfig()
    return (LimitsSpec().safety_margin_m + echo.base_slack_m
            + FilterParams().integration_slack_m + echo.carve_tol_m)


class SafetyGuard:
    """Echo memory and admissible-command filter for one loop.

    Args:
        spec: the fusion spec (its ``limits``: margin, latency, decelerations, caps; its
            ``accel_*``: the ramp-up limits; ``cycle_s``: how long a command holds).
        params: the robot model (sonar poses, footprint).
        baud: the link's baud (bits/s); default the slowest, 9600.
        echo_config: sensor limits and memory bounds (default: the P2DX's ring).
        compiled: run the filter's compiled kernels (:mod:`navfusion.safety.compiled`, the
            ``fast`` extra; the same verdicts). None: as ``NAVFUSION_KERNELS`` says
            (:mod:`navfusion.kernels`).
    """

    def __init__(self, spec: FusionSpec, params: ModelParams, baud: int = DEFAULT_BAUD,
                 echo_config: EchoConfig | None = None, compiled: bool | None = None) -> None:
        compiled = use_compiled(compiled)
        lim = spec.limits
        self.baud = int(baud)
        self.fp: Footprint = footprint(params)
        self.memory = EchoMemory(params.sonar_poses, echo_config, compiled=bool(compiled))
        self.host_s = lim.safety_latency_s
        self.silent_s = lim.safety_silent_s
        self.blind_speed = lim.blind_speed_m_s
        self._slow_w = self.blind_speed / self.fp.r_max  # no body point faster (rad/s)
        self.params = FilterParams(
            margin_m=lim.safety_margin_m,
            latency_s=cycle_latency(self.baud, 6, self.host_s),
            hold_s=spec.cycle_s,
            dyn=Dynamics(spec.accel_v_m_s2, lim.safety_decel_m_s2, spec.accel_w_rad_s2,
                         lim.safety_rot_decel_rad_s2),
            v_max=min(lim.max_speed_m_s, params.max_velocity_m_s),
            w_max=min(lim.max_turn_rate_rad_s, params.max_rot_velocity_rad_s),
            allow_reverse=lim.allow_reverse,
            compiled=bool(compiled),
        )
        self.recovery_params: RecoveryParams | None = (
            RecoveryParams(allow_reverse=lim.allow_reverse, after_s=lim.recovery_after_s,
                           backoff_m=lim.recovery_backoff_m, speed=lim.recovery_speed_m_s,
                           max_backoff_m=3.0 * lim.recovery_backoff_m)
            if lim.recovery else None
        )
        self.recovery = RecoveryMemory()
        self._held = False
        self._one = FilterParams(**{**_fields(self.params), "max_eval": 1})
        self.interventions = 0
        # the commands sent, newest first (rows of v m/s, w rad/s): a view of one preallocated
        # array, passed to ``admit`` as it is (no list, no new array). Each cycle's command
        # goes one row up (self._k); the newest HISTORY - 1 rows slide back to the bottom only
        # when the top is reached, once in HISTORY_SLACK cycles instead of a shift each cycle
        self._hist = np.zeros((HISTORY + HISTORY_SLACK, 2))
        self._k = HISTORY_SLACK + 1
        self._n_sent = 0
        self.extra_memories: dict[str, EchoMemory] = {}
        """One memory per :class:`RangeEchoes` group seen (made at its first cycle)."""
        self._by_latency: dict[float, FilterParams] = {}
        self._lat_of: dict[int, tuple[float, float]] = {}  # readings -> (latency, its key)
        self.work: np.ndarray | None = None
        """Compiled path: running totals of the filter's work
        (:data:`navfusion.safety.compiled.WORK_FIELDS`; bench/fusion.py prints them per
        cycle, a measure of cost that no load on the machine changes)."""
        if compiled:
            from navfusion.safety.compiled import WORK_FIELDS

            self._load_kernels(params)
            self.work = np.zeros(len(WORK_FIELDS), dtype=np.int64)

    def _load_kernels(self, params: ModelParams) -> None:
        """Call each compiled kernel once, on empty input of the real calls' types, so that
        numba loads them (from its cache, or compiles them) now, not in the first control
        cycle: loading takes ~1 s a process, which in real time would drop SIPs."""
        n = len(params.sonar_poses)
        EchoMemory(params.sonar_poses, self.memory.config, compiled=True).update(
            0.0, (0.0, 0.0, 0.0), (0.0, 0.0), [None] * n, [None] * n)
        admit((0.0, 0.0), (1.0, 1.0), (0.0, 0.0), [(0.0, 0.0)], np.zeros((0, 2)), np.zeros(0),
              self.fp, self.params)

    def reset(self) -> None:
        """Forget the echoes, the commands sent and the intervention count."""
        self.memory.reset()
        self.extra_memories.clear()
        self._n_sent = 0
        self.interventions = 0
        self.recovery = RecoveryMemory()
        self._held = False

    def filter(self, state: RobotState, fused: tuple[float, float],
               info: tuple[float, float], prev: tuple[float, float],
               extra: Sequence[RangeEchoes] = (),
               aim: tuple[float, float] | None = None, stopped: bool = False) -> SafetyRecord:
        """One cycle: remember the new echoes, then admit or replace ``fused`` (m/s, rad/s).

        ``info`` is the fused information (Yv, Yw) (the metric); ``prev`` the command sent
        last cycle. The guard keeps the ones before it: with a latency longer than a cycle,
        more than one command is still in flight. ``extra``: other range-sensor groups
        (:class:`RangeEchoes`), remembered and checked like the sonar's echoes. ``aim``: the
        point (m, odometry frame) the plan leads to next, the escape's rotation target
        (:mod:`navfusion.safety.recovery`; None: straight ahead). ``stopped``: the loop's hard
        limits zeroed the fused forward speed this cycle (a front sonar inside the stop
        distance); like a refusal by the filter, it holds the robot, so it counts toward the
        escape's hold."""
        mem = self.memory
        pose = (state.x, state.y, state.theta)
        mem.update(state.t, pose, (state.v, state.omega), state.sonar_range, state.sonar_time)
        p = self.params
        n_new = len(state.sonar_new) if state.sonar_new else 6
        got = self._lat_of.get(n_new)
        if got is None:
            got = self._lat_of[n_new] = (lat := cycle_latency(self.baud, n_new, self.host_s),
                                         round(lat, 4))
        lat, key = got
        if lat != p.latency_s:
            # the latency moves only with the SIP's size: a few distinct values, one
            # parameter object (and so one cached plan) each
            q = self._by_latency.get(key)
            if q is None:
                q = self._by_latency[key] = FilterParams(**{**_fields(p), "latency_s": key})
            p = q
            self.params = p
        flags: list[str] = []
        v_cap: float | None = None
        w_cap: float | None = None
        slow_w = self._slow_w
        silent = mem.silent(state.t, self.silent_s)
        if silent:
            flags.append("blind:" + ",".join(map(str, silent)))
        if state.stalled:
            flags.append("stall")
        extra_blind = False
        for g in extra:
            if g.blind:
                flags.append(f"blind:{g.name}:" + ",".join(g.blind))
                extra_blind = True
        if silent or state.stalled or extra_blind:
            v_cap, w_cap = self.blind_speed, slow_w
        if state.bumpers_front or state.bumpers_rear:
            flags.append("bumper")
            v_cap, w_cap = self.blind_speed, slow_w
        xy, slack, t_pts, sonar = mem.points()
        n_sonar = len(xy)
        groups: list[tuple[str, int]] = []  # (group, points) after the sonar's
        if extra:
            parts = [(xy, slack, t_pts, sonar)]
            vel = (state.v, state.omega)
            for g in extra:
                gm = self.extra_memories.get(g.name)
                if gm is None:
                    gm = self.extra_memories[g.name] = EchoMemory(g.mounts, g.config,
                                                                  self.params.compiled)
                gm.update(state.t, pose, vel, g.ranges, g.times)
                parts.append(gm.points())
                groups.append((g.name, len(parts[-1][0])))
            xy, slack, t_pts, sonar = (np.concatenate(a) for a in zip(*parts, strict=True))
        if self.params.compiled and not extra:
            local = mem.local_points()[0]  # the memory kernel's, at this pose
        elif self.params.compiled:
            from navfusion.safety.compiled_echoes import to_robot

            c, s = math.cos(state.theta), math.sin(state.theta)
            local = to_robot(xy, state.x, state.y, c, s)
        else:
            c, s = math.cos(state.theta), math.sin(state.theta)
            dx, dy = xy[:, 0] - state.x, xy[:, 1] - state.y
            local = np.empty((len(dx), 2))
            np.add(c * dx, s * dy, out=local[:, 0])
            np.add(-s * dx, c * dy, out=local[:, 1])
        hist = self._hist
        k = self._k - 1
        if k < 0:  # the top: the newest HISTORY - 1 rows back to the bottom
            k = HISTORY_SLACK
            hist[k + 1:] = hist[:HISTORY - 1]
        hist[k, 0] = float(prev[0])
        hist[k, 1] = float(prev[1])
        self._k = k
        self._n_sent = min(self._n_sent + 1, HISTORY)
        sent = hist[k:k + self._n_sent]
        vel = (state.v, state.omega)
        ask, event = self._escape(state, fused, info, sent, local, slack, p, v_cap, w_cap, aim,
                                  stopped)
        f_v, f_w = ask
        if state.bumpers_front and f_v > 0.0:
            f_v = 0.0
        if state.bumpers_rear and f_v < 0.0:
            f_v = 0.0
        verdict: Verdict = admit((f_v, f_w), info, vel, sent, local, slack, self.fp, p,
                                 v_cap, w_cap, work=self.work)
        asked = (float(ask[0]), float(ask[1]))
        self._held = (verdict.v, verdict.w) != asked  # next cycle's
        if not verdict.admissible:
            flags.append("no_admissible")
        if verdict.committed_clearance_m < p.margin_m:
            flags.append("committed")
        binding = None
        if verdict.binding is not None:
            b = verdict.binding
            binding = {
                "x": float(xy[b, 0]), "y": float(xy[b, 1]), "sonar": int(sonar[b]),
                "age_s": float(state.t - t_pts[b]),
                "clearance_m": verdict.binding_clearance_m,
            }
            if b >= n_sonar:  # another group's point: "sonar" is that group's sensor index
                k = n_sonar
                for name, n in groups:
                    if b < k + n:
                        binding["group"] = name
                        break
                    k += n
        cmd = (verdict.v, verdict.w)
        changed = cmd != asked
        self.interventions += int(changed)
        # positional, in field order (named beside): a keyword call costs three times as much
        return SafetyRecord(
            asked,  # fused
            cmd,  # cmd
            changed,  # changed
            (cmd[0] - asked[0], cmd[1] - asked[1]),  # delta
            verdict.admissible,  # admissible
            verdict.clearance_m,  # clearance_m
            binding,  # binding
            tuple(flags),  # flags
            p.latency_s,  # latency_s
            len(xy),  # echoes
            verdict.evaluated,  # evaluated
            self.recovery.state if self.recovery_params is not None else None,  # recovery
            event,  # recovery_event
        )

    def _escape(self, state: RobotState, fused: tuple[float, float],
                info: tuple[float, float], sent: np.ndarray,
                local: np.ndarray, slack: np.ndarray, p: FilterParams,
                v_cap: float | None, w_cap: float | None,
                aim: tuple[float, float] | None,
                stopped: bool = False) -> tuple[tuple[float, float], str | None]:
        """The command to ask the filter for (the fused one, or the escape's proposal) and
        the escape's event; advances :attr:`recovery` (:func:`navfusion.safety.recovery.step`).
        """
        rp = self.recovery_params
        if rp is None:
            return fused, None
        fwd_ok = False
        if self.recovery.state != IDLE and fused[0] > rp.still_v:
            # is the plan's way open? the fused command alone, no replacement search
            one = self._one if self._one.latency_s == p.latency_s else FilterParams(
                **{**_fields(p), "max_eval": 1})
            self._one = one
            fwd_ok = admit(fused, info, (state.v, state.omega), sent, local, slack, self.fp,
                           one, v_cap, w_cap, work=self.work).fused_ok
        if aim is None:
            aim = (state.x + math.cos(state.theta), state.y + math.sin(state.theta))
        inp = RecoveryInput(state.t, (state.x, state.y, state.theta), (state.v, state.omega),
                            self._held or stopped, fwd_ok, aim)
        self.recovery, proposal, event = recovery_step(self.recovery, inp, rp)
        return (proposal if proposal is not None else fused), event


def _fields(p: FilterParams) -> dict[str, Any]:
    return {k: getattr(p, k) for k in FilterParams.__slots__}  # type: ignore[attr-defined]
