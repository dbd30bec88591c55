"""What every controller returns: a proposal u = (v, omega) and its information."""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol

from navfusion.observations import Observations
from p2dx.state import RobotState


class Proposal(NamedTuple):
    """One controller's output for one cycle (a named tuple: immutable, and built in a third
    of a frozen dataclass's time; every controller makes one per cycle).

    Attributes:
        v: proposed translational velocity (m/s).
        omega: proposed rotational velocity (rad/s, CCW positive).
        info_v: information on v, 1/sigma_v^2 ((m/s)^-2); 0 = no opinion.
        info_omega: information on omega, 1/sigma_omega^2 ((rad/s)^-2); 0 = no opinion.
        detail: small JSON-ready dict for telemetry (estimates, tie-break side...), or None.
        strength_v, strength_omega: the controller's own ARIA-style strength on v / omega in
            [0, 1] (used only by the ``priority`` method, which multiplies it by the configured
            :attr:`~navfusion.spec.ControllerSpec.strength`); None = 1 where the channel has
            information, 0 where it has none.
    """

    v: float
    omega: float
    info_v: float
    info_omega: float
    detail: dict[str, Any] | None = None
    strength_v: float | None = None
    strength_omega: float | None = None

    def strength(self) -> tuple[float, float]:
        """(s_v, s_omega) in [0, 1]: :attr:`strength_v`/:attr:`strength_omega`, or 1/0 from the
        information when unset; always 0 on a channel without information."""
        s_v = self.strength_v if self.strength_v is not None else 1.0
        s_omega = self.strength_omega if self.strength_omega is not None else 1.0
        return (s_v if self.info_v > 0.0 else 0.0), (s_omega if self.info_omega > 0.0 else 0.0)

    @property
    def active(self) -> bool:
        """True if the proposal carries information on either channel."""
        return self.info_v > 0.0 or self.info_omega > 0.0


SILENT = Proposal(0.0, 0.0, 0.0, 0.0)


class Controller(Protocol):
    """A controller of the fused loop (pure law + at most a little explicit memory).

    A controller that steers to a goal also has ``set_goal(goal_xy, tolerance_m)`` (m), which
    :meth:`navfusion.loop.FusedLoop.set_goal` calls on every controller that has it.
    """

    name: str

    def propose(self, state: RobotState, obs: Observations) -> Proposal:
        """Proposal for ``state`` (odometry, velocities) and this cycle's observations ``obs``
        (``obs.sonar.fresh``: the ranges (m) fresh enough to use, None where there is none)."""
        ...

    def reset(self) -> None:
        """Forget any memory (hysteresis, ...)."""
        ...
