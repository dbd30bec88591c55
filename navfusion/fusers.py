"""Fusion methods: how the controllers' proposals become one command per cycle, and their
registry :data:`METHODS`.

A :class:`Fuser` is built once per loop by its method's factory (``(spec, members) -> Fuser``,
members = the enabled controllers in run order, with priority, weight and strength) and called
once per cycle: :meth:`Fuser.fuse` turns the proposals into a :class:`~navfusion.records.
FusedRecord` (and, for ``priority``, the strength each controller entered with);
:meth:`Fuser.sent` tells it the command actually sent after the limits (the prior of the
information filter starts from it). Adding a method is one new module with a
:class:`~navfusion.registry.FusionMethodInfo` plus one ``METHODS.register(...)`` line; see
docs/architecture.md.

Methods (docs/fusion.md):

* ``dif`` / ``kf``: the decentralized information filter (seed eqs. 21-24) and its Kalman form.
  Prior (``prior="random_walk"``): the previous command actually sent with the previous
  posterior variance plus Q = (a_max dt)^2, (alpha_max dt)^2; with ``slew_w_rad_s2`` the fused
  omega moves at most that x dt from the previous command. ``channels="joint"`` runs one 2x2
  filter (numpy). On a channel where no controller has an opinion the command is 0 (the prior
  alone never drives the robot).
* ``switching``, ``priority``, ``average``: the baselines of :mod:`navfusion.baselines`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from types import MappingProxyType
from typing import Protocol

import numpy as np

from navfusion import baselines
from navfusion.controllers.base import Proposal
from navfusion.fusion import (
    dif_channel,
    dif_fuse_matrix,
    kf_fuse,
    kf_fuse_matrix,
    predict_random_walk_matrix,
)
from navfusion.records import FusedRecord
from navfusion.registry import FusionMethodInfo, Member, Registry
from navfusion.spec import FusionSpec

Strengths = list[tuple[float, float]]

_Out = tuple[
    tuple[float, float], tuple[float, float], tuple[float, float], tuple[float, float],
    tuple[float, float],
]
"""(u, posterior info, prior u, prior info, posterior variance) of the information filter."""


class Fuser(Protocol):
    """One fusion method's state for one loop."""

    def fuse(self, props: Sequence[Proposal], dt: float) -> tuple[FusedRecord, Strengths | None]:
        """Fuse this cycle's proposals (run order); ``dt`` = SIP interval (s), clipped to
        [cycle/2, 1 s]. Returns the fused record and, for strength-based methods, the
        effective strength (s_v, s_omega) of each controller (else None)."""
        ...

    def sent(self, u: tuple[float, float]) -> None:
        """The command (v m/s, omega rad/s) actually sent after limits and goal stop."""
        ...

    def reset(self) -> None:
        """Forget the prior."""
        ...


class InformationFuser:
    """``dif`` (information form) or, with ``kalman``, ``kf`` (covariance form)."""

    def __init__(self, spec: FusionSpec, kalman: bool) -> None:
        self.spec = spec
        self.kalman = kalman
        self._joint_mode = spec.channels == "joint"
        self._use_prior = spec.prior == "random_walk"
        self._slew_w = spec.slew_w_rad_s2 if self._use_prior else None
        self.reset()

    def reset(self) -> None:
        """Robot assumed at rest: prior (0, 0) with variance Q."""
        self._u_prev = (0.0, 0.0)
        self._p_prev = (0.0, 0.0)
        self._p_post = (0.0, 0.0)
        self._P_mat: np.ndarray | None = np.zeros((2, 2))

    def fuse(self, props: Sequence[Proposal], dt: float) -> tuple[FusedRecord, None]:
        if self._joint_mode:
            fu, finfo, prior_u, prior_info, p_post = self._joint(props, dt)
        else:
            fu, finfo, prior_u, prior_info, p_post = self._channels(props, dt)
        self._p_post = p_post
        return FusedRecord(fu, finfo, prior_u, prior_info, None), None

    def sent(self, u: tuple[float, float]) -> None:
        self._u_prev = (u[0], u[1])  # a plain tuple: the fastest to index in _channels
        self._p_prev = self._p_post

    def _slew(self, omega: float, dt: float) -> float:
        """``omega`` (rad/s) moved at most slew x ``dt`` from the last command sent: the
        bounded acceleration the random walk stands for, as a hard bound (the estimate projected
        on the reachable interval). Why: the planner's carrot and the corridor's confidence
        move in steps, and the fused mean passed a share of each step on in one cycle."""
        step = self._slew_w * dt
        w0 = self._u_prev[1]
        return w0 + step if omega > w0 + step else w0 - step if omega < w0 - step else omega

    def _q(self, dt: float) -> tuple[float, float]:
        a = self.spec.accel_v_m_s2 * dt
        b = self.spec.accel_w_rad_s2 * dt
        return a * a, b * b

    def _channels(self, props: Sequence[Proposal], dt: float) -> _Out:
        qv, q_omega = self._q(dt)
        obs_v = [(p.v, p.info_v) for p in props]
        obs_omega = [(p.omega, p.info_omega) for p in props]
        out_u = [0.0, 0.0]
        out_Y = [0.0, 0.0]
        pri_u = [0.0, 0.0]
        pri_Y = [0.0, 0.0]
        p_post = [math.inf, math.inf]
        for c, (obs, q) in enumerate(((obs_v, qv), (obs_omega, q_omega))):
            # the prior and the DIF in plain floats (fusion.dif_channel: the same numbers as
            # predict_random_walk + dif_fuse, without an Info per node); kf: the prior only
            pm, pY, u, Y = dif_channel(self._u_prev[c], self._p_prev[c], q,
                                       obs if not self.kalman else (), self._use_prior)
            pri_u[c] = pm
            pri_Y[c] = pY
            s_info = 0.0
            for _, i in obs:
                s_info += i
            if self.kalman:
                var0 = 1.0 / pY if pY > 0.0 else math.inf
                u, var = kf_fuse(pm, var0, obs)
                Y = 1.0 / var if var > 0.0 and math.isfinite(var) else 0.0
            if s_info <= 0.0:
                u = 0.0
            elif c == 1 and self._slew_w is not None:
                u = self._slew(u, dt)
            out_u[c] = u
            out_Y[c] = Y
            p_post[c] = 1.0 / Y if Y > 0.0 else math.inf
        return (
            (out_u[0], out_u[1]), (out_Y[0], out_Y[1]),
            (pri_u[0], pri_u[1]), (pri_Y[0], pri_Y[1]), (p_post[0], p_post[1]),
        )

    def _joint(self, props: Sequence[Proposal], dt: float) -> _Out:
        if self.kalman and not self._use_prior:
            # covariance form needs a finite prior: the per-channel KF handles "no prior"
            return self._channels(props, dt)
        qv, q_omega = self._q(dt)
        Q = np.diag([qv, q_omega])
        u_prev = np.array(self._u_prev, dtype=float)
        if self._use_prior:
            P_prev = np.diag(self._p_prev) if self._P_mat is None else self._P_mat
            if not np.all(np.isfinite(P_prev)):
                P_prev = np.diag([min(x, 1e12) for x in np.diag(P_prev)])
            y_pr, Y_pr = predict_random_walk_matrix(u_prev, P_prev, Q)
        else:
            y_pr, Y_pr = np.zeros(2), np.zeros((2, 2))
        obs = [(np.array([p.v, p.omega]), np.diag([p.info_v, p.info_omega])) for p in props]
        if not self.kalman:
            u, Y, _ = dif_fuse_matrix(y_pr, Y_pr, obs)
            P = np.linalg.solve(Y, np.eye(2)) if np.all(np.diag(Y) > 0.0) else None
        else:
            P_pr = np.linalg.solve(Y_pr, np.eye(2))
            x_pr = P_pr @ y_pr
            u, P = kf_fuse_matrix(x_pr, P_pr, obs)
            Y = np.linalg.solve(P, np.eye(2))
        s_v = sum(p.info_v for p in props)
        s_omega = sum(p.info_omega for p in props)
        uu = [float(u[0]) if s_v > 0.0 else 0.0, float(u[1]) if s_omega > 0.0 else 0.0]
        if s_omega > 0.0 and self._slew_w is not None:
            uu[1] = self._slew(uu[1], dt)
        self._P_mat = P
        diagY = (float(Y[0, 0]), float(Y[1, 1]))
        p_post = tuple(1.0 / d if d > 0.0 else math.inf for d in diagY)
        if P is not None:
            p_post = (float(P[0, 0]), float(P[1, 1]))
        if Y_pr[0, 0] > 0.0 and Y_pr[1, 1] > 0.0:
            pu = np.linalg.solve(Y_pr, y_pr)
            prior_u = (float(pu[0]), float(pu[1]))
        else:
            prior_u = (0.0, 0.0)
        return (
            (uu[0], uu[1]), diagY, prior_u,
            (float(Y_pr[0, 0]), float(Y_pr[1, 1])), p_post,
        )



class PriorityFuser:
    """``priority``: ARIA's ArPriorityResolver over the members' priorities and strengths."""

    def __init__(self, members: Sequence[Member]) -> None:
        self._prio = [m.priority for m in members]
        self._strength = [m.strength for m in members]

    def reset(self) -> None:
        """Memoryless."""

    def sent(self, u: tuple[float, float]) -> None:
        """Memoryless."""

    def fuse(self, props: Sequence[Proposal], dt: float) -> tuple[FusedRecord, Strengths]:
        strengths = self._strengths(props)
        out = [0.0, 0.0]
        tot = [0.0, 0.0]
        for c in (0, 1):
            vals = [
                (p.v if c == 0 else p.omega, p.info_v if c == 0 else p.info_omega, pr, st[c])
                for p, pr, st in zip(props, self._prio, strengths, strict=True)
            ]
            out[c], tot[c] = baselines.priority_resolve(vals)
        info = (sum(p.info_v for p in props), sum(p.info_omega for p in props))
        return FusedRecord((out[0], out[1]), info, (0.0, 0.0), (0.0, 0.0), (tot[0], tot[1])), \
            strengths

    def _strengths(self, props: Sequence[Proposal]) -> list[tuple[float, float]]:
        """Effective strength per controller and channel: configured x the controller's own."""
        out = []
        for p, cap in zip(props, self._strength, strict=True):
            s_v, s_omega = p.strength()
            out.append((cap * s_v, cap * s_omega))
        return out



class BaselineFuser:
    """``switching`` and ``average``: per channel, a pure combiner of :mod:`navfusion.baselines`
    over ``(u, information, key)`` per controller, the key being its priority (switching) or its
    weight (average)."""

    def __init__(self, combine: Callable[[list], float], keys: Sequence[float]) -> None:
        self._combine = combine
        self._keys = list(keys)

    def reset(self) -> None:
        """Memoryless."""

    def sent(self, u: tuple[float, float]) -> None:
        """Memoryless."""

    def fuse(self, props: Sequence[Proposal], dt: float) -> tuple[FusedRecord, None]:
        keys = self._keys
        # per channel, (u, information, key) per controller in run order
        u_v = self._combine([(p.v, p.info_v, k) for p, k in zip(props, keys, strict=True)])
        u_w = self._combine([(p.omega, p.info_omega, k)
                             for p, k in zip(props, keys, strict=True)])
        info = (sum(p.info_v for p in props), sum(p.info_omega for p in props))
        return FusedRecord((u_v, u_w), info, (0.0, 0.0), (0.0, 0.0), None), None


METHODS: Registry[FusionMethodInfo] = Registry("fusion method")
"""Every fusion method by name, in the order ``navfusion sim --fusion`` lists them."""

METHODS.register(FusionMethodInfo(
    "dif",
    "decentralized information filter (seed eqs. 21-24), random-walk prior; the main method",
    lambda spec, members: InformationFuser(spec, kalman=False),
))
METHODS.register(FusionMethodInfo(
    "kf",
    "the same fusion in Kalman (covariance) form; gives the same command as dif",
    lambda spec, members: InformationFuser(spec, kalman=True),
))
METHODS.register(FusionMethodInfo(
    "switching",
    "per channel, the highest-priority controller with information > 0 wins "
    "(behaviour-based switching)",
    lambda spec, members: BaselineFuser(baselines.switching, [m.priority for m in members]),
))
METHODS.register(FusionMethodInfo(
    "priority",
    "ARIA ArPriorityResolver: strength-weighted mean per priority level, higher levels use up "
    "strength first; strengths from the avoid ramp, the corridor estimator's confidence and "
    "the goal's configured strength",
    lambda spec, members: PriorityFuser(members),
))
METHODS.register(FusionMethodInfo(
    "average",
    "fixed-weight mean of the controllers that have an opinion on the channel",
    lambda spec, members: BaselineFuser(baselines.average, [m.weight for m in members]),
))

FUSION_METHODS: tuple[str, ...] = tuple(METHODS)
"""The built-in method names (a snapshot of :data:`METHODS` at import, for option choices)."""

FUSION_METHOD_DOCS = MappingProxyType({n: m.doc for n, m in METHODS.items()})
"""Built-in method name -> doc line."""
